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

from eomopt.errors import EomoptError
from eomopt.solvers.backends.exact_ import ExactBackend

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
    return (isinstance(solver.backend, ExactBackend) and solver.backend.kernel == "l2" and form.kernel == "l2"
            and form.name == "l2" and form.polish is None and not solver.settings.options)


def _in_range(v):
    return (v >= _TINY) & (v <= _HUGE)


def solve_l2(backend, G, T, lower, upper):
    """The raw answers of N l2 problems (arrays G (N, 3, 6), T (N, 3), effective bounds (N, 6)).

    Returns:
        dict of arrays: ``slow`` (N,) bool, the cases left to the per-case path; for the others
        ``forces`` (N, 6), ``gap`` (N,), ``claim`` / ``raw_status`` / ``message`` (lists) and
        ``time_s`` (N,), as the per-case path gives them.
    """
    from eomopt.exact import solve_batch, solve_one

    n = G.shape[0]
    fixed = lower == upper
    slow = (fixed & (lower != 0)).any(axis=1) | fixed.all(axis=1)
    out = dict(slow=slow, forces=np.full((n, 6), np.nan), gap=np.full(n, np.nan), time_s=np.zeros(n),
               claim=[None] * n, raw_status=[""] * n, message=[""] * n)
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
            raw = backend._raw(None, None, res, int(rows[j]), elapsed)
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
        for i in di.tolist():
            out["claim"][i], out["raw_status"][i] = "optimal", "optimal (KKT certified)"
    return out


def _dot(a, b):
    """Row-wise a_i · b_i by stacked matmul (numpy's dot of each row, bit for bit)."""
    return (a[:, None, :] @ b[:, :, None])[:, 0, 0]
