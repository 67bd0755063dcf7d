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

The result is a :class:`~eomopt.analysis.search_results.SearchResult` of the N targets (the
one result type of the search; its rows are built by
:func:`~eomopt.analysis.search_results.batch_rows`).
"""

from __future__ import annotations

import functools
import logging
import threading

import numpy as np

from eomopt.analysis.search_lp import LPSearch
from eomopt.analysis.search_results import (
    ARRAY_FIELDS,
    DEFAULT_RTOL,
    EXACT_SOLVER,
    INDEX,
    LABELS,
    MEMBERS,
    PROPER,
    ROW_ERROR,
    ROW_OK,
    ROW_UNPROVEN,
    SIZES,  # noqa: F401 - part of this module's API
    SearchResult,
    candidates,
    check_rtol,
    empty_arrays,
    patch,
    proper_subsets,
    tested_mask,
)
from eomopt.errors import EomoptError, InputError
from eomopt.exact.search import SUBSETS, search_batch
from eomopt.formulations.problem import ForceProblem
from eomopt.model.muscles import N_MUSCLES

logger = logging.getLogger(__name__)

#: Tolerances of the recomputed checks (module docstring).
RESIDUAL_AGREE_RTOL = 1e-10
BALANCE_FORCE_RTOL = 1e-10
BOUND_RTOL = 1e-9
COST_RTOL = 1e-12
_TINY = 1e-300  # below it (or beyond double precision) a recomputed cost cannot be compared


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
                subsets=None, lp: LPSearch | None = None) -> SearchResult:
    """All 63 subsets of N targets by the exact engine, checked, with the LP path as fallback.

    Args:
        G: moment matrices (N·m per unit force), (N, 3, 6).
        torque: targets T (N·m), (N, 3), non-zero.
        lower, upper: Hill bounds (N), (N, 6) or (6,); both None: the cone F >= 0.
        rtol: balance tolerance (relative; see eomopt.analysis.search).
        inertia: globe inertia (kg·m²), scalar or (N,), for the off-axis rotation; None: NaN.
        max_size, subsets: the subsets the caller will report (the result's ``tested``): only
            their rows and those of their proper subsets decide a fallback. All 63 are
            computed, and minimality is judged against every proper subset.
        lp: the LP path of the fallback (default this thread's, default solvers).

    Returns:
        A :class:`~eomopt.analysis.search_results.SearchResult` of the N targets, (N, 63, …) arrays in
        SI units, without per-target ForceProblems (``problems`` empty).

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
        arrays = empty_arrays(n)
        reasons = {c: failure for c in range(n)}
    else:
        # the engine's own arrays (fresh, writeable, not used again): checked and patched in place
        arrays = {k: _writeable(getattr(raw, k)) for k in ARRAY_FIELDS}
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
    solutions = {}
    lp = lp or _default_lp()
    for c, why in reasons.items():
        # only the rows the engine left unsettled (all 63 when its call failed) go to the LP path
        todo = SUBSETS if raw is None else tuple(SUBSETS[k] for k in need if arrays["status_code"][c, k] != ROW_OK)
        logger.info("case %d: %s; settling %d subset(s) by the LP path", c, why, len(todo))
        problem = ForceProblem(G[c], torque[c], lower=lo[c], upper=up[c])
        results = lp.settle(problem, todo, bounded=bounded, rtol=rtol,
                            inertia=None if inertia is None else float(inertia[c]))
        flag = f"{why}; settled by the LP path ({lp.lp_solver.lower()} + {lp.qp_solver})"
        patch(arrays, c, results)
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
        solutions.update(((c, INDEX[sub]), (r.l2, r.l1, r.nnls)) for sub, r in results.items())
        fallback[c] = True
    # no error row is balanced or minimal (the LP path's rows already are so)
    err = arrays["status_code"] == ROW_ERROR
    arrays["balanced"] &= ~err
    arrays["minimal"] &= arrays["balanced"]
    return SearchResult(**arrays, message=message, lp_solver=lp_solver, qp_solver=qp_solver, fallback=fallback,
                        tested=tested_mask(cands), bounded=bounded, rtol=rtol, engine="exact",
                        elapsed_s=0.0 if raw is None else raw.elapsed_s, solutions=solutions,
                        inertia=None if inertia is None else np.array(inertia, dtype=float))


def _writeable(a):
    return a if isinstance(a, np.ndarray) and a.flags.writeable else np.array(a)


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
    cone = not np.any(lon) and bool(np.all(np.isposinf(upn)))  # the cone F >= 0 (its h_S has a short form)
    # the contractions are batched matmuls (a BLAS call per case of a (63, 6) x (6, 3) product),
    # several times faster than the equivalent np.einsum; the sums differ at rounding level only
    # (so may the gathered rows' (1, 6) x (6, 3) products from the (63, 6) x (6, 3) ones)
    Gt = G.transpose(0, 2, 1)  # (N, 6, 3)
    gcol = gn[:, :, None]  # (N, 6, 1)

    def force_checks(F, rows, sparse=False):
        """(N, 63) bool: the forces F (N, 63, 6) fail; only where ``rows`` (those only computed if ``sparse``)."""
        if sparse:  # the few rows asked for, gathered: (K, 6) forces of case ``ci``
            ci, ki = np.nonzero(rows)
            Fn = F[ci, ki] / s[ci, None]
            with np.errstate(invalid="ignore", over="ignore"):
                rr = np.matmul(Fn[:, None, :], Gt[ci])[:, 0]
                aF = np.abs(Fn)
                made = np.matmul(aF[:, None, :], gcol[ci])[:, 0, 0] + tnorm[ci]
            good = _in_box(Fn, lon[ci], upn[ci], BOUND_RTOL * _max_last(aF), MEMBERS[ki])
            fail = np.zeros(rows.shape, dtype=bool)
            fail[ci, ki] = ~good
            return fail, (ci, ki, rr, made)
        Fn = F / s[:, None, None]
        with np.errstate(invalid="ignore", over="ignore"):
            rr = np.matmul(Fn, Gt) - Tn[:, None, :]  # (G Fn − Tn) per subset, (N, 63, 3)
            aF = np.abs(Fn)
            made = np.matmul(aF, gcol)[..., 0] + tnorm[:, None]
        good = _in_box(Fn, lon[:, None, :], upn[:, None, :], BOUND_RTOL * _max_last(aF), MEMBERS[None])
        return rows & ~good, rr, made, Fn
    ok_rows = status != ROW_ERROR
    # the row's forces (l2 of balanced sets, nnls of the others) and the engine's residual
    fail, rr, made, Fn = force_checks(arrays["forces"], ok_rows)
    with np.errstate(invalid="ignore", over="ignore"):
        rn = arrays["residual"] / s[:, None, None]
        agree = _norm3(rr - rn) <= RESIDUAL_AGREE_RTOL * made
    fail |= ok_rows & ~agree
    # the balance of the l2 forces, the l1 forces and both costs: balanced sets only, on
    # their rows gathered (case ``ci``, subset ``ki``)
    rows1 = ok_rows & bal
    fail1, (ci, ki, rr1, made1) = force_checks(arrays["forces_l1"], rows1, sparse=True)
    with np.errstate(invalid="ignore", over="ignore"):
        reach_at = rtol * tnorm[ci]
        reach = _norm3(rr[ci, ki]) <= reach_at + BALANCE_FORCE_RTOL * made[ci, ki]
        reach1 = _norm3(rr1 - Tn[ci]) <= reach_at + BALANCE_FORCE_RTOL * made1
        F2 = Fn[ci, ki]
        c2 = np.einsum("kj,kj->k", F2, F2) * s[ci] * s[ci]
        c1 = _sum_last(arrays["forces_l1"][ci, ki])
    costs = _close(c2, arrays["cost_l2"][ci, ki]) & _close(c1, arrays["cost_l1"][ci, ki])
    fail |= fail1
    fail[ci, ki] |= ~(reach & reach1 & costs)
    status[fail] = ROW_ERROR
    # certificates of unbalanced sets: y·T > h_S(y)
    cert_rows = (status != ROW_ERROR) & ~bal & arrays["certificate_ok"]
    y = arrays["certificate"]
    with np.errstate(invalid="ignore", over="ignore"):
        c = np.matmul(y, G)  # y·g_j (N, 63, 6)
        # h_S(y) = Σ_{j∈S} max(l_j y·g_j, u_j y·g_j) (c > 0 with u_j = inf gives inf, as it must)
        h = _support(c, lon[:, None, :], upn[:, None, :], cone)
        gap = np.matmul(y, Tn[:, :, None])[..., 0] - h
    bad_cert = cert_rows & ~(gap > 0)
    arrays["certificate_ok"][bad_cert] = False
    status[bad_cert & (status == ROW_OK)] = ROW_UNPROVEN
    # an unbalanced row without a passing certificate is not settled
    status[(status == ROW_OK) & ~bal & ~arrays["certificate_ok"]] = ROW_UNPROVEN


def _support(c, lon, upn, cone) -> np.ndarray:
    """h_S(y) = Σ_{j∈S} (c_j u_j if c_j > 0) + (c_j l_j if c_j < 0), c_j = y·g_j (…, 63, 6), summed
    in muscle order from 0; lon, upn broadcast against c; ``cone``: they are 0 and inf."""
    with np.errstate(invalid="ignore", over="ignore"):
        if cone:
            # l = 0, u = inf: a member's term is inf where y·g_j > 0, NaN where y·g_j = −inf
            # (−inf × 0), else 0, so h_S is NaN, inf or exactly 0 -- the sum below, without it
            on = MEMBERS[None]
            h = np.where(_any_last((c > 0) & on), np.inf, 0.0)
            h[_any_last((c == -np.inf) & on)] = np.nan
        else:
            # the terms of all muscles at once, then summed in muscle order from 0
            term = np.where(c > 0, c * upn, 0.0)
            term += np.where(c < 0, c * lon, 0.0)
            term = np.where(MEMBERS[None], term, 0.0)  # (not a product: inf × 0 is NaN)
            h = np.zeros(c.shape[:-1])
            for j in range(N_MUSCLES):
                h += term[..., j]
    return h


def _in_box(Fn, lon, upn, tol, on) -> np.ndarray:
    """(…) bool over the forces' last axis (6): finite, zero off S (``on`` False), and
    lon − tol <= F <= upn + tol on S; lon, upn, on broadcast against Fn, tol against Fn[..., 0]."""
    t = tol[..., None]
    with np.errstate(invalid="ignore", over="ignore"):
        ok = Fn >= lon - t
        ok &= Fn <= upn + t
        ok &= np.isfinite(Fn)
        ok = np.where(on, ok, Fn == 0)
    return _all_last(ok)


def _any_last(b) -> np.ndarray:
    """b.any(axis=-1) by elementwise passes over the short last axis."""
    m = b[..., 0].copy()
    for j in range(1, b.shape[-1]):
        m |= b[..., j]
    return m


def _all_last(b) -> np.ndarray:
    """b.all(axis=-1) by elementwise passes over the short last axis."""
    m = b[..., 0].copy()
    for j in range(1, b.shape[-1]):
        m &= b[..., j]
    return m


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
