"""cvxpy backend: each formulation is built once with Parameters (DPP) and re-solved.

The parameters are the scaled moment matrix Ĝ, the scaled torque T̂, the bounds, the
weights w, ρ and k; changing the torque, orientation, Hill bounds or muscle subset only
changes parameter values, so cvxpy re-uses its canonicalisation.
"""

from __future__ import annotations

import logging
import time
import warnings

import cvxpy as cp
import numpy as np

from eomopt.formulations.base import BIG_M, FREE_UPPER, Scaling
from eomopt.solvers.quiet import quiet_fd1

log = logging.getLogger(__name__)

#: Solver options per cvxpy solver, chosen for accuracy (the forces are checked anyway).
SOLVER_OPTIONS = {
    "CLARABEL": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "tol_ktratio": 1e-8},
    "OSQP": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 200000, "polishing": True},
    "SCS": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200000},
    "ECOS": {"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10},
    "PIQP": {"eps_abs": 1e-12, "eps_rel": 1e-12, "eps_duality_gap_abs": 1e-12, "eps_duality_gap_rel": 1e-12},
    "PROXQP": {"eps_abs": 1e-12, "eps_rel": 0.0},
    # SCIP derives its LP tolerance as feastol x 1e-3 and refuses < 1e-10 without GMP.
    "SCIP": {"scip_params": {"numerics/feastol": 1e-7, "limits/gap": 0.0}},
    "HIGHS": {"mip_feasibility_tolerance": 1e-9, "primal_feasibility_tolerance": 1e-9,
              "output_flag": False, "log_to_console": False, "mip_rel_gap": 0.0},
}

_STATUS = {
    cp.OPTIMAL: "optimal",
    cp.OPTIMAL_INACCURATE: "optimal",  # eomopt's own checks decide
    cp.INFEASIBLE: "infeasible",
    cp.INFEASIBLE_INACCURATE: "infeasible",
    cp.UNBOUNDED: "unbounded",
    cp.UNBOUNDED_INACCURATE: "unbounded",
}


class CvxpyBuild:
    """One parametric cvxpy problem for a formulation.

    Args:
        formulation: a convex or mixed-integer Formulation.
        bounded: include the upper bounds x <= ub (Hill bounds); without them there is
            no upper bound at all (a large finite stand-in stalls interior-point solvers).

    A switched-off muscle keeps its variable but loses its column of Ĝ; every objective
    strictly increases in such a variable on x >= 0, so the optimum sets it to zero, and
    the returned force is set to exactly zero. Pinning it with x_i = 0 instead would leave
    x >= 0, x_i = 0 without a strictly feasible point, which stalls interior-point solvers.
    """

    def __init__(self, formulation, bounded: bool):
        start = time.perf_counter()
        self.formulation = formulation
        self.bounded = bounded
        x = cp.Variable(6, name="x")
        par = {
            "Gh": cp.Parameter((3, 6), name="Gh"),
            "Th": cp.Parameter(3, name="Th"),
            "lb": cp.Parameter(6, nonneg=True, name="lb"),
            "ub": cp.Parameter(6, nonneg=True, name="ub"),
            "w": cp.Parameter(6, nonneg=True, name="w"),
            "rho": cp.Parameter(nonneg=True, name="rho"),
            "k": cp.Parameter(nonneg=True, name="k"),
        }
        cons = []
        if formulation.kind in ("miqp", "milp"):
            z = cp.Variable(6, boolean=True, name="z")
            # z_i = 1 recruits muscle i above its passive force: lb <= x <= lb + (ub - lb) z.
            span = cp.Parameter(6, nonneg=True, name="span")
            par["span"] = span
            cons += [x >= par["lb"], x <= par["lb"] + cp.multiply(span, z), cp.sum(z) <= par["k"]]
            objective = cp.sum_squares(x) if formulation.kind == "miqp" else cp.sum(z)
            self.z = z
        else:
            cons.append(x >= par["lb"])
            if bounded:
                cons.append(x <= par["ub"])
            objective = formulation.cvxpy_objective(x, par)
            self.z = None
        if formulation.exact_torque:
            cons.append(par["Gh"] @ x == par["Th"])
        self.problem = cp.Problem(cp.Minimize(objective), cons)
        if not self.problem.is_dpp():  # a programming error, not a user error
            raise RuntimeError(f"formulation {formulation.name} is not DPP")
        self.x, self.par = x, par
        self.build_time_s = time.perf_counter() - start

    def solve(self, problem, solver: str, options: dict | None = None):
        """Solve for one ForceProblem; returns (forces N or None, claimed status, raw status, time s)."""
        scaling = Scaling.of(problem)
        mip = self.formulation.kind in ("miqp", "milp")
        data = scaling.data(problem, upper_cap=BIG_M if mip else FREE_UPPER)
        on = problem.active
        self.par["Gh"].value = data["Gh"] * on[None, :]
        self.par["Th"].value = data["Th"]
        self.par["lb"].value = data["lb"]
        # An upper bound of 0 on a switched-off muscle would pin it (no interior); MIPs use span = 0.
        self.par["ub"].value = data["ub"] if mip else np.where(on, data["ub"], 1.0)
        if mip:
            self.par["span"].value = np.maximum(data["ub"] - data["lb"], 0.0)
            self.par["w"].value = np.ones(6)
            self.par["rho"].value = 0.0
            self.par["k"].value = float(problem.max_muscles if self.formulation.kind == "miqp" else 6)
        else:
            self.par["w"].value = self.formulation.weights(problem)
            self.par["rho"].value = self.formulation.rho(problem, scaling)
            self.par["k"].value = 6.0
        opts = dict(SOLVER_OPTIONS.get(solver, {}))
        opts.update(options or {})
        start = time.perf_counter()
        with warnings.catch_warnings(), quiet_fd1(not opts.get("verbose")):
            # cvxpy warns on *_INACCURATE statuses; eomopt's own checks judge the answer.
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            self.problem.solve(solver=solver, warm_start=False, **opts)
        elapsed = time.perf_counter() - start
        raw = str(self.problem.status)
        claimed = _STATUS.get(self.problem.status, "error")
        if claimed != "optimal" or self.x.value is None:
            return None, claimed if claimed != "optimal" else "error", raw, elapsed
        forces = np.where(on, np.asarray(self.x.value, dtype=float) * scaling.f, 0.0)
        if mip:
            # Binary z decides recruitment; a muscle not recruited carries exactly its passive force.
            forces = np.where(np.asarray(self.z.value) > 0.5, forces, problem.effective_lower)
        return forces, claimed, raw, elapsed
