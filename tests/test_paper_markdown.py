"""Tests of eomopt.paper.markdown and evaluation, and of ``eomopt paper``: the report against numbers computed here."""

from __future__ import annotations

import hashlib

import pandas as pd
import pytest

from eomopt.analysis.simulate import simulate
from eomopt.cli.main import build_parser, main
from eomopt.errors import InputError
from eomopt.model.problem_file import DEFAULT_PROBLEM
from eomopt.paper import evaluation
from eomopt.paper.claims import CLAIMS, claim
from eomopt.paper.markdown import CSV_NAMES, claims_rows, render, summary_lines, write_report
from eomopt.paper.verdicts import FAILS, HOLDS, PARTLY, UNTESTABLE
from eomopt.tables import PAPER_CLAIMS, PAPER_LOADING, PAPER_SETS


@pytest.fixture(scope="module")
def results():
    """Every claim on kim2020 as given (no sign variants), evaluated once."""
    return evaluation.evaluate_paper(["kim2020"], variants=False, generated="2026-01-01T00:00:00+00:00")


@pytest.fixture(scope="module")
def text(results):
    return render(results)


def test_main_table_has_one_row_per_claim(results, text):
    """The claims section has one table row per claim, each with the verdict column of kim2020."""
    section = text.split("## Claims, one per row")[1].split("### Tally")[0]
    rows = [ln for ln in section.splitlines() if ln.startswith("| ") and not ln.startswith("| claim")]
    assert len(rows) == len(CLAIMS)


def test_tally_table_matches_the_findings(results, text):
    """The tally rows equal counts of the counted findings computed here."""
    counted = [results.findings[c.key][0] for c in CLAIMS if c.counted]
    section = text.split("### Tally of the claims the paper makes")[1].split("\n## ")[0]
    for verdict in (HOLDS, PARTLY, FAILS, UNTESTABLE):
        n = sum(f.verdict == verdict for f in counted)
        assert f"| {verdict} | {n} |" in section


def test_provenance_names_the_file_hash(text):
    """The header gives the SHA-256 of the problem file's bytes."""
    assert hashlib.sha256(DEFAULT_PROBLEM.read_bytes()).hexdigest() in text.split("## Summary")[0]


def test_summary_quotes_the_simulated_yz_ratio(kim, results):
    """The summary's nnls y and z rotations of SO+IR are those of a simulation run here."""
    s = simulate(kim, motion="depression", muscles="SO,IR", formulation="nnls", output_points=2).summary
    y, z = abs(s["off_axis_y_deg"]), abs(s["off_axis_z_deg"])
    assert f"nnls {y:.4f}° (z {z:.4f}°)" in " ".join(summary_lines(results))


def test_claims_rows_follow_the_declared_table(results):
    """claims_rows gives one row per claim and anatomy with the declared columns."""
    frame = PAPER_CLAIMS.frame(claims_rows(results))
    assert len(frame) == len(CLAIMS) and list(frame.columns) == PAPER_CLAIMS.names
    assert set(frame.loc[~frame["counted"], "claim"]) == {c.key for c in CLAIMS if not c.counted}


def test_write_report_writes_markdown_and_the_csv_tables(results, tmp_path):
    """write_report writes the Markdown and the three CSV tables with their declared columns."""
    paths = write_report(results, tmp_path / "claims.md")
    assert paths[0].read_text(encoding="utf-8").startswith("# The paper's claims against the model")
    for name, table in zip(CSV_NAMES.values(), (PAPER_CLAIMS, PAPER_SETS, PAPER_LOADING)):
        frame = pd.read_csv(tmp_path / name)
        assert list(frame.columns) == table.names and len(frame)


def test_evaluation_refuses_an_empty_problem_list():
    """No problem is a clear InputError."""
    with pytest.raises(InputError):
        evaluation.evaluate_paper([])


def test_cli_writes_the_report(tmp_path, monkeypatch, capsys):
    """'eomopt paper --output F' writes the report and its CSVs and says where."""
    real = evaluation.evaluate_paper
    monkeypatch.setattr(evaluation, "evaluate_paper", lambda problems, **kw: real(
        problems, variants=False, claims=[claim("t4-adduction"), claim("load-disturbance")]))
    out = tmp_path / "claims.md"
    assert main(["paper", "--problem", "kim2020", "--output", str(out)]) == 0
    assert out.exists() and (tmp_path / CSV_NAMES["claims"]).exists()
    assert str(out) in capsys.readouterr().out


def test_cli_default_output_is_reports_paper_claims():
    """The default --output of 'eomopt paper' is reports/paper-claims.md."""
    assert build_parser().parse_args(["paper"]).output.replace("\\", "/") == "reports/paper-claims.md"


def test_cli_bad_problem_exits_2_with_one_line(capsys, tmp_path):
    """An unknown problem name makes 'eomopt paper' exit 2 with a one-line message."""
    assert main(["paper", "--problem", "no-such-anatomy", "--output", str(tmp_path / "x.md")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("eomopt paper: error:")
