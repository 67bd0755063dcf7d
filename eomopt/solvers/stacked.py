r"""The exact engine's path of :meth:`ForceSolver.solve_many <eomopt.solvers.engine.ForceSolver.solve_many>`
for ``l2``, as array passes over all cases: the same numbers as the per-case pipeline, bit for bit.

The per-case pipeline (:mod:`eomopt.solvers.engine`) builds a Program for each problem, drops
its fixed variables (:class:`~eomopt.solvers.reductions.DropFixed`), scales it
(:class:`~eomopt.solvers.reductions.Scale`), maps it onto the engine
(:func:`~eomopt.solvers.backends.exact_.map_program`), inverts the answer and computes
eomopt's dual bound (:func:`~eomopt.solvers.certificates.dual_bound`): a few hundred
microseconds of Python per case. For ``l2`` every one of these steps has a closed form
on the problem's arrays (G, T, the force box), written here once for N cases, grouped by
their pattern of fixed variables so that each group has one shape:

* DropFixed: the free columns of G; the fixed variables are at 0 (others take the per-case path);
* Scale: f_s = max(max ℓ, |T|∞ / g_s), g_s = max |G|, t_s = g_s f_s, σ = √2 f_s / √2,
  R̂ = √2 (f_s / σ) I, Â = G / g_s, b̂ = T / t_s, ℓ̂ = ℓ / f_s, û = u / f_s;
* the engine's kernel ``l2`` on the padded arrays, κ = 2 / p with p = (√2 f_s / σ)²; a case it
  does not certify keeps the engine's word (``infeasible``, ``not_converged``, ``error``) for the checker;
* the dual bound at the engine's answer with its multipliers ν = −λ / κ:
  value = xᵀ(½ p x), d = −νᵀb̂ + min over the box of ½ p x² + (Âᵀν)ᵀx.

Every product, sum and dot is the one the per-case code forms, in the same order (numpy's
stacked matmul gives the numbers of the per-case matmul and dot, bit for bit; the tests
compare the records with those of the per-case path). A case outside the closed forms
is left to the per-case path (``slow``): fixed variables away from 0, a homogeneous
program (zero torque: answered by x = 0 there), scales outside double precision (the
per-case path raises its InputError), G = 0 on the free columns, an answer that is not
finite, multipliers that are not finite, a first dual bound whose gap is
above 1e-12 (the per-case dual bound tries further multipliers), and every case when the
kernel call raises (the per-case path retries program by program).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from eomopt.arrays import real_array
from eomopt.errors import EomoptError, InputError
from eomopt.formulations.convex import L2
from eomopt.formulations.problem import ForceProblem
from eomopt.mechanics.orientation import Orientation
from eomopt.solvers.backends.exact_ import ExactBackend
from eomopt.solvers.result import ProblemArrays

log = logging.getLogger(__name__)

_SQRT2 = float(np.sqrt(2.0))  # the Scale reduction's √2
_SQRT2_R = math.sqrt(2.0)  # the l2 program's R = √2 I
_TINY = np.finfo(float).tiny
_HUGE = np.finfo(float).max
#: The dual bound's early stop (:func:`eomopt.solvers.certificates.dual_bound`).
_CLOSE = 1e-12


def applies(solver) -> bool:
    """Whether a ForceSolver's solves can take this path: ``l2`` on the exact engine without options."""
    form = solver.formulation
    return (type(form) is L2 and type(solver.backend) is ExactBackend and solver.backend.kernel == "l2"
            and not solver.settings.options)


def _in_range(v):
    return (v >= _TINY) & (v <= _HUGE)


def solve_l2(backend, G, T, lower, upper):
    """The raw answers of N l2 problems (arrays G (N, 3, 6), T (N, 3), effective bounds (N, 6)).

    Returns:
        dict of arrays: ``slow`` (N,) bool, the cases left to the per-case path; for the others
        ``forces`` (N, 6), ``gap`` (N,), ``claim`` / ``raw_status`` / ``message`` ((N,) object arrays) and
        ``time_s`` (N,), as the per-case path gives them.
    """
    from eomopt.exact import solve_batch, solve_one

    n = G.shape[0]
    fixed = lower == upper
    slow = (fixed & (lower != 0)).any(axis=1) | fixed.all(axis=1)
    out = dict(slow=slow, forces=np.full((n, 6), np.nan), gap=np.full(n, np.nan), time_s=np.zeros(n),
               claim=np.full(n, None, dtype=object), raw_status=np.full(n, "", dtype=object),
               message=np.full(n, "", dtype=object))
    groups = {}
    for i in np.flatnonzero(~slow).tolist():
        groups.setdefault(fixed[i].tobytes(), []).append(i)
    parts = []
    for key, idx in groups.items():
        idx = np.array(idx)
        fx = fixed[idx[0]]
        free = ~fx
        nf = int(free.sum())
        Gi, Ti = G[idx], T[idx]
        lo, hi = lower[idx][:, free], upper[idx][:, free]
        if fx.any():  # DropFixed: b − A[:, fixed] @ x_fixed (x_fixed = the lower bounds, all 0 here)
            xf = lower[idx][:, fx]
            b = Ti - (Gi[:, :, fx] @ xf[:, :, None])[:, :, 0]
            A = Gi[:, :, free]
        else:
            b, A = Ti, Gi
        # Scale (no integer variable): f_s, g_s, t_s, σ as in Scale.apply, per case
        f = np.abs(lo).max(axis=1)
        g = np.abs(A).max(axis=(1, 2))
        ok = g > 0
        gs = np.where(ok, g, 1.0)
        with np.errstate(over="ignore"):  # |b| / g beyond double precision: inf, refused by _in_range below
            f = np.maximum(f, np.abs(b).max(axis=1) / gs)
        ok &= (f > 0) & _in_range(f) & _in_range(g)
        f = np.where(ok, f, 1.0)
        t = g * f
        sigma = (_SQRT2_R * f) / _SQRT2
        ok &= _in_range(t) & _in_range(sigma)
        t, sigma = np.where(ok, t, 1.0), np.where(ok, sigma, 1.0)
        inv_f = 1.0 / f
        As = A * (1.0 / gs)[:, None, None]
        bs = b * (1.0 / t)[:, None]
        e = _SQRT2_R * (f / sigma)  # the scaled R's diagonal
        los = lo * inv_f[:, None]
        with np.errstate(over="ignore"):
            his = hi * inv_f[:, None]
        homogeneous = ~bs.any(axis=1) & ~(los > 0).any(axis=1) & ~(his < 0).any(axis=1)
        ok &= ~homogeneous & np.isfinite(los).all(axis=1)
        slow[idx[~ok]] = True
        keep = ok
        if not keep.any():
            continue
        parts.append((idx[keep], nf, As[keep], bs[keep], los[keep], his[keep], e[keep], f[keep], fx))
    if not parts:
        return out
    # the engine's padded arrays (exact_._padded), all groups in one kernel call
    k = sum(len(p[0]) for p in parts)
    G6, T3 = np.zeros((k, 3, 6)), np.zeros((k, 3))
    L6, U6, act = np.zeros((k, 6)), np.full((k, 6), np.inf), np.zeros((k, 6), dtype=bool)
    at = 0
    for idx, nf, As, bs, los, his, *_ in parts:
        s = slice(at, at + len(idx))
        G6[s, :, :nf], T3[s], L6[s, :nf], U6[s, :nf], act[s, :nf] = As, bs, los, his, True
        at += len(idx)
    start = time.perf_counter()
    try:
        if k == 1:
            res = solve_one(G6[0], T3[0], formulation="l2", lower=L6[0], upper=U6[0], active=act[0], f0=np.ones(6),
                            weights=np.ones(6), rho=0.0, tie_break=None)
        else:
            res = solve_batch(G6, T3, formulation="l2", rho=np.zeros(k), tie_break=None, lower=L6, upper=U6,
                              active=act, f0=np.ones((k, 6)), weights=np.ones((k, 6)))
    except EomoptError:
        raise
    except Exception as exc:  # the per-case path retries program by program (ForceSolver._call_backend)
        log.info("exact: the batch call raised %s; the cases take the per-case path", exc)
        for part in parts:
            slow[part[0]] = True
        return out
    elapsed = (time.perf_counter() - start) / k
    certified = (res.status == "optimal") & res.certified
    at = 0
    for idx, nf, As, bs, los, his, e, f, fx in parts:
        rows = np.arange(at, at + len(idx))
        at += len(idx)
        out["time_s"][idx] = elapsed
        good = certified[rows]
        for j in np.flatnonzero(~good).tolist():  # the engine's word on the cases it did not certify
            raw = backend._raw(None, None, res, int(rows[j]), elapsed)  # (the program is read for optimal rows only)
            i = int(idx[j])
            out["claim"][i], out["raw_status"][i], out["message"][i] = raw.status, raw.raw_status, raw.message
        x = res.forces[rows, :nf]
        p = e * e  # the scaled program's diagonal of P (one non-zero per column of R̂)
        kappa = 2.0 / p
        nu = -res.multipliers[rows, :3] / kappa[:, None]
        finite = np.isfinite(x).all(axis=1) & np.isfinite(nu).all(axis=1)
        # dual bound with the engine's multipliers (certificates.dual_bound, its first candidate)
        P = np.repeat(p[:, None], nf, axis=1)
        zeros = np.zeros((len(idx), nf))
        qt = zeros - zeros  # q − R̂ᵀr̂ with q = 0, r̂ = 0
        half = 0.5 * P * x
        value = _dot(x, half + qt) + 0.0
        c = qt + (np.swapaxes(As, 1, 2) @ nu[:, :, None])[:, :, 0]
        xb = np.minimum(np.maximum(-c / P, los), his)
        with np.errstate(invalid="ignore"):
            d = ((0.0 - _dot(nu, bs)) - 0.0) + _dot(xb, 0.5 * P * xb + c)
            gap = np.maximum(value - d, 0.0) / np.maximum(np.maximum(1.0, np.abs(value)), np.abs(d))
        closed = np.isfinite(d) & (gap <= _CLOSE)
        slow[idx[good & ~(finite & closed)]] = True
        done = good & finite & closed
        di = idx[done]
        F = np.zeros((len(di), 6))
        F[:, fx] = lower[di][:, fx]
        F[:, ~fx] = x[done] * f[done][:, None]
        out["forces"][di] = F
        out["gap"][di] = gap[done]
        out["claim"][di], out["raw_status"][di] = "optimal", "optimal (KKT certified)"
    return out


def _dot(a, b):
    """Row-wise a_i · b_i by stacked matmul (numpy's dot of each row, bit for bit)."""
    return (a[:, None, :] @ b[:, :, None])[:, 0, 0]


# --- stacked input --------------------------------------------------------------------------
def _stacked(name, value, n, width, *, default=None, kinds="fiu", dtype=float):
    """``value`` as an (n, width) array (a (width,) row is repeated); InputError naming the argument otherwise."""
    if value is None:
        return np.broadcast_to(default, (n, width))
    arr = real_array(value, name, kinds=kinds, dtype=dtype)
    if arr.shape == (width,):
        return np.broadcast_to(arr, (n, width))
    if arr.shape != (n, width):
        raise InputError(f"solve_many: {name} must have shape (N, {width}) with N = {n} (the cases of G), "
                         f"or ({width},) for every case; got {arr.shape}")
    return arr


def _first_bad(mask):
    """Index of the first case flagged in an (N,) mask."""
    return int(np.flatnonzero(mask)[0])


def problems_from_arrays(G, torque, lower=None, upper=None, active=None, f0=None) -> tuple[list, ProblemArrays]:
    """N ForceProblems from stacked arrays, validated in one pass (the checks of ForceProblem, for all cases),
    and their :class:`~eomopt.solvers.result.ProblemArrays` (the checks' arrays, made here once).

    Args:
        G: moment matrices (N·m per unit force), (N, 3, 6), columns LR, MR, SR, IR, SO, IO.
        torque: target torques T (N·m), (N, 3).
        lower, upper: force bounds (N), (N, 6) or (6,) for every case; default 0 and +inf.
        active: muscles allowed to pull, bool (N, 6) or (6,); default all.
        f0: maximal isometric forces (units of F), (N, 6) or (6,); default 1 (``activation`` only).

    Raises:
        InputError: naming the argument, the expected shape and the first bad case: a wrong
            shape, a non-numeric array, NaN or inf (G, torque, lower, f0), NaN in upper,
            lower < 0 or upper < lower, a case without an active muscle, f0 <= 0.
    """
    G = real_array(G, "G")
    if G.ndim != 3 or G.shape[1:] != (3, 6):
        raise InputError(f"solve_many: G must have shape (N, 3, 6) (N moment matrices), got {G.shape}")
    n = G.shape[0]
    T = real_array(torque, "torque")
    if T.shape != (n, 3):
        raise InputError(f"solve_many: torque must have shape (N, 3) with N = {n} (the cases of G), got {T.shape}")
    lo = _stacked("lower", lower, n, 6, default=np.zeros(6))
    up = _stacked("upper", upper, n, 6, default=np.full(6, np.inf))
    act = _stacked("active", active, n, 6, default=np.ones(6, dtype=bool), kinds="biu", dtype=bool)
    f0 = _stacked("f0", f0, n, 6, default=np.ones(6))
    checks = (
        ("G", ~np.isfinite(G).all(axis=(1, 2)), "must be finite (no NaN or inf)"),
        ("torque", ~np.isfinite(T).all(axis=1), "must be finite (no NaN or inf)"),
        ("lower", ~(np.isfinite(lo) & (lo >= 0)).all(axis=1), "must be finite and >= 0 (N)"),
        ("upper", (np.isnan(up) | (up < lo)).any(axis=1), "must be >= lower (N; +inf for no bound, never NaN)"),
        ("active", ~act.any(axis=1), "must have at least one active muscle"),
        ("f0", ~(np.isfinite(f0) & (f0 > 0)).all(axis=1), "must be positive and finite"),
    )
    values = dict(G=G, torque=T, lower=lo, upper=up, active=act, f0=f0)
    for name, bad, what in checks:
        if bad.any():
            i = _first_bad(bad)
            raise InputError(f"solve_many: {name}[{i}] {what}, got {np.asarray(values[name][i]).tolist()}")
    # validated above for every case: the problems are made without ForceProblem's per-case checks
    G, T = np.array(G, dtype=float), np.array(T, dtype=float)
    lo, up, f0 = np.array(lo, dtype=float), np.array(up, dtype=float), np.array(f0, dtype=float)
    act = np.array(act, dtype=bool)
    # ForceProblem's cached figures, for all cases at once (the same numbers: np.where and maxima)
    eff_lo, eff_up = np.where(act, lo, 0.0), np.where(act, up, 0.0)
    g = np.where(act[:, None, :], np.abs(G), 0.0).max(axis=(1, 2))
    t = np.abs(T).max(axis=1)
    scales = np.maximum(np.where(g > 0, t / np.where(g > 0, g, 1.0), 0.0), eff_lo.max(axis=1))
    scale = scales.tolist()
    primary, zero = Orientation.primary(), np.zeros(3)
    zero.setflags(write=False)
    out = []
    for i in range(n):
        p = object.__new__(ForceProblem)
        p.__dict__.update(G=G[i], torque=T[i], lower=lo[i], upper=up[i], active=act[i], f0=f0[i], motion=None,
                          orientation=primary, load="inertial", load_torque=zero, effective_lower=eff_lo[i],
                          effective_upper=eff_up[i], force_scale=scale[i])
        out.append(p)
    return out, ProblemArrays(G, T, eff_lo, eff_up, scales)
