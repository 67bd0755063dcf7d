"""The one result record of every solve, and the checks eomopt makes itself.

A solver's status is never trusted alone: :func:`check_solution` recomputes the achieved
torque G F, the torque residual, the bound violation and the formulation's objective from
the returned forces and downgrades the status when they fail the tolerances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eomopt.model.muscles import MUSCLES, N_MUSCLES, subset_label

#: Statuses a Solution can carry.
STATUSES = (
    "optimal",          # solved and every recomputed check passed
    "infeasible",       # no F satisfies the constraints (solver certificate)
    "unbounded",
    "inaccurate",       # the solver claimed success but a recomputed check failed
    "torque_not_met",   # closed form: G F != T (T outside the range of the columns used)
    "bounds_violated",  # closed form: F breaks F >= 0 or the Hill bounds
    "error",            # the solver raised or returned nothing
)

#: Relative tolerance on |G F - T| / |T| and on bound violations / force scale.
DEFAULT_RTOL = 1e-6
#: Forces below this fraction of the largest force count as zero in the support.
SUPPORT_RTOL = 1e-6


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
        bound_violation_N: largest violation of lower <= F <= upper and of the subset (N).
        objective: the formulation's objective recomputed from F (SI units).
        support: indices of the muscles with non-zero force.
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
    build_time_s: float = 0.0
    solve_time_s: float = 0.0
    solver_status: str = ""
    message: str = ""

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"unknown status {self.status!r}")

    @property
    def ok(self) -> bool:
        """True when the status is ``optimal``."""
        return self.status == "optimal"

    @property
    def residual_rel(self) -> float:
        """|G F − T| / |T| (dimensionless; absolute when T = 0)."""
        norm = float(np.linalg.norm(self.torque_target))
        return self.residual_Nm / norm if norm > 0 else self.residual_Nm

    @property
    def support_label(self) -> str:
        """Support as ``MR+SR+IR`` (empty string when no force)."""
        return subset_label(self.support)

    def row(self) -> dict:
        """Flat dict with unit-carrying keys, for tables and CSV."""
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
            build_time_s=self.build_time_s,
            solve_time_s=self.solve_time_s,
            solver_status=self.solver_status,
            message=self.message,
        )
        return out


def bound_violation(problem, forces: np.ndarray) -> float:
    """Largest violation (N) of lower <= F <= upper, with inactive muscles bounded to 0."""
    lo, hi = problem.effective_lower, problem.effective_upper
    viol = np.maximum(lo - forces, 0.0)
    viol = np.maximum(viol, np.where(np.isfinite(hi), forces - hi, 0.0))
    return float(np.max(viol))


def support_of(forces: np.ndarray) -> tuple[int, ...]:
    """Muscles whose force exceeds SUPPORT_RTOL times the largest force."""
    if not np.all(np.isfinite(forces)):
        return ()
    top = float(np.max(np.abs(forces)))
    if top == 0:
        return ()
    return tuple(int(i) for i in np.flatnonzero(np.abs(forces) > SUPPORT_RTOL * top))


def check_solution(
    problem,
    forces,
    *,
    formulation,
    solver: str,
    solver_version: str,
    claimed: str,
    solver_status: str = "",
    build_time_s: float = 0.0,
    solve_time_s: float = 0.0,
    rtol: float = DEFAULT_RTOL,
    closed_form: bool = False,
    message: str = "",
) -> Solution:
    """Recompute torque, residual, bounds and objective, and settle the final status.

    Args:
        problem: the ForceProblem solved.
        forces: F returned by the solver (N) or None.
        formulation: the Formulation object (for its objective and exact-torque flag).
        claimed: the status the solver reported, mapped to :data:`STATUSES`.
        rtol: relative tolerance on the torque residual and on the bounds.
        closed_form: the forces come from a formula, not an optimiser.
    """
    target = problem.torque
    if forces is None or claimed not in ("optimal",):
        nan = np.full(N_MUSCLES, np.nan)
        return Solution(
            formulation=formulation.name, solver=solver, solver_version=solver_version,
            status=claimed if claimed != "optimal" else "error", forces=nan, torque_target=target,
            torque_achieved=np.full(3, np.nan), residual_Nm=float("nan"), bound_violation_N=float("nan"),
            objective=float("nan"), support=(), build_time_s=build_time_s, solve_time_s=solve_time_s,
            solver_status=solver_status, message=message or f"solver returned {solver_status or claimed}",
        )
    forces = np.asarray(forces, dtype=float).reshape(N_MUSCLES)
    achieved = problem.G @ forces
    residual = float(np.linalg.norm(achieved - target))
    tnorm = float(np.linalg.norm(target))
    violation = bound_violation(problem, forces)
    gmax = float(np.max(np.abs(problem.G)))
    # Force scale: the largest force, or the force a unit moment arm needs for |T|.
    scale = max(float(np.max(np.abs(forces))), tnorm / gmax if gmax > 0 else 0.0, 1e-300)
    # Torque scale: |T|, or for T = 0 the torque the force scale could make.
    torque_ok = residual <= rtol * (tnorm if tnorm > 0 else scale * gmax)
    bounds_ok = violation <= rtol * scale
    status, why = "optimal", message
    if formulation.exact_torque and not torque_ok:
        status = "torque_not_met" if closed_form else "inaccurate"
        why = f"|G F - T| / |T| = {residual / max(tnorm, 1e-300):.2e} > {rtol:.0e}"
    elif not bounds_ok:
        status = "bounds_violated" if closed_form else "inaccurate"
        why = f"bound violation {violation:.3e} N > {rtol:.0e} x force scale"
    return Solution(
        formulation=formulation.name, solver=solver, solver_version=solver_version, status=status,
        forces=forces, torque_target=target, torque_achieved=achieved, residual_Nm=residual,
        bound_violation_N=violation, objective=float(formulation.objective(problem, forces)),
        support=support_of(forces), build_time_s=build_time_s, solve_time_s=solve_time_s,
        solver_status=solver_status, message=why,
    )
