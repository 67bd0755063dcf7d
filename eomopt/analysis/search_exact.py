r"""The ``exact`` engine of the muscle-set search: many targets at once, checked, with a fallback.

:func:`search_many` runs :func:`eomopt.exact.search.search_batch` (all 63 subsets of N
targets in one call, microseconds per target; definitions as in
:mod:`eomopt.analysis.search`, with d_S the 2-norm nnls residual over ‖T‖) and then does
not take the engine's word for it. With the forces and certificates it returned it
recomputes, for every (case, subset), in numpy and in per-case units (T / max|T|, so
that torques of 1e160 or 1e-200 N·m neither overflow nor underflow):

* the residual G F − T (it must agree with the engine's to 1e-10 of Σ‖g_i‖|F_i| + ‖T‖),
  and for balanced sets ‖G F − T‖ <= rtol ‖T‖ + 1e-10 Σ‖g_i‖|F_i| for the l2 and the
  l1 forces;
* the force box: F_i = 0 off S, lower − tol <= F <= upper + tol on S (tol 1e-9 of the
  row's largest force);
* the costs ‖F‖² and Σ F_i (to 1e-12 relative, or both beyond double precision);
* each certificate y of an unbalanced set: y·T > h_S(y) = Σ_{i∈S} max(l_i y·g_i, u_i y·g_i).

A row that fails becomes ``error`` (forces) or ``unproven`` (certificate). The rows that are
not ``ok`` among the subsets asked for and their proper subsets (on which their minimality
depends) are settled again by the LP path (:mod:`eomopt.analysis.search_lp`), those rows
only (all 63 when the engine call failed); the target's minimality is then judged again
over all 63 subsets, and each row of such a target says in ``message`` which path settled
it. Finally no ``error`` row is balanced (nor minimal).

:func:`batch_rows` turns one case of the result into SEARCH table rows, cheaply (plain
Python values, one dict per row), and :func:`subset_results` into the records of
:class:`~eomopt.analysis.search_results.SearchResult`, with eomopt Solutions (solver
``exact``) built from the arrays.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
from dataclasses import dataclass, field, replace

import numpy as np

import eomopt
from eomopt.analysis.search_lp import LPSearch
from eomopt.analysis.search_results import (
    BASE_COLUMNS,
    DEFAULT_RTOL,
    EXACT_SOLVER,
    LOAD_BASE,
    ROW_STATUSES,
    SEARCH_COLUMNS,
    SubsetResult,
    candidates,
    check_rtol,
    load_values,
    proper_subsets,
    safe_norm,
)
from eomopt.errors import EomoptError, InputError
from eomopt.exact.search import SUBSETS, SearchBatch, search_batch
from eomopt.formulations.problem import ForceProblem
from eomopt.model.muscles import N_MUSCLES, subset_label
from eomopt.solvers.result import Solution, support_of

logger = logging.getLogger(__name__)

ROW_OK, ROW_UNPROVEN, ROW_ERROR = (ROW_STATUSES.index(s) for s in ("ok", "unproven", "error"))
#: Index of each subset (canonical tuple) in SUBSETS.
INDEX = {s: k for k, s in enumerate(SUBSETS)}
LABELS = tuple(subset_label(s) for s in SUBSETS)
SIZES = tuple(len(s) for s in SUBSETS)
#: (63, 6) membership of the muscles in each subset.
MEMBERS = np.array([[i in s for i in range(N_MUSCLES)] for s in SUBSETS])
#: (63, 63): PROPER[s, o], subset o is a proper subset of subset s.
PROPER = np.array([[set(o) < set(s) for o in SUBSETS] for s in SUBSETS])
#: Tolerances of the recomputed checks (module docstring).
RESIDUAL_AGREE_RTOL = 1e-10
BALANCE_FORCE_RTOL = 1e-10
BOUND_RTOL = 1e-9
COST_RTOL = 1e-12
_TINY = 1e-300  # below it (or beyond double precision) a recomputed cost cannot be compared


@dataclass(frozen=True)
class SearchMany(SearchBatch):
    """A :class:`~eomopt.exact.search.SearchBatch` checked by :func:`search_many`.

    Extra attributes: fallback (N,) bool, some rows of the case were settled by the LP path;
    message (N, 63) str, why each row is what it is; lp_solver (N, 63) str, the solver of each
    row's balance test (``exact``, or the LP's); qp_solver (N, 63) str, the solver of each
    row's forces; lp_results {case: {subset: SubsetResult}}, the LP path's records of the
    rows it settled.
    """

    fallback: np.ndarray | None = None
    message: np.ndarray | None = None
    lp_solver: np.ndarray | None = None
    qp_solver: np.ndarray | None = None
    lp_results: dict = field(default_factory=dict)


_LOCAL = threading.local()


def _default_lp() -> LPSearch:
    lp = getattr(_LOCAL, "lp", None)
    if lp is None:
        lp = _LOCAL.lp = LPSearch()
    return lp


@functools.lru_cache(maxsize=64)
def _needed_cached(cands: tuple) -> np.ndarray:
    return _needed(cands)


def _needed(cands) -> np.ndarray:
    """Indices of the subsets whose rows the candidates' verdicts depend on (themselves and their proper subsets)."""
    need = set()
    for c in cands:
        need.add(INDEX[c])
        need.update(INDEX[o] for o in proper_subsets(c))
    return np.array(sorted(need), dtype=np.int64)


def _inertia(inertia, n):
    if inertia is None:
        return None
    try:
        arr = np.broadcast_to(np.asarray(inertia, dtype=float), (n,))
    except (TypeError, ValueError):
        raise InputError(f"inertia must be a positive number (kg·m²) or one per case, got {inertia!r}") from None
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise InputError("inertia must be positive and finite (kg·m²)")
    return arr


def search_many(G, torque, *, lower=None, upper=None, rtol: float = DEFAULT_RTOL, inertia=None, max_size: int = 6,
                subsets=None, lp: LPSearch | None = None) -> SearchMany:
    """All 63 subsets of N targets by the exact engine, checked, with the LP path as fallback.

    Args:
        G: moment matrices (N·m per unit force), (N, 3, 6).
        torque: targets T (N·m), (N, 3), non-zero.
        lower, upper: Hill bounds (N), (N, 6) or (6,); both None: the cone F >= 0.
        rtol: balance tolerance (relative; see eomopt.analysis.search).
        inertia: globe inertia (kg·m²), scalar or (N,), for the off-axis rotation; None: NaN.
        max_size, subsets: the subsets the caller will report (:func:`batch_rows`): only
            their rows and those of their proper subsets decide a fallback. All 63 are
            computed, and minimality is judged against every proper subset.
        lp: the LP path of the fallback (default this thread's, default solvers).

    Returns:
        A :class:`SearchMany` (a SearchBatch), (N, 63, …) arrays in SI units.

    Raises:
        InputError: bad shapes, non-finite or zero torques, bad bounds, rtol, max_size,
            subsets or inertia.
    """
    rtol = check_rtol(rtol)
    cands = candidates(subsets, max_size)
    G = np.asarray(G, dtype=float) if not isinstance(G, np.ndarray) else G
    torque = np.asarray(torque, dtype=float) if not isinstance(torque, np.ndarray) else torque
    n = G.shape[0] if G.ndim == 3 else -1
    if G.ndim != 3 or G.shape[1:] != (3, N_MUSCLES) or torque.shape != (n, 3):
        raise InputError(f"G must be (N, 3, 6) and torque (N, 3); got {G.shape} and {torque.shape}")
    inertia = _inertia(inertia, n)
    bounded = lower is not None or upper is not None
    try:
        raw = search_batch(G, torque, lower=lower, upper=upper, rtol=rtol, inertia=inertia)
    except EomoptError:
        raise
    except Exception as exc:  # an engine failure: every case goes to the LP path
        logger.warning("exact search failed (%s: %s); searching every case by the LP path", type(exc).__name__, exc)
        raw, failure = None, f"the exact engine failed ({type(exc).__name__}: {str(exc)[:100]})"
    lo, up = _bounds_arrays(lower, upper, n)
    if raw is None:
        arrays = _empty_arrays(n)
        reasons = {c: failure for c in range(n)}
    else:
        # the engine's own arrays (fresh, writeable, not used again): checked and patched in place
        arrays = {k: _writeable(getattr(raw, k)) for k in _ARRAY_FIELDS}
        if arrays["offaxis_deg"] is None or arrays["offaxis_deg"].ndim == 0:
            arrays["offaxis_deg"] = np.full((n, 63, 3), np.nan)
        _recheck(arrays, G, torque, lo, up, bounded, rtol)
        need = _needed_cached(tuple(cands))
        bad = np.flatnonzero((arrays["status_code"][:, need] != ROW_OK).any(axis=1))
        reasons = {int(c): _why(arrays["status_code"][c], need) for c in bad}
    message = np.full((n, 63), "", dtype=object)
    lp_solver = np.full((n, 63), EXACT_SOLVER, dtype=object)
    qp_solver = np.full((n, 63), EXACT_SOLVER, dtype=object)
    fallback = np.zeros(n, dtype=bool)
    lp_results = {}
    lp = lp or _default_lp()
    for c, why in reasons.items():
        # only the rows the engine left unsettled (all 63 when its call failed) go to the LP path
        todo = SUBSETS if raw is None else tuple(SUBSETS[k] for k in need if arrays["status_code"][c, k] != ROW_OK)
        logger.info("case %d: %s; settling %d subset(s) by the LP path", c, why, len(todo))
        problem = ForceProblem(G[c], torque[c], lower=lo[c], upper=up[c])
        results = lp.settle(problem, todo, bounded=bounded, rtol=rtol,
                            inertia=None if inertia is None else float(inertia[c]))
        flag = f"{why}; settled by the LP path ({lp.lp_solver.lower()} + {lp.qp_solver})"
        _patch(arrays, c, results)
        minimal = _minimal(arrays["balanced"][c], arrays["status_code"][c])
        arrays["minimal"][c] = minimal
        unsettled = arrays["status_code"][c] == ROW_ERROR
        exact_msg = f"settled by the exact engine (the LP path settled {_shown([LABELS[INDEX[t]] for t in todo])})"
        for k in range(63):
            sub = SUBSETS[k]
            parts = [flag, results[sub].message] if sub in results else [exact_msg]
            failed = [LABELS[o] for o in np.flatnonzero(PROPER[k] & unsettled)] if minimal[k] else []
            if failed:
                parts.append("minimal unless " + ", ".join(failed) + " (not settled) balances")
            message[c, k] = "; ".join(p for p in parts if p)
            if sub in results:
                qp_solver[c, k] = results[sub].solver
                lp_solver[c, k] = results[sub].balance_solver or lp.lp_solver.lower()
        lp_results[c] = {sub: replace(r, minimal=bool(minimal[INDEX[sub]]), message=message[c, INDEX[sub]])
                         for sub, r in results.items()}
        fallback[c] = True
    # no error row is balanced or minimal (the LP path's rows already are so)
    err = arrays["status_code"] == ROW_ERROR
    arrays["balanced"] &= ~err
    arrays["minimal"] &= arrays["balanced"]
    return SearchMany(**arrays, bounded=bounded, rtol=rtol, elapsed_s=0.0 if raw is None else raw.elapsed_s,
                      fallback=fallback, message=message, lp_solver=lp_solver, qp_solver=qp_solver,
                      lp_results=lp_results)


_ARRAY_FIELDS = ("balanced", "minimal", "status_code", "distance", "forces", "forces_l1", "cost_l2", "cost_l1",
                 "margin", "margin_arms", "residual", "certificate", "certificate_gap", "certificate_ok",
                 "offaxis_deg")


def _writeable(a):
    return a if isinstance(a, np.ndarray) and a.flags.writeable else np.array(a)


def _empty_arrays(n) -> dict:
    nan = dict(distance=(n, 63), cost_l2=(n, 63), cost_l1=(n, 63), margin=(n, 63), margin_arms=(n, 63),
               certificate_gap=(n, 63), forces=(n, 63, 6), forces_l1=(n, 63, 6), residual=(n, 63, 3),
               certificate=(n, 63, 3), offaxis_deg=(n, 63, 3))
    out = {k: np.full(shape, np.nan) for k, shape in nan.items()}
    out.update(balanced=np.zeros((n, 63), bool), minimal=np.zeros((n, 63), bool),
               certificate_ok=np.zeros((n, 63), bool), status_code=np.full((n, 63), ROW_ERROR, dtype=np.int8))
    return out


def _bounds_arrays(lower, upper, n):
    lo = np.zeros((n, N_MUSCLES)) if lower is None else np.broadcast_to(np.asarray(lower, dtype=float), (n, 6))
    up = np.full((n, N_MUSCLES), np.inf) if upper is None else np.broadcast_to(np.asarray(upper, dtype=float), (n, 6))
    return lo, up


def _shown(labels) -> str:
    return ", ".join(labels[:4]) + (f" and {len(labels) - 4} more" if len(labels) > 4 else "")


def _why(status_row, need) -> str:
    parts = []
    for code, name in ((ROW_ERROR, "error"), (ROW_UNPROVEN, "unproven")):
        subs = [LABELS[s] for s in need if status_row[s] == code]
        if subs:
            parts.append(f"{name}: {_shown(subs)}")
    return "the exact engine left rows unsettled (" + "; ".join(parts) + ")"


def _close(a, b) -> np.ndarray:
    """a == b to COST_RTOL relative, or both beyond what double precision can compare."""
    with np.errstate(invalid="ignore", over="ignore"):
        same = np.abs(a - b) <= COST_RTOL * np.maximum(np.abs(a), np.abs(b))
        both_inf = np.isinf(a) & np.isinf(b)
        tiny = (np.abs(a) < _TINY) & (np.abs(b) < _TINY)
    return same | both_inf | tiny | (np.isinf(a) & (np.abs(b) > 1e300)) | (np.isinf(b) & (np.abs(a) > 1e300))


def _recheck(arrays, G, T, lo, up, bounded, rtol) -> None:
    """Recompute residuals, bounds, costs and certificates (module docstring); downgrade rows that fail."""
    status, bal = arrays["status_code"], arrays["balanced"]
    s = np.abs(T).max(axis=1)  # > 0 (the engine refuses a zero torque)
    Tn = T / s[:, None]
    gn = np.hypot.reduce(G, axis=1)  # (N, 6) column norms
    tnorm = np.hypot.reduce(Tn, axis=1)  # (N,)
    lon, upn = lo / s[:, None], up / s[:, None]
    off = ~MEMBERS[None, :, :]
    # the contractions are batched matmuls (a BLAS call per case of a (63, 6) x (6, 3) product),
    # several times faster than the equivalent np.einsum; the sums differ at rounding level only
    Gt = G.transpose(0, 2, 1)  # (N, 6, 3)
    gcol = gn[:, :, None]  # (N, 6, 1)

    def force_checks(F, rows):
        """(N, 63) bool: the forces F (N, 63, 6) pass; only where ``rows``."""
        Fn = F / s[:, None, None]
        with np.errstate(invalid="ignore", over="ignore"):
            rr = np.matmul(Fn, Gt) - Tn[:, None, :]  # (G Fn − Tn) per subset, (N, 63, 3)
            aF = np.abs(Fn)
            made = np.matmul(aF, gcol)[..., 0] + tnorm[:, None]
            tol = BOUND_RTOL * _max_last(aF)
            # per muscle on (N, 63) slices: finite, zero off S, inside the box on S (a numpy
            # reduction over a last axis of 6 costs several times these elementwise passes)
            good = np.ones(Fn.shape[:2], dtype=bool)
            for j in range(N_MUSCLES):
                f = Fn[..., j]
                on = MEMBERS[None, :, j]
                box = (f >= lon[:, None, j] - tol) & (f <= upn[:, None, j] + tol)
                good &= np.isfinite(f) & np.where(on, box, f == 0)
        return rows & ~good, rr, made
    ok_rows = status != ROW_ERROR
    # the row's forces (l2 of balanced sets, nnls of the others) and the engine's residual
    fail, rr, made = force_checks(arrays["forces"], ok_rows)
    with np.errstate(invalid="ignore", over="ignore"):
        rn = arrays["residual"] / s[:, None, None]
        agree = _norm3(rr - rn) <= RESIDUAL_AGREE_RTOL * made
        reach = _norm3(rr) <= rtol * tnorm[:, None] + BALANCE_FORCE_RTOL * made
    fail |= ok_rows & ~agree
    fail |= ok_rows & bal & ~reach
    # l1 forces and both costs of balanced sets
    fail1, rr1, made1 = force_checks(arrays["forces_l1"], ok_rows & bal)
    with np.errstate(invalid="ignore", over="ignore"):
        reach1 = _norm3(rr1) <= rtol * tnorm[:, None] + BALANCE_FORCE_RTOL * made1
        F2 = arrays["forces"] / s[:, None, None]
        c2 = np.einsum("nsj,nsj->ns", F2, F2) * s[:, None] * s[:, None]
        c1 = _sum_last(arrays["forces_l1"])
    fail |= fail1 | (ok_rows & bal & ~reach1)
    fail |= ok_rows & bal & ~(_close(c2, arrays["cost_l2"]) & _close(c1, arrays["cost_l1"]))
    status[fail] = ROW_ERROR
    # certificates of unbalanced sets: y·T > h_S(y)
    cert_rows = (status != ROW_ERROR) & ~bal & arrays["certificate_ok"]
    y = arrays["certificate"]
    with np.errstate(invalid="ignore", over="ignore"):
        c = np.matmul(y, G)  # y·g_j (N, 63, 6)
        # h_S(y) = Σ_{j∈S} max(l_j y·g_j, u_j y·g_j), muscle by muscle on (N, 63) slices
        # (c > 0 with u_j = inf gives inf, as it must)
        h = np.zeros(c.shape[:2])
        for j in range(N_MUSCLES):
            cj = c[..., j]
            term = np.where(cj > 0, cj * upn[:, None, j], 0.0) + np.where(cj < 0, cj * lon[:, None, j], 0.0)
            h += np.where(MEMBERS[None, :, j], term, 0.0)
        gap = np.matmul(y, Tn[:, :, None])[..., 0] - h
    bad_cert = cert_rows & ~(gap > 0)
    arrays["certificate_ok"][bad_cert] = False
    status[bad_cert & (status == ROW_OK)] = ROW_UNPROVEN
    # an unbalanced row without a passing certificate is not settled
    status[(status == ROW_OK) & ~bal & ~arrays["certificate_ok"]] = ROW_UNPROVEN


def _max_last(a) -> np.ndarray:
    """a.max(axis=-1) (NaN propagates), by elementwise passes over the short last axis."""
    m = a[..., 0].copy()
    for j in range(1, a.shape[-1]):
        np.maximum(m, a[..., j], out=m)
    return m


def _sum_last(a) -> np.ndarray:
    """a.sum(axis=-1) in order, by elementwise passes over the short last axis."""
    m = a[..., 0].copy()
    for j in range(1, a.shape[-1]):
        m += a[..., j]
    return m


def _norm3(v) -> np.ndarray:
    """‖v‖ over the last axis (3): sqrt of the sum of squares, and np.hypot where that could
    overflow or underflow (a result that is inf or below 1e-150)."""
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        n = np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2])
    redo = np.isinf(n) | (n < 1e-150)
    if redo.any():
        n[redo] = np.hypot.reduce(v[redo], axis=-1)
    return n


def _minimal(balanced, status) -> np.ndarray:
    """(63,) bool: balanced (and not an error row) with no balanced proper subset."""
    bal = balanced & (status != ROW_ERROR)
    return bal & ~(PROPER & bal[None, :]).any(axis=1)


def _patch(arrays, c, results) -> None:
    """Write the LP path's records {subset: SubsetResult} of case c into the arrays."""
    for sub, r in results.items():
        s = INDEX[sub]
        arrays["balanced"][c, s] = r.balanced
        arrays["minimal"][c, s] = r.minimal
        arrays["status_code"][c, s] = ROW_STATUSES.index(r.status)
        arrays["distance"][c, s] = r.distance_rel
        arrays["forces"][c, s] = r.forces
        arrays["forces_l1"][c, s] = np.nan if r.l1 is None else r.l1.forces
        arrays["cost_l2"][c, s] = r.cost_l2
        arrays["cost_l1"][c, s] = r.cost_l1
        arrays["margin"][c, s] = r.margin
        arrays["margin_arms"][c, s] = r.margin_arms
        arrays["residual"][c, s] = r.residual_Nm
        arrays["certificate"][c, s] = np.nan if r.certificate is None else r.certificate
        arrays["certificate_gap"][c, s] = r.certificate_gap_Nm
        arrays["certificate_ok"][c, s] = r.certificate_ok
        arrays["offaxis_deg"][c, s] = r.offaxis_deg


# --- rows ------------------------------------------------------------------------------------
def _check_base(base) -> None:
    if not isinstance(base, dict):
        raise InputError(f"base must be a dict of the case's columns ({', '.join(BASE_COLUMNS)}), got {base!r}")
    missing = [k for k in BASE_COLUMNS if k not in base]
    extra = [k for k in base if k not in BASE_COLUMNS and k not in LOAD_BASE]
    if missing or extra:
        raise InputError("base must give exactly the case's columns "
                         + (f"(missing: {', '.join(missing)})" if missing else "")
                         + (f"(unknown: {', '.join(map(str, extra))})" if extra else ""))


def batch_rows(batch: SearchBatch, i: int, *, base: dict, max_size: int = 6, subsets=None) -> list[dict]:
    """The SEARCH rows of case ``i`` of a search (keys exactly :data:`SEARCH_COLUMNS`).

    Args:
        batch: the result of :func:`search_many` (a plain SearchBatch is accepted: its rows
            carry the engine's word, solver ``exact``, and no fallback).
        i: the case's index.
        base: the case's columns: problem, motion, yaw_deg, pitch_deg, roll_deg, hill,
            target_x_Nm, target_y_Nm, target_z_Nm, problem_path, problem_sha256.
        max_size, subsets: the subsets reported (as :func:`search_subsets`).

    Raises:
        InputError: bad base, case index, max_size or subsets, or hill not matching the batch.
    """
    if not isinstance(batch, SearchBatch):
        raise InputError(f"batch must be a SearchBatch (search_many's result), got {type(batch).__name__}")
    n = batch.balanced.shape[0]
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < n:
        raise InputError(f"case index must be an integer in 0..{n - 1}, got {i!r}")
    _check_base(base)
    if bool(base["hill"]) != bool(batch.bounded):
        raise InputError(f"base says hill={base['hill']!r} but the batch was searched "
                         f"{'with' if batch.bounded else 'without'} force bounds")
    idx = [INDEX[c] for c in candidates(subsets, max_size)]
    head = (base["problem"], base["motion"], base["yaw_deg"], base["pitch_deg"], base["roll_deg"], base["hill"],
            base["target_x_Nm"], base["target_y_Nm"], base["target_z_Nm"], *load_values(base))
    tail = (base["problem_path"], base["problem_sha256"])
    status = [ROW_STATUSES[k] for k in batch.status_code[i].tolist()]
    bal, mini = batch.balanced[i].tolist(), batch.minimal[i].tolist()
    cost2, cost1 = batch.cost_l2[i].tolist(), batch.cost_l1[i].tolist()
    margin, marms, dist = batch.margin[i].tolist(), batch.margin_arms[i].tolist(), batch.distance[i].tolist()
    res = batch.residual[i]
    res_n, res_l = np.hypot.reduce(res, axis=1).tolist(), res.tolist()
    offa = batch.offaxis_deg[i] if batch.offaxis_deg is not None else np.full((63, 3), np.nan)
    off_n, off_l = np.hypot.reduce(offa, axis=1).tolist(), offa.tolist()
    forces, forces1 = batch.forces[i].tolist(), batch.forces_l1[i].tolist()
    cert, gap, cok = batch.certificate[i].tolist(), batch.certificate_gap[i].tolist(), batch.certificate_ok[i].tolist()
    many = isinstance(batch, SearchMany) and batch.message is not None
    msg = batch.message[i].tolist() if many else [""] * 63
    qp = batch.qp_solver[i].tolist() if many else [EXACT_SOLVER] * 63
    lps = batch.lp_solver[i].tolist() if many else [EXACT_SOLVER] * 63
    out = []
    for s in idx:
        values = (*head, LABELS[s], SIZES[s], status[s], bal[s], mini[s], cost2[s], cost1[s], margin[s], marms[s],
                  dist[s], res_n[s], *res_l[s], off_n[s], *off_l[s], *forces[s], *forces1[s], *cert[s], gap[s],
                  cok[s], lps[s], qp[s], *tail, msg[s])
        out.append(dict(zip(SEARCH_COLUMNS, values)))
    return out


# --- records ---------------------------------------------------------------------------------
def subset_results(batch: SearchMany, i: int, problem: ForceProblem, cands) -> list[SubsetResult]:
    """The SubsetResults of case ``i`` for the subsets ``cands``, with Solutions built from the arrays.

    A case the LP path settled gives the LP path's records (with their ForceSolver
    Solutions). Otherwise each row's Solutions (solver ``exact``) carry the engine's
    forces and costs, checked by :func:`search_many`; ``certified`` is the engine's KKT
    certificate (its gap is not reported by the search: NaN).
    """
    by_lp = batch.lp_results.get(i, {})
    if all(c in by_lp for c in cands):
        return [by_lp[c] for c in cands]
    T = problem.torque
    tn = safe_norm(T)
    sc = float(np.abs(T).max())
    F, F1 = batch.forces[i], batch.forces_l1[i]
    res = batch.residual[i]
    with np.errstate(invalid="ignore", over="ignore", under="ignore"):
        res1 = (np.einsum("ij,sj->si", problem.G, F1 / sc) - T / sc) * sc  # the l1 forces' residual
        norms, norms1 = np.hypot.reduce(res, axis=1), np.hypot.reduce(res1, axis=1)
        cost_nnls = np.where(np.isfinite(norms), norms * norms, np.nan)
        lower = np.where(MEMBERS, problem.lower, 0.0)
        upper = np.where(MEMBERS, problem.upper, 0.0)
        viol = np.maximum(np.maximum((lower - F).max(axis=1), (F - upper).max(axis=1)), 0.0)
        viol1 = np.maximum(np.maximum((lower - F1).max(axis=1), (F1 - upper).max(axis=1)), 0.0)
    off = batch.offaxis_deg[i] if batch.offaxis_deg is not None else np.full((63, 3), np.nan)
    out = []
    for c in cands:
        if c in by_lp:  # a row the LP path settled: its record
            out.append(by_lp[c])
            continue
        s = INDEX[c]
        status = ROW_STATUSES[int(batch.status_code[i, s])]
        bal = bool(batch.balanced[i, s])
        ok = status != "error"
        msg = str(batch.message[i, s]) if batch.message is not None else ""
        common = dict(subset=c, status=status, balanced=bal, minimal=bool(batch.minimal[i, s]),
                      distance_rel=float(batch.distance[i, s]), residual_Nm=res[s].copy(), offaxis_deg=off[s].copy(),
                      message=msg, balance_solver=EXACT_SOLVER)
        if bal:
            l2 = _solution("l2", T, tn, F[s], float(batch.cost_l2[i, s]), res[s], norms[s], viol[s], ok)
            l1 = _solution("l1", T, tn, F1[s], float(batch.cost_l1[i, s]), res1[s], norms1[s], viol1[s], ok)
            out.append(SubsetResult(**common, margin=float(batch.margin[i, s]),
                                    margin_arms=float(batch.margin_arms[i, s]), l2=l2, l1=l1))
        else:
            good = ok and bool(np.isfinite(F[s]).all())
            nnls = _solution("nnls", T, tn, F[s], float(cost_nnls[s]), res[s], norms[s], viol[s], good)
            y = batch.certificate[i, s]
            out.append(SubsetResult(**common, nnls=nnls, certificate=y.copy() if np.isfinite(y).all() else None,
                                    certificate_gap_Nm=float(batch.certificate_gap[i, s]),
                                    certificate_ok=bool(batch.certificate_ok[i, s])))
    return out


def _solution(formulation, T, tn, forces, objective, residual, rn, viol, ok) -> Solution:
    """An eomopt Solution from the engine's arrays (checked by search_many)."""
    forces = forces.copy()
    return Solution(
        formulation=formulation, solver=EXACT_SOLVER, solver_version=eomopt.__version__,
        status="optimal" if ok else "error", forces=forces, torque_target=T, torque_achieved=T + residual,
        residual_Nm=float(rn), bound_violation_N=float(viol), objective=objective if ok else math.nan,
        support=support_of(forces) if ok else (), residual_rel=float(rn) / tn, certified=bool(ok),
        message="" if ok else "the exact engine's answer failed a check; see the row's message",
        solver_status="exact search")
