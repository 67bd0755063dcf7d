"""Tests of eomopt.exact.qp through solve_batch: l2, activation, elastic against DAQP, Clarabel and
exact rational arithmetic, and the degenerate cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from exact_cases import DERANDOMISED, TORQUE_NM, cases, farkas_holds, geometry, rational_qp
from hypothesis import given

from eomopt.exact import solve_batch
from eomopt.formulations import get_formulation
from eomopt.formulations.problem import ForceProblem
from eomopt.solvers.engine import ForceSolver

QP_FORMULATIONS = ("l2", "activation", "elastic")
RHO = 2e-4


def _solver(formulation, solver):
    """ForceSolver of a formulation, with the tests' ρ for elastic."""
    return ForceSolver(formulation, solver, **({"rho": RHO} if formulation == "elastic" else {}))


def _objective_terms(formulation, f0):
    """p, q of Σ ½ p F² + q F for a formulation (SI)."""
    if formulation == "activation":
        return 2.0 / f0**2, np.zeros(6)
    return 2.0 * np.ones(6), (np.full(6, RHO) if formulation == "elastic" else np.zeros(6))


pytestmark = pytest.mark.usefixtures("quiet_solvers")


@pytest.mark.parametrize("formulation", QP_FORMULATIONS)
@DERANDOMISED
@given(case=cases())
def test_agrees_with_daqp_or_rational_arithmetic_decides(formulation, case):
    """Forces agree with DAQP to 1e-12 relative; where they do not, the rational solution sides with the engine."""
    G, T, lower, upper = case
    f0 = np.linspace(0.8, 1.3, 6)
    res = solve_batch(G[None], T[None], formulation=formulation, lower=lower, upper=upper, f0=f0, rho=RHO,
                      fallback=None)
    sol = _solver(formulation, "qpsolvers:daqp").solve(ForceProblem(G=G, torque=T, lower=lower, upper=upper, f0=f0))
    if not sol.ok:
        assert res.status[0] == "infeasible" and res.certified[0]
        return
    assert res.status[0] == "optimal" and res.certified[0]
    F, scale = res.forces[0], np.abs(res.forces[0]).max()
    if np.abs(F - sol.forces).max() > 1e-12 * scale:
        p, q = _objective_terms(formulation, f0)
        exact = rational_qp(G, T, lower, upper, np.ones(6, bool), p, q, F)
        ours, theirs = np.abs(F - exact).max(), np.abs(sol.forces - exact).max()
        assert ours <= 1e-13 * scale and ours < theirs, (ours / scale, theirs / scale)


@pytest.mark.parametrize("formulation", QP_FORMULATIONS)
@DERANDOMISED
@given(case=cases())
def test_agrees_with_clarabel(formulation, case):
    """Objective agrees with Clarabel (cvxpy, eomopt's tolerances) to 1e-7 relative, forces to 1e-4 of the largest."""
    G, T, lower, upper = case
    res = solve_batch(G[None], T[None], formulation=formulation, lower=lower, upper=upper, rho=RHO, fallback=None)
    sol = _solver(formulation, "clarabel").solve(ForceProblem(G=G, torque=T, lower=lower, upper=upper))
    if res.status[0] == "infeasible":
        assert not sol.ok
        return
    assert sol.ok and res.status[0] == "optimal"
    assert abs(res.objective[0] - sol.objective) <= 1e-7 * abs(sol.objective)
    assert np.abs(res.forces[0] - sol.forces).max() <= 1e-4 * np.abs(sol.forces).max()


@pytest.mark.parametrize("formulation", QP_FORMULATIONS)
def test_batch_agrees_with_single_cases(formulation):
    """A batch of many orientations gives, case by case, what a batch of one gives."""
    rng = np.random.default_rng(0)
    Gs = np.stack([geometry("kim2020", (y, p, 0))[0] for y, p in rng.uniform(-30, 30, (50, 2))])
    T = rng.normal(size=(50, 3)) * TORQUE_NM
    res = solve_batch(Gs, T, formulation=formulation, rho=RHO)
    for c in range(0, 50, 7):
        one = solve_batch(Gs[c:c + 1], T[c:c + 1], formulation=formulation, rho=RHO)
        assert one.status[0] == res.status[c]
        np.testing.assert_array_equal(one.forces[0], res.forces[c])


# --- degenerate cases ----------------------------------------------------------------------
def _kim(orientation=(0, 0, 0)):
    return geometry("kim2020", orientation)[0]


def _one(G, T, **kw):
    if isinstance(kw.get("formulation"), str):
        kw["formulation"] = get_formulation(kw["formulation"])  # the formulation supplies ρ and the tie-break
    return solve_batch(np.asarray(G)[None], np.asarray(T, dtype=float)[None], **kw)


@pytest.mark.parametrize("formulation", QP_FORMULATIONS)
def test_zero_torque_gives_exactly_zero_forces(formulation):
    """T = 0 without passive forces: F = 0 exactly, certified optimal."""
    res = _one(_kim(), np.zeros(3), formulation=formulation)
    assert res.status[0] == "optimal" and res.certified[0]
    assert np.all(res.forces[0] == 0.0)


def test_zero_torque_with_passive_forces_balances_them_or_proves_infeasible():
    """T = 0 with Hill lower bounds: the passive forces must balance (optimal) or a Farkas certificate holds."""
    from exact_cases import model

    from eomopt.mechanics.hill import hill_bounds
    for orientation in ((25, 20, 0), (-25, -20, 0), (10, -25, 3)):
        G, lengths = geometry("kim2020", orientation)
        hb = hill_bounds(model("kim2020"), lengths=lengths)
        res = _one(G, np.zeros(3), lower=hb.lower, upper=hb.upper)
        if res.status[0] == "optimal":
            assert np.linalg.norm(G @ res.forces[0]) <= 1e-12 * np.linalg.norm(np.abs(G) @ res.forces[0])
            assert np.all(res.forces[0] >= hb.lower)
        else:
            assert res.status[0] == "infeasible"
            assert farkas_holds(G, np.zeros(3), res.farkas[0], hb.lower, hb.upper, np.ones(6, bool))


def test_zero_column_gets_zero_force_and_is_not_in_the_support():
    """A muscle with zero moment carries exactly zero force in l2."""
    G = _kim()
    G[:, 4] = 0.0
    res = _one(G, G @ np.array([1e-4, 1e-3, 2e-4, 3e-4, 0, 4e-4]))
    assert res.status[0] == "optimal" and res.forces[0, 4] == 0.0


def test_identical_columns_share_the_force_equally():
    """Two identical columns (MR = IO) get equal l2 forces (the minimiser is symmetric)."""
    G = _kim()
    G[:, 5] = G[:, 1]
    res = _one(G, np.array([0.0, 0.0, TORQUE_NM]))
    assert res.status[0] == "optimal"
    assert abs(res.forces[0, 1] - res.forces[0, 5]) <= 1e-12 * res.forces[0, 1]


def test_torque_on_a_cone_boundary_is_balanced_by_its_face():
    """T = 1 mN·g_LR + 2 mN·g_SR with LR, SR, IR active: the l2 optimum is exactly that face's forces."""
    G = _kim()
    active = np.array([1, 0, 1, 1, 0, 0], bool)
    res = _one(G, G[:, 0] * 1e-3 + G[:, 2] * 2e-3, active=active)
    assert res.status[0] == "optimal" and res.certified[0]
    np.testing.assert_allclose(res.forces[0, [0, 2]], [1e-3, 2e-3], rtol=1e-12)
    assert abs(res.forces[0, 3]) <= 1e-12 * 2e-3


def test_single_active_muscle():
    """One active muscle: T along its column is balanced by the exact force, any other T is proven infeasible."""
    G = _kim()
    active = np.zeros(6, bool)
    active[1] = True
    res = _one(G, 0.01 * G[:, 1], active=active)
    assert res.status[0] == "optimal" and abs(res.forces[0, 1] - 0.01) <= 1e-15
    res = _one(G, np.array([0.0, 0.0, TORQUE_NM]), active=active)
    assert res.status[0] == "infeasible" and res.certified[0]
    assert farkas_holds(G, [0.0, 0.0, TORQUE_NM], res.farkas[0], np.zeros(6), np.full(6, np.inf), active)


def test_rank_deficient_active_set_with_torque_in_its_plane():
    """Two active muscles (rank 2) and T in their span: the unique solution, certified."""
    G = _kim()
    active = np.array([0, 0, 1, 0, 1, 0], bool)
    T = G[:, 2] * 3e-3 + G[:, 4] * 1e-3
    res = _one(G, T, active=active)
    assert res.status[0] == "optimal" and res.certified[0]
    np.testing.assert_allclose(res.forces[0, [2, 4]], [3e-3, 1e-3], rtol=1e-12)


def test_upper_bounds_bind():
    """A large torque with a low upper bound drives a muscle to it; KKT certified and DAQP agrees."""
    G = _kim()
    T = np.array([0.0, 0.0, 50 * TORQUE_NM])
    upper = np.full(6, 0.05)
    res = _one(G, T, upper=upper)
    assert res.status[0] == "optimal" and np.isclose(res.forces[0].max(), 0.05, rtol=0, atol=1e-15)
    sol = ForceSolver("l2", "qpsolvers:daqp").solve(ForceProblem(G=G, torque=T, upper=upper))
    np.testing.assert_allclose(res.forces[0], sol.forces, atol=1e-11 * 0.05)


def test_lower_bounds_above_zero():
    """Lower bounds > 0 on every muscle: no force below them, DAQP agrees."""
    G = _kim((20, 15, 0))
    lower = np.full(6, 2e-4)
    T = np.array([0.0, 1e-5, 1e-5])
    res = _one(G, T, lower=lower)
    assert res.status[0] == "optimal" and np.all(res.forces[0] >= lower)
    sol = ForceSolver("l2", "qpsolvers:daqp").solve(ForceProblem(G=G, torque=T, lower=lower))
    np.testing.assert_allclose(res.forces[0], sol.forces, atol=1e-12 * np.abs(sol.forces).max())


@pytest.mark.parametrize("scale", [1e160, 1e150, 1e-150, 1e-200])
def test_huge_and_tiny_torques_scale_the_forces(scale):
    """T × s gives F × s (to rounding) at 1e±150 and beyond, never overflow or underflow."""
    G = _kim()
    T = np.array([0.3, -0.2, 1.0])
    ref = _one(G, T)
    res = _one(G, T * scale)
    assert res.status[0] == "optimal" and res.certified[0]
    np.testing.assert_allclose(res.forces[0] / scale, ref.forces[0], rtol=1e-14, atol=1e-16 * np.abs(ref.forces[0]).max())


@pytest.mark.parametrize("strength", [1e9, 1e-12, 1e150, 1e-150])
def test_extreme_strength_of_one_muscle_is_solved_and_certified(strength):
    """One column scaled by 1e9 … 1e-150: a certified answer that DAQP or rational arithmetic confirms."""
    G = _kim()
    G[:, 2] *= strength
    T = np.array([0.0, 0.0, TORQUE_NM])
    res = _one(G, T)
    assert res.status[0] == "optimal" and res.certified[0]
    F = res.forces[0]
    exact = rational_qp(G, T, np.zeros(6), np.full(6, np.inf), np.ones(6, bool), 2 * np.ones(6), np.zeros(6), F)
    np.testing.assert_allclose(F, exact, rtol=1e-12, atol=1e-300)


def test_infeasible_hill_case_has_a_checked_certificate():
    """A torque beyond what the Hill box can deliver is infeasible with y·T > h(y), rechecked here."""
    from exact_cases import model

    from eomopt.mechanics.hill import hill_bounds
    G, lengths = geometry("kim2020", (10, 5, 0))
    hb = hill_bounds(model("kim2020"), lengths=lengths)
    T = np.array([0.0, 0.0, 1.0])  # far beyond the muscles' capacity
    res = _one(G, T, lower=hb.lower, upper=hb.upper)
    assert res.status[0] == "infeasible" and res.certified[0]
    y = res.farkas[0]
    assert farkas_holds(G, T, y, hb.lower, hb.upper, np.ones(6, bool))
    # the gap bounds the residual of every force in the box, e.g. the upper bounds
    assert 0 < res.farkas_gap[0] <= np.linalg.norm(G @ hb.upper - T)
    assert np.all(np.isnan(res.forces[0]))


def test_activation_weights_recover_l2_for_equal_f0():
    """activation with F0 = c for every muscle has the l2 minimiser."""
    G = _kim((10, -10, 0))
    T = np.array([1e-5, -0.5e-5, 1e-5])
    a = _one(G, T, formulation="activation", f0=np.full(6, 0.7))
    b = _one(G, T, formulation="l2")
    np.testing.assert_allclose(a.forces[0], b.forces[0], rtol=1e-13, atol=1e-18)


def test_elastic_with_zero_rho_is_l2():
    """elastic with ρ = 0 is l2."""
    G = _kim((-10, 20, 0))
    T = np.array([-1e-5, 0.5e-5, 1e-5])
    a = _one(G, T, formulation="elastic", rho=0.0)
    b = _one(G, T, formulation="l2")
    np.testing.assert_allclose(a.forces[0], b.forces[0], rtol=1e-13, atol=1e-18)


def test_feasible_but_suboptimal_point_is_not_certified():
    """A feasible point with a much larger objective (an l1 vertex without MR) fails the KKT check (issue 11)."""
    from exact_cases import packed

    from eomopt.exact import certify
    from eomopt.exact.layout import W_FIG, W_LAM, W_X
    G = _kim()
    T = np.array([0.0, 0.0, TORQUE_NM])
    l2 = _one(G, T)
    vertex = _one(G, T, formulation="l1", weights=[1, 100, 1, 1, 1, 1]).forces[0]
    assert np.sum(vertex**2) > 8 * l2.objective[0]
    D, W, IW, am, k, etau, E = packed(G, T, formulation="l2")
    for point, ok in ((l2.forces[0], True), (vertex, False)):
        W[W_X, :6] = np.ldexp(point, -k)
        W[W_LAM, :3] = np.ldexp(l2.multipliers[0], etau - E)
        assert certify.kkt_figures(D, W, am, W_X, W_LAM, 0, W_FIG) == ok


def test_result_is_a_dataclass_with_consistent_shapes():
    """BatchResult validates its shapes."""
    res = _one(_kim(), [0.0, 0.0, TORQUE_NM])
    with pytest.raises(ValueError):
        dataclasses.replace(res, forces=np.zeros((2, 6)))
