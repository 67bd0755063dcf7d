"""Tests of eomopt.exact.lp through solve_batch: the l1 LP against HiGHS, Clarabel and DAQP."""

from __future__ import annotations

import numpy as np
import pytest
from exact_cases import DERANDOMISED, TORQUE_NM, cases, farkas_holds, geometry
from hypothesis import given
from scipy.optimize import linprog

from eomopt.exact import solve_batch
from eomopt.formulations.problem import ForceProblem
from eomopt.solvers.engine import ForceSolver

pytestmark = pytest.mark.usefixtures("quiet_solvers")


def _highs(G, T, lower, upper, weights, active):
    """The LP by HiGHS on the problem scaled to unit size (objective in N, or None when infeasible)."""
    g = np.abs(G[:, active]).max()
    f = np.linalg.norm(T) / g
    idx = np.flatnonzero(active)
    res = linprog(weights[idx], A_eq=G[:, idx] / g, b_eq=T / (g * f),
                  bounds=list(zip(lower[idx] / f, np.where(np.isfinite(upper[idx]), upper[idx] / f, np.inf))),
                  method="highs", options=dict(primal_feasibility_tolerance=1e-10, dual_feasibility_tolerance=1e-10))
    return res.fun * f if res.status == 0 else None


@DERANDOMISED
@given(case=cases())
def test_objective_agrees_with_highs(case):
    """The l1 objective equals HiGHS's (simplex, tolerances 1e-10) to 1e-10 relative; both agree on infeasibility."""
    G, T, lower, upper = case
    w = np.array([1.0, 1.2, 0.8, 1.0, 1.5, 0.9])
    res = solve_batch(G[None], T[None], formulation="l1", lower=lower, upper=upper, weights=w, fallback=None)
    ref = _highs(G, T, lower, upper, w, np.ones(6, bool))
    if ref is None:
        assert res.status[0] == "infeasible" and res.certified[0]
        assert farkas_holds(G, T, res.farkas[0], lower, upper, np.ones(6, bool))
        return
    assert res.status[0] == "optimal" and res.certified[0]
    assert abs(res.objective[0] - ref) <= 1e-10 * ref


@DERANDOMISED
@given(case=cases())
def test_objective_agrees_with_clarabel(case):
    """The l1 objective agrees with ForceSolver('l1', 'clarabel') to 1e-8 relative."""
    G, T, lower, upper = case
    res = solve_batch(G[None], T[None], formulation="l1", lower=lower, upper=upper, fallback=None)
    sol = ForceSolver("l1", "clarabel").solve(ForceProblem(G=G, torque=T, lower=lower, upper=upper))
    if res.status[0] == "infeasible":
        assert not sol.ok
        return
    assert sol.ok
    assert abs(res.objective[0] - sol.objective) <= 1e-8 * sol.objective


@DERANDOMISED
@given(case=cases(hill=False))
def test_vertex_has_at_most_three_muscles_without_bounds(case):
    """Without upper bounds the answer is a basic solution: at most three non-zero forces."""
    G, T, lower, upper = case
    res = solve_batch(G[None], T[None], formulation="l1", fallback=None)
    if res.status[0] == "optimal":
        assert np.count_nonzero(res.forces[0]) <= 3


def test_daqp_on_the_lp_is_the_less_accurate_side():
    """Where DAQP's l1 disagrees (kim2020 adduction, MR+IR+SO+IO), HiGHS sides with the exact engine.

    A finding, kept as a test: DAQP on the LP (P = 0) returns a residual of ~2e-7 relative,
    which passes eomopt's 1e-6 check, with a cost ~3e-6 below the true optimum.
    """
    G = geometry("kim2020", (0, 0, 0))[0]
    from exact_cases import model

    import eomopt

    T = eomopt.motion_torque(model("kim2020"), "adduction")
    active = np.array([0, 1, 0, 1, 1, 1], bool)
    res = solve_batch(G[None], T[None], formulation="l1", active=active[None], fallback=None)
    ref = _highs(G, T, np.zeros(6), np.full(6, np.inf), np.ones(6), active)
    assert abs(res.objective[0] - ref) <= 1e-12 * ref
    sol = ForceSolver("l1", "qpsolvers:daqp").solve(ForceProblem(G=G, torque=T, active=active))
    assert abs(sol.objective - ref) >= abs(res.objective[0] - ref)


def test_dual_degenerate_lp_keeps_the_optimal_cost():
    """Two identical columns with equal weights (a tie between bases): the cost is the unique optimum."""
    G = geometry("kim2020", (0, 0, 0))[0]
    G[:, 5] = G[:, 1]
    T = np.array([0.0, 0.0, TORQUE_NM])
    res = solve_batch(G[None], T[None], formulation="l1", fallback=None)
    ref = _highs(G, T, np.zeros(6), np.full(6, np.inf), np.ones(6), np.ones(6, bool))
    assert res.status[0] == "optimal" and abs(res.objective[0] - ref) <= 1e-12 * ref


def test_primal_degenerate_vertex_on_a_cone_face():
    """T on the face of LR and SR (the third basic variable is 0): exact forces, certified."""
    G = geometry("kim2020", (0, 0, 0))[0]
    active = np.array([1, 0, 1, 1, 0, 0], bool)
    res = solve_batch(G[None], (G[:, 0] * 1e-3 + G[:, 2] * 2e-3)[None], formulation="l1", active=active[None],
                      fallback=None)
    assert res.status[0] == "optimal" and res.certified[0]
    np.testing.assert_allclose(res.forces[0, [0, 2]], [1e-3, 2e-3], rtol=1e-12)


def test_zero_torque_is_zero_force():
    """T = 0, no passive forces: F = 0 exactly."""
    G = geometry("kim2020", (0, 0, 0))[0]
    res = solve_batch(G[None], np.zeros((1, 3)), formulation="l1", fallback=None)
    assert res.status[0] == "optimal" and np.all(res.forces[0] == 0)


def test_infeasible_set_is_proven():
    """LR + SR cannot adduct: infeasible with a certificate checked here."""
    G = geometry("kim2020", (0, 0, 0))[0]
    active = np.array([1, 0, 1, 0, 0, 0], bool)
    T = np.array([0.0, 0.0, TORQUE_NM])
    res = solve_batch(G[None], T[None], formulation="l1", active=active[None], fallback=None)
    assert res.status[0] == "infeasible" and res.certified[0]
    assert farkas_holds(G, T, res.farkas[0], np.zeros(6), np.full(6, np.inf), active)


def test_weights_change_the_vertex():
    """A heavy weight on a muscle of the unweighted optimum moves the optimum off it."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = np.array([0.0, 0.0, TORQUE_NM])
    base = solve_batch(G[None], T[None], formulation="l1", fallback=None).forces[0]
    heavy = int(np.argmax(base))
    w = np.ones(6)
    w[heavy] = 1e3
    moved = solve_batch(G[None], T[None], formulation="l1", weights=w, fallback=None).forces[0]
    assert moved[heavy] < base[heavy]


def test_zero_torque_with_passive_forces_and_huge_upper_bounds():
    """T = 0 with Hill bounds (upper bounds 10⁴ × the force scale): certified, equal to HiGHS at tight tolerances.

    (The torque scale then comes from the passive forces alone, so rounding-level
    multipliers meet slacks of 2e4 in normalised units: the certificate must not mistake
    that for a complementarity violation.)
    """
    from exact_cases import model

    from eomopt.mechanics.hill import hill_bounds
    G, lengths = geometry("kim2020", (0, 0, 0.25))
    hb = hill_bounds(model("kim2020"), lengths=lengths)
    res = solve_batch(G[None], np.zeros((1, 3)), formulation="l1", lower=hb.lower, upper=hb.upper, fallback=None)
    g = np.abs(G).max()
    ref = linprog(np.ones(6), A_eq=G / g, b_eq=np.zeros(3), bounds=list(zip(hb.lower, hb.upper)), method="highs",
                  options=dict(primal_feasibility_tolerance=1e-10, dual_feasibility_tolerance=1e-10))
    assert res.status[0] == "optimal" and res.certified[0]
    assert abs(res.objective[0] - ref.fun) <= 1e-12 * ref.fun
