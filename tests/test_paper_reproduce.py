"""Smoke test of eomopt.tools.reproduce.reproduce (tiny studies, few claims) and of ``eomopt reproduce``'s errors."""

from __future__ import annotations

import re
import textwrap

import pytest

from eomopt.cli.main import main
from eomopt.errors import InputError
from eomopt.model.paper_data import PAPER_CASES
from eomopt.paper import evaluation
from eomopt.tools import reproduce as rep
from eomopt.paper.claims import claim

GAZE = """\
[sweep]
name = "tiny-gaze"
task = "search"
description = "tiny gaze field."
[axes]
problems = ["kim2020"]
motions = ["adduction"]
[axes.orientation]
mode = "listing"
yaw_deg = [-10, 10]
pitch_deg = [0]
[search]
max_size = 3
rows = "summary"
"""
ROBUST = """\
[sweep]
name = "tiny-robust"
task = "search"
description = "2 perturbed anatomies (sigma = 0.5 mm)."
[axes]
problems = ["kim2020"]
motions = ["depression"]
[perturbation]
samples = 2
sigma_mm = 0.5
seed = 1
include_nominal = true
[search]
max_size = 3
rows = "summary"
"""
FORMS = """\
[sweep]
name = "tiny-forms"
task = "solve"
description = "l2 by two solvers."
[axes]
problems = ["kim2020"]
motions = ["adduction"]
formulations = ["l2"]
solvers = ["clarabel", "qpsolvers:daqp"]
[solve]
rtol = 1e-6
"""
FORMS_EXACT = """\
[sweep]
name = "tiny-forms-exact"
task = "solve"
description = "l2 by the exact engine on two gazes."
[axes]
problems = ["kim2020"]
motions = ["adduction"]
formulations = ["l2"]
solvers = ["exact"]
[axes.orientation]
mode = "listing"
yaw_deg = [0, 10]
pitch_deg = [0]
[solve]
rtol = 1e-6
"""


def _drawn_as(real, drawn: list):
    """A stand-in for the figure function ``real``: binds its arguments to ``real``'s signature (a call the real one
    would refuse fails here too), records the call in ``drawn`` and writes a PNG signature to ``path``.

    The figures themselves are drawn by tests/test_figures.py; here they would take half of reproduce's time."""
    import inspect
    from pathlib import Path

    signature = inspect.signature(real)

    def draw(*args, **kwargs):
        bound = signature.bind(*args, **kwargs)
        path = Path(bound.arguments["path"])
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"\x89PNG\r\n\x1a\n")
        drawn.append(real.__name__)
        return path
    return draw


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """reproduce() on kim2020 with three claims and three tiny studies, counting the case simulations and the
    simulation figures (not drawn, see :func:`_drawn_as`)."""
    folder = tmp_path_factory.mktemp("repro")
    specs = {}
    for name, text in (("gaze", GAZE), ("robust", ROBUST), ("forms", FORMS), ("exact", FORMS_EXACT)):
        specs[name] = folder / f"{name}.toml"
        specs[name].write_text(textwrap.dedent(text), encoding="utf-8")
    studies = (rep.Study("Gaze field", specs["gaze"], specs["gaze"], "gaze"),
               rep.Study("Robustness", specs["robust"], specs["robust"], "robustness"),
               rep.Study("Formulations", specs["forms"], specs["forms"], "formulations", specs["exact"]))
    mp = pytest.MonkeyPatch()
    real = evaluation.evaluate_paper
    mp.setattr(rep, "evaluate_paper", lambda problems: real(
        problems, variants=False, claims=[claim("t4-adduction"), claim("sim-so-ir-mr"), claim("load-disturbance")]))
    calls = []
    from eomopt.paper import anatomy

    original = anatomy.simulate_case

    def counting(model, case, formulation="nnls", **kw):
        calls.append((getattr(case, "key", case), formulation, kw.get("angle_deg")))
        return original(model, case, formulation, **kw)

    mp.setattr(anatomy, "simulate_case", counting)
    from eomopt.report import figures, globe

    drawn = []
    mp.setattr(figures, "simulation_figure", _drawn_as(figures.simulation_figure, drawn))
    mp.setattr(globe, "globe_figure", _drawn_as(globe.globe_figure, drawn))
    out = folder / "reports"
    try:
        result = rep.reproduce(out, problems=("kim2020",), studies=studies, workers=1)
    finally:
        mp.undo()
    calls.append(("figures", tuple(drawn)))
    return result, calls


def test_returns_what_it_ran(run):
    """The result names the steps run, the report written and the paper's three simulated cases."""
    result, _ = run
    assert [s.name for s in result.steps] == ["paper", "simulations", "opensim", "physiology", "gaze", "robustness",
                                             "formulations"]
    assert result.report.exists() and result.paper is not None
    assert set(result.simulations) == {c.key for c in PAPER_CASES}


def test_every_linked_file_exists_and_is_listed(run):
    """Every file REPORT.md links exists, and every file it lists is linked."""
    result, _ = run
    text = result.report.read_text(encoding="utf-8")
    links = set(re.findall(r"\]\(([^)#]+\.(?:csv|png|md))\)", text))
    for link in links:
        if not link.startswith("../"):
            assert (result.output_dir / link).exists(), link
    assert {p.relative_to(result.output_dir).as_posix() for p in result.files} <= links


def test_report_opens_with_a_summary_and_captions_every_figure(run):
    """REPORT.md starts with the summary of findings; every embedded figure is followed by a caption."""
    result, _ = run
    text = result.report.read_text(encoding="utf-8")
    assert text.index("## Summary of findings") < text.index("## Provenance")
    lines = text.splitlines()
    for k, line in enumerate(lines):
        if line.startswith("!["):
            assert lines[k + 2].startswith("*"), line


def test_each_case_is_simulated_once(run):
    """The nnls case at the assumed 10° is simulated once although claims, report and figures use it."""
    _, calls = run
    for case in PAPER_CASES:
        assert calls.count((case.key, "nnls", 10.0)) == 1, case.key


def test_each_case_gets_its_time_series_and_globe_figures(run):
    """The simulations step draws one time-series and one globe figure per paper case (the figure functions'
    signatures accept the calls)."""
    _, calls = run
    drawn = dict(c for c in calls if c[0] == "figures")["figures"]
    assert sorted(drawn) == sorted(["simulation_figure", "globe_figure"] * len(PAPER_CASES))


def test_formulation_study_joins_the_exact_engines_sweep(run):
    """The quick formulation study also runs its exact-engine spec: its table is linked and every solver is
    compared with the exact engine on the cases both ran."""
    import pandas as pd

    result, _ = run
    step = result.step("formulations")
    assert {p.name for p in step.files} >= {"tiny-forms-exact.csv", "tiny-forms-exact.timing.csv"}
    table = pd.read_csv(result.output_dir / "tiny-forms-by-solver.csv").set_index("solver")
    assert table.loc["exact", "cases"] == 2 and table.loc["clarabel", "cases"] == 1
    assert table.loc["qpsolvers:daqp", "max deviation vs reference"].endswith("(exact)")


def test_unknown_step_is_an_input_error(tmp_path):
    """reproduce(skip=...) refuses an unknown step before any work."""
    with pytest.raises(InputError, match="unknown step"):
        rep.reproduce(tmp_path, skip=["nope"])


def test_cli_unknown_step_exits_2(tmp_path, capsys):
    """'eomopt reproduce --skip nope' exits 2 with one line."""
    assert main(["reproduce", "--output-dir", str(tmp_path), "--skip", "nope"]) == 2
    assert "unknown step" in capsys.readouterr().err


def test_opensim_step_writes_the_agreement_report(run):
    """The opensim step writes opensim-agreement.md with its CSV and figure, and REPORT.md links them."""
    result, _ = run
    step = result.step("opensim")
    names = {p.name for p in step.files}
    assert names == {"opensim-agreement.md", "opensim-agreement.csv", "opensim-moment-arms.png"}
    assert all(p.exists() for p in step.files)
    assert "opensim-agreement.md" in result.report.read_text(encoding="utf-8")


def test_cli_lists_the_library_steps():
    """The command line's --skip accepts exactly the steps reproduce() runs."""
    from eomopt.cli import reproduce as cli

    assert cli.STEPS == rep.STEPS and "opensim" in rep.STEPS
