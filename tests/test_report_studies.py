"""Tests of the study reports' proportions and figures (eomopt.report.studies, figures, globe; issue 17).

Every proportion is checked against a Wilson interval computed here from its formula, every
figure fix against the drawn artists (the figure is captured instead of saved).
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from eomopt.analysis.proportions import proportion_text, wilson_interval
from eomopt.report import figures as figures_mod
from eomopt.report import globe as globe_mod
from eomopt.report import studies

Z95 = 1.959963984540054


def wilson(k: int, n: int) -> tuple[float, float]:
    """The Wilson score interval from its formula (an oracle independent of scipy)."""
    p = k / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 / (1 + Z95**2 / n) * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n))
    return centre - half, centre + half


@pytest.mark.parametrize(("k", "n"), [(0, 20), (0, 200), (9, 20), (20, 20), (3, 169), (86, 2000)])
def test_wilson_interval_matches_its_formula(k, n):
    """wilson_interval is the Wilson score interval (0 of 20: upper bound 0.161)."""
    lo, hi = wilson_interval(k, n)
    elo, ehi = wilson(k, n)
    assert lo == pytest.approx(max(elo, 0.0), abs=1e-12) and hi == pytest.approx(min(ehi, 1.0), abs=1e-12)


def test_zero_of_twenty_is_at_most_sixteen_percent():
    """A zero count is shown with its upper bound: 0 of 20 → [0.00, 0.16], 0 of 200 → [0.000, 0.019]."""
    assert proportion_text(0, 20) == f"0.00 [0.00, {Z95**2 / (20 + Z95**2):.2f}]" == "0.00 [0.00, 0.16]"
    assert proportion_text(0, 200) == f"0.000 [0.000, {Z95**2 / (200 + Z95**2):.3f}]" == "0.000 [0.000, 0.019]"


def test_proportion_text_rejects_impossible_counts():
    """k > n is an error, not a proportion above 1."""
    with pytest.raises(ValueError, match="0 <= k <= n"):
        wilson_interval(5, 3)


def _robustness_frame(n: int = 20) -> pd.DataFrame:
    """A synthetic robustness sweep: intorsion's Table 4 set balances in no sample, adduction's in 9 of n."""
    rows = []
    for sample in range(n + 1):
        rows.append({"problem": "kim2020", "sample": sample, "motion": "intorsion", "status": "ok",
                     "minimal_sets": "MR+SR+SO", "balanced_sets": "MR+SR+SO", "sigma_mm": 0.5 if sample else 0.0})
        add = "MR+SR+IR;SR+IR+IO" if sample < 10 else "SR+IR+IO"
        rows.append({"problem": "kim2020", "sample": sample, "motion": "adduction", "status": "ok",
                     "minimal_sets": add, "balanced_sets": add, "sigma_mm": 0.5 if sample else 0.0})
    return pd.DataFrame(rows)


def test_robustness_table_lists_table4_set_with_its_zero_count():
    """Table 4's set is in the table even where it balances in no sample: count 0, upper bound z²/(n + z²)."""
    table = studies.robustness_table(_robustness_frame(20))
    row = table[(table["motion"] == "intorsion") & (table["set"] == "LR+SR+SO")].iloc[0]
    assert row["balanced"] == 0 and row["n"] == 20 and row["ci_low"] == 0
    assert row["ci_high"] == pytest.approx(Z95**2 / (20 + Z95**2))
    add = table[(table["motion"] == "adduction") & (table["set"] == "MR+SR+IR")].iloc[0]
    assert add["balanced"] == 9 and (add["ci_low"], add["ci_high"]) == pytest.approx(wilson(9, 20))


def test_robustness_summary_gives_the_interval_of_a_zero():
    """'0 (minimal in no sample)' carries its interval, computed from the count."""
    summary = studies.robustness_summary(studies.robustness_table(_robustness_frame(20))).set_index("motion")
    hi = Z95**2 / (20 + Z95**2)
    assert summary.loc["intorsion", "P(Table 4 set balances) [95% CI]"] == \
        f"0.00 [0.00, {hi:.2f}] (minimal in no sample)"
    lo9, hi9 = wilson(9, 20)
    assert summary.loc["adduction", "P(Table 4 set balances) [95% CI]"] == f"{9 / 20:.2f} [{lo9:.2f}, {hi9:.2f}]"


def _capture(monkeypatch, module):
    """Replace a module's save_figure by one that keeps the figure."""
    kept = []

    def keep(fig, path, **_):
        kept.append(fig)
        return path

    monkeypatch.setattr(module, "save_figure", keep)
    return kept


def test_robustness_figure_shows_table4_set_and_marks_zero(monkeypatch, tmp_path):
    """The intorsion panel lists Table 4's LR+SR+SO, its zero bar marked '0 (≤ upper bound)'."""
    kept = _capture(monkeypatch, studies)
    studies.robustness_figure(studies.robustness_table(_robustness_frame(20)), tmp_path / "r.png", sigma_mm=0.5)
    panel = next(ax for ax in kept[0].axes if ax.get_title() == "intorsion")
    assert "LR+SR+SO (Table 4)" in [t.get_text() for t in panel.get_yticklabels()]
    assert f"0 (≤ {Z95**2 / (20 + Z95**2):.2f})" in [t.get_text() for t in panel.texts]


def _gaze_frame() -> pd.DataFrame:
    """A 4×4 synthetic gaze field of elevation: Table 4's LR+SR+IO best at 3 gazes, balancing at 5."""
    rows = []
    for i, (yaw, pitch) in enumerate((y, p) for y in (-10, 0, 10, 20) for p in (-10, 0, 10, 20)):
        best = "LR+SR+IO" if i < 3 else ("MR+SR+IO" if i < 12 else "SR+IR+IO")
        balanced = "LR+SR+IO;MR+SR+IO" if i < 5 else best
        rows.append({"problem": "kim2020", "motion": "elevation", "yaw_deg": yaw, "pitch_deg": pitch,
                     "best_set": best, "balanced_sets": balanced, "best_margin": 0.01 * (i + 1),
                     "best_cost_l2": 1e-6, "status": "ok"})
    return pd.DataFrame(rows)


def test_gaze_field_shares_carry_wilson_intervals():
    """Where Table 4's set is best and balances, and the commonest best set: k/n with the Wilson interval."""
    row = studies.gaze_field_summary(_gaze_frame()).iloc[0]

    def text(k, n):
        lo, hi = wilson(k, n)
        return f"{100 * k / n:.0f} % [{100 * max(lo, 0):.0f}, {100 * min(hi, 1):.0f} %]"

    assert row["Table 4 set best at [95% CI]"] == text(3, 16)
    assert row["Table 4 set balances at [95% CI]"] == text(5, 16)
    assert row["most common best set [95% CI]"] == f"MR+SR+IO ({text(9, 16)})"
    table = studies.gaze_field_table(_gaze_frame())
    assert table.loc[table["best set"] == "SR+IR+IO", "share of field [95% CI]"].iloc[0] == text(4, 16)


def test_margin_panels_say_they_show_the_best_sets_margin(monkeypatch, tmp_path):
    """The margin map's panel titles name the best set's margin (Table 4's set only for reference)."""
    kept = _capture(monkeypatch, studies)
    studies.gaze_field_figures(_gaze_frame(), tmp_path)
    margin = kept[1]
    titles = [ax.get_title() for ax in margin.axes if ax.get_title()]
    assert titles == ["elevation: margin of the best set (Table 4: LR+SR+IO)"]


def _rgb_distance(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a[:3]) - np.asarray(b[:3])))


@pytest.mark.parametrize("n", [2, 5, 10, 14, 20])
def test_best_set_colours_are_distinct(n):
    """No two sets of the best-set map share a colour: RGB distance ≥ 0.25 between any two of up to 20."""
    from matplotlib.colors import to_rgb

    colours = [to_rgb(c) for c in studies.set_palette(n)]
    assert len(colours) == n
    assert min(_rgb_distance(a, b) for a, b in combinations(colours, 2)) >= 0.25


def test_component_colours_are_not_muscle_colours():
    """x, y, z components and muscles never share a colour in the simulation figure."""
    from matplotlib.colors import to_rgb

    muscles = [to_rgb(c) for c in figures_mod.MUSCLE_COLORS.values()]
    axes = [to_rgb(c) for c in figures_mod.AXIS_COLORS.values()]
    assert min(_rgb_distance(a, m) for a in axes for m in muscles) >= 0.15


def test_simulation_figure_has_legend_entries_for_the_dotted_curves(monkeypatch, tmp_path, kim):
    """Muscles outside the set (dotted length curves) have legend entries of their own, dotted."""
    from eomopt.analysis.simulate import simulate

    kept = _capture(monkeypatch, figures_mod)
    res = simulate(kim, motion="depression", muscles="SO,IR", formulation="nnls", output_points=3)
    figures_mod.simulation_figure(res, tmp_path / "s.png")
    legend = kept[0].legends[0]
    dotted = {t.get_text(): h.get_linestyle() for t, h in zip(legend.get_texts(), legend.legend_handles)}
    for m in ("LR", "MR", "SR", "IO"):
        assert dotted[f"{m} (not pulling; length only)"] == ":"
    assert "SO" in dotted and "IR" in dotted


def test_globe_rows_are_titled_with_the_rotation_vector(monkeypatch, tmp_path, kim):
    """Each row names its orientation as a rotation vector (the text's convention), not Fick angles."""
    from eomopt.mechanics.orientation import as_orientation

    kept = _capture(monkeypatch, globe_mod)
    end = Rotation.from_rotvec(np.radians([0.271, -9.95, -0.648]))
    globe_mod.globe_figure(kim, {"rest": None, "end": end}, tmp_path / "g.png")
    titles = [sf._suptitle.get_text() for sf in kept[0].subfigs]
    rv = np.degrees(as_orientation(end).rotation.as_rotvec())
    assert titles[1].startswith(f"end: rotation vector (x, y, z) = ({rv[0]:+.3f}°, {rv[1]:+.3f}°, {rv[2]:+.3f}°)")
    assert not any("Fick" in t for t in titles)


def test_search_summary_rows_carry_tensions(kim):
    """tension_{m}_N = λ_m · force_{m}_N, as in the solve table; the columns exist in the summary table."""
    from eomopt.analysis.sweep.tasks import add_tensions
    from eomopt.model.muscles import MUSCLES
    from eomopt.tables import SEARCH_SUMMARY

    names = SEARCH_SUMMARY.names
    assert all(f"tension_{m}_N" in names for m in MUSCLES)
    forces = np.array([0.0, 1.2, 0.4, 0.0, 0.3, 0.0])
    row = add_tensions({f"force_{m}_N": f for m, f in zip(MUSCLES, forces)}, kim)
    expected = forces * np.asarray(kim.tension_scale)
    assert [row[f"tension_{m}_N"] for m in MUSCLES] == pytest.approx(expected.tolist(), rel=1e-15)


# --- population: P(Table 4's set balances) ------------------------------------------------------
def _wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval from its closed form (independent of scipy's binomtest)."""
    centre = (k + z * z / 2) / (n + z * z)
    half = z / (n + z * z) * (k * (n - k) / n + z * z / 4) ** 0.5
    return centre - half, centre + half


def _population_csv(tmp_path):
    """A small population table: adduction's Table 4 set (MR+SR+IR) balances 7 of 10 valid samples, one more
    sample is invalid; elevation's (LR+SR+IO) 0 of 10, though a superset and a near-name balance."""
    rows = [{"problem": "kim2020", "sample": 0, "motion": m, "status": "ok", "sigma_mm": 0.0,
             "balanced_sets": "MR+SR+IR;LR+MR+SR+IR" if m == "adduction" else "LR+SR"} for m in ("adduction", "elevation")]
    for s in range(1, 12):
        rows.append({"problem": "kim2020", "sample": s, "motion": "adduction", "sigma_mm": 0.5,
                     "status": "invalid_model" if s == 11 else "ok",
                     "balanced_sets": "MR+SR+IR" if s <= 7 or s == 11 else "LR+MR+SR+IR"})
        if s <= 10:
            rows.append({"problem": "kim2020", "sample": s, "motion": "elevation", "status": "ok", "sigma_mm": 0.5,
                         "balanced_sets": "LR+SR+IO+SO;LR+SR+I"})
    path = tmp_path / "population.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_population_table_counts_table4_sets_with_wilson_intervals(tmp_path):
    """P(Table 4's set balances) counts exact set names over valid perturbed samples; intervals are Wilson's."""
    from eomopt.report.studies import population_table

    table = population_table(_population_csv(tmp_path)).set_index("motion")
    add, ele = table.loc["adduction"], table.loc["elevation"]
    assert (add["table4_set"], add["n"], add["balanced"], add["excluded"]) == ("MR+SR+IR", 10, 7, 1)
    assert (ele["n"], ele["balanced"], ele["excluded"]) == (10, 0, 0)  # LR+SR+IO+SO is not LR+SR+IO
    assert add["nominal_balances"] and not ele["nominal_balances"]
    for r, k in ((add, 7), (ele, 0)):
        assert r["p_balanced"] == k / 10
        assert np.allclose((r["ci_low"], r["ci_high"]), _wilson(k, 10), rtol=0, atol=1e-12)


def test_population_report_writes_table_and_figure_or_nothing(tmp_path):
    """The report writes its table and figure for a population CSV, and returns None when there is none."""
    from eomopt.report.studies import population_report

    assert population_report(tmp_path / "absent.csv", tmp_path / "figures") is None
    body, files = population_report(_population_csv(tmp_path), tmp_path / "figures")
    assert {f.name for f in files} == {"population-table4.csv", "population-table4.png"}
    assert all(f.stat().st_size > 0 for f in files)
    assert "| kim2020 | adduction | MR+SR+IR | 0.70 [" in body and "population-table4.png" in body


def _solve_rows(solver: str, statuses, forces) -> list[dict]:
    """Rows of a synthetic l2 solve sweep: one per case (adduction at yaw 0, 10, ...), forces in N."""
    from eomopt.tables import FORCE_COLUMNS

    rows = []
    for k, (status, f) in enumerate(zip(statuses, forces)):
        row = {"problem": "kim2020", "sample": 0, "motion": "adduction", "magnitude_Nm": 1e-5, "yaw_deg": 10.0 * k,
               "pitch_deg": 0.0, "roll_deg": 0.0, "hill": False, "muscles": "all", "formulation": "l2",
               "solver": solver, "status": status, "residual_rel": 0.0, "bound_violation_N": 0.0,
               "support_size": 3}
        row.update(dict(zip(FORCE_COLUMNS, f)))
        rows.append(row)
    return rows


def test_formulation_table_compares_each_solver_with_the_exact_engine_case_by_case():
    """Reference = the exact engine where it ran; status agreement and force deviation over the shared cases."""
    nan6 = [float("nan")] * 6
    one, other = [1.0, 2.0, 0, 0, 0, 0], [1.0, 2.5, 0, 0, 0, 0]
    exact = _solve_rows("exact", ["optimal", "infeasible", "optimal", "optimal"], [one, nan6, one, one])
    osqp = _solve_rows("osqp", ["optimal", "not_converged", "optimal"], [one, nan6, other])
    table = studies.formulation_table(pd.DataFrame(exact + osqp)).set_index("solver")
    assert (table["reference"] == "exact").all()
    assert table.loc["exact", "success_rate"] == 1.0  # optimal or infeasible (a proof) settle a case
    assert table.loc["osqp", "success_rate"] == pytest.approx(2 / 3)
    assert table.loc["osqp", "compared"] == 3 and table.loc["osqp", "status_agreement"] == pytest.approx(2 / 3)
    assert table.loc["osqp", "max_deviation"] == pytest.approx(0.5 / 2.0)  # max |ΔF| / max |F_ref|


def test_status_agreement_skips_the_cases_the_reference_did_not_settle():
    """A case where the exact engine raised is not counted against another solver's status."""
    nan6 = [float("nan")] * 6
    one = [1.0, 2.0, 0, 0, 0, 0]
    exact = _solve_rows("exact", ["optimal", "error"], [one, nan6])
    scip = _solve_rows("scip", ["optimal", "optimal"], [one, one])
    table = studies.formulation_table(pd.DataFrame(exact + scip)).set_index("solver")
    assert table.loc["scip", "compared"] == 1 and table.loc["scip", "status_agreement"] == 1.0


def test_formulation_table_falls_back_to_the_kinds_reference_without_the_exact_engine():
    """Without exact-engine rows an l2 answer is compared with Clarabel's."""
    one = [1.0, 2.0, 0, 0, 0, 0]
    rows = _solve_rows("clarabel", ["optimal"], [one]) + _solve_rows("daqp", ["optimal"], [[1.0, 2.0, 1e-3, 0, 0, 0]])
    table = studies.formulation_table(pd.DataFrame(rows)).set_index("solver")
    assert (table["reference"] == "clarabel").all()
    assert table.loc["daqp", "max_deviation"] == pytest.approx(1e-3 / 2.0)
