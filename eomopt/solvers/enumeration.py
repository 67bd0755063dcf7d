r"""``cardinality`` and ``fewest-muscles`` solved exactly, by enumerating the muscle subsets.

Six muscles have 63 non-empty subsets, so the mixed-integer programs of
:mod:`eomopt.formulations.mixed_integer` need no branch and bound: each subset S is a box

.. math::

    B_S = \{F : \ell_i \le F_i \le u_i \ (i \in S), \ F_i = \ell_i \ (i \notin S)\}

(a muscle not recruited carries its passive force ℓ_i, zero without Hill bounds), and one
certified ``l2`` solve per box (the exact engine, :class:`~eomopt.solvers.engine.ForceSolver`;
the boxes of one size in one ``solve_many``)
says either "feasible, with least ‖F‖² on B_S" (KKT certificate) or "infeasible" (Farkas
certificate). From these:

* ``cardinality`` (k): B_S ⊂ B_S' for S ⊂ S', so the boxes of the sets of exactly
  min(k, active) muscles cover every admissible F; the answer is the least ‖F‖² over them.
* ``fewest-muscles``: the sets are tried by size, 0, 1, 2, ...; the answer is the first size
  with a feasible box, and among its feasible boxes the one of least ‖F‖² (a deterministic
  choice; the MILP's was arbitrary). Size 0 is the point F = ℓ, checked by its residual.

``certified`` is True when the enumeration proves the answer optimal: every box that
decides it was settled by a certificate (for ``cardinality`` every box; for
``fewest-muscles`` every smaller box proven infeasible and the chosen one certified).
``infeasible`` (every box proven infeasible) carries the weakest of the boxes' Farkas
certificates, a lower bound on |G F − T| over all of them.
"""

from __future__ import annotations

import time
from dataclasses import replace
from itertools import combinations

import numpy as np

from eomopt.solvers.certificates import FarkasCertificate
from eomopt.solvers.result import Solution, failed_solution, feasibility, support_of

#: Formulations the exact engine solves by enumerating the subsets.
ENUMERATED = ("cardinality", "fewest-muscles")


def _box(problem, subset):
    """The problem restricted to the box B_S: muscles outside S fixed at their passive force."""
    mask = np.zeros(problem.G.shape[1], dtype=bool)
    mask[list(subset)] = True
    return replace(problem, upper=np.where(mask, problem.upper, problem.lower))


def _settled(level: Solution) -> np.ndarray:
    """(N,) bool: the box answers a certificate settles: certified optimal, or proven infeasible."""
    return (level.ok & level.certified) | (level.status == "infeasible")


def solve_by_enumeration(formulation, problem, l2_solver, rtol: float, common: dict) -> Solution:
    """The one-case Solution of a ``cardinality`` or ``fewest-muscles`` problem (module docstring).

    Args:
        formulation: the Cardinality or FewestMuscles formulation object.
        problem: the ForceProblem.
        l2_solver: a ForceSolver of ``l2`` (the exact engine) that solves each box.
        rtol: the relative tolerance of the checks.
        common: the Solution fields naming the formulation and the solver.
    """
    start = time.perf_counter()
    on = [int(i) for i in np.flatnonzero(problem.active)]
    if formulation.name == "cardinality":
        sizes = [min(int(formulation.k), len(on))]
    else:
        sizes = list(range(len(on) + 1))
    tried: list[Solution] = []
    best, settled_before = None, True
    for size in sizes:
        if size == 0:  # the point F = ℓ: its residual decides, exactly
            level = Solution.stack([_point(problem, rtol, common)])
        else:  # every box of this size in one solve_many (one kernel call)
            level = Solution.stack(l2_solver.solve_many([_box(problem, subset) for subset in combinations(on, size)]))
        tried.append(level)
        settled = _settled(level)
        feasible = np.flatnonzero(level.ok)
        if feasible.size:  # the least |F| (not ‖F‖², which underflows at 1e-200), the first of equals
            best = level[int(feasible[np.argmin(np.hypot.reduce(level.forces[feasible], axis=1))])]
            certified = settled_before and best.certified and (
                formulation.name == "fewest-muscles" or bool(settled.all()))
            break
        settled_before = settled_before and bool(settled.all())
    elapsed = time.perf_counter() - start
    tried = Solution.stack(tried)
    n_boxes = len(tried)
    if best is None:
        if (tried.status == "infeasible").all():
            weakest = int(np.argmin(tried.certificate_gap_Nm))
            cert = FarkasCertificate(tried.certificate[weakest].copy(), float(tried.certificate_gap_Nm[weakest]))
            return failed_solution(problem, status="infeasible", certificate=cert, solve_time_s=elapsed,
                                   solver_status=f"enumerated {n_boxes} subsets", message=(
                                       f"no admissible forces reach T: Farkas certificates for all {n_boxes} "
                                       f"subsets, |G F - T| >= {cert.gap_Nm:.3e} N·m"), **common)
        open_ = int((~_settled(tried)).sum())
        return failed_solution(problem, status="not_converged", solve_time_s=elapsed,
                               solver_status=f"enumerated {n_boxes} subsets", message=(
                                   f"no subset found feasible and {open_} of {n_boxes} not settled by a "
                                   "certificate"), **common)
    forces = best.forces
    feas = feasibility(problem, forces)
    why = (f"least ‖F‖² over {n_boxes} enumerated subsets" if formulation.name == "cardinality"
           else f"fewest muscles: every smaller subset {'proven infeasible' if settled_before else 'tried'}, "
                f"{n_boxes} enumerated")
    if not certified:
        why += "; not every subset was settled by a certificate (not certified)"
    return Solution(
        status="optimal", forces=forces, torque_target=problem.torque, torque_achieved=feas.achieved,
        residual_Nm=feas.residual_Nm, residual_rel=feas.residual_rel, bound_violation_N=feas.violation_N,
        objective=float(formulation.objective(problem, forces)), support=support_of(forces),
        certified=bool(certified), optimality_gap=best.optimality_gap, solve_time_s=elapsed,
        solver_status=f"enumerated {n_boxes} subsets", message=why, **common,
    )


def _point(problem, rtol, common) -> Solution:
    """The box of the empty set: F = ℓ, optimal (certified) when it balances T to rtol, else infeasible.

    A single point is infeasible by its own residual; the Farkas direction is the residual's.
    """
    forces = problem.effective_lower.astype(float)
    feas = feasibility(problem, forces)
    if feas.torque_ok(rtol):
        return Solution(
            status="optimal", forces=forces, torque_target=problem.torque, torque_achieved=feas.achieved,
            residual_Nm=feas.residual_Nm, residual_rel=feas.residual_rel, bound_violation_N=feas.violation_N,
            objective=float(forces @ forces), support=support_of(forces), certified=True, optimality_gap=0.0,
            **common)
    y = problem.torque - feas.achieved
    cert = FarkasCertificate(y / np.hypot.reduce(y), feas.residual_Nm)
    return failed_solution(problem, status="infeasible", certificate=cert, **common)
