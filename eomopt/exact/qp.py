r"""Separable strictly convex QP with three equality rows, solved exactly, for one case.

.. math::

    \min_x \sum_i \tfrac12 p_i x_i^2 + q_i x_i
    \quad\text{s.t.}\quad A x = b,\; l \le x \le u,\; x_i = 0 \text{ for inactive } i,

with p > 0, A (3×6) the normalised moment matrix (:mod:`eomopt.exact.scaling`). It covers
``l2`` (p = 2, q = 0), ``activation`` (p_i = 2/F0_i²) and ``elastic`` (q = ρ).

Method: a semismooth Newton method on the dual, i.e. the primal–dual active-set method.
The dual function φ(λ) = bᵀλ + Σ_i min_{l_i<=s<=u_i} (½ p_i s² + (q_i − a_iᵀλ) s) is concave,
piecewise quadratic and C¹ in the multiplier λ ∈ R³, with gradient b − A x(λ) where
x_i(λ) = clip((a_iᵀλ − q_i)/p_i, l_i, u_i). A Newton step from λ is exactly the solution of
the equality system of the *state* of λ (each variable free, at its lower or at its
upper bound): x_F = P_F⁻¹(A_Fᵀλ − q_F), x_B at their bounds, A x = b, i.e. the 3×3 system

.. math::  \Big(\sum_{i\in F} a_i a_i^\top / p_i\Big)\,\lambda
           = b - \sum_{i\in B} a_i x_i + \sum_{i\in F} a_i q_i / p_i .

The iteration stops when the state of the new λ is the state it was computed from: the
KKT conditions then hold exactly (up to the rounding of one 3×3 solve, improved by one
step of iterative refinement). Why this method: the dual has only three unknowns, each
step is one 3×3 Cholesky solve, the iteration is finite in practice (2–4 steps from the
pseudo-inverse start) and it *ends on an exact active set*, which an interior-point or
first-order method never does. After :data:`DAMP_AFTER` steps an Armijo line search on φ
guards against cycling (a damped semismooth Newton method on a concave function).

When the p_i of the active muscles differ by more than :data:`FAST_SPREAD` (e.g. strengths
1e9 apart), the 3×3 dual matrix is ill-conditioned although the problem is not; when
some |q_i| / p_i exceeds it (elastic with ρ far above the forces, e.g. a torque of
1e-100 N·m), x = (aᵀλ − q)/p cancels. Then each state's equality system is solved
instead as the (|F|+3)-square KKT system in x̂ and λ by LU with partial pivoting
(``robust`` path).

Safeguards, in order, when the Newton iteration does not end certified:

1. feasibility: the exact bounded least squares (:mod:`eomopt.exact.lsq`, ε = 0); a
   residual above :data:`INFEAS_RTOL` gives the Farkas candidate y = b − A x*, accepted
   only when :func:`eomopt.exact.certify.certify_infeasible` proves it;
2. enumeration: every state whose free columns span the range of A (the optimum has one:
   at an extreme point of the optimal dual set, see the module tests), solved exactly, the
   one with the smallest KKT violation kept;
3. the Farkas candidate again, however small the residual;
4. otherwise :data:`QP_FAILED`; the caller falls back to a general solver.

Rank-deficient A (one or two active muscles, parallel or zero columns): the rows are
first rotated onto an orthonormal basis of the span of the active columns
(:func:`eomopt.exact.linalg.range_basis`); the dual then has r <= 3 components.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.exact.certify import certify_infeasible, kkt_figures
from eomopt.exact.jit import jit
from eomopt.exact.layout import (
    D_B,
    D_L,
    D_P,
    D_Q,
    D_U,
    IW_EV,
    W_AT,
    W_BT,
    W_EVT,
    W_FIG,
    W_FIG2,
    W_K,
    W_LAM,
    W_LT,
    W_PC,
    W_Q,
    W_RK,
    W_SK,
    W_X,
    W_XE,
    W_XT,
)
from eomopt.exact.linalg import lu_solve, range_basis, sym3_solve, working_rows
from eomopt.exact.lsq import exact_residual

#: Unit columns closer than this to the span of others are dependent (rank of A).
RANK_RTOL = 1e-12
#: Hadamard ratio of a state's dual matrix below which its free columns do not span.
PIVOT_RTOL = 1e-14
#: Hadamard ratio of the all-free dual matrix below which the rank of A is examined.
RANK_SCREEN = 1e-8
#: Relative pivot of the robust KKT LU.
LU_RTOL = 1e-15
#: Newton steps allowed before the safeguards.
MAX_NEWTON = 40
#: Newton steps taken without line search (pure primal–dual active set).
DAMP_AFTER = 8
#: max p / min p above which each state is solved by the KKT LU.
FAST_SPREAD = 1e6
#: Relative least-squares residual above which infeasibility is tried first.
INFEAS_RTOL = 1e-9

#: Return codes.
QP_OPTIMAL, QP_INFEASIBLE, QP_FAILED = 0, 1, 2
#: Which path produced the answer.
METHOD_NEWTON, METHOD_ENUMERATION, METHOD_FARKAS, METHOD_NONE = 0, 1, 2, 3


@jit
def _precompute(D, W, am):
    """Per-column products of the working rows (W_AT) used by every state solve, into W rows
    W_PC..: 1/p, q/p, the six entries of a aᵀ/p and a/p (zero for inactive columns)."""
    n = D.shape[1]
    for i in range(n):
        if (am >> i) & 1:
            w = 1.0 / D[D_P, i]
            a0, a1, a2 = W[W_AT, i], W[W_AT + 1, i], W[W_AT + 2, i]
            W[W_PC, i] = w
            W[W_PC + 1, i] = D[D_Q, i] * w
            W[W_PC + 2, i] = a0 * a0 * w
            W[W_PC + 3, i] = a0 * a1 * w
            W[W_PC + 4, i] = a0 * a2 * w
            W[W_PC + 5, i] = a1 * a1 * w
            W[W_PC + 6, i] = a1 * a2 * w
            W[W_PC + 7, i] = a2 * a2 * w
            W[W_PC + 8, i] = a0 * w
            W[W_PC + 9, i] = a1 * w
            W[W_PC + 10, i] = a2 * w
        else:
            for j in range(11):
                W[W_PC + j, i] = 0.0


@jit
def _dual_matrix(W, mask, r):
    """Σ_{i in mask} a_i a_iᵀ / p_i (6 entries), with identity rows/columns beyond r."""
    n = 6
    m00 = m01 = m02 = m11 = m12 = m22 = 0.0
    for i in range(n):
        if (mask >> i) & 1:
            m00 += W[W_PC + 2, i]
            m01 += W[W_PC + 3, i]
            m02 += W[W_PC + 4, i]
            m11 += W[W_PC + 5, i]
            m12 += W[W_PC + 6, i]
            m22 += W[W_PC + 7, i]
    if r < 3:
        m22, m02, m12 = 1.0, 0.0, 0.0
    if r < 2:
        m11, m01, m12 = 1.0, 0.0, 0.0
    if r < 1:
        m00, m01, m02 = 1.0, 0.0, 0.0
    return m00, m01, m02, m11, m12, m22


@jit
def _solve_state(D, W, am, r, free, upm, robust, xrow):
    """Solve the equality system of one state (free mask, upper mask): x into W[xrow],
    returns (ok, λ̃0, λ̃1, λ̃2); ok is False when the free columns do not span R^r."""
    n = D.shape[1]
    c0, c1, c2 = W[W_BT, 0], W[W_BT, 1], W[W_BT, 2]
    k = 0
    for i in range(n):
        if not (am >> i) & 1:
            W[xrow, i] = 0.0
        elif (free >> i) & 1:
            k += 1
        else:
            xb = D[D_U, i] if (upm >> i) & 1 else D[D_L, i]
            W[xrow, i] = xb
            if xb != 0.0:
                c0 -= W[W_AT, i] * xb
                c1 -= W[W_AT + 1, i] * xb
                c2 -= W[W_AT + 2, i] * xb
    if not robust:
        m00, m01, m02, m11, m12, m22 = _dual_matrix(W, free, r)
        for i in range(n):
            if (free >> i) & 1:
                qp = W[W_PC + 1, i]
                if qp != 0.0:
                    c0 += W[W_AT, i] * qp
                    c1 += W[W_AT + 1, i] * qp
                    c2 += W[W_AT + 2, i] * qp
        if r < 3:
            c2 = 0.0
        if r < 2:
            c1 = 0.0
        if r < 1:
            c0 = 0.0
        ok, l0, l1, l2 = sym3_solve(m00, m01, m02, m11, m12, m22, c0, c1, c2, PIVOT_RTOL)
        if not ok:
            return False, 0.0, 0.0, 0.0
        for i in range(n):
            if (free >> i) & 1:
                W[xrow, i] = W[W_PC + 8, i] * l0 + W[W_PC + 9, i] * l1 + W[W_PC + 10, i] * l2 - W[W_PC + 1, i]
        return True, l0, l1, l2
    # robust: the KKT system [P_F  -A_Fᵀ; A_F  0] [x_F; λ/s] = [-q_F/s; c] by LU, the
    # objective divided by s = max(1, |q_F|) so that a dominant linear term does not swamp x
    sq = 1.0
    for i in range(n):
        if (free >> i) & 1:
            sq = max(sq, abs(D[D_Q, i]))
    m = k + r
    for a in range(m):
        for j in range(m):
            W[W_K + a, j] = 0.0
    jj = 0
    for i in range(n):
        if (free >> i) & 1:
            W[W_K + jj, jj] = D[D_P, i] / sq
            for a in range(r):
                W[W_K + jj, k + a] = -W[W_AT + a, i]
                W[W_K + k + a, jj] = W[W_AT + a, i]
            W[W_RK, jj] = -D[D_Q, i] / sq
            jj += 1
    if r > 0:
        W[W_RK, k] = c0
    if r > 1:
        W[W_RK, k + 1] = c1
    if r > 2:
        W[W_RK, k + 2] = c2
    if m > 0 and not lu_solve(m, W, W_K, W_RK, W_SK, LU_RTOL):
        return False, 0.0, 0.0, 0.0
    jj = 0
    for i in range(n):
        if (free >> i) & 1:
            W[xrow, i] = W[W_SK, jj]
            jj += 1
    l0 = W[W_SK, k] * sq if r > 0 else 0.0
    l1 = W[W_SK, k + 1] * sq if r > 1 else 0.0
    l2 = W[W_SK, k + 2] * sq if r > 2 else 0.0
    return True, l0, l1, l2


@jit
def _grad(D, W, am, r, l0, l1, l2):
    """∇φ(λ̃) = b − A x(λ̃), zero beyond row r."""
    n = D.shape[1]
    g0, g1, g2 = W[W_BT, 0], W[W_BT, 1], W[W_BT, 2]
    for i in range(n):
        if (am >> i) & 1:
            s = (W[W_AT, i] * l0 + W[W_AT + 1, i] * l1 + W[W_AT + 2, i] * l2 - D[D_Q, i]) / D[D_P, i]
            s = min(max(s, D[D_L, i]), D[D_U, i])
            g0 -= W[W_AT, i] * s
            g1 -= W[W_AT + 1, i] * s
            g2 -= W[W_AT + 2, i] * s
    if r < 3:
        g2 = 0.0
    if r < 2:
        g1 = 0.0
    return g0, g1, g2


@jit
def _state(D, W, am, l0, l1, l2, solved_free, use_x):
    """State (free mask, upper mask) of λ̃; variables free in the last solve are judged by
    their x (W_XT), the others by the sign of a_iᵀλ̃ − q_i − p_i × bound."""
    n = D.shape[1]
    free = 0
    upm = 0
    for i in range(n):
        if not (am >> i) & 1:
            continue
        if use_x and (solved_free >> i) & 1:
            v = W[W_XT, i]
            if v <= D[D_L, i]:
                continue
            if v >= D[D_U, i]:
                upm |= 1 << i
            else:
                free |= 1 << i
            continue
        g = W[W_AT, i] * l0 + W[W_AT + 1, i] * l1 + W[W_AT + 2, i] * l2 - D[D_Q, i]
        if g - D[D_P, i] * D[D_L, i] <= 0.0:
            continue
        if D[D_U, i] < np.inf and g - D[D_P, i] * D[D_U, i] >= 0.0:
            upm |= 1 << i
        else:
            free |= 1 << i
    return free, upm


@jit
def _null_direction(W, free, r, g0, g1, g2):
    """Part of g orthogonal to the span of the free columns (Gram–Schmidt), zero beyond row r.

    Along it the free variables do not move and φ rises linearly until a bound variable
    enters: the ascent direction of a state whose free columns do not span R^r.
    """
    if r < 3:
        g2 = 0.0
    if r < 2:
        g1 = 0.0
    e = 0
    e10 = e11 = e12 = e20 = e21 = e22 = 0.0
    for i in range(6):
        if not (free >> i) & 1:
            continue
        v0, v1, v2 = W[W_AT, i], W[W_AT + 1, i], W[W_AT + 2, i]
        vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        if vn == 0.0:
            continue
        v0, v1, v2 = v0 / vn, v1 / vn, v2 / vn
        if e >= 1:
            d = v0 * e10 + v1 * e11 + v2 * e12
            v0, v1, v2 = v0 - d * e10, v1 - d * e11, v2 - d * e12
        if e >= 2:
            d = v0 * e20 + v1 * e21 + v2 * e22
            v0, v1, v2 = v0 - d * e20, v1 - d * e21, v2 - d * e22
        vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        if vn <= RANK_RTOL:
            continue
        if e == 0:
            e10, e11, e12 = v0 / vn, v1 / vn, v2 / vn
            e = 1
        elif e == 1:
            e20, e21, e22 = v0 / vn, v1 / vn, v2 / vn
            e = 2
        else:
            return 0.0, 0.0, 0.0
    if e >= 1:
        d = g0 * e10 + g1 * e11 + g2 * e12
        g0, g1, g2 = g0 - d * e10, g1 - d * e11, g2 - d * e12
    if e >= 2:
        d = g0 * e20 + g1 * e21 + g2 * e22
        g0, g1, g2 = g0 - d * e20, g1 - d * e21, g2 - d * e22
    return g0, g1, g2


@jit
def _line_search(D, W, IW, am, l0, l1, l2, d0, d1, d2, g0, g1, g2):
    """Exact maximisation of φ(λ̃ + t d) over t >= 0 (φ is concave piecewise quadratic along the line).

    Walks the breakpoints where a variable enters or leaves its bounds (event times in
    W row W_EVT, their variables in IW row IW_EV). Returns (t*, free, upm, unbounded): the
    maximiser, the state on the segment containing it, and True when φ increases without
    bound along d (then the primal problem is infeasible).
    """
    n = D.shape[1]
    free = 0
    upm = 0
    slope = 0.0
    nev = 0
    for i in range(n):
        if not (am >> i) & 1:
            continue
        p = D[D_P, i]
        sig = W[W_AT, i] * l0 + W[W_AT + 1, i] * l1 + W[W_AT + 2, i] * l2 - D[D_Q, i]
        dl = W[W_AT, i] * d0 + W[W_AT + 1, i] * d1 + W[W_AT + 2, i] * d2
        lo, hi = p * D[D_L, i], p * D[D_U, i]
        if dl > 0.0:
            if sig < lo:
                W[W_EVT, nev], IW[IW_EV, nev] = (lo - sig) / dl, i
                nev += 1
                if hi < np.inf:
                    W[W_EVT, nev], IW[IW_EV, nev] = (hi - sig) / dl, i
                    nev += 1
            elif sig < hi:
                free |= 1 << i
                slope -= dl * dl / p
                if hi < np.inf:
                    W[W_EVT, nev], IW[IW_EV, nev] = (hi - sig) / dl, i
                    nev += 1
            else:
                upm |= 1 << i
        elif dl < 0.0:
            if sig > hi:
                upm |= 1 << i
                W[W_EVT, nev], IW[IW_EV, nev] = (hi - sig) / dl, i
                nev += 1
                W[W_EVT, nev], IW[IW_EV, nev] = (lo - sig) / dl, i
                nev += 1
            elif sig > lo:
                free |= 1 << i
                slope -= dl * dl / p
                W[W_EVT, nev], IW[IW_EV, nev] = (lo - sig) / dl, i
                nev += 1
        else:
            if sig > lo and sig < hi:
                free |= 1 << i
            elif sig >= hi:
                upm |= 1 << i
    for a in range(1, nev):  # insertion sort of the events by time
        tv, iv = W[W_EVT, a], IW[IW_EV, a]
        c = a - 1
        while c >= 0 and W[W_EVT, c] > tv:
            W[W_EVT, c + 1], IW[IW_EV, c + 1] = W[W_EVT, c], IW[IW_EV, c]
            c -= 1
        W[W_EVT, c + 1], IW[IW_EV, c + 1] = tv, iv
    slope_d = g0 * d0 + g1 * d1 + g2 * d2
    if not (slope_d > 0.0):
        return 0.0, free, upm, False
    tprev = 0.0
    for e in range(nev):
        te = W[W_EVT, e]
        if slope < 0.0 and slope_d + slope * (te - tprev) <= 0.0:
            return tprev - slope_d / slope, free, upm, False
        slope_d += slope * (te - tprev)
        tprev = te
        i = IW[IW_EV, e]
        dl = W[W_AT, i] * d0 + W[W_AT + 1, i] * d1 + W[W_AT + 2, i] * d2
        if (free >> i) & 1:  # leaves through a bound
            free &= ~(1 << i)
            slope += dl * dl / D[D_P, i]
            if dl > 0.0:
                upm |= 1 << i
        else:  # enters the interior
            free |= 1 << i
            upm &= ~(1 << i)
            slope -= dl * dl / D[D_P, i]
    if slope < 0.0:
        return tprev - slope_d / slope, free, upm, False
    return np.inf, free, upm, True


@jit
def _enumerate(D, W, am, r):
    """Best state over all free sets spanning R^r (smallest KKT violation), each solved by the
    robust KKT LU; x into W_XE, λ̃ into W_LT columns 6–8. Returns the violation (inf: none)."""
    n = D.shape[1]
    xs = 1.0
    for i in range(n):
        if (am >> i) & 1:
            xs = max(xs, abs(D[D_L, i]))
    best = np.inf
    for F in range(1, 1 << n):
        if F & ~am:
            continue
        cnt = 0
        for i in range(n):
            cnt += (F >> i) & 1
        if cnt < r:
            continue
        fin = 0
        nfin = 0
        for i in range(n):
            if (am >> i) & 1 and not (F >> i) & 1 and D[D_U, i] < np.inf:
                fin |= 1 << i
                nfin += 1
        for assign in range(1 << nfin):
            upm = 0
            bit = 0
            for i in range(n):
                if (fin >> i) & 1:
                    if (assign >> bit) & 1:
                        upm |= 1 << i
                    bit += 1
            ok, l0, l1, l2 = _solve_state(D, W, am, r, F, upm, True, W_XT)
            if not ok:
                break  # singularity depends on F only
            ms = 0.0
            ln = math.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
            for i in range(n):
                if (am >> i) & 1:
                    ms = max(ms, D[D_P, i] * xs + abs(D[D_Q, i]) + ln)
            v = 0.0
            for i in range(n):
                if not (am >> i) & 1:
                    continue
                if (F >> i) & 1:
                    v = max(v, max(D[D_L, i] - W[W_XT, i], W[W_XT, i] - D[D_U, i]) / xs)
                else:
                    g = W[W_AT, i] * l0 + W[W_AT + 1, i] * l1 + W[W_AT + 2, i] * l2 - D[D_Q, i]
                    if (upm >> i) & 1:
                        v = max(v, (D[D_P, i] * D[D_U, i] - g) / ms)
                    else:
                        v = max(v, (g - D[D_P, i] * D[D_L, i]) / ms)
            if v < best:
                best = v
                for i in range(n):
                    W[W_XE, i] = min(max(W[W_XT, i], D[D_L, i]), D[D_U, i]) if (am >> i) & 1 else 0.0
                W[W_LT, 6], W[W_LT, 7], W[W_LT, 8] = l0, l1, l2
                if best <= 0.0:
                    return best
    return best


@jit
def _store_lambda(W, r, l0, l1, l2, row, col):
    """λ = Q λ̃ (unrotate) into W[row, col:col+3]."""
    if r == 3:
        W[row, col], W[row, col + 1], W[row, col + 2] = l0, l1, l2
        return
    for a in range(3):
        W[row, col + a] = (W[W_Q + a, 0] * l0 if r > 0 else 0.0) + (W[W_Q + a, 1] * l1 if r > 1 else 0.0)


@jit
def _infeasible(W, n, gap):
    for i in range(n):
        W[W_X, i] = np.nan
    W[W_LAM, 0] = W[W_LAM, 1] = W[W_LAM, 2] = np.nan
    W[W_FIG, 0] = W[W_FIG, 1] = W[W_FIG, 2] = W[W_FIG, 3] = np.nan
    W[W_FIG, 4] = gap


@jit
def prove_infeasible(D, W, IW, am, min_rel):
    """Exact nnls residual → Farkas certificate (only tried when ‖r‖ > min_rel × scale).

    On success the unit certificate is in W[W_LAM, 3:6] and the outputs are those of an
    infeasible case; returns (proven, ‖r‖ relative to its scale).
    """
    rn, scale, r0, r1, r2 = exact_residual(D, W, IW, am, W_XE)
    rel = rn / scale if scale > 0.0 else rn
    if rn > 0.0 and rn > min_rel * scale:
        valid, gap = certify_infeasible(D, am, W, IW, r0, r1, r2, W_LAM, 3)
        if valid:
            _infeasible(W, D.shape[1], gap)
            return True, rel
    W[W_LAM, 3] = W[W_LAM, 4] = W[W_LAM, 5] = np.nan
    return False, rel


@jit
def qp_case(D, W, IW, am, warm):
    """Solve one QP of the module docstring (normalised units, packed arrays of :mod:`eomopt.exact.layout`).

    Args:
        D: the problem: A, b, l, u, p (> 0), q; with ``warm`` the start multiplier in
            D[D_B, 3:6].
        W, IW: work arrays. Outputs: x in W[W_X], λ in W[W_LAM, 0:3], the unit Farkas
            certificate of an infeasible case in W[W_LAM, 3:6] (NaN otherwise), the KKT
            figures in W[W_FIG, 0:5] (for an infeasible case: NaN and the certificate's
            gap, units of b, in column 4).
        am: active bit mask.
        warm: start from the given multiplier instead of the all-free (pseudo-inverse) one.

    Returns:
        (code, newton_steps, method): QP_OPTIMAL (certified), QP_INFEASIBLE (proven) or
        QP_FAILED; method is one of the METHOD_* codes.
    """
    n = D.shape[1]
    W[W_LAM, 3] = W[W_LAM, 4] = W[W_LAM, 5] = np.nan
    pmin, pmax, qp_max = np.inf, 0.0, 0.0
    for i in range(n):
        if (am >> i) & 1:
            pmin = min(pmin, D[D_P, i])
            pmax = max(pmax, D[D_P, i])
            qp_max = max(qp_max, abs(D[D_Q, i]) / D[D_P, i])
    # the dual formula x = (aᵀλ − q)/p cancels when q/p is large (elastic with ρ ≫ the forces)
    robust = pmax > FAST_SPREAD * pmin or qp_max > FAST_SPREAD
    if D[D_B, 0] == 0.0 and D[D_B, 1] == 0.0 and D[D_B, 2] == 0.0:
        # zero torque, no passive force, q >= 0: F = 0 is the exact answer (λ = 0, μ = q >= 0)
        trivial = True
        for i in range(n):
            if (am >> i) & 1 and (D[D_L, i] != 0.0 or D[D_Q, i] < 0.0):
                trivial = False
        if trivial:
            for i in range(n):
                W[W_X, i] = 0.0
            W[W_LAM, 0] = W[W_LAM, 1] = W[W_LAM, 2] = 0.0
            if kkt_figures(D, W, am, W_X, W_LAM, 0, W_FIG):
                return QP_OPTIMAL, 0, METHOD_NEWTON
    # rank of the active columns: examined only when the all-free dual matrix is near singular
    r = 3
    working_rows(D, W, 3)
    _precompute(D, W, am)
    m00, m01, m02, m11, m12, m22 = _dual_matrix(W, am, 3)
    det = m00 * (m11 * m22 - m12 * m12) + m01 * (m02 * m12 - m01 * m22) + m02 * (m01 * m12 - m02 * m11)
    if not (det > RANK_SCREEN * m00 * m11 * m22):
        r = range_basis(D, am, W, RANK_RTOL)
        if r < 3:
            working_rows(D, W, r)
            _precompute(D, W, am)
    # start: warm multiplier, or every active variable free (the weighted pseudo-inverse)
    ok = True
    if warm:
        w0, w1, w2 = D[D_B, 3], D[D_B, 4], D[D_B, 5]
        if r == 3:
            l0, l1, l2 = w0, w1, w2
        else:
            l0 = W[W_Q, 0] * w0 + W[W_Q + 1, 0] * w1 + W[W_Q + 2, 0] * w2 if r > 0 else 0.0
            l1 = W[W_Q, 1] * w0 + W[W_Q + 1, 1] * w1 + W[W_Q + 2, 1] * w2 if r > 1 else 0.0
            l2 = 0.0
    else:
        ok, l0, l1, l2 = _solve_state(D, W, am, r, am, 0, robust, W_XT)
        if not ok:
            l0 = l1 = l2 = 0.0
    exact = ok and not warm
    solved_free = am
    prev, prev2 = -1, -1
    converged = False
    forced = False
    ffree, fupm = 0, 0
    steps = 0
    for it in range(MAX_NEWTON):
        if forced:
            free, upm = ffree, fupm
            forced = False
        else:
            free, upm = _state(D, W, am, l0, l1, l2, solved_free, exact)
        code = free | (upm << 8)
        if exact and (code == prev or code == prev2):
            converged = True
            break
        steps += 1
        ok, n0, n1, n2 = _solve_state(D, W, am, r, free, upm, robust, W_XT)
        if ok and it < DAMP_AFTER:
            l0, l1, l2 = n0, n1, n2
            solved_free = free
            prev2, prev = prev, code
            exact = True
            continue
        # damped step: exact line search along the Newton direction or, when the free
        # columns do not span R^r, along the part of ∇φ orthogonal to them
        g0, g1, g2 = _grad(D, W, am, r, l0, l1, l2)
        if ok:
            d0, d1, d2 = n0 - l0, n1 - l1, n2 - l2
        else:
            d0, d1, d2 = _null_direction(W, free, r, g0, g1, g2)
            if not (d0 * d0 + d1 * d1 + d2 * d2 > 0.0):
                break
        t, nfree, nupm, unb = _line_search(D, W, IW, am, l0, l1, l2, d0, d1, d2, g0, g1, g2)
        if unb:
            break  # the dual rises without bound: infeasible, proven below
        if ok and abs(t - 1.0) <= 1e-9 and nfree == free and nupm == upm:
            l0, l1, l2 = n0, n1, n2
            solved_free = free
            prev2, prev = prev, code
            exact = True
            continue
        if not (t > 0.0):
            break
        l0, l1, l2 = l0 + t * d0, l1 + t * d1, l2 + t * d2
        forced, ffree, fupm = True, nfree, nupm
        exact = False
        prev = prev2 = -1
    if converged:
        for i in range(n):
            W[W_X, i] = min(max(W[W_XT, i], D[D_L, i]), D[D_U, i]) if (am >> i) & 1 else 0.0
        if not robust:
            # one step of iterative refinement of the state's dual system
            g0, g1, g2 = W[W_BT, 0], W[W_BT, 1], W[W_BT, 2]
            for i in range(n):
                xi = W[W_X, i]
                if xi != 0.0:
                    g0 -= W[W_AT, i] * xi
                    g1 -= W[W_AT + 1, i] * xi
                    g2 -= W[W_AT + 2, i] * xi
            if r < 3:
                g2 = 0.0
            if r < 2:
                g1 = 0.0
            if g0 != 0.0 or g1 != 0.0 or g2 != 0.0:
                m00, m01, m02, m11, m12, m22 = _dual_matrix(W, solved_free, r)
                ok, d0, d1, d2 = sym3_solve(m00, m01, m02, m11, m12, m22, g0, g1, g2, PIVOT_RTOL)
                if ok:
                    l0, l1, l2 = l0 + d0, l1 + d1, l2 + d2
                    for i in range(n):
                        if (solved_free >> i) & 1:
                            v = W[W_PC + 8, i] * l0 + W[W_PC + 9, i] * l1 + W[W_PC + 10, i] * l2 - W[W_PC + 1, i]
                            W[W_X, i] = min(max(v, D[D_L, i]), D[D_U, i])
        _store_lambda(W, r, l0, l1, l2, W_LAM, 0)
        if kkt_figures(D, W, am, W_X, W_LAM, 0, W_FIG):
            return QP_OPTIMAL, steps, METHOD_NEWTON
    else:
        for j in range(5):
            W[W_FIG, j] = np.inf
    return _safeguards(D, W, IW, am, r, converged, steps)


@jit
def _safeguards(D, W, IW, am, r, have, steps):
    """Infeasibility proof, then enumeration, then the proof again (module docstring)."""
    n = D.shape[1]
    proven, rel = prove_infeasible(D, W, IW, am, INFEAS_RTOL)
    if proven:
        return QP_INFEASIBLE, steps, METHOD_FARKAS
    best = _enumerate(D, W, am, r)
    if best < np.inf:
        _store_lambda(W, r, W[W_LT, 6], W[W_LT, 7], W[W_LT, 8], W_LT, 3)
        certified = kkt_figures(D, W, am, W_XE, W_LT, 3, W_FIG2)
        worse = max(W[W_FIG2, 0], max(W[W_FIG2, 1], max(W[W_FIG2, 2], W[W_FIG2, 3])))
        if certified or not have or worse < max(W[W_FIG, 0], max(W[W_FIG, 1], max(W[W_FIG, 2], W[W_FIG, 3]))):
            for i in range(n):
                W[W_X, i] = W[W_XE, i]
            for a in range(3):
                W[W_LAM, a] = W[W_LT, 3 + a]
            for a in range(5):
                W[W_FIG, a] = W[W_FIG2, a]
            have = True
        if certified:
            return QP_OPTIMAL, steps, METHOD_ENUMERATION
    if rel > 0.0:
        for i in range(n):
            W[W_XT, i] = W[W_X, i]  # keep the best answer: the proof overwrites W_XE
        proven, rel = prove_infeasible(D, W, IW, am, 0.0)
        if proven:
            return QP_INFEASIBLE, steps, METHOD_FARKAS
        for i in range(n):
            W[W_X, i] = W[W_XT, i]
    if not have:
        for i in range(n):
            W[W_X, i] = np.nan
        W[W_LAM, 0] = W[W_LAM, 1] = W[W_LAM, 2] = np.nan
    return QP_FAILED, steps, METHOD_NONE
