r"""KKT certification of every answer, and Farkas certificates of infeasibility.

All figures are computed from the returned point itself, in the normalised units of
:mod:`eomopt.exact.scaling` (where ‖b‖∞ <= 1, l <= 1 and the columns have max-abs in
[½, 1)), never taken from the algorithm that produced it.

Equality-constrained problems (QP / LP): min Σ_i ½ p_i x_i² + q_i x_i s.t. A x = b,
l <= x <= u (u may be +inf), x_i = 0 for inactive i; with multipliers λ (3,) of A x = b
and the reduced gradient μ = P x + q − Aᵀλ (μ = z_l − z_u, z >= 0 the bound multipliers):

* ``primal_rel``  = ‖A x − b‖₂ / max(‖b‖₂, Σ_i ‖a_i‖ |x_i|)   (cancellation-aware);
* ``bound_rel``   = max_i violation of l <= x <= u (and of x_i = 0 when inactive) / x_s;
* ``dual_rel``    = max_{i: u_i = inf} max(0, −μ_i) / m_s  (a bound multiplier z_u would
  be needed where no upper bound exists);
* ``compl_rel``   = max_i max(z_l,i s_l,i / max(x_s, s_l,i), z_u,i s_u,i / max(x_s, s_u,i)) / m_s,
  z_l = max(μ, 0), z_u = max(−μ, 0), s_l = x − l, s_u = u − x (a multiplier against its
  slack; a slack larger than x_s leaves the multiplier itself: stationarity);
* ``gap_rel``     = (f(x) − φ(λ)) / max(|f|, |φ|, m_s x_s), with the Lagrange dual
  φ(λ) = bᵀλ + Σ_i min_{l_i<=s<=u_i} (½ p_i s² + (q_i − a_iᵀλ) s): when x is feasible,
  f(x) − f* <= f(x) − φ(λ), a proven bound on the suboptimality. The term of variable i
  in f − φ is μ_i²/(2 p_i) (QP) when x_i is free: with a tiny p_i (a muscle 1e150 times
  stronger than the others) a rounding-level μ_i would dominate it, and a bound
  multiplier of the wrong sign would make it −inf (LP). So φ takes the term of i at its
  projection μ_i = 0 wherever |μ_i| <= DUAL_RTOL m_s or μ_i has the wrong sign at a bound:
  those residuals are what ``dual_rel`` and ``compl_rel`` report, and the gap is the
  duality gap up to them;

with x_s = max(1, ‖x‖∞) and m_s = max_i (p_i x_s + |q_i| + ‖a_i‖ ‖λ‖). Box least squares
(nnls): f = ‖A x − b‖² + Σ ε_i x_i², g = ∇f, the same bound / dual / complementarity
figures with μ = g, and the gap f − φ equal to the complementarity sum.

A case is ``certified`` when every figure is finite and within its tolerance below.

Infeasibility. {A x = b, x ∈ B} is empty when some y has y·b > h(y) =
Σ_i max(l_i a_iᵀy, u_i a_iᵀy) (the support function of A·B; +inf when a_iᵀy > 0 and
u_i = inf). :func:`farkas_check` evaluates this with plain floating-point arithmetic and
accepts it only when the computed gap exceeds a bound on its own rounding error
(and a_iᵀy is below minus its rounding bound wherever u_i = inf), so an accepted
certificate is a proof for the floating-point data as given. The gap / ‖y‖ is then a
proven lower bound on ‖A x − b‖ over the box.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.exact.jit import jit
from eomopt.exact.layout import D_A, D_B, D_L, D_NRM, D_P, D_Q, D_U, IW_PERM, W_N, W_QTB, W_R, W_RHS, W_W3
from eomopt.exact.linalg import lstsq_small

#: Tolerances of the certificate (relative, see module docstring).
PRIMAL_RTOL = 1e-12
BOUND_RTOL = 1e-12
DUAL_RTOL = 1e-12
COMPL_RTOL = 1e-12
GAP_RTOL = 1e-10
#: Order of the figures in a figures array.
FIGURES = ("primal_residual_rel", "bound_violation", "dual_infeasibility", "complementarity", "gap")

_EPS = 2.0**-52
#: The tilt's constants: copies of :data:`eomopt.checks.TILT_ZERO`, ``TILT_STEP`` and ``TILT_ATOL``
#: (numba compiles globals in, and the engine's cache stamp covers eomopt/exact only, so the kernel
#: keeps its own copy; tests/test_checks.py asserts they are equal).
TILT_ZERO = 1e-9
TILT_STEP = 1e-3
TILT_ATOL = 1e-9


@jit
def within_tolerances(W, figrow):
    """True when the five figures in W[figrow, 0:5] are finite and within their tolerances."""
    return (W[figrow, 0] <= PRIMAL_RTOL and W[figrow, 1] <= BOUND_RTOL and W[figrow, 2] <= DUAL_RTOL
            and W[figrow, 3] <= COMPL_RTOL and abs(W[figrow, 4]) <= GAP_RTOL)


@jit
def kkt_figures(D, W, am, xrow, lrow, lcol, figrow):
    """KKT figures (module docstring) of x = W[xrow] and λ = W[lrow, lcol:lcol+3] for the
    problem in D (p = D_P, q = D_Q), into W[figrow, 0:5]; returns certified."""
    n = D.shape[1]
    l0, l1, l2 = W[lrow, lcol], W[lrow, lcol + 1], W[lrow, lcol + 2]
    lnorm = math.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
    b0, b1, b2 = D[D_B, 0], D[D_B, 1], D[D_B, 2]
    bnorm = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    r0, r1, r2 = -b0, -b1, -b2
    den = 0.0
    xs = 1.0
    for i in range(n):
        xs = max(xs, abs(W[xrow, i]))
    ms = 0.0
    for i in range(n):
        if (am >> i) & 1:
            xi = W[xrow, i]
            a0, a1, a2 = D[D_A, i], D[D_A + 1, i], D[D_A + 2, i]
            r0 += a0 * xi
            r1 += a1 * xi
            r2 += a2 * xi
            an = D[D_NRM, i]
            den += an * abs(xi)
            ms = max(ms, D[D_P, i] * xs + abs(D[D_Q, i]) + an * lnorm)
    rn = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    den = max(den, bnorm)
    W[figrow, 0] = rn / den if den > 0.0 else rn
    if ms == 0.0:
        ms = 1.0
    bviol = 0.0
    dual = 0.0
    comp = 0.0
    f = 0.0
    phi = b0 * l0 + b1 * l1 + b2 * l2
    for i in range(n):
        xi = W[xrow, i]
        if not (am >> i) & 1:
            bviol = max(bviol, abs(xi))
            continue
        li, ui, pi, qi = D[D_L, i], D[D_U, i], D[D_P, i], D[D_Q, i]
        bviol = max(bviol, max(li - xi, xi - ui))
        at = D[D_A, i] * l0 + D[D_A + 1, i] * l1 + D[D_A + 2, i] * l2
        mu = pi * xi + qi - at
        f += 0.5 * pi * xi * xi + qi * xi
        # complementarity of the bound multipliers z_l = max(μ, 0), z_u = max(−μ, 0) with their
        # slacks, each relative to max(x_s, slack): a huge slack leaves |μ| / m_s (stationarity)
        sl = abs(xi - li)
        cc = max(mu, 0.0) * sl / max(xs, sl)
        if ui == np.inf:
            dual = max(dual, -mu)
        else:
            su = abs(ui - xi)
            cc = max(cc, max(-mu, 0.0) * su / max(xs, su))
        comp = max(comp, cc)
        d = qi - at
        if (xi == li and mu < 0.0) or (xi == ui and mu > 0.0) or abs(mu) <= DUAL_RTOL * ms:
            sv = xi  # φ's term at the projection μ_i = 0 (see the module docstring)
        elif pi > 0.0:
            sv = min(max(-d / pi, li), ui)
        elif d >= 0.0:
            sv = li
        elif ui < np.inf:
            sv = ui
        else:
            sv = xi  # φ = −inf there: a dual infeasibility, reported by dual_rel
        phi += 0.5 * pi * sv * sv + d * sv
    W[figrow, 1] = max(bviol, 0.0) / xs
    W[figrow, 2] = max(dual, 0.0) / ms
    W[figrow, 3] = comp / ms
    W[figrow, 4] = (f - phi) / max(max(abs(f), abs(phi)), ms * xs)
    return within_tolerances(W, figrow)


@jit
def lsq_figures(D, W, am, xrow, epsrow, figrow):
    """Figures of x = W[xrow] for min ‖A x − b‖² + Σ ε x² over the box (ε = D[epsrow]);
    returns certified. fig[0] (primal) is 0: the problem has no equality constraint."""
    n = D.shape[1]
    b0, b1, b2 = D[D_B, 0], D[D_B, 1], D[D_B, 2]
    bnorm = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    r0, r1, r2 = -b0, -b1, -b2
    xs = 1.0
    for i in range(n):
        xs = max(xs, abs(W[xrow, i]))
    tot = 0.0
    amax = 0.0
    emax = 0.0
    for i in range(n):
        if (am >> i) & 1:
            xi = W[xrow, i]
            a0, a1, a2 = D[D_A, i], D[D_A + 1, i], D[D_A + 2, i]
            r0 += a0 * xi
            r1 += a1 * xi
            r2 += a2 * xi
            an = D[D_NRM, i]
            tot += an * abs(xi)
            amax = max(amax, an)
            emax = max(emax, D[epsrow, i])
    gs = 2.0 * (amax * max(bnorm, tot) + emax * xs)
    if gs == 0.0:
        gs = 1.0
    f = r0 * r0 + r1 * r1 + r2 * r2
    bviol = 0.0
    dual = 0.0
    comp = 0.0
    gap = 0.0
    for i in range(n):
        xi = W[xrow, i]
        if not (am >> i) & 1:
            bviol = max(bviol, abs(xi))
            continue
        li, ui, ei = D[D_L, i], D[D_U, i], D[epsrow, i]
        bviol = max(bviol, max(li - xi, xi - ui))
        f += ei * xi * xi
        g = 2.0 * (D[D_A, i] * r0 + D[D_A + 1, i] * r1 + D[D_A + 2, i] * r2 + ei * xi)
        sl, su = abs(xi - li), abs(ui - xi)
        if ui == np.inf:
            dual = max(dual, -g)
            raw = max(g, 0.0) * sl
            cc = raw / max(xs, sl)
        else:
            raw = max(g, 0.0) * sl + max(-g, 0.0) * su
            cc = max(max(g, 0.0) * sl / max(xs, sl), max(-g, 0.0) * su / max(xs, su))
        comp = max(comp, cc)
        if abs(g) > DUAL_RTOL * gs:  # the gap up to the reported residuals, as for the QP
            gap += raw
    W[figrow, 0] = 0.0
    W[figrow, 1] = max(bviol, 0.0) / xs
    W[figrow, 2] = max(dual, 0.0) / gs
    W[figrow, 3] = comp / gs
    W[figrow, 4] = gap / max(f, gs * xs)
    return within_tolerances(W, figrow)


@jit
def farkas_check(D, am, y0, y1, y2):
    """Check y·b > h(y) with a rounding guard (module docstring).

    Returns (valid, gap) with gap = (y·b − h(y)) / ‖y‖ (units of b), a proven lower bound
    on ‖A x − b‖ over the box when valid; gap is −inf when h(y) = +inf.
    """
    n = D.shape[1]
    ynorm = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    if not (ynorm > 0.0 and ynorm < np.inf):
        return False, np.nan
    yb = y0 * D[D_B, 0] + y1 * D[D_B, 1] + y2 * D[D_B, 2]
    err = abs(y0 * D[D_B, 0]) + abs(y1 * D[D_B, 1]) + abs(y2 * D[D_B, 2])
    h = 0.0
    valid = True
    for i in range(n):
        if not (am >> i) & 1:
            continue
        a0, a1, a2 = D[D_A, i], D[D_A + 1, i], D[D_A + 2, i]
        c = a0 * y0 + a1 * y1 + a2 * y2
        cabs = abs(a0 * y0) + abs(a1 * y1) + abs(a2 * y2)
        cerr = 4.0 * _EPS * cabs
        ui = D[D_U, i]
        if ui == np.inf:
            if c > 0.0:
                return False, -np.inf
            if c > -cerr:
                valid = False  # touching a column without an upper bound: its sign is not proven
                continue
            h += c * D[D_L, i]
            err += (cabs + abs(c)) * D[D_L, i]
        else:
            h += max(c * D[D_L, i], c * ui)
            # a sign that rounding could flip makes the bound that counts uncertain: charge u
            err += (cabs + abs(c)) * (ui if c > -cerr else D[D_L, i])
    gap = yb - h
    return bool(valid and gap > 8.0 * _EPS * err), gap / ynorm


@jit
def tilt(D, am, W, IW, y0, y1, y2, bounded_too=False):
    """Make y·a_i strictly negative where a_i is touched and has no upper bound (:func:`eomopt.checks.tilt`).

    For K = {i : u_i = inf, a_iᵀy / ‖a_i‖ > −TILT_ZERO ‖y‖} (with ``bounded_too``, touched
    columns with an upper bound as well: their rounding-level y·a_i times a large u_i can
    exceed a tiny gap), finds w with
    a_kᵀw / ‖a_k‖ = −1 (k ∈ K) and returns y + η w, η = 1e-3 × room / ‖w‖, where room is
    the smallest of ‖y‖, the other columns' −a_iᵀy / ‖a_i‖ and y·b / ‖b‖. Returns
    (False, y) when K is empty or its equations have no solution.
    """
    n = D.shape[1]
    ynorm = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    b0, b1, b2 = D[D_B, 0], D[D_B, 1], D[D_B, 2]
    bnorm = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    if not (ynorm > 0.0) or not (bnorm > 0.0):
        return False, y0, y1, y2
    room = min(ynorm, (y0 * b0 + y1 * b1 + y2 * b2) / bnorm)
    nk = 0
    for i in range(n):
        if not (am >> i) & 1 or (D[D_U, i] < np.inf and not bounded_too):
            continue
        a0, a1, a2 = D[D_A, i], D[D_A + 1, i], D[D_A + 2, i]
        an = D[D_NRM, i]
        if an == 0.0:
            continue
        c = (a0 * y0 + a1 * y1 + a2 * y2) / an
        if c > -TILT_ZERO * ynorm and (D[D_U, i] == np.inf or abs(c) <= TILT_ZERO * ynorm):
            W[W_N + nk, 0], W[W_N + nk, 1], W[W_N + nk, 2] = a0 / an, a1 / an, a2 / an
            W[W_RHS, nk] = -1.0
            nk += 1
        else:
            room = min(room, -c)
    if nk == 0 or not (room > 0.0):
        return False, y0, y1, y2
    if nk == 1:  # least-norm w with n·w = -1
        w0, w1, w2 = -W[W_N, 0], -W[W_N, 1], -W[W_N, 2]
    elif nk == 2:  # w = a (n1 + n2), a = -1 / (1 + n1·n2)
        cc = W[W_N, 0] * W[W_N + 1, 0] + W[W_N, 1] * W[W_N + 1, 1] + W[W_N, 2] * W[W_N + 1, 2]
        if not (1.0 + cc > 1e-12):
            return False, y0, y1, y2
        a = -1.0 / (1.0 + cc)
        w0 = a * (W[W_N, 0] + W[W_N + 1, 0])
        w1 = a * (W[W_N, 1] + W[W_N + 1, 1])
        w2 = a * (W[W_N, 2] + W[W_N + 1, 2])
    else:
        lstsq_small(nk, 3, W, W_N, W_RHS, W_W3, W_R, W_QTB, IW, IW_PERM, 1e-12)
        w0, w1, w2 = W[W_W3, 0], W[W_W3, 1], W[W_W3, 2]
    for j in range(nk):
        if abs(W[W_N + j, 0] * w0 + W[W_N + j, 1] * w1 + W[W_N + j, 2] * w2 + 1.0) > TILT_ATOL:
            return False, y0, y1, y2
    wn = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if not (wn > 0.0):
        return False, y0, y1, y2
    eta = TILT_STEP * room / wn
    return True, y0 + eta * w0, y1 + eta * w1, y2 + eta * w2


@jit
def certify_infeasible(D, am, W, IW, y0, y1, y2, outrow, outcol):
    """A proven Farkas certificate from a candidate y (e.g. the nnls residual b − A x*).

    Tries y itself, then y tilted (:func:`tilt`) by η, η/16, η/256 against the touched
    columns without an upper bound, then against every touched column. The accepted
    certificate, scaled to unit norm, goes to W[outrow, outcol:outcol+3]. Returns
    (valid, gap) as :func:`farkas_check`.
    """
    ok, gap = farkas_check(D, am, y0, y1, y2)
    for attempt in range(2):
        if ok:
            break
        tilted, t0, t1, t2 = tilt(D, am, W, IW, y0, y1, y2, attempt == 1)
        if tilted:
            for shrink in range(3):
                f = 16.0**-shrink
                z0, z1, z2 = y0 + f * (t0 - y0), y1 + f * (t1 - y1), y2 + f * (t2 - y2)
                ok, g2 = farkas_check(D, am, z0, z1, z2)
                if ok:
                    y0, y1, y2, gap = z0, z1, z2, g2
                    break
    if not ok:
        return False, gap
    yn = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    W[outrow, outcol], W[outrow, outcol + 1], W[outrow, outcol + 2] = y0 / yn, y1 / yn, y2 / yn
    return True, gap


@jit
def cone_proof_mask(D, am, y0, y1, y2):
    """For the cone (l = 0, u = inf): the active columns on which y passes the Farkas check,
    and the check's gap. A set S is proven unbalanced by y iff S ⊆ mask and ``ok``.

    Returns (mask, ok, gap) with gap = y·b / ‖y‖ (h = 0 on the cone) and ok = gap exceeds
    its rounding guard, exactly as :func:`farkas_check` decides column by column.
    """
    ynorm = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    if not (ynorm > 0.0 and ynorm < np.inf):
        return 0, False, np.nan
    yb = y0 * D[D_B, 0] + y1 * D[D_B, 1] + y2 * D[D_B, 2]
    err = abs(y0 * D[D_B, 0]) + abs(y1 * D[D_B, 1]) + abs(y2 * D[D_B, 2])
    mask = 0
    for i in range(D.shape[1]):
        if not (am >> i) & 1:
            continue
        a0, a1, a2 = D[D_A, i], D[D_A + 1, i], D[D_A + 2, i]
        c = a0 * y0 + a1 * y1 + a2 * y2
        cabs = abs(a0 * y0) + abs(a1 * y1) + abs(a2 * y2)
        if c <= 0.0 and not (c > -4.0 * _EPS * cabs):
            mask |= 1 << i
    return mask, bool(yb > 8.0 * _EPS * err), yb / ynorm
