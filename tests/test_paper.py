"""Tests of eomopt.report.paper and ``eomopt paper``: claims, verdicts, sensitivity, provenance."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
import types

import numpy as np
import pytest

from eomopt import __version__
from eomopt.cli.main import main
from eomopt.errors import InputError
from eomopt.formulations.closed_form import table4_active
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.model import load_problem, problem_hash
from eomopt.model.muscles import MUSCLES
from eomopt.report import paper
from eomopt.solvers.engine import ForceSolver

VERDICTS = {paper.HOLDS, paper.PARTLY, paper.FAILS}

_CACHE: dict = {}


def _kim_report() -> str:
    """The kim2020 report without the simulation section (built once)."""
    if "report" not in _CACHE:
        _CACHE["report"] = paper.paper_report(["kim2020"], simulation=False, generated="2026-01-01T00:00:00+00:00")
    return _CACHE["report"]


def _anatomy(name="kim2020") -> paper.Anatomy:
    key = ("anat", name)
    if key not in _CACHE:
        _CACHE[key] = paper.Anatomy(name, load_problem(name))
    return _CACHE[key]


def test_every_claim_gets_a_verdict_on_every_anatomy():
    """Each claim evaluates to holds / holds only partly / fails, with numbers, on each bundled anatomy."""
    anats = [_anatomy(n) for n in ("kim2020", "seekid", "volkmann")]
    findings = paper._evaluate(anats)
    assert set(findings) == {c.key for c in paper.CLAIMS}
    for key, fs in findings.items():
        assert len(fs) == 3
        for f in fs:
            assert f.verdict in VERDICTS, (key, f)
            assert any(ch.isdigit() for ch in f.detail), key


def test_report_has_one_row_per_claim():
    """The claims section has one table row per claim, with a column per anatomy."""
    text = _kim_report()
    section = text.split("## Claims, one per row")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and not line.startswith("| claim")]
    assert len(rows) == len(paper.CLAIMS)
    assert all(line.count("**") >= 2 for line in rows)


def test_provenance_header_names_version_files_hashes_and_solvers():
    """The report opens with eomopt's version, the date, each problem file's SHA-256 and solver versions."""
    head = _kim_report().split("## Summary")[0]
    assert f"eomopt {__version__}" in head
    assert "2026-01-01T00:00:00+00:00" in head
    assert "problems/kim2020.toml" in head and problem_hash("kim2020") in head
    assert "highs" in head and "scip" in head and "cvxpy" in head


def test_table4_rows_use_the_papers_eq9_forces():
    """The Table 4 finding quotes the pinv-augmented forces of Table 4's set and fails exactly when one is negative."""
    anat = _anatomy()
    for motion in MOTIONS:
        sol = ForceSolver("pinv-augmented").solve(force_problem(anat.model, motion=motion))
        finding = paper._table4_check(motion)(anat)
        sub = table4_active(motion)
        for i in sub:
            assert f"{MUSCLES[i]} {sol.forces[i] * 1e3:.4f}" in finding.detail
        negative = bool(np.any(sol.forces[list(sub)] <= 0))
        assert (finding.verdict == paper.FAILS) == negative


def test_table1_verdict_fails_when_a_first_effect_is_reversed():
    """Mirroring SR's insertion vertically reverses its elevation, and Table 1's SR row then fails."""
    model = load_problem("kim2020")
    sr = model.muscles[MUSCLES.index("SR")]
    flipped = sr.moved(insertion=sr.insertion * np.array([1, 1, -1]), pulley=sr.pulley * np.array([1, 1, -1]),
                       origin=sr.origin * np.array([1, 1, -1]))
    muscles = tuple(flipped if m.name == "SR" else m for m in model.muscles)
    anat = paper.Anatomy("mirrored", model.replace(muscles=muscles))
    assert anat.G[0, MUSCLES.index("SR")] < 0
    assert paper._table1_check("SR")(anat).verdict == paper.FAILS


def test_flip_pulley_z_negates_only_the_named_heights():
    """flip_pulley_z negates the z of the named pulleys and leaves everything else as it was."""
    model = load_problem("kim2020")
    flipped = paper.flip_pulley_z(model, ("LR", "MR"))
    for a, b in zip(model.muscles, flipped.muscles):
        sign = -1.0 if a.name in ("LR", "MR") else 1.0
        np.testing.assert_array_equal(b.pulley, a.pulley * np.array([1, 1, sign]))
        np.testing.assert_array_equal(b.insertion, a.insertion)
        np.testing.assert_array_equal(b.origin, a.origin)


def test_sensitivity_marks_a_claim_fragile_when_a_flip_changes_it():
    """A claim whose verdict changes under a pulley flip is listed as fragile, naming the flip."""
    anats = [_anatomy()]
    findings = paper._evaluate(anats)
    _, fragile = paper._sensitivity(anats, findings)
    variants = [paper.Anatomy("v", paper.flip_pulley_z(anats[0].model, m)) for m in paper.VARIANTS.values()]
    var_findings = paper._evaluate(variants)
    for c in paper.CLAIMS:
        changed = any(vf.verdict != findings[c.key][0].verdict for vf in var_findings[c.key])
        assert (c.key in fragile) == changed, c.key


def test_why_three_paragraph_cites_caratheodory_without_overclaiming():
    """The 'why three' section ties the count to 3 torque dimensions and one-way muscles, and says 'generic'."""
    section = _kim_report().split("## Why three?")[1].split("\n## ")[0]
    assert "Carathéodory" in section and "three dimensions" in section and "pull" in section
    assert "generic" in section


def test_simulation_section_is_appended_when_the_module_exists(monkeypatch):
    """paper_report calls eomopt.report.paper_simulation.simulation_section(models) when it is importable."""
    fake = types.ModuleType("eomopt.report.paper_simulation")
    seen = {}

    def section(models):
        seen["names"] = [m.name for m in models]
        return "## Simulated here\n\nfake section\n"

    fake.simulation_section = section
    fake.__spec__ = importlib.machinery.ModuleSpec("eomopt_fake_simulation", None)
    monkeypatch.setitem(sys.modules, "eomopt_fake_simulation", fake)
    monkeypatch.setattr(paper, "SIMULATION_MODULE", "eomopt_fake_simulation")
    text = paper.paper_report(["kim2020"], sensitivity=False)
    assert seen["names"] == ["kim2020"] and "## Simulated here" in text


def test_simulation_section_is_skipped_when_the_module_is_missing(monkeypatch):
    """Without eomopt.report.paper_simulation the report is written without that section."""
    monkeypatch.setattr(paper, "SIMULATION_MODULE", "eomopt.report.no_such_simulation_module")
    text = paper.paper_report(["kim2020"], sensitivity=False)
    assert "## Why three?" in text and "Dynamic simulation" not in text


def test_empty_problem_list_raises_input_error():
    """An empty list of problems is a clear InputError."""
    with pytest.raises(InputError):
        paper.paper_report([])


def test_cli_writes_the_report(tmp_path, monkeypatch, capsys):
    """'eomopt paper --problem kim2020 --output F' writes the Markdown report and says where."""
    monkeypatch.setattr(paper, "SIMULATION_MODULE", "eomopt.report.no_such_simulation_module")
    out = tmp_path / "claims.md"
    assert main(["paper", "--problem", "kim2020", "--output", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert text.startswith("# The paper's claims against the model")
    assert "## Sensitivity to the two unresolved pulley heights" in text
    assert str(out) in capsys.readouterr().out


def test_cli_default_output_is_reports_paper_claims():
    """The default --output of 'eomopt paper' is reports/paper-claims.md."""
    from eomopt.cli.main import build_parser

    args = build_parser().parse_args(["paper"])
    assert args.output.replace("\\", "/") == "reports/paper-claims.md"


def test_cli_bad_problem_exits_2_with_one_line(capsys, tmp_path):
    """An unknown problem name makes 'eomopt paper' exit 2 with a one-line message."""
    assert main(["paper", "--problem", "no-such-anatomy", "--output", str(tmp_path / "x.md")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("eomopt paper: error:")
