"""Tests of the paper's checks (eomopt.paper.checks_*, claims, verdicts): verdicts against numbers computed here."""

from __future__ import annotations

import numpy as np
import pytest

from eomopt.analysis.search import search_subsets
from eomopt.analysis.simulate import simulate
from eomopt.formulations.closed_form import table4_active
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.loading import pull_directions, tension_stiffness
from eomopt.mechanics.motions import MOTIONS
from eomopt.mechanics.paths import moment_matrix, muscle_geometry
from eomopt.model.muscles import MUSCLES, parse_muscles
from eomopt.paper import checks_cases, checks_count, checks_loading, checks_tables
from eomopt.paper.anatomy import Anatomy
from eomopt.paper.claims import CLAIMS, claim
from eomopt.paper.sensitivity import flip_pulley_z
from eomopt.paper.verdicts import FAILS, HOLDS, PARTLY, UNTESTABLE, VERDICTS, Claim, Finding, evaluate, tally
from eomopt.solvers.engine import ForceSolver

AXIS = {m: (int(np.flatnonzero(v)[0]), float(v[np.flatnonzero(v)[0]])) for m, v in MOTIONS.items()}


@pytest.fixture(scope="module")
def anat(kim):
    """kim2020 as given, its computations cached for the module."""
    return Anatomy("kim2020", kim)


# --- the framework ----------------------------------------------------------------------------
def test_every_claim_has_a_known_verdict_and_numbers(anat):
    """Each claim gives one of the four verdicts with digits in its text on kim2020."""
    findings = evaluate(CLAIMS, [anat])
    assert set(findings) == {c.key for c in CLAIMS}
    for key, (f,) in findings.items():
        assert f.verdict in VERDICTS, (key, f)
        assert any(ch.isdigit() for ch in f.short + f.detail), key


def test_a_check_that_raises_is_reported_not_hidden(anat):
    """A failing check becomes a 'not evaluated' finding naming the error."""
    def boom(_):
        raise RuntimeError("broken check")

    (f,) = evaluate([Claim("x", "g", "t", "w", "r", boom)], [anat])["x"]
    assert f.verdict == "not evaluated" and "broken check" in f.short


def test_tally_counts_only_the_papers_own_claims():
    """Rejected views are 'not counted'; marginal counts marginal verdicts; untestable is its own row."""
    claims = [Claim("a", "g", "", "", "", None), Claim("b", "g", "", "", "", None, counted=False),
              Claim("c", "g", "", "", "", None), Claim("d", "g", "", "", "", None)]
    findings = {"a": [Finding(HOLDS, "", marginal=True)], "b": [Finding(FAILS, "")], "c": [Finding(FAILS, "")],
                "d": [Finding(UNTESTABLE, "")]}
    t = tally(claims, findings, 0)
    assert (t[HOLDS], t[FAILS], t[UNTESTABLE], t["marginal"], t["not counted"]) == (1, 1, 1, 1, 1)


def test_views_the_paper_rejects_are_not_counted():
    """Table 1's MR and LR rows (revised in Table 3) and the clinical two-muscle view are not counted."""
    assert {c.key for c in CLAIMS if not c.counted} == {"t1-MR", "t1-LR", "clinical"}


# --- Tables 1, 3, 4 and Eq. 6–9 ----------------------------------------------------------------
@pytest.mark.parametrize("muscle, effect_rank", [("MR", 1), ("MR", 2), ("LR", 1), ("LR", 2)])
def test_table3_verdict_is_the_sign_and_marginal_below_5_percent(kim, muscle, effect_rank):
    """Table 3 holds iff the column's component has the effect's sign; marginal iff it is < 5 % of the main one."""
    from eomopt.model.paper_data import TABLE3

    for model in (kim, flip_pulley_z(kim, (muscle,))):
        g = moment_matrix(model)[:, MUSCLES.index(muscle)]
        axis, sign = AXIS[TABLE3[muscle][effect_rank]]
        f = checks_tables.table3_sign_check(muscle, effect_rank)(Anatomy("m", model))
        assert (f.verdict == HOLDS) == (np.sign(g[axis]) == sign)
        assert f.marginal == (abs(g[axis]) < 0.05 * abs(g[2]))


def test_table1_sr_row_follows_its_column(anat):
    """SR: signs of elevation (+x), intorsion (−y), adduction (+z) and their order decide the verdict."""
    g = moment_matrix(anat.model)[:, MUSCLES.index("SR")]
    signs_ok = g[0] > 0 and g[1] < 0 and g[2] > 0
    order_ok = abs(g[0]) > abs(g[1]) > abs(g[2])
    f = checks_tables.table1_check("SR")(anat)
    assert f.verdict == (HOLDS if signs_ok and order_ok else PARTLY)
    assert f.marginal == (abs(g[2]) < 0.05 * abs(g[0]))


@pytest.mark.parametrize("motion", list(MOTIONS))
def test_table4_fails_exactly_when_eq9_needs_a_push(kim, anat, motion):
    """Table 4's row fails iff the reduced Eq. 9 (computed here) gives a tension ≤ 0 on its set."""
    problem = force_problem(kim, motion=motion)
    sub = list(table4_active(motion))
    forces = np.linalg.solve(problem.G[:, sub], problem.torque)  # three muscles: B square, one solution
    negative = bool(np.any(forces <= 0))
    assert (checks_tables.table4_check(motion)(anat).verdict == FAILS) == negative


def test_eq6_holds_when_the_pseudo_inverse_pushes(kim, anat):
    """Eq. 6: G⁺T (computed here) has a negative entry for some motion, and the claim then holds."""
    G = moment_matrix(kim)
    mag = force_problem(kim, motion="adduction").torque[2]
    negative = [m for m, axis in MOTIONS.items() if np.any(np.linalg.pinv(G) @ (mag * axis) < 0)]
    assert negative and checks_tables.eq6_check(anat).verdict == HOLDS
    assert checks_tables.eq6_check(anat).values["n_negative"] >= len(negative)


def test_eq9_literal_reading_depends_on_the_units(kim):
    """For SO+IR the literal B⁺ in SI and in mm/mg differ, and neither equals the exact-[A] reduced system."""
    problem = force_problem(kim, motion="depression", muscles="SO,IR")
    A = np.eye(6)[~problem.active]
    B = np.vstack([problem.G, A])
    rhs = np.concatenate([problem.torque, np.zeros(len(A))])
    si = np.linalg.pinv(B) @ rhs
    paper_units = np.linalg.pinv(np.vstack([problem.G * 1e3, A])) @ np.concatenate([problem.torque * 1e12,
                                                                                     np.zeros(len(A))]) * 1e-9
    readings = checks_tables.eq9_readings(kim)
    got_si, got_mm, got_red = (r["forces_N"] for r in readings.values())
    np.testing.assert_allclose(got_si, si, rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(got_mm, paper_units, rtol=1e-9, atol=1e-15)
    assert np.max(np.abs(si - paper_units)) > 1e-3 * np.max(np.abs(si))
    assert np.all(got_red[~problem.active] == 0)
    assert readings[list(readings)[1]]["leak_N"] == pytest.approx(np.max(np.abs((paper_units * kim.strengths)
                                                                                [~problem.active])), rel=1e-9)


# --- the simulated cases -------------------------------------------------------------------
def test_so_ir_y_verdict_follows_the_simulated_ratio(kim, anat):
    """Under nnls 'no rotation about y' fails iff the simulated |y| ≥ 5 % of |z| (simulated here)."""
    res = simulate(kim, motion="depression", muscles="SO,IR", formulation="nnls", output_points=2)
    y, z = res.summary["off_axis_y_deg"], res.summary["off_axis_z_deg"]
    f = checks_cases.so_ir_y_check(anat)
    assert (f.values["verdicts"]["nnls"] == FAILS) == (abs(y) >= 0.05 * abs(z))
    assert f.values["yz_ratio"] == pytest.approx(abs(y / z), rel=1e-6)


def test_so_ir_sign_is_clockwise_about_z(kim, anat):
    """The sign check holds iff the simulated z rotation is negative."""
    z = simulate(kim, motion="depression", muscles="SO,IR", formulation="nnls", output_points=2).summary[
        "off_axis_z_deg"]
    assert (checks_cases.so_ir_sign_check(anat).verdict == HOLDS) == (z < -1e-4)


def test_size_of_the_residual_is_not_testable_and_names_the_amplitude(anat):
    """0.86° is a size: not testable, with the amplitude at which it would follow."""
    f = checks_cases.so_ir_size_check(anat)
    assert f.verdict == UNTESTABLE and 1 < f.values["amplitude_for_paper_deg"] < 60


def test_hill_passive_tension_verdict(kim, anat):
    """With l_opt = the primary length, 'others negligible' fails iff some outsider's Thelen passive tension is ≥ 5 % of
    the set's largest active one."""
    from eomopt.mechanics.hill import optimal_lengths, passive_force_length
    from eomopt.model.paper_data import PAPER_CASES

    worst = 0.0
    for case in PAPER_CASES:
        res = simulate(kim, motion=case.motion, muscles=case.muscles, formulation="nnls", output_points=2)
        last = res.history.iloc[-1]
        lengths = np.array([last[f"length_{m}_m"] for m in MUSCLES])
        passive = kim.f0 * passive_force_length(lengths / optimal_lengths(kim))
        inside = parse_muscles(case.muscles)
        active = max(last[f"tension_{MUSCLES[i]}_N"] for i in inside)
        worst = max(worst, max(passive[i] for i in range(6) if i not in inside) / active)
    expected = FAILS if worst >= 0.05 else HOLDS
    f = checks_cases.negligible_others_check(anat)
    primary = next(iter(f.values["worst_ratio_by_l_opt"]))  # l_opt = the primary-position length
    assert f.values["worst_ratio_by_l_opt"][primary] == pytest.approx(worst, rel=1e-9)
    assert f.values["verdicts"][primary] == expected


# --- how many muscles --------------------------------------------------------------------------
def test_small_cone_distance_equals_nnls(kim):
    """The closed-form distance to a pair's cone equals the nnls residual of that pair (relative to |T|)."""
    G = moment_matrix(kim)
    rng = np.random.default_rng(3)
    torques = rng.normal(size=(5, 3)) * 1e-5
    d = checks_count.small_cone_distance(G, torques)
    nnls = ForceSolver("nnls")
    for t, row in zip(torques, d):
        for k, s in enumerate(checks_count.SMALL_SETS):
            sol = nnls.solve(force_problem(kim, torque=t, muscles=[MUSCLES[i] for i in s]))
            assert row[k] == pytest.approx(sol.residual_Nm / np.linalg.norm(t), rel=1e-5, abs=1e-7)


def test_positive_spanning_of_the_six_axes():
    """±x, ±y, ±z positively span R³ together and no five of them do."""
    G = np.hstack([np.eye(3), -np.eye(3)])
    assert checks_count.positively_spans(G)
    assert not any(checks_count.positively_spans(np.delete(G, k, axis=1)) for k in range(6))


def test_three_holds_iff_no_pair_balances(kim, anat):
    """'three muscles' holds iff no single muscle or pair balances any motion (search run here)."""
    small = any(s.balanced for m in MOTIONS for s in search_subsets(kim, motion=m, max_size=2).subsets)
    assert (checks_count.three_check(anat).verdict == HOLDS) == (not small)


def test_mixed_motions_have_exceptions_along_a_muscles_moment(kim, anat):
    """A torque along MR's own moment (a mixed motion) is balanced by MR alone, so 'at least three' is partly true."""
    G = moment_matrix(kim)
    d = checks_count.small_cone_distance(G, G[:, [MUSCLES.index("MR")]].T)
    assert d[0, MUSCLES.index("MR")] < 1e-12
    assert checks_count.mixed_check(anat).verdict == PARTLY


def test_parallel_axes_need_one_muscle_per_motion(anat):
    """6 muscles with parallel axes against 4 real make every torque (the paper's count), but one muscle makes each
    motion (not the paper's two): the claim holds only partly, not fails (issue 17, point 3)."""
    f = checks_count.parallel_check(anat)
    assert f.values["parallel_spanning"] == 6 and f.values["real_spanning"] == 4 and f.values["one_muscle_each"]
    assert f.verdict == PARTLY


# --- internal loading ---------------------------------------------------------------------------
def test_translation_along_x_of_sr_and_io(kim, anat):
    """Fig. 4a: the verdict fails iff SR's and IO's pulls (computed here) have the same x sign."""
    geom = muscle_geometry(kim)
    u = pull_directions(kim, geom.tangent_points)
    same = np.sign(u[MUSCLES.index("SR"), 0]) == np.sign(u[MUSCLES.index("IO"), 0])
    f = claim("load-elevation-x").check(anat)
    assert (f.verdict == FAILS) == bool(same)


def test_disturbance_margins_and_stiffness_are_the_sets_own(kim, anat):
    """The disturbance check quotes each Table 4 set's search margin and K of its Eq. 9 forces."""
    f = checks_loading.disturbance_check(anat)
    worst = 0.0
    for motion in MOTIONS:
        s = search_subsets(kim, motion=motion).get(table4_active(motion))
        assert f.values["margins"][motion] == pytest.approx(s.margin if s.balanced else 0.0, rel=1e-9)
        sol = ForceSolver("pinv-augmented").solve(force_problem(kim, motion=motion))
        worst = max(worst, float(np.max(np.abs(np.linalg.eigvalsh(tension_stiffness(kim, sol.forces))))))
    assert f.values["max_abs_stiffness_Nm_per_rad"] == pytest.approx(worst, rel=1e-9)


def test_third_muscle_of_depression(kim, anat):
    """MR completes SO+IR iff SO+IR+MR balances depression and SO+IR does not (search run here)."""
    res = search_subsets(kim, motion="depression")
    expect = res.get(parse_muscles("SO,IR,MR")).minimal and not res.get("SO+IR").balanced
    assert (checks_tables.third_muscle_check("depression")(anat).verdict == HOLDS) == expect


# --- issue 17: the referee's points, each recomputed here ------------------------------------------
def _two_axes_tensions(kim, motion, pair):
    """F of the pair solving the x and y torque rows exactly (a 2×2 solve here), as tensions (N), and the residual."""
    problem = force_problem(kim, motion=motion)
    G = moment_matrix(kim)
    idx = [MUSCLES.index(m) for m in pair]
    F = np.zeros(6)
    F[idx] = np.linalg.solve(G[np.ix_([0, 1], idx)], problem.torque[[0, 1]])
    return F * np.asarray(kim.tension_scale), G @ F - problem.torque


def test_two_axes_rule_gives_positive_tensions_and_a_z_residual_only(kim):
    """Point 1: SO+IR solved on x and y: IR ≈ 0.892, SO ≈ 0.569 mN, both pulling; the residual is along z only."""
    t, r = _two_axes_tensions(kim, "depression", ("IR", "SO"))
    assert t[MUSCLES.index("IR")] == pytest.approx(0.892e-3, abs=2e-6)
    assert t[MUSCLES.index("SO")] == pytest.approx(0.569e-3, abs=2e-6)
    assert abs(r[0]) < 1e-15 and abs(r[1]) < 1e-15 and abs(r[2]) > 1e-8
    from eomopt.paper.rules import two_axes_forces

    problem = force_problem(kim, motion="depression")
    F = two_axes_forces(problem.G, problem.torque, parse_muscles("IR,SO"))
    assert F * np.asarray(kim.tension_scale) == pytest.approx(t, rel=1e-12)


def test_so_ir_y_verdict_is_given_per_rule_and_depends_on_it(anat):
    """Point 1: 'no rotation about y' holds iff |y|/|z| < 5 % under each rule; nnls fails, two axes holds."""
    from eomopt.paper.rules import RULE_NNLS, RULE_TWO_AXES
    from eomopt.paper.verdicts import RULE_DEPENDS

    f = checks_cases.so_ir_y_check(anat)
    ratios, verdicts = f.values["yz_ratio_by_rule"], f.values["verdicts"]
    for rule, q in ratios.items():
        assert verdicts[rule] == (HOLDS if q < 0.05 else FAILS), rule
    assert verdicts[RULE_NNLS] == FAILS and verdicts[RULE_TWO_AXES] == HOLDS
    assert f.verdict == RULE_DEPENDS
    assert ratios[RULE_TWO_AXES] < 1e-3  # the paper's 0.0002° of y against 0.77° of z


def test_one_direction_verdict_per_rule_follows_the_static_residuals(kim, anat):
    """Point 1: SR+IO and SO+IR under the two-axes rule leave z only (second/first = 0 here), so that rule holds."""
    from eomopt.paper.rules import RULE_TWO_AXES

    f = checks_cases.two_muscle_one_axis_check(anat)
    for motion, pair in (("elevation", ("SR", "IO")), ("depression", ("IR", "SO"))):
        _, r = _two_axes_tensions(kim, motion, pair)
        order = np.sort(np.abs(r))[::-1]
        assert f.values["by_rule"][RULE_TWO_AXES][motion] == pytest.approx(order[1] / order[0], abs=1e-9)
    for rule, ratios in f.values["by_rule"].items():
        expect = [q < 0.05 for q in ratios.values()]
        assert f.values["verdicts"][rule] == (HOLDS if all(expect) else PARTLY if any(expect) else FAILS)


def test_force_change_nearly_vanishes_under_the_two_axes_rule(anat):
    """Point 1: from Fig. 9a to 11a SO and IR change far less under the two-axes rule than under nnls."""
    v = claim("sim-extra-loading").check(anat).values
    assert v["so_ir_change_two_axes"] < 0.25 * v["so_ir_change"]


def _eq9_loading(kim, motion):
    sol = ForceSolver("pinv-augmented").solve(force_problem(kim, motion=motion))
    t = sol.forces * np.asarray(kim.tension_scale)
    u = pull_directions(kim, muscle_geometry(kim).tangent_points)
    return t, u, (t[:, None] * u).sum(axis=0)


def test_net_force_points_forwards_for_abduction_and_intorsion(kim, anat):
    """Point 2: Σ t_i u_i of Table 4's abduction and intorsion sets has y > 0; intorsion's |f|/Σ|t| ≈ 51 %."""
    rows = {r["motion"]: r for r in checks_loading.loading_rows(anat) if r["role"].startswith("Table 4")}
    for motion in MOTIONS:
        t, _, net = _eq9_loading(kim, motion)
        assert rows[motion]["net_force_y_N"] == pytest.approx(net[1], rel=1e-9, abs=1e-15)
        assert rows[motion]["net_over_abs_total"] == pytest.approx(np.linalg.norm(net) / np.abs(t).sum(), rel=1e-9)
    assert rows["abduction"]["net_force_y_N"] > 0 and rows["intorsion"]["net_force_y_N"] > 0
    t, _, net = _eq9_loading(kim, "intorsion")
    assert np.linalg.norm(net) / np.abs(t).sum() == pytest.approx(0.51, abs=0.01)
    assert np.linalg.norm(net) / t.sum() == pytest.approx(0.74, abs=0.01)


def test_sr_and_io_oppose_along_y(kim, anat):
    """Point 4: Fig. 4a's SR and IO (nnls tensions × pulls, here) oppose along y: SR −0.785, IO +0.393 mN."""
    sol = ForceSolver("nnls").solve(force_problem(kim, motion="elevation", muscles=parse_muscles("SR,IO")))
    t = sol.forces * np.asarray(kim.tension_scale)
    u = pull_directions(kim, muscle_geometry(kim).tangent_points)
    y = {m: t[MUSCLES.index(m)] * u[MUSCLES.index(m), 1] for m in ("SR", "IO")}
    assert y["SR"] == pytest.approx(-0.785e-3, abs=2e-6) and y["IO"] == pytest.approx(0.393e-3, abs=2e-6)
    f = claim("load-elevation-x").check(anat)
    assert f.values["components_by_axis"]["y"] == pytest.approx(y, rel=1e-6)
    assert 1 in f.values["oppose_axes"] and "oppose along y" in f.short


def test_fig12_reading_is_ambiguous_and_both_are_given(kim, anat):
    """Point 4: SO+IR+MR's y and z torque components cancel (Eq. 9 here), its x pulls do not: 'holds only partly'."""
    problem = force_problem(kim, motion="depression", muscles=parse_muscles("SO,IR,MR"))
    sol = ForceSolver("pinv-augmented").solve(problem)
    achieved = moment_matrix(kim) @ sol.forces
    cancel = max(abs(achieved[1]), abs(achieved[2])) / np.linalg.norm(problem.torque) <= 1e-9
    u = pull_directions(kim, muscle_geometry(kim).tangent_points)
    x = sol.forces * np.asarray(kim.tension_scale) * u[:, 0]
    same = len({np.sign(x[MUSCLES.index(m)]) for m in ("SO", "IR", "MR")}) == 1
    f = claim("load-depression-x").check(anat)
    assert cancel and same
    assert f.verdict == PARTLY and f.values["force_reading"] == FAILS


def test_intrinsic_stiffness_decides_which_sets_are_definite(kim, anat):
    """Point 5: K_t + Σ 10 t_i/L_i r_i r_iᵀ (built here) is positive definite exactly for the sets the check says, and
    the antisymmetric part ½‖J − Jᵀ‖ is ≈ 7.5 µN·m/rad."""
    from eomopt.mechanics.loading import torque_jacobian

    f = checks_loading.disturbance_check(anat)
    geo = muscle_geometry(kim)
    arms = geo.G / np.asarray(kim.tension_scale)
    worst_antisym = 0.0
    for k, motion in enumerate(MOTIONS):
        sol = ForceSolver("pinv-augmented").solve(force_problem(kim, motion=motion))
        t = np.clip(sol.forces * np.asarray(kim.tension_scale), 0, None)
        Km = sum(10.0 * t[i] / geo.lengths[i] * np.outer(arms[:, i], arms[:, i]) for i in range(6))
        J = torque_jacobian(kim, sol.forces)
        K = 0.5 * (J + J.T) + Km
        assert f.values["positive_definite"][k] == bool(np.linalg.eigvalsh(K).min() > 0), motion
        worst_antisym = max(worst_antisym, np.linalg.norm(0.5 * (J - J.T), 2))
    assert f.values["intrinsic_factor"] == 10.0
    assert f.values["antisymmetric_Nm_per_rad"] == pytest.approx(worst_antisym, rel=1e-9)
    assert worst_antisym == pytest.approx(7.5e-6, abs=0.1e-6)


def test_paper_torque_figure_is_adductions(kim, anat):
    """Point 6: 4.8e-8 N·m is adduction's T_z (Fig. 8): as an amplitude it is 10° × 4.8e-8 / |T_adduction(10°)|."""
    T = force_problem(kim, motion="adduction").torque
    f = checks_cases.so_ir_size_check(anat)
    assert f.values["paper_torque_amplitude_deg"] == pytest.approx(10.0 * 4.8e-8 / np.linalg.norm(T), rel=1e-6)
    assert "belongs to adduction (Fig. 8)" in f.detail and "the paper does not say" in f.detail


def test_tally_counts_marginal_verdicts_per_verdict(anat):
    """Point 7: the marginal count of each verdict is the number of marginal findings with that verdict."""
    findings = evaluate(CLAIMS, [anat])
    t = tally(CLAIMS, findings, 0)
    for v in (HOLDS, PARTLY, FAILS):
        n = sum(1 for c in CLAIMS if c.counted and findings[c.key][0].verdict == v and findings[c.key][0].marginal)
        assert t[f"marginal {v}"] == n
    assert t["marginal"] == sum(t[f"marginal {v}"] for v in (HOLDS, PARTLY, FAILS))


def test_only_the_static_ratio_is_amplitude_free(kim, anat):
    """Point 9: the static |y|/|z| is |r_y|/|r_z| of the nnls residual at primary position (any amplitude); the
    simulated one changes between 1° and 20°."""
    study = anat.amplitude()
    sol = ForceSolver("nnls").solve(force_problem(kim, motion="depression", muscles=parse_muscles("SO,IR")))
    r = moment_matrix(kim) @ sol.forces - force_problem(kim, motion="depression").torque
    assert study.static_yz_ratio == pytest.approx(abs(r[1] / r[2]), rel=1e-6)
    assert abs(study.yz_ratio[0] - study.yz_ratio[-1]) > 0.02


def test_hill_claim_under_five_optimal_lengths(anat):
    """Point 11: the Hill verdict is given for five l_opt choices and is 'not testable' where they disagree at 5 %."""
    f = checks_cases.negligible_others_check(anat)
    ratios = f.values["worst_ratio_by_l_opt"]
    assert len(ratios) == 5
    sides = {q >= 0.05 for q in ratios.values()}
    assert f.verdict == (UNTESTABLE if len(sides) == 2 else FAILS if sides == {True} else HOLDS)
