"""The one checker: raw answers of N ForceProblems in, one checked batch :class:`~eomopt.solvers.result.Solution` out.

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

The statuses, figures and supports of all cases are array operations (the objectives too, for the
formulations that give :meth:`~eomopt.formulations.base.Formulation.objectives` as one); per case are
only the messages of the cases that fail a check and the Farkas proofs of the cases without an
answer or whose forces miss T.

The caller supplies the figures it owns: the forces, the optimality gap of each answer
(eomopt's dual bound of the program, :func:`eomopt.solvers.certificates.dual_bound`), the
integrality offsets, and ``prove``, which returns a Farkas certificate of a case or None.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from eomopt.model.muscles import N_MUSCLES
from eomopt.solvers.result import ProblemArrays, Solution, feasibility_many, support_mask

#: Largest |z − round(z)| accepted for an integer variable.
INTEGRALITY_TOL = 1e-6
#: Longest message of a case without forces.
_MESSAGE_CHARS = 300


def _infeasible_message(cert, why: str) -> str:
    return f"no admissible forces reach T: Farkas certificate, |G F - T| >= {cert.gap_Nm:.3e} N·m ({why})"


def _texts(values, n) -> np.ndarray:
    """(n,) object array of str from a sequence (or one str for every case)."""
    out = np.empty(n, dtype=object)
    out[:] = values
    return out


def assess(problems: Sequence, forces, *, formulation, rtol: float, claims: Sequence[str], solver: str,
           solver_version: str = "", solver_status=None, build_time_s=0.0, solve_time_s=0.0,
           messages: Sequence[str] | None = None, gaps=None, shortcut=None, integrality_off=None,
           prove: Callable | None = None, arrays: ProblemArrays | None = None) -> Solution:
    """The checked Solution of N problems, batch shape (N,) (module docstring).

    Args:
        problems: N ForceProblems.
        forces: (N, 6) forces F (N); rows without an answer are ignored (NaN).
        formulation: the Formulation object (its name, kind, ``exact_torque`` and ``objective``).
        rtol: the relative tolerance of every check.
        claims: (N,) the backend's sanitized claims (:data:`eomopt.solvers.raw.CLAIMS`); a case has
            forces to check exactly when its claim is ``optimal``.
        solver, solver_version: the solver's name (also named in messages: mixed-integer optimality
            is its word) and version.
        solver_status, build_time_s, solve_time_s: (N,) or one for all, the Solution fields of each case.
        messages: (N,) the backend's messages (why a claim is not ``optimal``).
        gaps: (N,) optimality gaps of the answers (dimensionless; NaN where none was computed).
        shortcut: (N,) bool, the answer is x = 0 of a homogeneous program (its gap applies to
            mixed-integer programs too).
        integrality_off: (N,) largest |z − round(z)| of the integer variables (mixed-integer only).
        prove: ``prove(i)`` is a Farkas certificate that case i has no admissible forces, or None.
        arrays: the problems' stacked arrays, when the caller has them (else stacked here, once).
    """
    n = len(problems)
    arrays = ProblemArrays.of(problems) if arrays is None else arrays
    claims = _texts(list(claims), n)
    messages = _texts("" if messages is None else list(messages), n)
    solver_status = _texts("" if solver_status is None else list(solver_status), n)
    has = claims == "optimal"
    F = np.asarray(forces, dtype=float).reshape(n, N_MUSCLES)
    feas = feasibility_many(arrays, np.where(has[:, None], F, 0.0))
    gaps = np.full(n, np.nan) if gaps is None else np.asarray(gaps, dtype=float)
    shortcut = np.zeros(n, dtype=bool) if shortcut is None else np.asarray(shortcut, dtype=bool)
    off = np.zeros(n) if integrality_off is None else np.asarray(integrality_off, dtype=float)
    mixed = formulation.kind in ("miqp", "milp")
    closed = formulation.kind == "closed-form"

    status, why = _texts("optimal", n), _texts("", n)
    torque_bad = has & bool(formulation.exact_torque) & ~(feas.residual_rel <= rtol)
    bounds_bad = has & ~torque_bad & ~(feas.violation_rel <= rtol)
    status[torque_bad] = "torque_not_met" if closed else "inaccurate"
    why[torque_bad] = [f"|G F - T| / |T| = {r:.2e} > {rtol:.0e}" for r in feas.residual_rel[torque_bad].tolist()]
    status[bounds_bad] = "bounds_violated" if closed else "inaccurate"
    why[bounds_bad] = [f"bound violation {v:.3e} N > {rtol:.0e} x force scale"
                       for v in feas.violation_N[bounds_bad].tolist()]
    if mixed:
        unintegral = has & (status == "optimal") & (off > INTEGRALITY_TOL)
        status[unintegral] = "inaccurate"
        why[unintegral] = [f"integer variables off by {o:.1e} > {INTEGRALITY_TOL:.0e}" for o in off[unintegral].tolist()]
    gapped = has & (shortcut | (not mixed))
    gap = np.where(gapped, gaps, np.nan)
    good = gap <= rtol
    certified = gapped & good & ((status == "optimal") | (status == "bounds_violated"))
    not_optimal = gapped & (status == "optimal") & ~good
    status[not_optimal] = "inaccurate"
    why[not_optimal] = [f"objective not optimal: it exceeds eomopt's dual bound by a relative gap of {g:.2e} > "
                        f"{rtol:.0e}" for g in gap[not_optimal].tolist()]
    if mixed:
        why[has & ~gapped & (status == "optimal")] = (f"feasible and integral; optimality by {solver}'s word "
                                                      "(mixed-integer, not certified)")
    objective = np.full(n, np.nan)
    answered = np.flatnonzero(has)
    if answered.size:  # the formulation's objective of each answer (an array pass where it has one)
        objective[answered] = formulation.objectives([problems[i] for i in answered.tolist()], F[answered])
    huge = has & ~np.isfinite(objective)
    why[huge] = ["; ".join(filter(None, [w, "the objective's value is beyond double precision (the forces and "
                                            "checks are not)"])) for w in why[huge].tolist()]

    nan = np.nan
    out = dict(forces=np.where(has[:, None], F, nan), torque_achieved=np.where(has[:, None], feas.achieved, nan),
               residual_Nm=np.where(has, feas.residual_Nm, nan), residual_rel=np.where(has, feas.residual_rel, nan),
               bound_violation_N=np.where(has, feas.violation_N, nan), objective=objective, gap=gap,
               certified=certified, certificate=np.full((n, 3), nan), certificate_gap_Nm=np.full(n, nan))
    # per case: the Farkas proofs of the cases without forces and of the forces that miss T
    for i in np.flatnonzero(~has | (torque_bad & (prove is not None) & (not closed))).tolist():
        cert = None if prove is None else prove(i)
        if cert is not None:
            origin = (f"the solver's forces missed T: {why[i]}" if has[i] else
                      f"solver: {claims[i]}{': ' + messages[i] if messages[i] else ''}")
            status[i], why[i] = "infeasible", _infeasible_message(cert, origin)[:_MESSAGE_CHARS]
            for name in ("forces", "torque_achieved", "residual_Nm", "residual_rel", "bound_violation_N", "objective",
                         "gap"):
                out[name][i] = nan
            out["certified"][i] = False
            out["certificate"][i], out["certificate_gap_Nm"][i] = cert.y, cert.gap_Nm
        elif not has[i]:
            status[i] = "error" if claims[i] == "error" else "not_converged"
            if claims[i] == "infeasible":  # the claim stays unproven: say so, whatever the solver's own words
                message = "the solver said infeasible, but no Farkas certificate was found" + (
                    f" ({messages[i]})" if messages[i] else "")
            else:
                message = messages[i] or f"solver returned {solver_status[i] or claims[i]}"
            why[i] = message[:_MESSAGE_CHARS]
    gap = out.pop("gap")
    return Solution(formulation=formulation.name, solver=solver, solver_version=solver_version, status=status,
                    torque_target=arrays.torque, support=support_mask(out["forces"]), optimality_gap=gap,
                    build_time_s=build_time_s, solve_time_s=solve_time_s, solver_status=solver_status, message=why,
                    **out)


__all__ = ["INTEGRALITY_TOL", "assess"]
