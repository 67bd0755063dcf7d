"""The README's summary of the paper report states the numbers the code computes (issue 17).

Every number of the README section "What the model says about the paper" is rebuilt here
from the evaluated claims (kim2020 under its four sign choices) or computed directly, and
looked up in the README's text: never read from the generated report. The fixture evaluates
every claim on the four sign variants of kim2020 (the tallies need them), which is why this
module takes longer than the usual 2 s: it is the only check that the README's headline
numbers are the code's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eomopt.formulations.problem import force_problem
from eomopt.model.muscles import parse_muscles
from eomopt.paper import evaluation
from eomopt.paper.checks_count import best_pairs
from eomopt.paper.checks_loading import loading_rows
from eomopt.paper.rules import RULE_NNLS, RULE_TWO_AXES, two_axes_forces
from eomopt.paper.sensitivity import ANATOMY_CONSISTENT, TUNED, sign_role
from eomopt.paper.text import pct, signed
from eomopt.paper.verdicts import FAILS, HOLDS, PARTLY, RULE_DEPENDS, UNTESTABLE

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.fixture(scope="module")
def section() -> str:
    """The README's paper section, whitespace collapsed (the README wraps its lines)."""
    text = README.read_text(encoding="utf-8")
    body = text.split("## What the model says about the paper", 1)[1].split("\n### ", 1)[0]
    return " ".join(body.split())


@pytest.fixture(scope="module")
def results():
    """Every claim on kim2020 under the four sign choices (no other anatomy)."""
    return evaluation.evaluate_paper(["kim2020"], generated="2026-01-01T00:00:00+00:00")


def _role(results, role):
    return next(k for k in results.variants_of(results.main) if sign_role(results.anatomies[k]) == role)


def test_readme_tallies_are_the_computed_ones(results, section):
    """Lead (anatomy-consistent) and tuned tallies in the README are the counts of the evaluated verdicts."""
    t = results.tally(_role(results, ANATOMY_CONSISTENT))
    assert (f"{t[HOLDS]} hold, {t[PARTLY]} hold only partly, {t[FAILS]} fail, {t[RULE_DEPENDS]} depend on the "
            f"force rule, {t[UNTESTABLE]} cannot be tested") in section
    t = results.tally(_role(results, TUNED))
    assert (f"{t[HOLDS]} hold, {t[PARTLY]} partly, {t[FAILS]} fail, {t[RULE_DEPENDS]} depend on the force rule, "
            f"{t[UNTESTABLE]} cannot be tested") in section
    assert section.index("anatomy-consistent signs") < section.index("The tuned choice")


def test_readme_three_muscle_numbers(results, section):
    """Closest pair and the parallel-axes counts of the lead anatomy."""
    lead = results.anatomies[results.lead]
    motion, pair = min(best_pairs(lead).items(), key=lambda kv: kv[1]["residual_rel"])
    assert f"closest pair ({pair['pair']} for {motion}, anatomy-consistent signs) leaves " \
           f"{pct(pair['residual_rel'], 2)}" in section
    v = results.findings["parallel"][results.lead].values
    assert f"needs {v['parallel_spanning']} muscles against {v['real_spanning']} in the real geometry" in section
    assert results.findings["parallel"][results.lead].verdict == PARTLY and "holds only partly" in section


def test_readme_two_muscle_numbers(kim, results, section):
    """SO+IR under nnls and the two-axes rule, the amplitudes for 0.86°, the ratios, the two-axes tensions."""
    k = results.lead
    rules = results.findings["sim-so-ir-sign"][k].values["by_rule"]
    assert f"{abs(rules[RULE_NNLS][1]):.4f}° under nnls" in section
    assert f"but {abs(rules[RULE_TWO_AXES][1]):.4f}° when the x and y torque rows" in section
    problem = force_problem(kim, motion="depression")
    t = two_axes_forces(problem.G, problem.torque, parse_muscles("IR,SO")) * np.asarray(kim.tension_scale)
    assert f"(IR {t[3] * 1e3:.3f}, SO {t[4] * 1e3:.3f} mN)" in section
    size = results.findings["sim-so-ir-size"][k].values
    assert f"{size['amplitude_for_paper_deg']:.1f}° in 0.1 s under nnls and at " \
           f"{size['amplitude_for_paper_deg_two_axes']:.1f}° under the two-axes rule" in section
    amp = results.anatomies[k].amplitude()
    assert f"|y|/|z| = {amp.static_yz_ratio:.3f} is amplitude-free" in section
    assert f"falls from {amp.yz_ratio[0]:.3f} at {amp.amplitudes_deg[0]:g}° to {amp.yz_ratio[-1]:.3f} at " \
           f"{amp.amplitudes_deg[-1]:g}°" in section
    verdicts = results.findings["sim-so-ir-y"][k].values["verdicts"]
    assert (verdicts[RULE_TWO_AXES], verdicts[RULE_NNLS]) == (HOLDS, FAILS)


def test_readme_loading_numbers(results, section):
    """Net force range over Σ|t|, the forward sets, SR/IO along y, stiffness and margins of the lead anatomy."""
    k = results.lead
    lead = results.anatomies[k]
    net = [r for r in loading_rows(lead) if r["role"].startswith("Table 4")]
    fracs = [r["net_over_abs_total"] for r in net]
    assert f"is {100 * min(fracs):.0f}–{100 * max(fracs):.0f} % of their total tension Σ|t|" in section
    forwards = [r["motion"] for r in net if r["net_force_y_N"] > 0]
    assert f"points forwards for {len(forwards)} of the 6 sets ({', '.join(forwards)})" in section
    y = results.findings["load-elevation-x"][k].values["components_by_axis"]["y"]
    assert f"(SR {signed(y['SR'] * 1e3)}, IO {signed(y['IO'] * 1e3)} mN)" in section
    d = results.findings["load-disturbance"][k].values
    assert f"at most {pct(d['stiffness_over_orbit'], 1)} of the orbit's passive stiffness" in section
    assert f"positive definite for {sum(d['positive_definite'])} of 6 sets" in section
    m = list(d["margins"].values())
    assert f"only {pct(min(m), 0).replace(' %', '')}–{pct(max(m), 0)} of |T|" in section


def test_readme_hill_numbers(results, section):
    """The Hill claim's passive share at the primary length and at +10 %, and its verdict."""
    f = results.findings["sim-others-negligible"][results.lead]
    ratios = list(f.values["worst_ratio_by_l_opt"].items())
    plus = next(v for name, v in ratios if "+10" in name)
    assert f"is {100 * ratios[0][1]:.0f} % of the active one with l_opt = the primary-position length and " \
           f"{100 * plus:.0f} % at +10 %" in section
    assert f.verdict == UNTESTABLE and "not testable" in section


def test_summary_leads_with_the_anatomy_consistent_signs(results):
    """Point 8: the summary's first line is the LR −, MR − column's tally; the tuned one follows, named as tuned."""
    from eomopt.paper.markdown import summary_lines

    lead = results.anatomies[results.lead]
    assert lead.pulley_z_mm("LR") < 0 and lead.pulley_z_mm("MR") < 0
    first = summary_lines(results)[0]
    tuned = _role(results, TUNED)
    assert first.index(results.label(results.lead)) < first.index(results.label(tuned))
    assert "tuned" in results.label(tuned) and results.anatomies[tuned].pulley_z_mm("MR") > 0
