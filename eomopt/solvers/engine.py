"""ForceSolver: a formulation bound to a backend, built once, solved many times.

>>> solver = ForceSolver("l2", "qpsolvers:daqp")
>>> sol = solver.solve(force_problem(model, motion="adduction"))   # doctest: +SKIP
>>> sol.status, sol.certified, sol.forces                          # doctest: +SKIP
>>> sols = ForceSolver("l2", "exact").solve_many(problems)         # doctest: +SKIP
>>> sols.status, sols.forces, sols[0], sols.to_frame()             # doctest: +SKIP

One solve is a pipeline, the same for every backend and for one problem or many::

    ForceProblem ──formulation.program──▶ Program (SI) ──DropFixed, Scale──▶ Program (unit-free)
        ──backend.solve_many──▶ RawResult ──sanitized, inverted──▶ x (SI) ──formulation.forces──▶ F
        ──dual bound; checks and Farkas proof (solvers.assess)──▶ Solution

``solve_many`` returns one batch :class:`~eomopt.solvers.result.Solution` (array fields, batch
shape (N,)); ``solve(problem)`` is ``solve_many([problem])[0]``, a one-case Solution. For many problems the backend is called
once (the exact engine solves them all in one kernel call, :meth:`ExactBackend.solve_many
<eomopt.solvers.backends.exact_.ExactBackend.solve_many>`; other backends one program after
the other) and every answer goes through the one checker, :func:`eomopt.solvers.assess.assess`.
For ``l2`` on the exact engine the steps before the checker are array passes over all cases
(:mod:`eomopt.solvers.stacked`, the same numbers bit for bit). ``solve_many`` also takes the
problems as stacked arrays (``G``, ``torque``, ``lower``, ``upper``, ``active``, ``f0``).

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
from eomopt.errors import EomoptError, InputError
from eomopt.formulations import get_formulation
from eomopt.model.muscles import N_MUSCLES
from eomopt.solvers.assess import assess
from eomopt.solvers.certificates import dual_bound, farkas_certificate
from eomopt.solvers.enumeration import ENUMERATED, solve_by_enumeration
from eomopt.solvers.raw import RawResult
from eomopt.solvers.reductions import Chain, DropFixed, Scale
from eomopt.solvers.registry import DEFAULT_SOLVER, solver_for
from eomopt.solvers.result import DEFAULT_RTOL, ProblemArrays, Solution, support_of
from eomopt.solvers import stacked
from eomopt.solvers.settings import Settings

log = logging.getLogger(__name__)

#: Statuses the fallback solver is asked to settle (class docstring).
FALLBACK_STATUSES = ("error", "not_converged", "inaccurate")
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
        fallback: solver of the problems the first one leaves unsettled. The one fallback rule, for
            :meth:`solve` and :meth:`solve_many` alike: every problem whose checked status is
            ``error``, ``not_converged`` or ``inaccurate`` (:data:`FALLBACK_STATUSES`) is solved again
            by ``ForceSolver(formulation, fallback, rtol=rtol, fallback=None)``, all such problems of a
            call in one :meth:`solve_many`, and the fallback's checked Solution is returned, with its
            own ``solver``, ``solver_status`` ``fallback:<solver>:…`` and a message that gives the
            first solver's status and why. ``optimal``, ``infeasible`` (proven) and the closed forms'
            ``torque_not_met`` / ``bounds_violated`` are final. Default: the kind's solver
            (:data:`~eomopt.solvers.registry.DEFAULT_SOLVER`) when ``solver`` is not given and the
            default is ``exact``, else none.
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

    # --- solves -------------------------------------------------------------------------
    def solve(self, problem) -> Solution:
        """Solve one ForceProblem and return a checked Solution (never raises for solver failures):
        ``solve_many([problem])[0]``.

        Raises:
            FormulationError: the formulation cannot apply to this problem.
            InputError: magnitudes that double precision cannot hold, even scaled.
        """
        return self.solve_many([problem])[0]

    def solve_many(self, problems=None, *, G=None, torque=None, lower=None, upper=None, active=None,
                   f0=None) -> Solution:
        """The checked Solution of N ForceProblems, batch shape (N,), in order: the one way to solve many.

        Each problem takes the path of :meth:`solve`, with the backend called once for all of
        them (the exact engine solves them in one kernel call; other backends one by one), and
        every answer checked by :func:`eomopt.solvers.assess.assess`; then the fallback rule
        (class docstring). ``solve_many(problems)[i]`` equals ``solve(problems[i])`` field for field.

        The problems are given either as ForceProblems or as stacked arrays (keywords only,
        :func:`eomopt.solvers.stacked.problems_from_arrays`): ``G`` (N, 3, 6) N·m per unit
        force, ``torque`` (N, 3) N·m, and optionally ``lower``, ``upper`` (N), ``active`` and
        ``f0``, each (N, 6) or (6,) for every case::

            ForceSolver("l2", "exact").solve_many(G=G, torque=T, lower=lower)

        Raises:
            FormulationError: the formulation cannot apply to one of the problems.
            InputError: one of the problems has magnitudes that double precision cannot hold;
                problems and arrays both given, or neither; an array of the wrong shape, not
                finite or out of its range (the message names it, its expected shape and the case).
        """
        given = dict(G=G, torque=torque, lower=lower, upper=upper, active=active, f0=f0)
        named = [k for k, v in given.items() if v is not None]
        if problems is not None and named:
            raise InputError(f"solve_many: give ForceProblems or stacked arrays, not both (got problems and "
                             f"{', '.join(named)})")
        if problems is None:
            if G is None or torque is None:
                raise InputError("solve_many: give ForceProblems, or the stacked arrays G (N, 3, 6) and "
                                 f"torque (N, 3){' (got ' + ', '.join(named) + ')' if named else ''}")
            problems, arrays = stacked.problems_from_arrays(**given)
        else:
            problems = list(problems)
            arrays = ProblemArrays.of(problems)  # the one stacking of the problems' arrays
        return self._solve_with_fallback(problems, arrays)

    def _solve_with_fallback(self, problems, arrays: ProblemArrays) -> Solution:
        sols = self._solve_many(problems, arrays)
        if self.fallback is None or not len(sols):
            return sols
        redo = np.flatnonzero(np.isin(sols.status.astype(str), FALLBACK_STATUSES))
        if not redo.size:
            return sols
        if self._fallback_solver is None:
            self._fallback_solver = ForceSolver(self.formulation, self.fallback, rtol=self.rtol, fallback=None)
        fb = self._fallback_solver._solve_with_fallback([problems[i] for i in redo.tolist()], arrays.take(redo))
        first = sols[redo]
        fb = replace(fb, solver_status=[f"fallback:{s}:{st}" for s, st in zip(fb.solver.tolist(),
                                                                            fb.solver_status.tolist())],
                     message=[f"{self.spec.name}: {st} ({m[:120]}); {s}: {fm}"[:300] for st, m, s, fm in zip(
                         first.status.tolist(), first.message.tolist(), fb.solver.tolist(), fb.message.tolist())])
        return sols.updated(redo, fb)

    def _solve_many(self, problems, arrays: ProblemArrays) -> Solution:
        form = self.formulation
        for problem in problems:
            form.check(problem)
        if self._boxes is not None:  # per case by nature: each problem's subsets in one l2 solve_many
            sols = Solution.stack([solve_by_enumeration(form, p, self._boxes, self.rtol, self._common())
                                   for p in problems])
        else:
            sols = self._solve_programs(problems, arrays)
        if form.polish is not None and len(sols):
            done = np.flatnonzero(sols.ok)
            if done.size:
                sols = sols.updated(done, Solution.stack([self._polished(problems[i], sols[i])
                                                          for i in done.tolist()]))
        return sols

    def _solve_programs(self, problems, arrays: ProblemArrays) -> Solution:
        """Program, reductions, one backend call for all, inverse, checks (the module docstring's pipeline).

        ``l2`` on the exact engine takes the same pipeline as array passes over all cases
        (:mod:`eomopt.solvers.stacked`: the same numbers, bit for bit); the cases outside its
        closed forms take the per-case pipeline."""
        form, n = self.formulation, len(problems)
        if n and stacked.applies(self):  # l2 on the exact engine (checked per call: backends can be swapped)
            fast = stacked.solve_l2(self.backend, arrays.G, arrays.torque, arrays.lower, arrays.upper)
            forces, gaps = fast["forces"], fast["gap"]
            claims, messages, raw_status = fast["claim"], fast["message"], fast["raw_status"]
            times, builds = fast["time_s"], np.zeros(n)
            shortcut, off = np.zeros(n, dtype=bool), np.zeros(n)
            slow = np.flatnonzero(fast["slow"]).tolist()
            if slow:
                part = self._raw_figures([problems[i] for i in slow])
                forces[slow], gaps[slow], shortcut[slow] = part[0], part[1], part[3]
                times[slow], builds[slow] = part[7], part[8]
                for texts, values in zip((claims, messages, raw_status), part[4:7]):
                    texts[slow] = values
        else:
            forces, gaps, off, shortcut, claims, messages, raw_status, times, builds = self._raw_figures(problems)
        return assess(problems, forces, formulation=form, rtol=self.rtol, claims=claims, messages=messages,
                      solver=self.spec.name, solver_version=self.spec.version, solver_status=raw_status,
                      build_time_s=builds, solve_time_s=times, gaps=gaps, shortcut=shortcut, integrality_off=off,
                      prove=lambda i: self._infeasibility_proof(problems[i]), arrays=arrays)

    def _raw_figures(self, problems):
        """The per-case pipeline up to the checks: forces (N, 6), gaps, integrality offsets, shortcut (N,),
        and the claims, messages, solver statuses, solve and build times of the N answers."""
        form, n = self.formulation, len(problems)
        programs, reduced, inverses = [], [], []
        raws: list[RawResult | None] = [None] * n
        shortcut = np.zeros(n, dtype=bool)
        for i, problem in enumerate(problems):
            program = form.program(problem)
            red, inverse = self.reductions.apply(program)
            programs.append(program)
            reduced.append(red)
            inverses.append(inverse)
            raws[i] = self._homogeneous(red)
            shortcut[i] = raws[i] is not None
        pending = [i for i in range(n) if raws[i] is None]
        for i, raw in zip(pending, self._call_backend([reduced[i] for i in pending])):
            raws[i] = raw
        raws = [raw.sanitized(red.n) for raw, red in zip(raws, reduced)]
        mixed = form.kind in ("miqp", "milp")
        forces, gaps, off = np.full((n, N_MUSCLES), np.nan), np.full(n, np.nan), np.zeros(n)
        for i, raw in enumerate(raws):
            if raw.x is None:
                continue
            full = self.reductions.invert(raw, inverses[i])
            forces[i] = form.forces(problems[i], full.x)
            if mixed:
                z = full.x[programs[i].integrality]
                off[i] = float(np.max(np.abs(z - np.round(z)))) if z.size else 0.0
            if not mixed or shortcut[i]:
                gaps[i] = dual_bound(reduced[i], raw.x, raw.duals).gap
        return (forces, gaps, off, shortcut, [raw.status for raw in raws], [raw.message for raw in raws],
                [raw.raw_status for raw in raws], [raw.time_s for raw in raws], [raw.build_time_s for raw in raws])

    def _call_backend(self, programs) -> list[RawResult]:
        """The backend's RawResult of each reduced program: its batch method once, program by program if it raises."""
        out: list[RawResult | None] = [None] * len(programs)
        todo = []
        for i, red in enumerate(programs):
            why = self.backend.refuses(red)
            if why is not None:
                out[i] = RawResult(None, "error", "refused", message=f"{self.spec.name} cannot solve {why}")
            else:
                todo.append(i)
        if len(todo) > 1:
            try:
                for i, raw in zip(todo, self.backend.solve_many([programs[i] for i in todo], self.settings)):
                    out[i] = raw
                return out
            except EomoptError:
                raise
            except Exception as exc:  # one program's crash must not take the others: program by program
                log.info("%s: the batch call raised %s; solving program by program", self.spec.name, exc)
        for i in todo:
            out[i] = self._call_one(programs[i])
        return out

    def _call_one(self, reduced) -> RawResult:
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
