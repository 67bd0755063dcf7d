"""cardinality and fewest-muscles by enumerating the subsets on the exact engine (eomopt.solvers.enumeration)."""

from dataclasses import replace
from itertools import combinations

import numpy as np
import pytest
import scipy.optimize as so

from eomopt.formulations import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.solvers.engine import ForceSolver

CASES = [dict(motion="abduction"), dict(motion="elevation", orientation=(15, 10, 0)),
         dict(motion="depression", hill=True, orientation=(-20, 5, 0)), dict(torque=[1e-3, -2e-3, 5e-4])]


def _balances(problem, subset) -> bool:
    """Oracle: does some F with F_S in [ℓ, u] and the others at ℓ give G F = T? (scipy's HiGHS LP)."""
    lower, upper = problem.effective_lower, problem.effective_upper
    bounds = [(lower[i], upper[i] if i in subset else lower[i]) for i in range(6)]
    bounds = [(lo, None if not np.isfinite(hi) else hi) for lo, hi in bounds]
    scale = problem.force_scale
    res = so.linprog(np.zeros(6), A_eq=problem.G * scale, b_eq=problem.torque,
                     bounds=[(lo / scale, None if hi is None else hi / scale) for lo, hi in bounds])
    return res.status == 0


@pytest.mark.parametrize("case", CASES)
def test_cardinality_is_certified_and_agrees_with_scip(kim, case):
    """The enumerated cardinality optimum is certified and has SCIP's objective (k = 2 and 3)."""
    prob = force_problem(kim, **case)
    for k in (2, 3):
        form = get_formulation("cardinality", k=k)
        sol, ref = ForceSolver(form).solve(prob), ForceSolver(form, "scip").solve(prob)
        assert sol.solver == "exact" and sol.status == ref.status
        if ref.ok:
            assert sol.certified and sol.objective == pytest.approx(ref.objective, rel=1e-5)
            recruited = sol.forces - prob.effective_lower > 1e-6 * sol.forces.max()  # above the passive force
            assert recruited.sum() <= k and sol.residual_rel < 1e-9


@pytest.mark.parametrize("case", CASES)
def test_fewest_muscles_count_is_the_smallest_balancing_set(kim, case):
    """The count is the size of the smallest subset an LP oracle finds balancing T; certified."""
    prob = force_problem(kim, **case)
    sol = ForceSolver("fewest-muscles").solve(prob)
    smallest = next(n for n in range(7) if any(_balances(prob, set(s)) for s in combinations(range(6), n)))
    assert sol.status == "optimal" and sol.certified and sol.objective == smallest
    assert ForceSolver("fewest-muscles", "highs").solve(prob).objective == smallest


def test_cardinality_infeasible_carries_a_checked_farkas_certificate(kim):
    """k = 1 cannot elevate (an LP oracle agrees): 'infeasible', its y separates T from a one-muscle box by
    the reported gap (h computed here), and that gap is a lower bound over all six boxes."""
    prob = force_problem(kim, motion="elevation")
    assert not any(_balances(prob, {i}) for i in range(6))
    sol = ForceSolver("cardinality", k=1).solve(prob)
    assert sol.status == "infeasible" and sol.certificate_gap_Nm > 0
    y = sol.certificate
    c = y @ prob.G
    gaps = []
    for i in range(6):  # h over box i: muscle i in [ℓ_i, u_i], the others at ℓ
        hi = np.where(np.arange(6) == i, prob.upper, prob.lower)
        h = np.inf if c[i] > 0 and not np.isfinite(hi[i]) else float(np.sum(np.where(c > 0, c * hi, c * prob.lower)))
        gaps.append(y @ prob.torque - h)
    assert max(gaps) == pytest.approx(sol.certificate_gap_Nm, rel=1e-9)


def test_zero_torque_needs_no_muscle(kim):
    """T = 0 without passive forces: zero muscles, F = 0, certified."""
    sol = ForceSolver("fewest-muscles").solve(force_problem(kim, torque=[0.0, 0.0, 0.0]))
    assert sol.ok and sol.certified and sol.objective == 0 and np.all(sol.forces == 0)


def test_an_unsettled_box_withdraws_the_certificate(kim):
    """When one box's l2 answer is not certified, the enumeration's answer is not certified either."""
    fs = ForceSolver("cardinality")
    solve_boxes = fs._boxes.solve_many
    fs._boxes.solve_many = lambda ps: [replace(s, certified=False) if p.upper[0] == p.lower[0] else s
                                       for p, s in zip(ps, solve_boxes(ps))]
    sol = fs.solve(force_problem(kim, motion="abduction"))
    assert sol.ok and not sol.certified and "not certified" in sol.message


def test_an_unsettled_smaller_set_withdraws_the_fewest_muscles_certificate(kim):
    """A one-muscle box that is not_converged (not proven infeasible) leaves the count uncertified."""
    fs = ForceSolver("fewest-muscles")
    solve_boxes = fs._boxes.solve_many

    def shaky(ps):
        return [replace(sol, status="not_converged") if int(np.sum(p.upper > p.lower)) == 1
                and sol.status == "infeasible" else sol for p, sol in zip(ps, solve_boxes(ps))]

    fs._boxes.solve_many = shaky
    sol = fs.solve(force_problem(kim, motion="elevation"))
    assert sol.ok and not sol.certified
