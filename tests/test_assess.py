"""The one checker, eomopt.solvers.assess: raw answers in, statuses settled from the forces alone."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eomopt.formulations import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.solvers.assess import INTEGRALITY_TOL, assess
from eomopt.solvers.certificates import FarkasCertificate
from eomopt.solvers.result import ProblemArrays, Solution, feasibility_many

RTOL = 1e-6
F0 = np.array([0.02, 0.01, 0.005, 0.004, 0.003, 0.002])  # N, all positive


def _common(n=1, status="raw"):
    return dict(solver="test", solver_version="0", solver_status=[status] * n)


def _same(a: dict, b: dict) -> bool:
    """Rows equal value for value, NaN equal to NaN."""
    return a.keys() == b.keys() and all(a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]) for k in a)


def _problem(kim, forces=F0):
    """A problem whose torque is made by ``forces`` exactly (T = G F, computed here)."""
    base = force_problem(kim, motion="adduction", orientation=(10, -5, 0))
    return force_problem(kim, torque=base.G @ forces, orientation=(10, -5, 0))


def _one(problem, forces, name="l2", claim="optimal", gap=0.0, **kw):
    form = get_formulation(name)
    return assess([problem], np.asarray(forces, dtype=float)[None], formulation=form, rtol=RTOL, claims=[claim],
                  gaps=[gap], **_common(), **kw)[0]


def test_forces_that_meet_everything_are_optimal_and_certified(kim):
    """F >= 0 with G F = T and a zero gap: optimal, certified, with |G F − T| recomputed."""
    p = _problem(kim)
    sol = _one(p, F0)
    assert sol.status == "optimal" and sol.certified and sol.optimality_gap == 0.0
    assert sol.residual_Nm == pytest.approx(np.linalg.norm(p.G @ F0 - p.torque), abs=1e-20)
    assert sol.objective == pytest.approx(float(F0 @ F0), rel=1e-12) and sol.support == tuple(range(6))


def test_forces_that_miss_the_torque_are_inaccurate(kim):
    """3 rtol more force misses T by a residual (between rtol and 10 rtol) the message states: inaccurate."""
    p = _problem(kim)
    F = (1 + 3 * RTOL) * F0
    sol = _one(p, F)
    rel = np.linalg.norm(p.G @ F - p.torque) / np.linalg.norm(p.torque)
    assert RTOL < rel < 10 * RTOL
    assert sol.status == "inaccurate" and not sol.certified and f"{rel:.2e}" in sol.message
    assert _one(p, (1 + 0.3 * RTOL) * F0).status == "optimal"


def test_a_closed_form_that_misses_the_torque_is_torque_not_met(kim):
    """A closed form's forces that miss T are torque_not_met (no proof is sought)."""
    called = []
    sol = _one(_problem(kim), 1.01 * F0, name="pinv", prove=lambda i: called.append(i))
    assert sol.status == "torque_not_met" and called == []


def test_a_miss_with_a_farkas_proof_is_infeasible(kim):
    """Forces that miss T of a problem proven infeasible: infeasible, with the certificate's gap and direction."""
    cert = FarkasCertificate(np.array([0.0, 0.0, 1.0]), 2.5e-6)
    sol = _one(_problem(kim), 1.01 * F0, prove=lambda i: cert)
    assert sol.status == "infeasible" and sol.certificate_gap_Nm == 2.5e-6 and np.isnan(sol.forces).all()
    assert "2.500e-06 N·m" in sol.message and "missed T" in sol.message


def test_a_bound_violation_just_above_rtol_is_inaccurate(kim):
    """A violation of 3 rtol times the force scale is inaccurate; 0.3 rtol is within tolerance."""
    p = _problem(kim)
    scale = max(float(F0.max()), p.force_scale)
    for k, status in ((3.0, "inaccurate"), (0.3, "optimal")):
        F = F0.copy()
        F[5] = -k * RTOL * scale
        q = _problem(kim, F)
        assert _one(q, F).status == status, k


def test_a_bound_violation_is_inaccurate_or_bounds_violated(kim):
    """A negative force that still makes T: inaccurate for a QP, bounds_violated (and certified) for a closed form."""
    F = F0 * np.array([1, 1, 1, 1, 1, -1])
    p = _problem(kim, F)
    qp, closed = _one(p, F), _one(p, F, name="pinv")
    assert qp.status == "inaccurate" and not qp.certified and qp.bound_violation_N == pytest.approx(F0[5])
    assert closed.status == "bounds_violated" and closed.certified


def test_a_gap_above_rtol_is_inaccurate(kim):
    """Feasible forces whose gap exceeds rtol are not optimal: the message gives the gap; NaN is no certificate."""
    sol = _one(_problem(kim), F0, gap=10 * RTOL)
    assert sol.status == "inaccurate" and not sol.certified and "1.00e-05" in sol.message
    assert _one(_problem(kim), F0, gap=float("nan")).status == "inaccurate"


def test_mixed_integer_answers_need_integral_variables(kim):
    """Mixed-integer: off-integral variables are inaccurate; integral ones optimal by the solver's word, not certified."""
    p = _problem(kim)
    bad = _one(p, F0, name="cardinality", integrality_off=[10 * INTEGRALITY_TOL])
    good = _one(p, F0, name="cardinality", integrality_off=[0.0], gap=float("nan"))
    assert bad.status == "inaccurate" and "integer variables" in bad.message
    assert good.status == "optimal" and not good.certified and "test's word" in good.message


@pytest.mark.parametrize("claim,message,status,says", [
    ("error", "boom", "error", "boom"),
    ("not_converged", "", "not_converged", "solver returned raw"),
    ("infeasible", "", "not_converged", "no Farkas certificate was found"),
])
def test_a_case_without_forces(kim, claim, message, status, says):
    """No forces and no proof: error or not_converged (an unproven infeasibility claim too), never infeasible."""
    sol = _one(_problem(kim), np.full(6, np.nan), claim=claim, messages=[message], prove=lambda i: None)
    assert sol.status == status and says in sol.message and np.isnan(sol.forces).all()


def test_an_unproven_infeasibility_claim_says_so_beside_the_solvers_words(kim):
    """A backend's own message on an unproven infeasibility claim is kept, and the record says no proof was found."""
    sol = _one(_problem(kim), np.full(6, np.nan), claim="infeasible", messages=["primal infeasible (Clarabel)"],
               prove=lambda i: None)
    assert sol.status == "not_converged"
    assert "no Farkas certificate was found" in sol.message and "primal infeasible (Clarabel)" in sol.message


def test_a_case_without_forces_and_a_proof_is_infeasible(kim):
    """No forces, and prove gives a certificate: infeasible, the solver's claim quoted."""
    cert = FarkasCertificate(np.array([1.0, 0.0, 0.0]), 1e-5)
    sol = _one(_problem(kim), np.full(6, np.nan), claim="infeasible", prove=lambda i: cert)
    assert sol.status == "infeasible" and "(solver: infeasible)" in sol.message


def test_many_cases_give_the_records_of_each_alone(kim):
    """assess of N cases at once equals assess of each case alone."""
    problems = [_problem(kim), _problem(kim, F0 * [1, 1, 1, 1, 1, -1]), _problem(kim)]
    forces = np.stack([F0, F0 * [1, 1, 1, 1, 1, -1], 1.01 * F0])
    form = get_formulation("l2")
    many = assess(problems, forces, formulation=form, rtol=RTOL, claims=["optimal"] * 3, gaps=[0.0, 0.0, 0.0],
                  **_common(3))
    alone = [_one(p, f) for p, f in zip(problems, forces)]
    assert isinstance(many, Solution) and many.shape == (3,)
    assert all(_same(a, b) for a, b in zip(many.rows(), [s.row() for s in alone]))
    assert many.status.tolist() == ["optimal", "inaccurate", "inaccurate"]


def _relative_residual(G, forces, torque):
    """Scalar oracle: (G F, ‖G F − T‖, that relative to ‖T‖), norms by hypot; for T = 0 relative to the torque the
    forces could make, Σ ‖g_i‖ |F_i| (0 for F = 0)."""
    achieved = G @ forces
    residual = float(np.hypot.reduce(achieved - torque))
    tnorm = float(np.hypot.reduce(torque))
    if tnorm > 0:
        return achieved, residual, residual / tnorm
    made = float(np.hypot.reduce(G, axis=0) @ np.abs(forces))
    return achieved, residual, residual / made if made > 0 else (0.0 if residual == 0 else math.inf)


def test_feasibility_many_keeps_the_scalar_numbers(kim):
    """The array pass gives, bit for bit, the scalar numbers (a residual and the largest bound violation computed
    here), a zero torque included (with forces, and with none: 0), and |G F − T| / |T| as numpy's norm does."""
    rng = np.random.default_rng(3)
    problems = [force_problem(kim, motion=m, orientation=(yaw, 0, 0), hill=h)
                for m in ("adduction", "elevation") for yaw in (-20, 15) for h in (False, True)]
    problems += [force_problem(kim, torque=[0.0, 0.0, 0.0])] * 2
    F = rng.random((len(problems), 6)) * 0.01
    F[-1] = 0.0  # T = 0 and F = 0: relative residual 0
    many = feasibility_many(problems, F)
    assert np.array_equal(feasibility_many(ProblemArrays.of(problems), F).violation_N, many.violation_N)
    for i, (p, f) in enumerate(zip(problems, F)):
        achieved, residual, rel = _relative_residual(p.G, f, p.torque)
        violation = max(float(np.max(p.effective_lower - f)), float(np.max(f - p.effective_upper)), 0.0)
        assert (residual, rel, violation) == (many.residual_Nm[i], many.residual_rel[i], many.violation_N[i])
        assert np.array_equal(achieved, many.achieved[i])
        if i < len(problems) - 2:
            assert rel == pytest.approx(np.linalg.norm(p.G @ f - p.torque) / np.linalg.norm(p.torque), rel=1e-14)
