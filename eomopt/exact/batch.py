r"""Public API of the exact engine: :func:`solve_batch` and :func:`solve_one`.

>>> import numpy as np, eomopt
>>> from eomopt.exact import solve_batch
>>> model = eomopt.load_problem("kim2020")
>>> G = np.stack([eomopt.moment_matrix(model, (yaw, 0, 0)) for yaw in (-20, 0, 20)])
>>> T = np.tile([0.0, 0.0, 1.5e-5], (3, 1))                     # N·m, adduction
>>> res = solve_batch(G, T, formulation="l2")
>>> res.status.tolist(), bool(res.certified.all())               # doctest: +SKIP
(['optimal', 'optimal', 'optimal'], True)

Every case is one of eomopt's formulations on the data of a
:class:`~eomopt.formulations.problem.ForceProblem`: forces F (6,) in N with G F = T (N·m),
lower <= F <= upper, F_i = 0 for inactive muscles, minimising

* ``l2``: ‖F‖² (N²);  ``activation``: Σ (F_i / F0_i)²;  ``elastic``: ‖F‖² + ρ Σ F_i (N²);
* ``l1``: Σ w_i F_i (N), an LP;
* ``nnls``: ‖G F − T‖² ((N·m)²) without the torque equality, with eomopt's tie-break.

Each case is solved exactly by :mod:`~eomopt.exact.qp`, :mod:`~eomopt.exact.lp` or
:mod:`~eomopt.exact.lsq` and certified in the same pass (:mod:`~eomopt.exact.certify`).
Statuses are eomopt's: ``optimal`` (the KKT figures are within their tolerances, or the
fallback solver's answer passed eomopt's residual and bound checks, see ``fallback``),
``infeasible`` (only with a Farkas certificate verified here, in ``farkas``),
``not_converged`` (neither the engine nor the fallback produced a checked answer; never a
claim of infeasibility) and ``error`` (numbers outside the float range, or a fallback
crash).

A case the engine cannot certify is handed, one by one, to
``ForceSolver(formulation, fallback, weights=…, rho=…)`` on a ``ForceProblem`` (default
Clarabel through cvxpy) and flagged in ``fallback``; ``fallback=None`` disables that.
In the fuzz campaign of ``tests/test_exact_batch.py`` (1,500 hard cases per
formulation: strengths ×e^N(0, 0.5), torques at 10^±150, Hill bounds, subsets, zero
columns, zero torques) no case needs it.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from eomopt.errors import InputError
from eomopt.exact.certify import support_function
from eomopt.exact.drivers import (
    ERROR,
    INFEASIBLE,
    NOT_CONVERGED,
    ONE_ERRORS,
    ONE_IN,
    ONE_OUT,
    OPTIMAL,
    STATUS_NAMES,
    solve_cases,
    solve_one_packed,
)
from eomopt.exact.jit import runner
from eomopt.exact.parallel import call, run_chunks
from eomopt.exact.scaling import FORMULATION_CODES, NNLS_TIE_BREAK
from eomopt.exact.validate import DEFAULT_RHO_N, out_of_range, thread_count, validated

log = logging.getLogger(__name__)

#: Names of the ``method`` codes.
METHOD_NAMES = ("newton", "enumeration", "farkas", "none")
#: Formulation names the engine solves.
FORMULATIONS = tuple(FORMULATION_CODES)

_STATUS = np.array(STATUS_NAMES, dtype=object)


@dataclass(frozen=True)
class BatchResult:
    """The answers of :func:`solve_batch`, one row per case (arrays, SI units).

    Attributes:
        formulation: formulation name.
        forces: F (N, 6) in N (NaN for infeasible / failed cases).
        status: (N,) str, one of ``optimal``, ``infeasible``, ``not_converged``, ``error``.
        certified: (N,) bool: the answer carries a KKT certificate (optimal: the engine's, or
            the fallback's duality-gap certificate) or a verified Farkas certificate (infeasible).
        objective: (N,) the formulation's objective at F (N², N, dimensionless or (N·m)²;
            +inf when it overflows the float range although F does not).
        multipliers: λ (N, 3) of G F = T, in objective units per N·m (NaN for nnls).
        primal_residual_rel, bound_violation, dual_infeasibility, complementarity, gap:
            (N,) the certificate's figures (dimensionless, :mod:`eomopt.exact.certify`).
        farkas: (N, 3) unit y with y·T > h(y) for infeasible cases, else NaN.
        farkas_gap: (N,) N·m, (y·T − h(y)): a proven lower bound on ‖G F − T‖ over the
            force box for infeasible cases, else NaN.
        residual: (N, 3) G F − T in N·m.
        fallback: (N,) bool, the answer comes from the fallback solver.
        steps: (N,) int, Newton steps (QP), bases tried (LP) or outer iterations (nnls).
        method: (N,) int, index into :data:`METHOD_NAMES`.
        messages: {case index: why} for the cases that fell back or failed.
        fallback_solver: the fallback solver's name (None: disabled).
        elapsed_s: wall time of the call (s).
    """

    formulation: str
    forces: np.ndarray
    status: np.ndarray
    certified: np.ndarray
    objective: np.ndarray
    multipliers: np.ndarray
    primal_residual_rel: np.ndarray
    bound_violation: np.ndarray
    dual_infeasibility: np.ndarray
    complementarity: np.ndarray
    gap: np.ndarray
    farkas: np.ndarray
    farkas_gap: np.ndarray
    residual: np.ndarray
    fallback: np.ndarray
    steps: np.ndarray
    method: np.ndarray
    messages: dict = field(default_factory=dict)
    fallback_solver: str | None = None
    elapsed_s: float = 0.0

    def __post_init__(self):
        n = len(self.status)
        shapes = {"forces": (n, 6), "certified": (n,), "objective": (n,), "multipliers": (n, 3),
                  "farkas": (n, 3), "farkas_gap": (n,), "residual": (n, 3), "fallback": (n,)}
        for name, shape in shapes.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"BatchResult.{name} has shape {getattr(self, name).shape}, expected {shape}")

    def __len__(self) -> int:
        return len(self.status)

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool, status ``optimal``."""
        return self.status == "optimal"


def _code(formulation) -> int:
    key = str(formulation).strip().lower()
    if key not in FORMULATION_CODES:
        raise InputError(f"the exact engine solves formulations {', '.join(FORMULATIONS)}; got {formulation!r}")
    return FORMULATION_CODES[key]


# --- the solve --------------------------------------------------------------------------
def _outputs(n):
    return dict(forces=np.empty((n, 6)), objective=np.empty(n), multipliers=np.empty((n, 3)),
                status=np.empty(n, dtype=np.int8), certified=np.empty(n, dtype=bool), figures=np.empty((n, 5)),
                farkas=np.empty((n, 3)), farkas_gap=np.empty(n), residual=np.empty((n, 3)),
                steps=np.zeros(n, dtype=np.int16), method=np.empty(n, dtype=np.int8))


def _run(code, arrays, out, threads, tie_break):
    n = arrays[0].shape[0]
    args = (code, float(tie_break), *arrays, out["forces"], out["objective"], out["multipliers"], out["status"],
            out["certified"], out["figures"], out["farkas"], out["farkas_gap"], out["residual"], out["steps"],
            out["method"])
    run_chunks(solve_cases, n, args, threads)


def solve_batch(G, torque, *, formulation="l2", lower=None, upper=None, active=None, f0=None, weights=None,
                rho=None, tie_break=NNLS_TIE_BREAK, fallback: str | None = "clarabel",
                threads: int | None = None) -> BatchResult:
    """Solve N force-distribution problems exactly, each with its certificate.

    Args:
        G: moment matrices (N·m per unit force), (N, 3, 6), columns LR, MR, SR, IR, SO, IO.
        torque: target torques T (N·m), (N, 3) or (3,) for all cases.
        formulation: ``l2``, ``activation``, ``elastic``, ``l1`` or ``nnls``.
        lower, upper: force bounds (N), (N, 6) or (6,); default 0 and +inf (F >= 0).
        active: muscles allowed to pull, bool (N, 6) or (6,); default all.
        f0: maximal isometric forces (units of F) for ``activation``, (N, 6) or (6,).
        weights: l1 weights (dimensionless, > 0), (N, 6) or (6,).
        rho: elastic-net weight ρ (N), scalar or (N,); default 1e-3 N.
        tie_break: nnls tie-break t (eomopt's ``nnls``: 1e-9, see :mod:`eomopt.exact.scaling`).
        fallback: solver name for ``ForceSolver`` on the cases the engine cannot certify
            (default ``clarabel``), or None.
        threads: threads for large batches, an integer >= 1 (default: all available CPUs).

    Returns:
        A :class:`BatchResult`.

    Raises:
        InputError: wrong shapes, non-finite input, lower < 0, upper < lower, a case with
            no active muscle, non-positive f0 or weights, negative ρ, unknown formulation,
            a complex, boolean or string array (real floats and integers only), threads < 1.
        A case whose magnitudes leave double precision (a subnormal torque, say) gets
        status ``error`` with the reason in ``messages``, as on the command line.
    """
    start = time.perf_counter()
    code = _code(formulation)
    name = str(formulation).strip().lower()
    arrays = validated(G, torque, lower, upper, active, f0, weights, rho)
    threads = thread_count(threads)
    n = arrays[0].shape[0]
    out = _outputs(n)
    if n:
        _run(code, arrays, out, threads, tie_break)
    outside = out_of_range(arrays[0], arrays[1], arrays[2])  # the command line's magnitude rule
    for c in outside:
        out["status"][c], out["certified"][c] = ERROR, False
        for key in ("forces", "objective", "multipliers", "residual"):
            out[key][c] = np.nan
    status = _STATUS[out["status"]] if n else np.empty(0, dtype=object)
    fallback_mask = np.zeros(n, dtype=bool)
    messages: dict[int, str] = {}
    todo = np.flatnonzero(out["status"] == NOT_CONVERGED)
    for c in np.flatnonzero(out["status"] == ERROR):
        messages[int(c)] = outside.get(int(c), "forces or objective weights outside the float range after scaling")
    if len(todo):
        if fallback:
            _fallback(name, fallback, todo, arrays, out, status, fallback_mask, messages, tie_break)
        else:
            for c in todo:
                messages[int(c)] = "the exact engine could not certify this case and no fallback solver was given"
    fig = out["figures"]
    return BatchResult(
        formulation=name, forces=out["forces"], status=status, certified=out["certified"],
        objective=out["objective"], multipliers=out["multipliers"], primal_residual_rel=fig[:, 0],
        bound_violation=fig[:, 1], dual_infeasibility=fig[:, 2], complementarity=fig[:, 3], gap=fig[:, 4],
        farkas=out["farkas"], farkas_gap=out["farkas_gap"], residual=out["residual"], fallback=fallback_mask,
        steps=out["steps"], method=out["method"], messages=messages, fallback_solver=fallback,
        elapsed_s=time.perf_counter() - start,
    )


def _fallback(name, solver, todo, arrays, out, status, fallback_mask, messages, tie_break):
    """Solve the uncertified cases one by one with ForceSolver(name, solver) (imported lazily).

    Its answer is kept when it passed eomopt's checks (``certified`` then says whether its
    duality gap certified it); its ``infeasible`` only when its Farkas certificate passes
    this module's own check (:func:`eomopt.exact.certify.support_function`), else the case
    is ``not_converged``.
    """
    from eomopt.formulations.problem import ForceProblem
    from eomopt.solvers.engine import ForceSolver

    G, T, lower, upper, active, f0, weights, rho = arrays
    if name == "nnls" and tie_break != NNLS_TIE_BREAK:
        log.warning("fallback nnls uses eomopt's own tie-break %g, not %g", NNLS_TIE_BREAK, tie_break)
    solvers: dict = {}
    for c in todo:
        c = int(c)
        params = {"l1": {"weights": tuple(weights[c])}, "elastic": {"rho": float(rho[c])}}.get(name, {})
        key = tuple(sorted(params.items()))
        try:
            if key not in solvers:
                solvers[key] = ForceSolver(name, solver, **{k: (np.array(v) if k == "weights" else v)
                                                            for k, v in params.items()})
            problem = ForceProblem(G=G[c], torque=T[c], lower=lower[c], upper=upper[c], active=active[c], f0=f0[c])
            sol = solvers[key].solve(problem)
        except Exception as exc:  # the fallback is best effort: a crash is a row, never an abort
            status[c] = "error"
            messages[c] = f"exact engine uncertified; fallback {solver} raised {type(exc).__name__}: {exc}"[:300]
            continue
        fallback_mask[c] = True
        out["multipliers"][c] = np.nan
        out["farkas"][c] = np.nan
        out["farkas_gap"][c] = np.nan
        out["figures"][c] = np.nan
        if sol.ok:
            status[c] = "optimal"
            F = sol.forces
            out["certified"][c] = bool(sol.certified)
            out["forces"][c] = F
            out["objective"][c] = sol.objective
            out["residual"][c] = G[c] @ F - T[c]
            denom = max(float(np.linalg.norm(T[c])), float(np.sum(np.linalg.norm(G[c], axis=0) * np.abs(F))))
            out["figures"][c, 0] = np.linalg.norm(out["residual"][c]) / denom if denom > 0 else 0.0
            out["figures"][c, 1] = sol.bound_violation_N / max(float(np.max(np.abs(F))), 1e-300)
            messages[c] = (f"exact engine uncertified; {solver} answer passed eomopt's checks"
                           + ("" if sol.certified else " (not certified)"))
            continue
        y = sol.certificate
        lo, up = np.where(active[c], lower[c], 0.0), np.where(active[c], upper[c], 0.0)
        if (sol.status == "infeasible" and y is not None and np.all(np.isfinite(y))
                and float(y @ T[c]) > support_function(G[c], y, lo, up, active[c])):
            status[c] = "infeasible"
            out["certified"][c] = True
            out["forces"][c] = np.nan
            out["objective"][c] = np.nan
            out["residual"][c] = np.nan
            out["farkas"][c] = y / np.linalg.norm(y)
            out["farkas_gap"][c] = (float(y @ T[c]) - support_function(G[c], y, lo, up, active[c])) / np.linalg.norm(y)
            messages[c] = f"exact engine uncertified; {solver}'s Farkas certificate checked here"
            continue
        out["certified"][c] = False
        status[c] = "error" if sol.status == "error" else "not_converged"
        messages[c] = (f"exact engine uncertified; {solver} returned {sol.status}"
                       + (" (its certificate did not pass the check here)" if sol.status == "infeasible" else "")
                       + (f": {sol.message}" if sol.message else ""))[:300]
    log.info("exact engine: %d case(s) handed to %s", len(todo), solver)


# --- one case ---------------------------------------------------------------------------
@dataclass(frozen=True)
class CaseResult:
    """One case of :func:`solve_one` (the fields of :class:`BatchResult` for a single case)."""

    formulation: str
    forces: np.ndarray
    status: str
    certified: bool
    objective: float
    multipliers: np.ndarray
    figures: np.ndarray
    farkas: np.ndarray
    farkas_gap: float
    residual: np.ndarray
    fallback: bool = False
    message: str = ""

    def __post_init__(self):
        if self.status not in STATUS_NAMES:
            raise ValueError(f"unknown status {self.status!r}")


_ONE_DEFAULTS = np.concatenate([np.zeros(6), np.full(6, np.inf), np.ones(6), np.ones(6), np.ones(6)])


def solve_one(G, torque, *, formulation="l2", lower=None, upper=None, active=None, f0=None, weights=None,
              rho=None, tie_break=NNLS_TIE_BREAK, fallback: str | None = "clarabel") -> CaseResult:
    """One problem: G (3, 6) N·m per unit F, torque (3,) N·m, bounds / masks / weights (6,).

    The arguments and the answer are those of :func:`solve_batch` for a single case, for the
    single-problem adapter of ``ForceSolver(formulation, "exact")``. The case is packed into
    one array and solved by one compiled call (a few µs); a case the engine cannot certify
    goes through :func:`solve_batch` and its fallback.

    Raises:
        InputError: as :func:`solve_batch`.
    """
    code = _code(formulation)
    inp = np.empty(ONE_IN)
    try:
        inp[0:18] = np.asarray(G, dtype=float).reshape(18) if np.shape(G) == (3, 6) else _bad_shape("G", G, "(3, 6)")
        inp[18:21] = torque if np.shape(torque) == (3,) else _bad_shape("torque", torque, "(3,)")
        inp[21:51] = _ONE_DEFAULTS
        for name, value, at in (("lower", lower, 21), ("upper", upper, 27), ("active", active, 33), ("f0", f0, 39),
                                ("weights", weights, 45)):
            if value is not None:
                if np.shape(value) != (6,):
                    _bad_shape(name, value, "(6,)")
                inp[at:at + 6] = value
        inp[51] = DEFAULT_RHO_N if rho is None else rho
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"solve_one needs numeric arrays: {exc}") from None
    inp[52] = code
    inp[53] = tie_break
    out = np.empty(ONE_OUT)
    err = call(runner(solve_one_packed, 1, (inp, out)), inp, out)
    if err:
        raise InputError(ONE_ERRORS[err])
    status = STATUS_NAMES[int(out[22])]
    if status == "not_converged" and fallback or status == "error":
        res = solve_batch(np.asarray(G, dtype=float)[None], np.asarray(torque, dtype=float)[None],
                          formulation=formulation, lower=None if lower is None else np.asarray(lower)[None],
                          upper=None if upper is None else np.asarray(upper)[None],
                          active=None if active is None else np.asarray(active)[None],
                          f0=None if f0 is None else np.asarray(f0)[None],
                          weights=None if weights is None else np.asarray(weights)[None],
                          rho=rho, tie_break=tie_break, fallback=fallback, threads=1)
        fig = np.array([res.primal_residual_rel[0], res.bound_violation[0], res.dual_infeasibility[0],
                        res.complementarity[0], res.gap[0]])
        return CaseResult(res.formulation, res.forces[0], str(res.status[0]), bool(res.certified[0]),
                          float(res.objective[0]), res.multipliers[0], fig, res.farkas[0],
                          float(res.farkas_gap[0]), res.residual[0], bool(res.fallback[0]), res.messages.get(0, ""))
    return CaseResult(FORMULATIONS[code], out[0:6], status, out[23] == 1.0, float(out[6]), out[7:10], out[10:15],
                      out[15:18], float(out[18]), out[19:22], False,
                      "" if status != "not_converged" else "the exact engine could not certify this case")


def _bad_shape(name, value, expected):
    raise InputError(f"{name} must have shape {expected}, got {np.shape(value)}")


__all__ = ["BatchResult", "CaseResult", "DEFAULT_RHO_N", "FORMULATIONS", "METHOD_NAMES", "OPTIMAL", "INFEASIBLE",
           "solve_batch", "solve_one"]
