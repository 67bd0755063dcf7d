"""ForceSolver: a formulation bound to a backend, built once, solved many times.

>>> solver = ForceSolver("l2", "qpsolvers:daqp")
>>> sol = solver.solve(force_problem(model, motion="adduction"))   # doctest: +SKIP
>>> sol.status, sol.certified, sol.forces                          # doctest: +SKIP

One solve is a pipeline, the same for every backend::

    ForceProblem ──formulation.program──▶ Program (SI) ──DropFixed, Scale──▶ Program (unit-free)
        ──backend.solve──▶ RawResult ──sanitized, inverted──▶ x (SI) ──formulation.forces──▶ F
        ──checks, dual bound, Farkas proof──▶ Solution

A homogeneous program (zero torque without passive forces) whose x = 0 is certified
optimal by the dual bound is answered by x = 0 exactly, without a solver call, so that
zero torque gives exactly zero forces and an empty support.

Solver exceptions become ``status="error"`` with the message; they never escape. A
problem the formulation cannot take (e.g. ``pinv-augmented`` without a motion or a
muscle subset) or magnitudes beyond double precision raise eomopt's own errors.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np

from eomopt.checks import check_rtol
from eomopt.errors import EomoptError
from eomopt.formulations import get_formulation
from eomopt.solvers.certificates import dual_bound, farkas_certificate
from eomopt.solvers.enumeration import ENUMERATED, solve_by_enumeration
from eomopt.solvers.raw import RawResult
from eomopt.solvers.reductions import Chain, DropFixed, Scale
from eomopt.solvers.registry import DEFAULT_SOLVER, solver_for
from eomopt.solvers.result import DEFAULT_RTOL, Solution, failed_solution, feasibility, support_of
from eomopt.solvers.settings import Settings

log = logging.getLogger(__name__)

#: Largest |z − round(z)| accepted for an integer variable.
INTEGRALITY_TOL = 1e-6
#: Polishing solver of the formulations that polish (``fewest-muscles``): None, the default (the exact engine).
POLISH_SOLVER = None


class ForceSolver:
    """Solve ForceProblems with one formulation and one solver.

    Args:
        formulation: formulation name or object (see ``eomopt.formulation_names()``).
        solver: solver name (see ``eomopt.available_solvers()``); default
            :func:`~eomopt.solvers.registry.default_solver`: ``exact`` wherever the exact engine takes
            the formulation (``cardinality`` and ``fewest-muscles`` by enumerating the subsets), else
            numpy for closed forms, clarabel for QP/LP.
        fallback: solver of the programs the first one refuses or leaves unsettled (``error``,
            ``not_converged``, ``inaccurate``); default: the kind's solver
            (:data:`~eomopt.solvers.registry.DEFAULT_SOLVER`) when ``solver`` is not given and the
            default is ``exact``, else none. Its Solution is returned with ``solver_status``
            ``fallback:<solver>:…``.
        rtol: relative tolerance of the recomputed torque residual, bound and
            duality-gap checks (0 < rtol < 1).
        options: native solver options, on top of the settings table
            (:data:`eomopt.solvers.settings.SOLVER_SETTINGS`).
        **params: formulation parameters, with a formulation name (``weights=...``, ``rho=...``).
    """

    def __init__(self, formulation="l2", solver: str | None = None, *, rtol: float = DEFAULT_RTOL,
                 options: dict | None = None, fallback: str | None = "default", **params):
        self.formulation = get_formulation(formulation, **params)
        self.spec = solver_for(self.formulation, solver)
        if fallback == "default":
            fallback = DEFAULT_SOLVER[self.formulation.kind] if solver is None and self.spec.name == "exact" else None
        self.fallback = fallback
        self.rtol = check_rtol(rtol)
        self.backend = self.spec.make().for_formulation(self.formulation)
        self.settings = Settings.for_solver(self.spec.native, options)
        self.reductions = Chain([DropFixed(), Scale()])
        self._polisher = None
        self._fallback_solver = None
        self._boxes = None  # the l2 ForceSolver of the subset enumeration
        if self.spec.name == "exact" and self.formulation.name in ENUMERATED:
            self._boxes = ForceSolver("l2", rtol=self.rtol)

    @property
    def solver_name(self) -> str:
        """Name of the solver, as written in results."""
        return self.spec.name

    def __repr__(self) -> str:
        return f"ForceSolver({self.formulation!r}, {self.spec.name!r})"

    # --- one solve ----------------------------------------------------------------------
    def solve(self, problem) -> Solution:
        """Solve one ForceProblem and return a checked Solution (never raises for solver failures).

        Raises:
            FormulationError: the formulation cannot apply to this problem.
            InputError: magnitudes that double precision cannot hold, even scaled.
        """
        sol = self._solve(problem)
        if self.fallback is not None and sol.status in ("error", "not_converged", "inaccurate"):
            if self._fallback_solver is None:
                self._fallback_solver = ForceSolver(self.formulation, self.fallback, rtol=self.rtol, fallback=None)
            fb = self._fallback_solver.solve(problem)
            sol = replace(fb, solver_status=f"fallback:{fb.solver}:{fb.solver_status}", message=(
                f"{self.spec.name}: {sol.status} ({sol.message[:120]}); {fb.solver}: {fb.message}")[:300])
        return sol

    def _solve(self, problem) -> Solution:
        form = self.formulation
        form.check(problem)
        if self._boxes is not None:
            sol = solve_by_enumeration(form, problem, self._boxes, self.rtol, self._common())
            if form.polish is not None and sol.ok:
                sol = self._polished(problem, sol)
            return sol
        program = form.program(problem)
        reduced, inverse = self.reductions.apply(program)
        raw, shortcut = self._homogeneous(reduced), True
        if raw is None:
            shortcut = False
            raw = self._call_backend(reduced)
        raw = raw.sanitized(reduced.n)
        sol = self._assess(problem, program, reduced, inverse, raw, shortcut)
        if form.polish is not None and sol.ok:
            sol = self._polished(problem, sol)
        return sol

    def _call_backend(self, reduced) -> RawResult:
        why = self.backend.refuses(reduced)
        if why is not None:
            return RawResult(None, "error", "refused", message=f"{self.spec.name} cannot solve {why}")
        try:
            return self.backend.solve(reduced, self.settings)
        except EomoptError:
            raise
        except Exception as exc:  # a solver crash is a result, not a crash of eomopt
            log.warning("%s/%s raised %s: %s", self.formulation.name, self.spec.name, type(exc).__name__, exc)
            return RawResult(None, "error", type(exc).__name__,
                             message=f"{type(exc).__name__}: {exc}".splitlines()[0][:300])

    @staticmethod
    def _homogeneous(reduced) -> RawResult | None:
        """x = 0 when the program is homogeneous and the dual bound certifies it, else None."""
        if reduced.b.any() or reduced.r.any() or (reduced.d < 0).any() or (reduced.lower > 0).any() \
                or (reduced.upper < 0).any():
            return None
        start = time.perf_counter()
        zero = np.zeros(reduced.n)
        if dual_bound(reduced, zero).gap > 0:
            return None
        return RawResult(zero, "optimal", "x = 0 (homogeneous program, certified)",
                         time_s=time.perf_counter() - start)

    def _assess(self, problem, program, reduced, inverse, raw, shortcut) -> Solution:
        """Settle the status from the forces (see :data:`eomopt.solvers.result.STATUSES`)."""
        form, rtol = self.formulation, self.rtol
        common = self._common(build_time_s=raw.build_time_s, solve_time_s=raw.time_s, solver_status=raw.raw_status)
        if raw.x is None:
            cert = self._infeasibility_proof(problem)
            if cert is not None:
                return failed_solution(problem, status="infeasible", certificate=cert, message=(
                    f"no admissible forces reach T: Farkas certificate, |G F - T| >= {cert.gap_Nm:.3e} N·m "
                    f"(solver: {raw.status}{': ' + raw.message if raw.message else ''})"), **common)
            status = "error" if raw.status == "error" else "not_converged"
            message = raw.message or (
                "the solver said infeasible, but no Farkas certificate was found" if raw.status == "infeasible"
                else f"solver returned {raw.raw_status or raw.status}")
            return failed_solution(problem, status=status, message=message, **common)

        full = self.reductions.invert(raw, inverse)
        forces = form.forces(problem, full.x)
        feas = feasibility(problem, forces)
        mixed = form.kind in ("miqp", "milp")
        closed = form.kind == "closed-form"
        status, why, cert = "optimal", "", None
        torque_bad = form.exact_torque and not feas.torque_ok(rtol)
        if torque_bad:
            status = "torque_not_met" if closed else "inaccurate"
            why = f"|G F - T| / |T| = {feas.residual_rel:.2e} > {rtol:.0e}"
            cert = None if closed else self._infeasibility_proof(problem)
        elif not feas.bounds_ok(rtol):
            status = "bounds_violated" if closed else "inaccurate"
            why = f"bound violation {feas.violation_N:.3e} N > {rtol:.0e} x force scale"
        if cert is not None:
            return failed_solution(problem, status="infeasible", certificate=cert, message=(
                f"no admissible forces reach T: Farkas certificate, |G F - T| >= {cert.gap_Nm:.3e} N·m "
                f"(the solver's forces missed T: {why})"), **common)
        if mixed and status == "optimal":
            z = full.x[program.integrality]
            off = float(np.max(np.abs(z - np.round(z)))) if z.size else 0.0
            if off > INTEGRALITY_TOL:
                status, why = "inaccurate", f"integer variables off by {off:.1e} > {INTEGRALITY_TOL:.0e}"
        gap, certified = float("nan"), False
        if not mixed or shortcut:
            bound = dual_bound(reduced, raw.x, raw.duals)
            gap = bound.gap
            good = gap <= rtol
            certified = good and status in ("optimal", "bounds_violated")
            if status == "optimal" and not good:
                status = "inaccurate"
                why = (f"objective not optimal: it exceeds eomopt's dual bound by a relative gap of {gap:.2e} "
                       f"> {rtol:.0e}")
        elif status == "optimal":
            why = f"feasible and integral; optimality by {self.spec.name}'s word (mixed-integer, not certified)"
        objective = float(form.objective(problem, forces))
        if not np.isfinite(objective):
            why = "; ".join(filter(None, [why, "the objective's value is beyond double precision (the forces "
                                               "and checks are not)"]))
        return Solution(
            status=status, forces=forces, torque_target=problem.torque, torque_achieved=feas.achieved,
            residual_Nm=feas.residual_Nm, residual_rel=feas.residual_rel, bound_violation_N=feas.violation_N,
            objective=objective, support=support_of(forces), certified=certified, optimality_gap=gap,
            message=why, **common,
        )

    def _common(self, **fields) -> dict:
        """The Solution fields naming the formulation and the solver."""
        return dict(formulation=self.formulation.name, solver=self.spec.name, solver_version=self.spec.version,
                    **fields)

    def _infeasibility_proof(self, problem):
        """A Farkas certificate covering every admissible force box, or None (see :meth:`Formulation.force_boxes`)."""
        boxes = self.formulation.force_boxes(problem)
        if not boxes:
            return None
        worst = None
        for lower, upper in boxes:
            try:
                cert = farkas_certificate(problem.G, problem.torque, lower, upper)
            except Exception as exc:  # the proof is an extra; its failure only means "not proven"
                log.info("Farkas certificate failed: %s", exc)
                return None
            if cert is None:
                return None
            if worst is None or cert.gap_Nm < worst.gap_Nm:
                worst = cert
        return worst

    def _polished(self, problem, sol) -> Solution:
        """Replace the forces by those of the polishing formulation on the support chosen."""
        support = support_of(sol.forces)
        if not support:  # nothing recruited (zero torque): the zero forces stand
            return sol
        if self._polisher is None:
            self._polisher = ForceSolver(self.formulation.polish, POLISH_SOLVER, rtol=self.rtol)
        by = "by enumeration" if sol.certified else f"by {sol.solver}'s word (mixed-integer)"
        active = np.zeros(6, dtype=bool)
        active[list(support)] = True
        polished = self._polisher.solve(replace(problem, active=active & problem.active))
        if not polished.ok:
            return replace(sol, status="inaccurate", certified=False,
                           message=f"{self.formulation.polish} polish on {sol.support_label} failed: "
                                   f"{polished.status} {polished.message}")
        return replace(
            polished, formulation=self.formulation.name, solver=sol.solver, solver_version=sol.solver_version,
            objective=self.formulation.objective(problem, polished.forces),
            certified=bool(sol.certified and polished.certified),
            build_time_s=sol.build_time_s, solve_time_s=sol.solve_time_s + polished.solve_time_s,
            solver_status=sol.solver_status,
            message=(f"support {sol.support_label or 'none'} {by}; forces: "
                     f"{self.formulation.polish} on it by {polished.solver}, gap {polished.optimality_gap:.1e}"),
        )


def solve(model, *, formulation="l2", solver=None, rtol=DEFAULT_RTOL, options=None, **kwargs):
    """One-shot convenience: build the ForceProblem of a model and solve it.

    Keyword arguments that are parameters of the formulation (``weights``, ``rho``, ``k``,
    ``null_vector``) go to it; the others to :func:`eomopt.formulations.problem.force_problem`
    (motion or torque, magnitude in N·m, orientation, hill, muscles).
    """
    from eomopt.formulations.problem import force_problem

    form = get_formulation(formulation)
    params = {k: kwargs.pop(k) for k in list(kwargs) if k in form.parameters}
    fs = ForceSolver(form.with_params(**params) if params else form, solver, rtol=rtol, options=options)
    return fs.solve(force_problem(model, **kwargs))
