"""qpsolvers backend: QP/LP formulations handed to any qpsolvers solver.

The problem is the same scaled one the cvxpy backend solves, written as
min ½ xᵀ P x + qᵀ x s.t. Ĝ x = T̂, lb <= x <= ub, restricted to the active muscles
(switched-off muscles are removed, not bounded to zero). Without Hill bounds no upper
bound is passed at all: a large finite stand-in stalls interior-point solvers.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import qpsolvers
from qpsolvers.warnings import SparseConversionWarning

from eomopt.formulations.base import FREE_UPPER, Scaling
from eomopt.solvers.quiet import quiet_fd1

#: Options per qpsolvers backend for accurate answers (forces are checked anyway).
SOLVER_OPTIONS = {
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 200000, "polishing": True},
    "scs": {"eps_abs": 1e-9, "eps_rel": 1e-9},
    "piqp": {"eps_abs": 1e-12, "eps_rel": 1e-12, "eps_duality_gap_abs": 1e-12, "eps_duality_gap_rel": 1e-12},
    "proxqp": {"eps_abs": 1e-12, "eps_rel": 0.0},
}


def solve_qpsolvers(formulation, problem, solver: str, options: dict | None = None):
    """Solve one ForceProblem; returns (forces N or None, claimed status, raw status, time s)."""
    scaling = Scaling.of(problem)
    data = scaling.data(problem)
    P, q = formulation.qp_objective(data, formulation.weights(problem), formulation.rho(problem, scaling))
    on = problem.active
    upper = problem.effective_upper[on]
    ub = None if not np.isfinite(upper).any() else np.minimum(data["ub"][on], FREE_UPPER)
    qp = qpsolvers.Problem(
        P[np.ix_(on, on)], q[on],
        A=data["Gh"][:, on] if formulation.exact_torque else None,
        b=data["Th"] if formulation.exact_torque else None,
        lb=data["lb"][on], ub=ub,
    )
    opts = dict(SOLVER_OPTIONS.get(solver, {}))
    opts.update(options or {})
    start = time.perf_counter()
    with warnings.catch_warnings(), quiet_fd1(not opts.get("verbose")):
        # Dense 6x6 matrices converted for sparse-only solvers: harmless at this size.
        warnings.simplefilter("ignore", SparseConversionWarning)
        sol = qpsolvers.solve_problem(qp, solver=solver, **opts)
    elapsed = time.perf_counter() - start
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        return None, "infeasible", "not found", elapsed
    forces = np.zeros(6)
    forces[on] = np.asarray(sol.x, dtype=float) * scaling.f
    return forces, "optimal", "found", elapsed
