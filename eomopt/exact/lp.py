r"""The l1 LP, solved exactly by enumerating bases, for one case.

.. math::

    \min_x \; w^\top x \quad\text{s.t.}\quad A x = b,\; l \le x \le u,\;
    x_i = 0 \text{ for inactive } i,

with w > 0 (normalised weights, :mod:`eomopt.exact.scaling`). With r = rank of the active
columns (3 unless fewer than three independent muscles are active; the rows are then
rotated onto their span, as in :mod:`eomopt.exact.qp`), an optimum is attained at a basic
solution: r linearly independent basic columns B, every other variable at one of its
bounds. For each of the at most C(6, 3) = 20 bases:

* the multiplier λ = A_B⁻ᵀ w_B and the reduced costs d_j = w_j − a_jᵀλ fix the bound of
  every non-basic variable: d_j > 0 → lower, d_j < 0 → upper (a basis with d_j < 0 and
  u_j = inf is not dual feasible and is skipped); |d_j| <= :data:`DUAL_ZERO` (a dual
  degenerate basis) tries both bounds;
* x_B = A_B⁻¹ (b − Σ_N a_j x_j) is accepted when it lies in its box to
  :data:`PRIMAL_ZERO` (primal degenerate vertices, x_B = −1e-17, are snapped onto the bound).

A basis that is both primal and dual feasible is optimal, with zero duality gap; its
(x, λ) is then certified independently by :func:`eomopt.exact.certify.kkt_figures`
(p = 0, q = w). Such a basis exists whenever the LP is feasible (w > 0 and l >= 0 make it
bounded), so when none is found the exact nnls residual is turned into a Farkas
certificate (:func:`eomopt.exact.certify.certify_infeasible`). When the optimum is not
unique (ties between bases, d_j = 0), the first optimal basis in canonical order is
returned: the objective is unique, the forces need not be.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.exact.certify import kkt_figures
from eomopt.exact.jit import jit
from eomopt.exact.layout import D_L, D_Q, D_U, IW_EV, W_AT, W_BT, W_FIG, W_K, W_LAM, W_Q, W_X, W_XE, W_XT
from eomopt.exact.linalg import inverse_small, range_basis, working_rows
from eomopt.exact.qp import METHOD_ENUMERATION, METHOD_FARKAS, METHOD_NONE, RANK_RTOL, prove_infeasible

#: Relative Hadamard ratio |det A_B| / Π ‖a_j‖ below which a basis is singular.
BASIS_RTOL = 1e-13
#: Reduced costs with |d_j| <= DUAL_ZERO × scale are ties (both bounds are tried).
DUAL_ZERO = 1e-13
#: Basic variables outside their box by <= PRIMAL_ZERO × scale are snapped onto it.
PRIMAL_ZERO = 1e-13

LP_OPTIMAL, LP_INFEASIBLE, LP_FAILED = 0, 1, 2


@jit
def lp_case(D, W, IW, am):
    """Solve one LP of the module docstring (normalised units, packed arrays).

    D holds A, b, l, u and the weights w (> 0) in row D_Q (row D_P must be zero);
    outputs as :func:`eomopt.exact.qp.qp_case`.

    Returns:
        (code, bases_tried, method): LP_OPTIMAL (certified), LP_INFEASIBLE (proven) or
        LP_FAILED.
    """
    n = D.shape[1]
    W[W_LAM, 3] = W[W_LAM, 4] = W[W_LAM, 5] = np.nan
    r = range_basis(D, am, W, RANK_RTOL)
    working_rows(D, W, r)
    xs = 1.0
    wmax = 0.0
    for i in range(n):
        if (am >> i) & 1:
            xs = max(xs, abs(D[D_L, i]))
            wmax = max(wmax, D[D_Q, i])
    tried = 0
    best_v = np.inf
    for B in range(1 << n):
        if B & ~am:
            continue
        cnt = 0
        for i in range(n):
            cnt += (B >> i) & 1
        if cnt != r:
            continue
        # the basis matrix (r×r) in W rows W_K.., its inverse in W rows W_K+3..
        jj = 0
        for i in range(n):
            if (B >> i) & 1:
                for a in range(r):
                    W[W_K + a, jj] = W[W_AT + a, i]
                IW[IW_EV, jj] = i
                jj += 1
        if r > 0 and not inverse_small(r, W, W_K, 0, W_K + 3, 0, BASIS_RTOL):
            continue
        tried += 1
        l0 = l1 = l2 = 0.0
        for j in range(r):
            wj = D[D_Q, IW[IW_EV, j]]
            l0 += W[W_K + 3 + j, 0] * wj
            if r > 1:
                l1 += W[W_K + 3 + j, 1] * wj
            if r > 2:
                l2 += W[W_K + 3 + j, 2] * wj
        tz = DUAL_ZERO * (wmax + math.sqrt(l0 * l0 + l1 * l1 + l2 * l2))
        amb = 0
        namb = 0
        upm = 0
        dual_ok = True
        for i in range(n):
            if not (am >> i) & 1 or (B >> i) & 1:
                continue
            d = D[D_Q, i] - (W[W_AT, i] * l0 + W[W_AT + 1, i] * l1 + W[W_AT + 2, i] * l2)
            if d < -tz:
                if D[D_U, i] == np.inf:
                    dual_ok = False
                    break
                upm |= 1 << i
            elif d <= tz and D[D_U, i] < np.inf:
                amb |= 1 << i
                namb += 1
        if not dual_ok:
            continue
        for assign in range(1 << namb):
            um = upm
            bit = 0
            for i in range(n):
                if (amb >> i) & 1:
                    if (assign >> bit) & 1:
                        um |= 1 << i
                    bit += 1
            c0, c1, c2 = W[W_BT, 0], W[W_BT, 1], W[W_BT, 2]
            for i in range(n):
                if not (am >> i) & 1:
                    W[W_XT, i] = 0.0
                elif not (B >> i) & 1:
                    xb = D[D_U, i] if (um >> i) & 1 else D[D_L, i]
                    W[W_XT, i] = xb
                    if xb != 0.0:
                        c0 -= W[W_AT, i] * xb
                        c1 -= W[W_AT + 1, i] * xb
                        c2 -= W[W_AT + 2, i] * xb
            v = 0.0
            for j in range(r):
                i = IW[IW_EV, j]
                sv = W[W_K + 3 + j, 0] * c0
                if r > 1:
                    sv += W[W_K + 3 + j, 1] * c1
                if r > 2:
                    sv += W[W_K + 3 + j, 2] * c2
                W[W_XT, i] = sv
                v = max(v, max(D[D_L, i] - sv, sv - D[D_U, i]) / xs)
            if v < best_v:
                best_v = v
                for i in range(n):
                    W[W_XE, i] = min(max(W[W_XT, i], D[D_L, i]), D[D_U, i]) if (am >> i) & 1 else 0.0
            if v <= PRIMAL_ZERO:
                for i in range(n):
                    W[W_X, i] = min(max(W[W_XT, i], D[D_L, i]), D[D_U, i]) if (am >> i) & 1 else 0.0
                if r == 3:
                    W[W_LAM, 0], W[W_LAM, 1], W[W_LAM, 2] = l0, l1, l2
                else:
                    for a in range(3):
                        W[W_LAM, a] = (W[W_Q + a, 0] * l0 if r > 0 else 0.0) + (W[W_Q + a, 1] * l1 if r > 1 else 0.0)
                if kkt_figures(D, W, am, W_X, W_LAM, 0, W_FIG):
                    return LP_OPTIMAL, tried, METHOD_ENUMERATION
    # no certified optimal basis: infeasible (prove it) or a numerical failure
    have = best_v < np.inf
    if have:
        for i in range(n):
            W[W_XT, i] = W[W_XE, i]
    proven, rel = prove_infeasible(D, W, IW, am, 0.0)
    if proven:
        return LP_INFEASIBLE, tried, METHOD_FARKAS
    for i in range(n):
        W[W_X, i] = W[W_XT, i] if have else np.nan
    W[W_LAM, 0] = W[W_LAM, 1] = W[W_LAM, 2] = np.nan
    for j in range(5):
        W[W_FIG, j] = np.inf
    return LP_FAILED, tried, METHOD_NONE
