r"""Many ForceProblems of one formulation at once, on the exact engine.

The batched counterpart of ``ForceSolver(formulation, "exact").solve``: the problems' G,
T, bounds and masks are stacked and handed to :func:`eomopt.exact.solve_batch` in one call,
and each answer becomes the same :class:`~eomopt.solvers.result.Solution` record a
ForceSolver returns. As everywhere in eomopt, the engine's word is not taken for the
status:

* the forces' torque residual and bound violation are recomputed here
  (:func:`~eomopt.solvers.result.feasibility`, scale-invariant); an answer that misses
  ``rtol`` is ``inaccurate``, never ``optimal``;
* ``certified`` and ``optimality_gap`` are the engine's KKT certificate, computed in the
  same pass (primal and dual feasibility, complementarity, duality gap, see
  :mod:`eomopt.exact.certify`); a case it could not certify goes to
  ``ForceSolver(formulation, fallback, rtol=rtol)`` (Clarabel by default), whose Solution,
  with all of eomopt's checks at this rtol, is returned with ``solver_status``
  ``fallback:<solver>:…`` and says so in ``message``;
* ``infeasible`` carries the engine's verified Farkas certificate (a unit y with
  y·T − h(y) > 0, ``certificate_gap_Nm``); a case neither the engine nor the fallback
  settled is ``not_converged``, never ``infeasible``.

>>> solver = BatchSolver("l2")
>>> solutions = solver.solve([problem_a, problem_b])   # doctest: +SKIP

One :class:`BatchSolver` serves any number of batches; nothing is built per batch.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence

import numpy as np

from eomopt.checks import check_rtol
from eomopt.errors import FormulationError
from eomopt.formulations import get_formulation
from eomopt.solvers.certificates import FarkasCertificate
from eomopt.solvers.enumeration import ENUMERATED
from eomopt.solvers.result import DEFAULT_RTOL, Solution, failed_solution, feasibility, support_of

log = logging.getLogger(__name__)

#: The solver name written in results.
SOLVER_NAME = "exact"


def _version() -> str:
    from eomopt import __version__

    return __version__


class BatchSolver:
    """Solve lists of ForceProblems with one formulation on the exact engine.

    Args:
        formulation: a formulation name or object with an exact kernel (``formulation.kernel``,
            see :mod:`eomopt.formulations.base`), with its parameters (l1 ``weights``, elastic ``rho``).
        rtol: relative tolerance of the recomputed torque residual and bound checks.
        fallback: solver of the cases the engine cannot certify (default Clarabel), or None.
        **params: formulation parameters, with a formulation name.

    Raises:
        FormulationError: a formulation the engine does not solve.
    """

    def __init__(self, formulation="l2", *, rtol: float = DEFAULT_RTOL, fallback: str | None = "clarabel",
                 **params):
        self.formulation = get_formulation(formulation, **params)
        if self.formulation.kernel is None and self.formulation.name not in ENUMERATED:
            raise FormulationError(f"the formulation {self.formulation.name!r} has no exact kernel; solve it with "
                                   "ForceSolver and a general solver")
        self.rtol = check_rtol(rtol)  # validated as ForceSolver's: a number strictly between 0 and 1
        self.fallback = fallback
        self.version = _version()
        self._fallback_solver = None
        self._enumerating = None

    def __repr__(self) -> str:
        return f"BatchSolver({self.formulation!r})"

    def solve(self, problems: Sequence) -> list[Solution]:
        """One Solution per ForceProblem, in order (never raises for a failed case).

        Raises:
            FormulationError: the formulation cannot apply to one of the problems.
        """
        from eomopt.exact import solve_batch

        problems = list(problems)
        if not problems:
            return []
        form = self.formulation
        if form.name in ENUMERATED:  # the subsets enumerated case by case (eomopt.solvers.enumeration)
            if self._enumerating is None:
                from eomopt.solvers.engine import ForceSolver

                # its boxes fall back as a default l2 ForceSolver does; the MIP solvers are not needed
                self._enumerating = ForceSolver(form, "exact", rtol=self.rtol, fallback=None)
            return [self._enumerating.solve(p) for p in problems]
        for p in problems:
            form.check(p)
        cases = [form.kernel_case(p) for p in problems]
        arrays = {key: np.stack([c[key] for c in cases]) for key in ("G", "torque", "lower", "upper", "active", "f0")}
        start = time.perf_counter()
        # The fallback runs here, in the solver layer, at this solver's rtol; the kernel calls no other solver.
        res = solve_batch(arrays.pop("G"), arrays.pop("torque"), formulation=form, **arrays)
        per_case = (time.perf_counter() - start) / len(problems)
        return [self._fallback_solution(p, res, i) if self.fallback and res.status[i] == "not_converged"
                else self._solution(p, res, i, per_case) for i, p in enumerate(problems)]

    def _fallback_solution(self, problem, res, i) -> Solution:
        """A case the engine could not certify, solved by ForceSolver(formulation, fallback, rtol) and flagged."""
        from dataclasses import replace

        from eomopt.solvers.engine import ForceSolver

        if self._fallback_solver is None:
            self._fallback_solver = ForceSolver(self.formulation, self.fallback, rtol=self.rtol)
        sol = self._fallback_solver.solve(problem)
        why = res.messages.get(i, "") or "the exact engine could not certify this case"
        log.info("exact engine: case handed to %s (%s)", self.fallback, why)
        return replace(sol, solver=SOLVER_NAME, solver_version=self.version,
                       solver_status=f"fallback:{self.fallback}:{sol.solver_status}",
                       message=f"{why}; {self.fallback}'s answer, checked by eomopt: {sol.status}"
                               + (f" ({sol.message})" if sol.message else ""))

    def _solution(self, problem, res, i, time_s) -> Solution:
        form = self.formulation
        status = str(res.status[i])
        common = dict(formulation=form.name, solver=SOLVER_NAME, solver_version=self.version, solve_time_s=time_s,
                      solver_status=status)
        message = res.messages.get(i, "")
        if status == "infeasible":
            cert = FarkasCertificate(res.farkas[i].copy(), float(res.farkas_gap[i]))
            return failed_solution(problem, status="infeasible", certificate=cert, message=(
                f"no admissible forces reach T: Farkas certificate, |G F - T| >= {cert.gap_Nm:.3e} N·m"
                + (f" ({message})" if message else "")), **common)
        if status != "optimal":
            return failed_solution(problem, status=status, message=message or f"exact engine: {status}", **common)
        forces = np.array(form.forces(problem, res.forces[i]), dtype=float)
        feas = feasibility(problem, forces)
        why = message
        ok = True
        if form.exact_torque and not feas.torque_ok(self.rtol):
            ok, why = False, f"|G F - T| / |T| = {feas.residual_rel:.2e} > {self.rtol:.0e}"
        elif not feas.bounds_ok(self.rtol):
            ok, why = False, f"bound violation {feas.violation_N:.3e} N > {self.rtol:.0e} x force scale"
        gap = float(res.gap[i])
        return Solution(
            status="optimal" if ok else "inaccurate", forces=forces, torque_target=problem.torque,
            torque_achieved=feas.achieved, residual_Nm=feas.residual_Nm, residual_rel=feas.residual_rel,
            bound_violation_N=feas.violation_N, objective=float(form.objective(problem, forces)),
            support=support_of(forces), certified=bool(res.certified[i]) and ok,
            optimality_gap=gap if np.isfinite(gap) else float("nan"), message=why, **common,
        )


__all__ = ["SOLVER_NAME", "BatchSolver"]
