"""The status of a Solution is decided by its recomputed figures: each figure just above rtol (between rtol and
10·rtol) makes the answer inaccurate and uncertified, on its own.

Each case is a real solve with loose solver tolerances (OSQP, Clarabel), whose figures are measured here
independently: the torque residual and the bound violation from the forces with numpy, the suboptimality
against scipy's SLSQP optimum. The rtol of the check is then set to the figure / 3 (and to 3 × the figure,
where the answer must pass), the other figures being asserted far below it, so each check alone decides."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import minimize

from eomopt.formulations.problem import force_problem
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.registry import available_solvers

#: OSQP at eps 1e-4 without polishing: its forces miss T by ~2e-10 (l2, elevation, F >= 0) or the bounds by ~1e-6 of
#: the force scale (elastic, adduction, Hill bounds).
LOOSE_OSQP = {"eps_abs": 1e-4, "eps_rel": 1e-4, "polishing": False}
#: Clarabel stopped at a gap of 1e-5: feasible to 1e-11, suboptimal by a gap of ~7e-7.
LOOSE_CLARABEL = {"tol_gap_abs": 1e-5, "tol_gap_rel": 1e-5, "tol_feas": 1e-5}

needs_osqp = pytest.mark.skipif("osqp" not in available_solvers(), reason="osqp not installed")


@pytest.fixture(scope="module")
def problem(kim):
    """kim2020's adduction at primary position with the Hill bounds (0 <= F <= F0)."""
    return force_problem(kim, motion="adduction", hill=True)


@pytest.fixture(scope="module")
def unbounded(kim):
    """kim2020's elevation at primary position with F >= 0 only."""
    return force_problem(kim, motion="elevation")


def _figures(problem, forces):
    """(|G F − T| / |T|, bound violation / force scale), recomputed with numpy from the forces."""
    res = np.linalg.norm(problem.G @ forces - problem.torque) / np.linalg.norm(problem.torque)
    viol = max(float((problem.lower - forces).max()), float((forces - problem.upper).max()), 0.0)
    scale = max(np.abs(problem.torque).max() / np.abs(problem.G).max(), problem.lower.max(), np.abs(forces).max())
    return res, viol / scale


@needs_osqp
def test_a_torque_residual_between_rtol_and_ten_rtol_is_inaccurate(unbounded):
    """OSQP's l2 forces miss T by r ≈ 2e-10 (numpy): at rtol = r / 3 they are inaccurate and not certified."""
    problem = unbounded
    loose = ForceSolver("l2", "osqp", rtol=0.5, options=LOOSE_OSQP).solve(problem)
    res, vrel = _figures(problem, loose.forces)
    assert 1e-11 < res < 1e-6 and vrel < res / 5 and loose.optimality_gap < res / 5  # the residual alone decides
    assert loose.residual_rel == pytest.approx(res, rel=1e-9)
    sol = ForceSolver("l2", "osqp", rtol=res / 3, options=LOOSE_OSQP, fallback=None).solve(problem)
    np.testing.assert_array_equal(sol.forces, loose.forces)  # the same answer, judged against a tighter rtol
    assert sol.status == "inaccurate" and not sol.certified
    ok = ForceSolver("l2", "osqp", rtol=res * 3, options=LOOSE_OSQP, fallback=None).solve(problem)
    assert ok.status == "optimal"


@needs_osqp
def test_a_bound_violation_between_rtol_and_ten_rtol_is_inaccurate(problem):
    """OSQP's elastic forces leave a bound by v ≈ 1e-6 of the force scale: at rtol = v / 3 they are inaccurate."""
    loose = ForceSolver("elastic", "osqp", rtol=0.5, options=LOOSE_OSQP).solve(problem)
    res, vrel = _figures(problem, loose.forces)
    assert 1e-8 < vrel < 1e-4 and res < vrel / 100  # the bound violation alone decides
    sol = ForceSolver("elastic", "osqp", rtol=vrel / 3, options=LOOSE_OSQP, fallback=None).solve(problem)
    assert sol.status == "inaccurate" and not sol.certified
    assert sol.optimality_gap <= vrel / 3  # not the gap: the bounds failed
    assert ForceSolver("elastic", "osqp", rtol=vrel * 3, options=LOOSE_OSQP, fallback=None).solve(problem).ok


def _l2_optimum(problem) -> np.ndarray:
    """min ‖F‖² s.t. G F = T within the bounds, by scipy's SLSQP (in units of the force scale), as an oracle."""
    s = problem.force_scale
    G, T = problem.G * s, problem.torque
    res = minimize(lambda x: 0.5 * x @ x, np.full(6, 0.1), jac=lambda x: x, method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda x: G @ x - T, "jac": lambda x: G}],
                   bounds=list(zip(problem.lower / s, problem.upper / s)), options={"ftol": 1e-16, "maxiter": 500})
    assert res.success and np.linalg.norm(G @ res.x - T) <= 1e-14 * np.linalg.norm(T)
    return res.x * s


def test_a_duality_gap_between_rtol_and_ten_rtol_is_inaccurate(problem):
    """Clarabel stopped early is suboptimal by g = (‖F‖² − ‖F*‖²) / ‖F*‖² ≈ 7e-7 (SLSQP's F*): at rtol = g / 3 it is inaccurate."""
    loose = ForceSolver("l2", "clarabel", rtol=0.5, options=LOOSE_CLARABEL).solve(problem)
    best = _l2_optimum(problem)
    gap = (loose.forces @ loose.forces - best @ best) / (best @ best)
    res, vrel = _figures(problem, loose.forces)
    assert 1e-8 < gap < 1e-5 and res < gap / 100 and vrel < gap / 100  # the gap alone decides
    sol = ForceSolver("l2", "clarabel", rtol=gap / 3, options=LOOSE_CLARABEL, fallback=None).solve(problem)
    np.testing.assert_array_equal(sol.forces, loose.forces)
    assert sol.status == "inaccurate" and not sol.certified
    ok = ForceSolver("l2", "clarabel", rtol=gap * 3, options=LOOSE_CLARABEL, fallback=None).solve(problem)
    assert ok.status == "optimal" and ok.certified


@pytest.mark.skipif("scip" not in available_solvers(), reason="scip not installed")
def test_zero_torque_is_certified_even_for_a_mixed_integer_formulation(kim):
    """T = 0: F = 0 attains the least value (0) of the nonnegative objective, so cardinality by scip is certified."""
    sol = ForceSolver("cardinality", "scip", fallback=None).solve(force_problem(kim, torque=[0.0, 0.0, 0.0]))
    assert sol.status == "optimal" and sol.certified
    assert (sol.forces == 0).all() and sol.support == ()


def _three_muscle_problem(kim, upper_N):
    """LR, SR, SO alone, T = G F with F = (1, 2, 3) mN on them (so pinv's answer is F itself), F <= upper_N."""
    p = force_problem(kim, motion="adduction", muscles=("LR", "SR", "SO"))
    F = np.zeros(6)
    F[[0, 2, 4]] = [1e-3, 2e-3, 3e-3]
    return replace(p, torque=p.G @ F, upper=np.full(6, upper_N)), F


def test_a_force_above_its_upper_bound_is_reported_bounds_violated(kim):
    """pinv on three muscles returns F = (1, 2, 3) mN (G_S⁻¹ T): with F <= 2.5 mN, SO's 3 mN is bounds_violated by 0.5 mN."""
    problem, F = _three_muscle_problem(kim, 2.5e-3)
    sol = ForceSolver("pinv").solve(problem)
    np.testing.assert_allclose(sol.forces, F, rtol=1e-12, atol=1e-18)
    assert sol.status == "bounds_violated" and sol.bound_violation_N == pytest.approx(0.5e-3, rel=1e-9)
    assert ForceSolver("pinv").solve(_three_muscle_problem(kim, 3.5e-3)[0]).status == "optimal"


@pytest.mark.parametrize("distance_rel", [3e-7, 1e-3])
def test_a_torque_just_out_of_one_muscles_reach_is_proven_infeasible(kim, distance_rel):
    """LR alone reaches only the ray along g_LR: T = g_LR + δ n (n ⊥ g_LR) is proven infeasible, gap in [0.99 δ, δ]."""
    p = force_problem(kim, motion="adduction", muscles=("LR",))
    g = p.G[:, 0]
    n = np.cross(g, [0.0, 0.0, 1.0])
    n /= np.linalg.norm(n)
    delta = distance_rel * np.linalg.norm(g)
    sol = ForceSolver("l2", "clarabel", fallback=None).solve(replace(p, torque=g + delta * n))
    assert sol.status == "infeasible" and not sol.certified
    assert 0.99 * delta <= sol.certificate_gap_Nm <= delta  # a lower bound on |G F - T| = δ, the distance to the ray
