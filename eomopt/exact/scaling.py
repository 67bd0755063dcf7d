r"""Per-case scaling by powers of two: overflow- and underflow-safe, and exact.

Every case is solved in normalised units. With e_i the binary exponent of the largest
|G_ki| of column i (``math.frexp``), e_τ the exponent of the torque scale
τ = max(‖T‖∞, max_i l_i 2^{e_i}) and k_i = e_τ − e_i,

.. math::

    \hat a_i = 2^{-e_i} g_i, \qquad \hat b = 2^{-e_\tau} T, \qquad
    F_i = 2^{k_i} \hat x_i, \qquad \hat l_i = 2^{-k_i} l_i, \quad \hat u_i = 2^{-k_i} u_i,

so that G F = T ⟺ Â x̂ = b̂ with max |Â_ki| in [½, 1) per column and ‖b̂‖∞, l̂_i <= 1.
Multiplying by a power of two is exact in floating point (barring over/underflow of the
result), so:

* no norm of a raw SI quantity is ever taken (torques of 1e160 or 1e-200 N·m, strengths
  of 1e9 or 1e-12 are all mapped to O(1) numbers);
* a positive column scaling of G (a muscle strength) by a power of two leaves the
  normalised problem bit-for-bit unchanged, and any other positive factor changes it by
  rounding only; balance tests and supports are therefore column-scale invariant.

Objectives are rescaled by a positive constant 2^{E} (E returned by
:func:`objective_coefficients`), which does not change the minimiser: with F = 2^k x̂,

* ``l2``:          Σ F_i² = 2^{2K} Σ ½ p̂_i x̂_i²,  p̂_i = 2·4^{k_i−K}, K = max k_i;
* ``activation``:  Σ (F_i/F0_i)², the same with k_i replaced by k_i − h_i (F0_i = m_i 2^{h_i});
* ``elastic``:     Σ F_i² + ρ Σ F_i: p̂ as l2, q̂_i = ρ 2^{k_i − 2K};
* ``l1``:          Σ w_i F_i = 2^{E} Σ q̂_i x̂_i, q̂_i in (0, 1];
* ``nnls``:        ‖G F − T‖² + t g_s² ‖F‖² = 4^{e_τ} (‖Â x̂ − b̂‖² + Σ ε̂_i x̂_i²),
  ε̂_i = t (g_s 2^{−e_i})², with g_s = max |G_ki| over the active columns and t the
  tie-break the formulation gives (``kernel_params()["tie_break"]`` of eomopt's ``nnls``).

A zero (or inactive) column keeps Â_i = 0 and takes the reference exponent of the
largest active column, so its scales stay in range. An upper bound whose scaled value
overflows becomes +inf (it could only bind at forces beyond the float range); a
quadratic weight that underflows to zero (force scales more than 2^500 apart) is
refused with :data:`SCALE_UNREPRESENTABLE`.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.exact.jit import jit
from eomopt.exact.layout import D_A, D_B, D_EPS, D_L, D_NRM, D_P, D_Q, D_U, D_ZERO, IW_E, IW_K

#: Formulation codes shared by every kernel.
L2, ACTIVATION, ELASTIC, L1, NNLS = 0, 1, 2, 3, 4
#: Names of the formulation codes, in code order.
FORMULATION_CODES = {"l2": L2, "activation": ACTIVATION, "elastic": ELASTIC, "l1": L1, "nnls": NNLS}

#: Return codes of :func:`scale_case` / :func:`objective_coefficients`.
SCALE_OK = 0
SCALE_UNREPRESENTABLE = 1


_POW2 = np.ldexp(1.0, np.arange(-1022, 1024))


@jit
def _pow2(k):
    """2^k as a float when it is a normal number (then x × 2^k is exact like ldexp), else 0."""
    if k < -1022 or k > 1023:
        return 0.0
    return _POW2[k + 1022]


@jit
def ldexp(x, k):
    """x × 2^k (math.ldexp, by a table lookup when 2^k is a normal number)."""
    f = _pow2(k)
    return x * f if f > 0.0 else math.ldexp(x, k)


@jit
def load_case(c, G, T, lower, upper, active, f0, weights, D):
    """Copy case c's raw SI data into D (the bounds, mask, F0 and weights from row c, or row 0 of a
    (1, 6) array shared by every case) (rows D_A, D_B, D_L, D_U; F0 into D_P and the l1
    weights into D_Q, which :func:`objective_coefficients` replaces); returns the active mask.

    The kernels then take only the packed arrays (few array arguments per call).
    """
    am = 0
    for r in range(3):
        D[D_B, r] = T[c, r]
        for i in range(6):
            D[D_A + r, i] = G[c, r, i]
    ca = c if active.shape[0] > 1 else 0  # a (1, 6) row holds for every case
    cl = c if lower.shape[0] > 1 else 0
    cu = c if upper.shape[0] > 1 else 0
    cf = c if f0.shape[0] > 1 else 0
    cw = c if weights.shape[0] > 1 else 0
    for i in range(6):
        if active[ca, i]:
            am |= 1 << i
        D[D_L, i] = lower[cl, i]
        D[D_U, i] = upper[cu, i]
        D[D_P, i] = f0[cf, i]
        D[D_Q, i] = weights[cw, i]
    return am


@jit
def scale_case(D, IW, am):
    """Normalise the raw case in D in place (module docstring): rows D_A, D_B, D_L, D_U, D_NRM;
    the exponents e, k into IW rows IW_E, IW_K.

    Returns:
        (e_τ, g_s): the binary exponent of the torque scale and max |G_ki| over the active
        columns (raw, for the nnls tie-break).
    """
    n = D.shape[1]
    eref = -100000
    gs = 0.0
    for i in range(n):
        cmax = 0.0
        if (am >> i) & 1:
            for r in range(3):
                cmax = max(cmax, abs(D[D_A + r, i]))
        gs = max(gs, cmax)
        if cmax > 0.0:
            IW[IW_E, i] = math.frexp(cmax)[1]
            eref = max(eref, IW[IW_E, i])
        else:
            IW[IW_E, i] = -100000
    if eref == -100000:
        eref = 0
    tmax = max(abs(D[D_B, 0]), max(abs(D[D_B, 1]), abs(D[D_B, 2])))
    etau = -100000
    if tmax > 0.0:
        etau = math.frexp(tmax)[1]
    for i in range(n):
        if IW[IW_E, i] == -100000:
            IW[IW_E, i] = eref
            for r in range(3):
                D[D_A + r, i] = 0.0
        else:
            f = _pow2(-IW[IW_E, i])
            for r in range(3):
                D[D_A + r, i] = D[D_A + r, i] * f if f > 0.0 else math.ldexp(D[D_A + r, i], -IW[IW_E, i])
        if (am >> i) & 1 and D[D_L, i] > 0.0:
            etau = max(etau, math.frexp(D[D_L, i])[1] + IW[IW_E, i])
    if etau == -100000:
        etau = eref
    ft = _pow2(-etau)
    for r in range(3):
        D[D_B, r] = D[D_B, r] * ft if ft > 0.0 else math.ldexp(D[D_B, r], -etau)
        D[D_B, 3 + r] = 0.0
    for i in range(n):
        k = etau - IW[IW_E, i]
        IW[IW_K, i] = k
        D[D_ZERO, i] = 0.0
        if (am >> i) & 1:
            fk = _pow2(-k)
            if fk > 0.0:
                D[D_L, i] = D[D_L, i] * fk
                D[D_U, i] = D[D_U, i] * fk
            else:
                D[D_L, i] = math.ldexp(D[D_L, i], -k)
                D[D_U, i] = math.ldexp(D[D_U, i], -k) if D[D_U, i] < np.inf else np.inf
        else:
            D[D_L, i] = 0.0
            D[D_U, i] = 0.0
        D[D_NRM, i] = math.sqrt(D[D_A, i] ** 2 + D[D_A + 1, i] ** 2 + D[D_A + 2, i] ** 2)
    return etau, gs


@jit
def objective_coefficients(code, D, IW, am, rho, tie, gs):
    """The scaled objective ½ Σ p̂ x̂² + q̂ᵀx̂ (QP, LP) or the nnls tie-break ε̂, into D rows
    D_P, D_Q, D_EPS, replacing the raw F0 (D_P) and l1 weights (D_Q) put there by
    :func:`load_case`.

    Args:
        code: formulation code (L2, ACTIVATION, ELASTIC, L1, NNLS).
        D, IW: packed arrays after :func:`scale_case` (exponents in IW).
        am: active bit mask; rho: ρ (N); tie: nnls tie-break t; gs: max |G_ki| (raw).

    Returns:
        (status, E): SCALE_OK or SCALE_UNREPRESENTABLE, and the exponent E with
        objective_SI = 2^E × scaled objective (nnls: E = 0, the caller uses 4^{e_τ}).
    """
    n = D.shape[1]
    big = -100000
    if code == L2 or code == ELASTIC:
        for i in range(n):
            if (am >> i) & 1:
                big = max(big, IW[IW_K, i])
        for i in range(n):
            D[D_EPS, i] = 0.0
            if (am >> i) & 1:
                D[D_P, i] = ldexp(2.0, 2 * (IW[IW_K, i] - big))
                D[D_Q, i] = ldexp(rho, IW[IW_K, i] - 2 * big) if code == ELASTIC else 0.0
            else:
                D[D_P, i] = D[D_Q, i] = 0.0
        E = 2 * big
    elif code == ACTIVATION:
        for i in range(n):
            if (am >> i) & 1:
                big = max(big, IW[IW_K, i] - math.frexp(D[D_P, i])[1])
        for i in range(n):
            D[D_EPS, i] = 0.0
            D[D_Q, i] = 0.0
            if (am >> i) & 1:
                m, h = math.frexp(D[D_P, i])
                D[D_P, i] = ldexp(2.0 / (m * m), 2 * (IW[IW_K, i] - h - big))
            else:
                D[D_P, i] = 0.0
        E = 2 * big
    elif code == L1:
        for i in range(n):
            if (am >> i) & 1:
                big = max(big, IW[IW_K, i] + math.frexp(D[D_Q, i])[1])
        for i in range(n):
            D[D_EPS, i] = 0.0
            D[D_P, i] = 0.0
            if (am >> i) & 1:
                m, h = math.frexp(D[D_Q, i])
                D[D_Q, i] = ldexp(m, IW[IW_K, i] + h - big)
            else:
                D[D_Q, i] = 0.0
        E = big
    else:  # NNLS
        if gs == 0.0:
            gs = 1.0
        m, h = math.frexp(gs)
        for i in range(n):
            D[D_P, i] = D[D_Q, i] = 0.0
            if (am >> i) & 1:
                v = ldexp(m, h - IW[IW_E, i])
                D[D_EPS, i] = tie * v * v
            else:
                D[D_EPS, i] = 0.0
        E = 0
    for i in range(n):
        if (am >> i) & 1:
            if code != L1 and code != NNLS and not (D[D_P, i] > 0.0 and D[D_P, i] < np.inf):
                return SCALE_UNREPRESENTABLE, E
            if not (abs(D[D_Q, i]) < np.inf and D[D_EPS, i] < np.inf):
                return SCALE_UNREPRESENTABLE, E
    return SCALE_OK, E
