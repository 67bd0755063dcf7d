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
Statuses: ``optimal`` (the KKT figures are within their tolerances), ``infeasible``
(only with a Farkas certificate verified here, in ``farkas``), ``not_converged`` (the
engine could not certify the case; never a claim of infeasibility) and ``error``
(numbers outside the float range).

The engine is a kernel: it imports nothing of eomopt above :mod:`eomopt.errors`,
:mod:`eomopt.arrays` and :mod:`eomopt.checks` and calls no other solver. The formulation is given by its kernel
code (``l2``, ``activation``, ``elastic``, ``l1``, ``nnls``) with its parameters, or by an
object that carries them, as eomopt's formulations do (``formulation.kernel``, the code,
and ``formulation.kernel_params()``, the parameters: l1 ``weights``, elastic ``rho``,
nnls ``tie_break``); the engine has no default of its own for ρ or the tie-break. The
cases it cannot certify are handed to another solver by the solver layer
(:class:`eomopt.solvers.engine.ForceSolver`, option ``fallback``), never from here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from eomopt.errors import InputError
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
from eomopt.exact.scaling import ELASTIC, FORMULATION_CODES, NNLS
from eomopt.exact.validate import out_of_range, thread_count, validated

#: Names of the ``method`` codes.
METHOD_NAMES = ("newton", "enumeration", "farkas", "none")
#: Formulation names the engine solves.
FORMULATIONS = tuple(FORMULATION_CODES)

_STATUS = np.array(STATUS_NAMES, dtype=object)


@dataclass(frozen=True)
class BatchResult:
    """The kernel's raw answers, one row per case (arrays, SI units): :func:`solve_batch`'s, and
    :func:`solve_one`'s as one row.

    Raw and unchecked, like :class:`eomopt.solvers.raw.RawResult`: the status and the
    certificate figures are the engine's own word. The checked record of a solve is the
    :class:`~eomopt.solvers.result.Solution` that ``ForceSolver(formulation, "exact").solve_many``
    returns (:func:`eomopt.solvers.assess.assess`).

    Attributes:
        formulation: formulation name.
        forces: F (N, 6) in N (NaN for infeasible / failed cases).
        status: (N,) str, one of ``optimal``, ``infeasible``, ``not_converged``, ``error``.
        certified: (N,) bool: the answer carries the engine's KKT certificate (optimal) or a
            verified Farkas certificate (infeasible).
        objective: (N,) the formulation's objective at F (N², N, dimensionless or (N·m)²;
            +inf when it overflows the float range although F does not).
        multipliers: λ (N, 3) of G F = T, in objective units per N·m (NaN for nnls).
        primal_residual_rel, bound_violation, dual_infeasibility, complementarity, gap:
            (N,) the certificate's figures (dimensionless, :mod:`eomopt.exact.certify`).
        farkas: (N, 3) unit y with y·T > h(y) for infeasible cases, else NaN.
        farkas_gap: (N,) N·m, (y·T − h(y)): a proven lower bound on ‖G F − T‖ over the
            force box for infeasible cases, else NaN.
        residual: (N, 3) G F − T in N·m.
        steps: (N,) int, Newton steps (QP), bases tried (LP) or outer iterations (nnls).
        method: (N,) int, index into :data:`METHOD_NAMES`.
        messages: {case index: why} for the cases the engine could not certify or failed.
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
    steps: np.ndarray
    method: np.ndarray
    messages: dict = field(default_factory=dict)
    elapsed_s: float = 0.0

    def __post_init__(self):
        n = len(self.status)
        shapes = {"forces": (n, 6), "certified": (n,), "objective": (n,), "multipliers": (n, 3),
                  "farkas": (n, 3), "farkas_gap": (n,), "residual": (n, 3)}
        for name, shape in shapes.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"BatchResult.{name} has shape {getattr(self, name).shape}, expected {shape}")

    def __len__(self) -> int:
        return len(self.status)

    @property
    def ok(self) -> np.ndarray:
        """(N,) bool, status ``optimal``."""
        return self.status == "optimal"


def kernel_of(formulation, weights=None, rho=None, tie_break=None):
    """(code, name, weights, rho, tie_break) of a formulation given by its kernel code or by an object.

    An object gives its code as ``formulation.kernel`` and its parameters as
    ``formulation.kernel_params()`` (a dict with any of ``weights``, ``rho``, ``tie_break``);
    arguments given here take precedence. ρ (elastic) and the tie-break (nnls) have no
    default here: they belong to the formulation.

    Raises:
        InputError: an unknown code, an object without one, or a missing ρ / tie-break.
    """
    if isinstance(formulation, str):
        key = formulation.strip().lower()
    else:
        key = getattr(formulation, "kernel", None)
        if not isinstance(key, str):
            raise InputError(f"the exact engine solves formulations {', '.join(FORMULATIONS)}; "
                             f"{formulation!r} has no exact kernel")
        params = dict(formulation.kernel_params())
        weights = params.get("weights") if weights is None else weights
        rho = params.get("rho") if rho is None else rho
        tie_break = params.get("tie_break") if tie_break is None else tie_break
    if key not in FORMULATION_CODES:
        raise InputError(f"the exact engine solves formulations {', '.join(FORMULATIONS)}; got {formulation!r}")
    code = FORMULATION_CODES[key]
    if code == ELASTIC and rho is None:
        raise InputError("the elastic formulation needs rho (N), the weight of its linear term")
    if code == NNLS:
        try:
            tie_break = float(tie_break)
        except (TypeError, ValueError):
            raise InputError(f"the nnls formulation needs tie_break, a positive number, got {tie_break!r}") from None
        if not (0 < tie_break < np.inf):
            raise InputError(f"the nnls formulation needs tie_break, a positive number, got {tie_break!r}")
    else:
        tie_break = 0.0
    return code, key, weights, 0.0 if rho is None else rho, tie_break


def _no_fallback(fallback):
    if fallback is not None:
        raise InputError(f"the exact engine calls no other solver (fallback={fallback!r}); the fallback is an "
                         "option of the solver layer: eomopt.ForceSolver(..., fallback=...)")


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


def _error_messages(status, G, torque, lower) -> dict[int, str]:
    """{case: why} for the cases with status error: outside double precision (the command line's
    magnitude rule, applied by the kernel and worded by :func:`~eomopt.exact.validate.out_of_range`)
    or outside the float range after scaling."""
    bad = np.flatnonzero(status == ERROR)
    lower = np.broadcast_to(lower, (len(status), 6))  # a (1, 6) row holds for every case
    outside = out_of_range(G[bad], torque[bad], lower[bad]) if len(bad) else {}
    return {int(c): outside.get(k, "forces or objective weights outside the float range after scaling")
            for k, c in enumerate(bad)}


def solve_batch(G, torque, *, formulation="l2", lower=None, upper=None, active=None, f0=None, weights=None,
                rho=None, tie_break=None, fallback=None, threads: int | None = None) -> BatchResult:
    """Solve N force-distribution problems exactly, each with its certificate.

    Args:
        G: moment matrices (N·m per unit force), (N, 3, 6), columns LR, MR, SR, IR, SO, IO.
        torque: target torques T (N·m), (N, 3) or (3,) for all cases.
        formulation: a kernel code (``l2``, ``activation``, ``elastic``, ``l1``, ``nnls``) or
            an object with ``kernel`` and ``kernel_params()`` (eomopt's formulations).
        lower, upper: force bounds (N), (N, 6) or (6,); default 0 and +inf (F >= 0).
        active: muscles allowed to pull, bool (N, 6) or (6,); default all.
        f0: maximal isometric forces (units of F) for ``activation``, (N, 6) or (6,).
        weights: l1 weights (dimensionless, > 0), (N, 6) or (6,); default all 1.
        rho: elastic-net weight ρ (N), scalar or (N,); required for ``elastic``.
        tie_break: nnls tie-break t (the objective adds t g_s² ‖F‖², g_s = max |G_ki| over
            the active columns, see :mod:`eomopt.exact.scaling`); required for ``nnls``.
        fallback: must be None: the engine calls no other solver (the solver layer's
            :class:`eomopt.solvers.engine.ForceSolver` has the option).
        threads: threads for large batches, an integer >= 1 (default: all available CPUs).

    Returns:
        A :class:`BatchResult`.

    Raises:
        InputError: wrong shapes, non-finite input, lower < 0, upper < lower, a case with
            no active muscle, non-positive f0 or weights, negative ρ, unknown formulation,
            a missing ρ or tie-break, a fallback solver, a complex, boolean or string array
            (real floats and integers only), threads < 1.
        A case whose magnitudes leave double precision (a subnormal torque, say) gets
        status ``error`` with the reason in ``messages``, as on the command line.
    """
    start = time.perf_counter()
    _no_fallback(fallback)
    code, name, weights, rho, tie_break = kernel_of(formulation, weights, rho, tie_break)
    arrays = validated(G, torque, lower, upper, active, f0, weights, rho)
    threads = thread_count(threads)
    n = arrays[0].shape[0]
    out = _outputs(n)
    if n:
        _run(code, arrays, out, threads, tie_break)
    status = _STATUS[out["status"]] if n else np.empty(0, dtype=object)
    messages = _error_messages(out["status"], arrays[0], arrays[1], arrays[2])
    for c in np.flatnonzero(out["status"] == NOT_CONVERGED):
        messages[int(c)] = "the exact engine could not certify this case"
    fig = out["figures"]
    return BatchResult(
        formulation=name, forces=out["forces"], status=status, certified=out["certified"],
        objective=out["objective"], multipliers=out["multipliers"], primal_residual_rel=fig[:, 0],
        bound_violation=fig[:, 1], dual_infeasibility=fig[:, 2], complementarity=fig[:, 3], gap=fig[:, 4],
        farkas=out["farkas"], farkas_gap=out["farkas_gap"], residual=out["residual"], steps=out["steps"],
        method=out["method"], messages=messages, elapsed_s=time.perf_counter() - start,
    )


# --- one case ---------------------------------------------------------------------------
_ONE_DEFAULTS = np.concatenate([np.zeros(6), np.full(6, np.inf), np.ones(6), np.ones(6), np.ones(6)])


def solve_one(G, torque, *, formulation="l2", lower=None, upper=None, active=None, f0=None, weights=None,
              rho=None, tie_break=None, fallback=None) -> BatchResult:
    """One problem: G (3, 6) N·m per unit F, torque (3,) N·m, bounds / masks / weights (6,).

    The arguments are those of :func:`solve_batch` for a single case and the answer is its
    one-row :class:`BatchResult` (the same numbers, bit for bit), for the single-program
    adapter of the exact backend. The case is packed into one array and solved by one
    compiled call (a few µs). The magnitude rule of :func:`solve_batch` (status ``error``
    outside double precision) applies here too: the kernel applies it to every case.

    Raises:
        InputError: as :func:`solve_batch`.
    """
    _no_fallback(fallback)
    code, name, weights, rho, tie_break = kernel_of(formulation, weights, rho, tie_break)
    inp = np.empty(ONE_IN)
    try:
        inp[0:18] = np.asarray(G, dtype=float).reshape(18) if np.shape(G) == (3, 6) else _bad_shape("G", G, "(3, 6)")
        inp[18:21] = torque if np.shape(torque) == (3,) else _bad_shape("torque", torque, "(3,)")
        inp[21:51] = _ONE_DEFAULTS
        for key, value, at in (("lower", lower, 21), ("upper", upper, 27), ("active", active, 33), ("f0", f0, 39),
                               ("weights", weights, 45)):
            if value is not None:
                if np.shape(value) != (6,):
                    _bad_shape(key, value, "(6,)")
                inp[at:at + 6] = value
        inp[51] = rho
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
    messages = {0: "the exact engine could not certify this case"} if status == "not_converged" else \
        _error_messages(np.array([ERROR]), inp[None, 0:18].reshape(1, 3, 6), inp[None, 18:21],
                        inp[None, 21:27]) if status == "error" else {}
    return BatchResult(
        formulation=name, forces=out[None, 0:6], status=np.array([status], dtype=object),
        certified=np.array([out[23] == 1.0]), objective=out[6:7], multipliers=out[None, 7:10],
        primal_residual_rel=out[10:11], bound_violation=out[11:12], dual_infeasibility=out[12:13],
        complementarity=out[13:14], gap=out[14:15], farkas=out[None, 15:18], farkas_gap=out[18:19],
        residual=out[None, 19:22], steps=out[24:25].astype(np.int16), method=out[25:26].astype(np.int8),
        messages=messages)


def _bad_shape(name, value, expected):
    raise InputError(f"{name} must have shape {expected}, got {np.shape(value)}")


__all__ = ["BatchResult", "FORMULATIONS", "METHOD_NAMES", "OPTIMAL", "INFEASIBLE", "kernel_of",
           "solve_batch", "solve_one"]
