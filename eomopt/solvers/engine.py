"""ForceSolver: a formulation bound to a solver, built once, solved many times.

>>> solver = ForceSolver("l2", "clarabel")          # builds the cvxpy problem once
>>> sol = solver.solve(force_problem(model, motion="adduction"))
>>> sol.status, sol.forces                          # doctest: +SKIP

Every path (closed form, cvxpy, qpsolvers, mixed-integer) returns the same
:class:`~eomopt.solvers.result.Solution`, with its checks recomputed by eomopt.
Solver exceptions become ``status="error"`` with the message; they never escape.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np

from eomopt.errors import EomoptError
from eomopt.formulations.base import get_formulation
from eomopt.solvers.cvxpy_backend import CvxpyBuild
from eomopt.solvers.qpsolvers_backend import solve_qpsolvers
from eomopt.solvers.registry import solver_for
from eomopt.solvers.result import DEFAULT_RTOL, check_solution, support_of

log = logging.getLogger(__name__)


class ForceSolver:
    """Solve ForceProblems with one formulation and one solver.

    Args:
        formulation: formulation name or object (see ``eomopt.formulation_names()``).
        solver: solver name (see ``eomopt.available_solvers()``); default per kind:
            numpy for closed forms, clarabel for QP/LP, scip for MIQP, highs for MILP.
        rtol: relative tolerance of the recomputed torque residual and bound checks.
        options: extra keyword options handed to the solver.
    """

    def __init__(self, formulation="l2", solver: str | None = None, *, rtol: float = DEFAULT_RTOL,
                 options: dict | None = None):
        self.formulation = get_formulation(formulation)
        self.spec = solver_for(self.formulation, solver)
        self.rtol = float(rtol)
        self.options = dict(options or {})
        self._builds: dict[bool, CvxpyBuild] = {}
        self._polish = None
        if self.formulation.kind == "milp":
            self._polish = ForceSolver("l2", "clarabel", rtol=rtol)

    @property
    def solver_name(self) -> str:
        """Name of the solver, as written in results."""
        return self.spec.name

    def solve(self, problem):
        """Solve one ForceProblem and return a checked Solution (never raises for solver failures)."""
        build_time = 0.0
        raw, elapsed = "", 0.0
        try:
            if self.spec.backend == "cvxpy":
                build, build_time = self._build_for(problem)
            forces, claimed, raw, elapsed = self._dispatch(problem)
        except EomoptError:  # the problem itself is wrong (e.g. pinv-augmented without a set): tell the user
            raise
        except Exception as exc:  # a solver crash is a result, not a crash of eomopt
            log.warning("%s/%s raised %s: %s", self.formulation.name, self.spec.name, type(exc).__name__, exc)
            return check_solution(
                problem, None, formulation=self.formulation, solver=self.spec.name,
                solver_version=self.spec.version, claimed="error", solver_status=type(exc).__name__,
                build_time_s=build_time, message=f"{type(exc).__name__}: {exc}".splitlines()[0][:300],
            )
        sol = check_solution(
            problem, forces, formulation=self.formulation, solver=self.spec.name,
            solver_version=self.spec.version, claimed=claimed, solver_status=raw,
            build_time_s=build_time, solve_time_s=elapsed, rtol=self.rtol,
            closed_form=self.formulation.kind == "closed-form",
        )
        if self._polish is not None and sol.ok:
            sol = self._polished(problem, sol)
        return sol

    def _build_for(self, problem):
        """The cvxpy build for this problem's bound structure, built on first use (time s or 0)."""
        mip = self.formulation.kind in ("miqp", "milp")
        bounded = mip or bool(np.isfinite(problem.effective_upper[problem.active]).any())
        if bounded in self._builds:
            return self._builds[bounded], 0.0
        build = self._builds[bounded] = CvxpyBuild(self.formulation, bounded)
        return build, build.build_time_s

    def _dispatch(self, problem):
        if self.spec.backend == "numpy":
            start = time.perf_counter()
            forces = self.formulation.forces(problem)
            return forces, "optimal", "closed form", time.perf_counter() - start
        if self.spec.backend == "cvxpy":
            return self._build_for(problem)[0].solve(problem, self.spec.native, self.options)
        return solve_qpsolvers(self.formulation, problem, self.spec.native, self.options)

    def _polished(self, problem, sol):
        """Replace the MILP's forces by the l2 forces on the support it chose."""
        support = support_of(sol.forces)
        active = np.zeros(6, dtype=bool)
        active[list(support)] = True
        polished = self._polish.solve(replace(problem, active=active & problem.active))
        if not polished.ok:
            return replace(sol, status="inaccurate", message=f"l2 polish on {sol.support_label} failed: "
                           f"{polished.status} {polished.message}")
        return replace(
            polished, formulation=self.formulation.name, solver=sol.solver, solver_version=sol.solver_version,
            objective=self.formulation.objective(problem, polished.forces), build_time_s=sol.build_time_s,
            solve_time_s=sol.solve_time_s + polished.solve_time_s, solver_status=sol.solver_status,
            message="MILP support polished by l2 (clarabel)",
        )


def solve(model, *, formulation="l2", solver=None, rtol=DEFAULT_RTOL, options=None, **problem_args):
    """One-shot convenience: build the ForceProblem of a model and solve it.

    ``problem_args`` go to :func:`eomopt.formulations.problem.force_problem` (motion or
    torque, magnitude in N·m, orientation, hill, muscles, weights, rho, max_muscles).
    """
    from eomopt.formulations.problem import force_problem

    return ForceSolver(formulation, solver, rtol=rtol, options=options).solve(force_problem(model, **problem_args))
