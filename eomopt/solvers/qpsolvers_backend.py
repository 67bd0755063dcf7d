"""qpsolvers backend: QP/LP formulations handed to any qpsolvers solver.

The problem is the same scaled one the cvxpy backend solves, written as
min ½ xᵀ P x + qᵀ x s.t. Ĝ x = T̂, lb <= x <= ub.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import qpsolvers
from qpsolvers.warnings import SparseConversionWarning

from eomopt.formulations.base import Scaling

#: Options per qpsolvers backend for accurate answers (forces are checked anyway).
SOLVER_OPTIONS = {
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 200000, "polish": True},
    "scs": {"eps_abs": 1e-9, "eps_rel": 1e-9},
    "piqp": {"eps_abs": 1e-10, "eps_rel": 1e-10},
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
}


def solve_qpsolvers(formulation, problem, solver: str, options: dict | None = None):
    """Solve one ForceProblem; returns (forces N or None, claimed status, raw status, time s)."""
    scaling = Scaling.of(problem)
    data = scaling.data(problem)
    P, q = formulation.qp_objective(data, formulation.weights(problem), formulation.rho(problem, scaling))
    qp = qpsolvers.Problem(
        P, q,
        A=data["Gh"] if formulation.exact_torque else None,
        b=data["Th"] if formulation.exact_torque else None,
        lb=data["lb"], ub=data["ub"],
    )
    opts = dict(SOLVER_OPTIONS.get(solver, {}))
    opts.update(options or {})
    start = time.perf_counter()
    with warnings.catch_warnings():
        # Dense 6x6 matrices converted for sparse-only solvers: harmless at this size.
        warnings.simplefilter("ignore", SparseConversionWarning)
        sol = qpsolvers.solve_problem(qp, solver=solver, **opts)
    elapsed = time.perf_counter() - start
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        return None, "infeasible", "not found", elapsed
    return np.asarray(sol.x, dtype=float) * scaling.f, "optimal", "found", elapsed
