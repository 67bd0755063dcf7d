"""The one result record of every solve, and the recomputed figures its status is settled from
(by the one checker, :func:`eomopt.solvers.assess.assess`).

A solver's status is never trusted alone. From the returned forces eomopt recomputes the
achieved torque G F, the torque residual, the bound violation and the formulation's
objective; it certifies optimality by a duality gap it computes itself and proves
infeasibility by a Farkas certificate (:mod:`eomopt.solvers.certificates`). Every check
is relative (scale-invariant): |G F − T| against |T|, bound violations against the
problem's force scale, the gap in the scaled units of the program.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from eomopt.checks import column_norms, safe_norm, within_rtol  # noqa: F401 - safe_norm: part of this module's API
from eomopt.formulations.base import SUPPORT_RTOL
from eomopt.model.muscles import MUSCLES, N_MUSCLES, subset_label

#: Statuses a Solution can carry, with their meanings.
STATUSES = {
    "optimal": "feasible to rtol and optimal: a duality gap <= rtol certifies it (certified = True); for "
               "mixed-integer programs feasibility and integrality are checked and optimality is the solver's "
               "word (certified = False)",
    "inaccurate": "the solver's answer failed a recomputed check: torque, bounds, integrality or optimality gap",
    "infeasible": "proven: a Farkas certificate shows that no admissible forces reach the torque "
                  "(certificate_gap_Nm is a proven lower bound on |G F - T|)",
    "not_converged": "the solver stopped without a usable answer (no solution, iteration limit, or an "
                     "infeasibility claim that eomopt could not prove)",
    "error": "the solver raised, or returned malformed values (NaN, inf, a wrong shape)",
    "torque_not_met": "closed form: G F != T (T outside the range of the columns used)",
    "bounds_violated": "closed form: F breaks F >= 0 or the Hill bounds (reported, never clipped)",
}

#: Relative tolerance on |G F - T| / |T|, on bound violations / force scale and on the duality gap.
DEFAULT_RTOL = 1e-6


@dataclass(frozen=True)
class Solution:
    """Forces and everything needed to trust them.

    Attributes:
        formulation: formulation name.
        solver: solver name as given (e.g. ``clarabel``, ``qpsolvers:daqp``, ``numpy``).
        solver_version: version string of the solver package.
        status: one of :data:`STATUSES`.
        forces: F per muscle (N), shape (6,), NaN where nothing was returned.
        torque_target: T (N·m), shape (3,).
        torque_achieved: G F (N·m), shape (3,).
        residual_Nm: |G F − T| (N·m).
        residual_rel: |G F − T| / |T|; for T = 0, relative to the torque the forces could
            make (Σ |g_i| |F_i|), and 0 for F = 0.
        bound_violation_N: largest violation of lower <= F <= upper and of the subset (N).
        objective: the formulation's objective recomputed from F (SI units; inf only when
            its value is beyond double precision).
        support: indices of the muscles with non-zero force.
        certified: optimality was certified by eomopt's duality gap (False for
            mixed-integer programs, whose optimality is the solver's word).
        optimality_gap: (f(x) − dual bound) / max(1, |f|) in the program's scaled units;
            NaN when no answer was checked.
        certificate_gap_Nm: for ``infeasible``, y·T − h(y) > 0 of the Farkas certificate
            (N·m), a proven lower bound on |G F − T|; NaN otherwise.
        certificate: the certificate's unit direction y (infeasible only), else None.
        build_time_s: time to build the problem (s), 0 when it was re-used.
        solve_time_s: time inside the solver call (s).
        solver_status: the solver's own status string.
        message: why the status is what it is.
    """

    formulation: str
    solver: str
    solver_version: str
    status: str
    forces: np.ndarray
    torque_target: np.ndarray
    torque_achieved: np.ndarray
    residual_Nm: float
    bound_violation_N: float
    objective: float
    support: tuple[int, ...]
    residual_rel: float = float("nan")
    certified: bool = False
    optimality_gap: float = float("nan")
    certificate_gap_Nm: float = float("nan")
    certificate: np.ndarray | None = field(default=None, repr=False)
    build_time_s: float = 0.0
    solve_time_s: float = 0.0
    solver_status: str = ""
    message: str = ""

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"unknown status {self.status!r}; expected one of {', '.join(STATUSES)}")

    @property
    def ok(self) -> bool:
        """True when the status is ``optimal``."""
        return self.status == "optimal"

    @property
    def support_label(self) -> str:
        """Support as ``MR+SR+IR`` (empty string when no force)."""
        return subset_label(self.support)

    def row(self) -> dict:
        """Flat dict with unit-carrying keys, for tables and CSV (see :data:`eomopt.tables.SOLVE`)."""
        out = {
            "formulation": self.formulation,
            "solver": self.solver,
            "solver_version": self.solver_version,
            "status": self.status,
        }
        for name, f in zip(MUSCLES, self.forces):
            out[f"force_{name}_N"] = float(f)
        for axis, t in zip("xyz", self.torque_achieved):
            out[f"torque_{axis}_Nm"] = float(t)
        for axis, t in zip("xyz", self.torque_target):
            out[f"target_{axis}_Nm"] = float(t)
        out.update(
            residual_Nm=self.residual_Nm,
            residual_rel=self.residual_rel,
            bound_violation_N=self.bound_violation_N,
            support=self.support_label,
            support_size=len(self.support),
            objective=self.objective,
            certified=bool(self.certified),
            optimality_gap=float(self.optimality_gap),
            certificate_gap_Nm=float(self.certificate_gap_Nm),
            build_time_s=self.build_time_s,
            solve_time_s=self.solve_time_s,
            solver_status=self.solver_status,
            message=self.message,
        )
        return out


# --- recomputed checks ----------------------------------------------------------------
@dataclass(frozen=True)
class Feasibility:
    """The recomputed feasibility of forces F for a ForceProblem.

    Attributes:
        achieved: G F (N·m); residual_Nm: |G F − T|; residual_rel: see :class:`Solution`.
        violation_N: largest bound violation (N); violation_rel: over the force scale.
    """

    achieved: np.ndarray
    residual_Nm: float
    residual_rel: float
    violation_N: float
    violation_rel: float

    def torque_ok(self, rtol: float) -> bool:
        """|G F − T| within rtol (relative)."""
        return within_rtol(self.residual_rel, rtol)

    def bounds_ok(self, rtol: float) -> bool:
        """Bound violation within rtol of the force scale."""
        return within_rtol(self.violation_rel, rtol)


def bound_violation(problem, forces: np.ndarray) -> float:
    """Largest violation (N) of lower <= F <= upper, with inactive muscles bounded to 0."""
    viol = max(float((problem.effective_lower - forces).max()), float((forces - problem.effective_upper).max()))
    return max(viol, 0.0)


@dataclass(frozen=True)
class Feasibilities:
    """:class:`Feasibility` of N cases as arrays: achieved (N, 3), the others (N,)."""

    achieved: np.ndarray
    residual_Nm: np.ndarray
    residual_rel: np.ndarray
    violation_N: np.ndarray
    violation_rel: np.ndarray

    def __getitem__(self, i) -> Feasibility:
        return Feasibility(self.achieved[i], float(self.residual_Nm[i]), float(self.residual_rel[i]),
                           float(self.violation_N[i]), float(self.violation_rel[i]))


def feasibility_many(problems, forces) -> Feasibilities:
    """:func:`feasibility` of N ForceProblems and forces (N, 6) in one array pass (the same numbers, bit for bit:
    G F by stacked matmul, the norms by hypot, the violations over arrays)."""
    n = len(problems)
    F = np.asarray(forces, dtype=float).reshape(n, N_MUSCLES)
    if not n:
        empty = np.empty(0)
        return Feasibilities(np.empty((0, 3)), empty, empty, empty, empty)
    G = np.array([p.G for p in problems], dtype=float)
    T = np.array([p.torque for p in problems], dtype=float)
    achieved = (G @ F[:, :, None])[:, :, 0]
    residual = np.hypot.reduce(achieved - T, axis=1)
    tnorm = np.hypot.reduce(T, axis=1)
    zero = tnorm == 0
    rel = residual / np.where(zero, 1.0, tnorm)  # every denominator is non-zero: no warning to silence
    if zero.any():  # T = 0: relative to the torque the forces could make (checks.relative_residual)
        made = (column_norms(G[zero])[:, None, :] @ np.abs(F[zero])[:, :, None])[:, 0, 0]
        r = residual[zero]
        rel[zero] = np.where(made > 0, r / np.where(made > 0, made, 1.0), np.where(r == 0, 0.0, np.inf))
    lower = np.array([p.effective_lower for p in problems])
    upper = np.array([p.effective_upper for p in problems])
    violation = np.maximum(np.maximum((lower - F).max(axis=1), (F - upper).max(axis=1)), 0.0)
    scale = np.maximum(np.abs(F).max(axis=1), np.array([p.force_scale for p in problems]))
    vrel = np.where(scale > 0, violation / np.where(scale > 0, scale, 1.0), np.where(violation == 0, 0.0, np.inf))
    return Feasibilities(achieved, residual, rel, violation, vrel)


def feasibility(problem, forces) -> Feasibility:
    """Recompute G F, the torque residual and the bound violation, all scale-invariant.

    Forces and torques within double precision cannot overflow here: |G F| is at most the
    torque the forces make, and the norms are taken with hypot.
    """
    return feasibility_many([problem], np.asarray(forces, dtype=float)[None])[0]


def support_of(forces: np.ndarray) -> tuple[int, ...]:
    """Muscles whose force exceeds SUPPORT_RTOL times the largest force (none when F = 0)."""
    mags = np.abs(forces)
    top = float(mags.max())
    if not np.isfinite(top) or top == 0:
        return ()
    return tuple(np.flatnonzero(mags > SUPPORT_RTOL * top).tolist())


def failed_solution(problem, *, formulation: str, solver: str, solver_version: str, status: str,
                    solver_status: str = "", message: str = "", build_time_s: float = 0.0,
                    solve_time_s: float = 0.0, certificate=None) -> Solution:
    """The record of a solve without forces (NaN forces): infeasible, not_converged or error."""
    nan = np.full(N_MUSCLES, np.nan)
    return Solution(
        formulation=formulation, solver=solver, solver_version=solver_version, status=status, forces=nan,
        torque_target=problem.torque, torque_achieved=np.full(3, np.nan), residual_Nm=float("nan"),
        bound_violation_N=float("nan"), objective=float("nan"), support=(),
        certificate_gap_Nm=float("nan") if certificate is None else certificate.gap_Nm,
        certificate=None if certificate is None else certificate.y,
        build_time_s=build_time_s, solve_time_s=solve_time_s, solver_status=solver_status, message=message[:300],
    )
