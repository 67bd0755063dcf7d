"""The one checker: raw answers of one or many ForceProblems in, checked Solution records out.

Every solve of :class:`~eomopt.solvers.engine.ForceSolver` (one problem or many, any backend,
the exact engine's batch included) ends here, so a status means the same whichever path
produced it. The backend's claim is never taken alone (:data:`~eomopt.solvers.result.STATUSES`):

* a case with forces has its torque residual and bound violation recomputed, for all cases
  in one array pass (:func:`~eomopt.solvers.result.feasibility_many`); forces that miss T
  are ``torque_not_met`` (closed forms) or ``inaccurate``, unless a Farkas certificate proves
  that no admissible forces reach T (``infeasible``); bounds broken beyond rtol are
  ``bounds_violated`` (closed forms) or ``inaccurate``;
* mixed-integer answers must be integral (:data:`INTEGRALITY_TOL`) and are optimal by the
  solver's word (``certified = False``); the others are ``optimal`` only with an optimality
  gap <= rtol, which certifies them (``certified = True``);
* a case without forces is ``infeasible`` only with a Farkas certificate, else ``error``
  (the backend failed) or ``not_converged`` (it stopped, or claimed an infeasibility that
  could not be proven).

The caller supplies the figures it owns: the forces, the optimality gap of each answer
(eomopt's dual bound of the program, :func:`eomopt.solvers.certificates.dual_bound`), the
integrality offsets, and ``prove``, which returns a Farkas certificate of a case or None.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from eomopt.model.muscles import N_MUSCLES
from eomopt.solvers.result import Solution, failed_solution, feasibility_many, support_of

#: Largest |z − round(z)| accepted for an integer variable.
INTEGRALITY_TOL = 1e-6


def _infeasible_message(cert, why: str) -> str:
    return f"no admissible forces reach T: Farkas certificate, |G F - T| >= {cert.gap_Nm:.3e} N·m ({why})"


def assess(problems: Sequence, forces, *, formulation, rtol: float, claims: Sequence[str], common: Sequence[dict],
           solver_name: str, messages: Sequence[str] | None = None, gaps=None, shortcut=None, integrality_off=None,
           prove: Callable | None = None) -> list[Solution]:
    """One checked Solution per problem (module docstring).

    Args:
        problems: N ForceProblems.
        forces: (N, 6) forces F (N); rows without an answer are ignored (NaN).
        formulation: the Formulation object (its kind, ``exact_torque`` and ``objective``).
        rtol: the relative tolerance of every check.
        claims: (N,) the backend's sanitized claims (:data:`eomopt.solvers.raw.CLAIMS`); a case has
            forces to check exactly when its claim is ``optimal``.
        common: (N,) the Solution fields naming the formulation and the solver, and the times and
            ``solver_status`` of each case.
        solver_name: the solver named in messages (mixed-integer optimality is its word).
        messages: (N,) the backend's messages (why a claim is not ``optimal``).
        gaps: (N,) optimality gaps of the answers (dimensionless; NaN where none was computed).
        shortcut: (N,) bool, the answer is x = 0 of a homogeneous program (its gap applies to
            mixed-integer programs too).
        integrality_off: (N,) largest |z − round(z)| of the integer variables (mixed-integer only).
        prove: ``prove(i)`` is a Farkas certificate that case i has no admissible forces, or None.
    """
    n = len(problems)
    claims = list(claims)
    messages = list(messages) if messages is not None else [""] * n
    has = np.array([c == "optimal" for c in claims], dtype=bool)
    F = np.asarray(forces, dtype=float).reshape(n, N_MUSCLES)
    feas = feasibility_many(problems, np.where(has[:, None], F, 0.0))
    gaps = np.full(n, np.nan) if gaps is None else np.asarray(gaps, dtype=float)
    shortcut = np.zeros(n, dtype=bool) if shortcut is None else np.asarray(shortcut, dtype=bool)
    off = np.zeros(n) if integrality_off is None else np.asarray(integrality_off, dtype=float)
    mixed = formulation.kind in ("miqp", "milp")
    closed = formulation.kind == "closed-form"
    torque_bad = has & bool(formulation.exact_torque) & ~(feas.residual_rel <= rtol)
    bounds_bad = has & ~torque_bad & ~(feas.violation_rel <= rtol)
    out = []
    for i, problem in enumerate(problems):
        if not has[i]:
            out.append(_failed(problem, claims[i], messages[i], common[i], prove, i))
            continue
        status, why = "optimal", ""
        if torque_bad[i]:
            status = "torque_not_met" if closed else "inaccurate"
            why = f"|G F - T| / |T| = {feas.residual_rel[i]:.2e} > {rtol:.0e}"
            cert = None if closed or prove is None else prove(i)
            if cert is not None:
                out.append(failed_solution(problem, status="infeasible", certificate=cert, message=_infeasible_message(
                    cert, f"the solver's forces missed T: {why}"), **common[i]))
                continue
        elif bounds_bad[i]:
            status = "bounds_violated" if closed else "inaccurate"
            why = f"bound violation {feas.violation_N[i]:.3e} N > {rtol:.0e} x force scale"
        if mixed and status == "optimal" and off[i] > INTEGRALITY_TOL:
            status, why = "inaccurate", f"integer variables off by {off[i]:.1e} > {INTEGRALITY_TOL:.0e}"
        gap, certified = float("nan"), False
        if not mixed or shortcut[i]:
            gap = float(gaps[i])
            good = gap <= rtol
            certified = bool(good and status in ("optimal", "bounds_violated"))
            if status == "optimal" and not good:
                status = "inaccurate"
                why = (f"objective not optimal: it exceeds eomopt's dual bound by a relative gap of {gap:.2e} "
                       f"> {rtol:.0e}")
        elif status == "optimal":
            why = f"feasible and integral; optimality by {solver_name}'s word (mixed-integer, not certified)"
        f = F[i].copy()
        objective = float(formulation.objective(problem, f))
        if not np.isfinite(objective):
            why = "; ".join(filter(None, [why, "the objective's value is beyond double precision (the forces "
                                               "and checks are not)"]))
        out.append(Solution(
            status=status, forces=f, torque_target=problem.torque, torque_achieved=feas.achieved[i].copy(),
            residual_Nm=float(feas.residual_Nm[i]), residual_rel=float(feas.residual_rel[i]),
            bound_violation_N=float(feas.violation_N[i]), objective=objective, support=support_of(f),
            certified=certified, optimality_gap=gap, message=why, **common[i],
        ))
    return out


def _failed(problem, claim: str, message: str, common: dict, prove, i) -> Solution:
    """A case without forces: infeasible with a Farkas certificate, else error or not_converged."""
    cert = None if prove is None else prove(i)
    if cert is not None:
        return failed_solution(problem, status="infeasible", certificate=cert, message=_infeasible_message(
            cert, f"solver: {claim}{': ' + message if message else ''}"), **common)
    status = "error" if claim == "error" else "not_converged"
    if claim == "infeasible":  # the claim stays unproven: say so, whatever the solver's own words
        message = "the solver said infeasible, but no Farkas certificate was found" + (f" ({message})" if message else "")
    else:
        message = message or f"solver returned {common.get('solver_status') or claim}"
    return failed_solution(problem, status=status, message=message, **common)


__all__ = ["INTEGRALITY_TOL", "assess"]
