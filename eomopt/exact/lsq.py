r"""Bounded least squares: the residual torque a muscle set cannot deliver.

.. math::

    \min_x \; \lVert A x - b \rVert_2^2 + \sum_i \varepsilon_i x_i^2
    \quad\text{s.t.}\quad l \le x \le u,\; x_i = 0 \text{ for inactive } i,

with ε >= 0 (ε = 0: the exact nnls; ε > 0: eomopt's ``nnls`` formulation with its
tie-break, see :mod:`eomopt.exact.scaling`). Solved by the bounded-variable least
squares method of Stark & Parker (1995), the Lawson–Hanson active-set method extended to
two-sided bounds: variables start at their lower bounds; the bound variable whose
gradient most violates its sign condition is freed; the least-squares problem on the free
set is solved exactly (Householder QR with column pivoting on the augmented matrix
[A_F; diag(√ε_F)], :func:`eomopt.exact.linalg.lstsq_small`); when that solution leaves the
box the step is cut at the first bound reached and the variables that reached it are
fixed there. Each outer step strictly decreases the objective, so the method is finite
(with an iteration cap as a guard); it ends on an exact active set, whose optimality
is then checked by :func:`eomopt.exact.certify.lsq_figures`.

Why this method: it needs no feasible start, handles ε = 0 (rank-deficient A, 3 × 6)
because an entering column always has a positive gradient w_t = a_tᵀ(b − A x) at the
least-squares point of the free set, hence lies outside the span of the free columns,
and its result x* gives the residual y = b − A x* that is itself an infeasibility
certificate of {A x = b, x ∈ box} (y·b − h(y) = ‖y‖², see :mod:`eomopt.exact.certify`).
"""

from __future__ import annotations

import math

from eomopt.exact.jit import jit
from eomopt.exact.layout import (
    D_A,
    D_B,
    D_L,
    D_NRM,
    D_U,
    D_ZERO,
    IW_FIDX,
    IW_PERM,
    IW_STATE,
    W_AUG,
    W_LRHS,
    W_QTB,
    W_R,
    W_Z,
)
from eomopt.exact.linalg import lstsq_small

#: Relative size of a gradient entry that counts as a violated optimality condition.
GRAD_RTOL = 1e-14
#: Rank tolerance of the free-set least squares.
LS_RANK_RTOL = 1e-13
#: Outer iterations allowed per variable.
MAX_OUTER_PER_VAR = 4

_LOWER, _UPPER, _FREE = 0, 1, 2

LSQ_OK = 0
LSQ_MAXITER = 1


@jit
def bvls(D, W, IW, am, epsrow, xrow):
    """Solve the bounded least squares of the module docstring for one case.

    Args:
        D: the packed problem (:mod:`eomopt.exact.layout`): A, b, bounds (u may be +inf).
        W, IW: work arrays; x goes to W[xrow].
        am: active bit mask (inactive variables are fixed at 0).
        epsrow: row of D holding the tie-break weights ε >= 0 (``D_EPS`` or ``D_ZERO``).

    Returns:
        (code, iterations): LSQ_OK when no bound variable violates its optimality
        condition (to GRAD_RTOL), LSQ_MAXITER when the iteration cap was hit.
    """
    n = D.shape[1]
    for i in range(n):
        if (am >> i) & 1:
            W[xrow, i] = D[D_L, i]
            IW[IW_STATE, i] = _LOWER
        else:
            W[xrow, i] = 0.0
            IW[IW_STATE, i] = -1
    bn = math.sqrt(D[D_B, 0] ** 2 + D[D_B, 1] ** 2 + D[D_B, 2] ** 2)
    reject = -1
    it = 0
    for outer in range(MAX_OUTER_PER_VAR * n + 4):
        it = outer
        r0, r1, r2 = D[D_B, 0], D[D_B, 1], D[D_B, 2]
        tot = 0.0
        for i in range(n):
            xi = W[xrow, i]
            if xi != 0.0:
                a0, a1, a2 = D[D_A, i], D[D_A + 1, i], D[D_A + 2, i]
                r0 -= a0 * xi
                r1 -= a1 * xi
                r2 -= a2 * xi
                tot += abs(xi) * D[D_NRM, i]
        best = GRAD_RTOL * max(bn, tot)
        t = -1
        for i in range(n):
            st = IW[IW_STATE, i]
            if st == _LOWER or st == _UPPER:
                if i == reject or not (D[D_U, i] > D[D_L, i]):
                    continue
                wi = D[D_A, i] * r0 + D[D_A + 1, i] * r1 + D[D_A + 2, i] * r2 - D[epsrow, i] * W[xrow, i]
                if st == _LOWER and wi > best:
                    best, t = wi, i
                elif st == _UPPER and -wi > best:
                    best, t = -wi, i
        if t < 0:
            return LSQ_OK, it
        side = IW[IW_STATE, t]
        IW[IW_STATE, t] = _FREE
        first = True
        for inner in range(n + 2):
            # least squares on the free set, the bound variables fixed: [A_F; √ε_F] z = [b - A_B x_B; 0]
            k = 0
            for i in range(n):
                if IW[IW_STATE, i] == _FREE:
                    IW[IW_FIDX, k] = i
                    k += 1
            for r in range(3):
                sv = D[D_B, r]
                for i in range(n):
                    st = IW[IW_STATE, i]
                    if st == _LOWER or st == _UPPER:
                        sv -= D[D_A + r, i] * W[xrow, i]
                W[W_LRHS, r] = sv
            m = 3
            for j in range(k):
                i = IW[IW_FIDX, j]
                for r in range(3):
                    W[W_AUG + r, j] = D[D_A + r, i]
            for j in range(k):
                i = IW[IW_FIDX, j]
                if D[epsrow, i] > 0.0:
                    for jj in range(k):
                        W[W_AUG + m, jj] = 0.0
                    W[W_AUG + m, j] = math.sqrt(D[epsrow, i])
                    W[W_LRHS, m] = 0.0
                    m += 1
            lstsq_small(m, k, W, W_AUG, W_LRHS, W_Z, W_R, W_QTB, IW, IW_PERM, LS_RANK_RTOL)
            if first:
                first = False
                jt = 0
                for j in range(k):
                    if IW[IW_FIDX, j] == t:
                        jt = j
                if (side == _LOWER and not (W[W_Z, jt] > D[D_L, t])) or (
                        side == _UPPER and not (W[W_Z, jt] < D[D_U, t])):
                    # numerically the freed variable would not move: keep it at its bound
                    IW[IW_STATE, t] = side
                    reject = t
                    break
            inside = True
            for j in range(k):
                i = IW[IW_FIDX, j]
                if not (W[W_Z, j] > D[D_L, i] and W[W_Z, j] < D[D_U, i]):
                    inside = False
            if inside:
                for j in range(k):
                    W[xrow, IW[IW_FIDX, j]] = W[W_Z, j]
                reject = -1
                break
            # step towards z, cut at the first bound reached; fix the variables that reach it
            alpha = 1.0
            for j in range(k):
                i = IW[IW_FIDX, j]
                zj, xi = W[W_Z, j], W[xrow, i]
                if not (zj > D[D_L, i]):
                    d = xi - zj
                    alpha = min(alpha, (xi - D[D_L, i]) / d if d > 0.0 else 0.0)
                elif not (zj < D[D_U, i]):
                    d = zj - xi
                    alpha = min(alpha, (D[D_U, i] - xi) / d if d > 0.0 else 0.0)
            alpha = max(alpha, 0.0)
            for j in range(k):
                i = IW[IW_FIDX, j]
                zj, xi = W[W_Z, j], W[xrow, i]
                xn = xi + alpha * (zj - xi)
                if not (zj > D[D_L, i]):
                    d = xi - zj
                    a = (xi - D[D_L, i]) / d if d > 0.0 else 0.0
                    if a <= alpha * (1.0 + 1e-12) or xn <= D[D_L, i]:
                        W[xrow, i] = D[D_L, i]
                        IW[IW_STATE, i] = _LOWER
                        continue
                elif not (zj < D[D_U, i]):
                    d = zj - xi
                    a = (D[D_U, i] - xi) / d if d > 0.0 else 0.0
                    if a <= alpha * (1.0 + 1e-12) or xn >= D[D_U, i]:
                        W[xrow, i] = D[D_U, i]
                        IW[IW_STATE, i] = _UPPER
                        continue
                W[xrow, i] = min(max(xn, D[D_L, i]), D[D_U, i])
    return LSQ_MAXITER, it


@jit
def exact_residual(D, W, IW, am, xrow):
    """The exact nnls (ε = 0) over the box: x into W[xrow]; returns (‖r‖, scale, r0, r1, r2).

    r = b − A x is the Farkas candidate of {A x = b, x ∈ box} (:mod:`eomopt.exact.certify`);
    scale = max(‖b‖, Σ_i ‖a_i‖ |x_i|) is the size it is relative to.
    """
    n = D.shape[1]
    bvls(D, W, IW, am, D_ZERO, xrow)
    r0, r1, r2 = D[D_B, 0], D[D_B, 1], D[D_B, 2]
    tot = 0.0
    for i in range(n):
        xi = W[xrow, i]
        if (am >> i) & 1 and xi != 0.0:
            a0, a1, a2 = D[D_A, i], D[D_A + 1, i], D[D_A + 2, i]
            r0 -= a0 * xi
            r1 -= a1 * xi
            r2 -= a2 * xi
            tot += abs(xi) * D[D_NRM, i]
    bn = math.sqrt(D[D_B, 0] ** 2 + D[D_B, 1] ** 2 + D[D_B, 2] ** 2)
    return math.sqrt(r0 * r0 + r1 * r1 + r2 * r2), max(bn, tot), r0, r1, r2
