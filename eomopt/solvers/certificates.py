r"""Certificates computed by eomopt itself, in plain numpy: optimality by a dual bound,
infeasibility by a Farkas direction.

Optimality. For a convex program (see :mod:`eomopt.formulations.program`) with
f(x) = ½ xᵀPx + q̃ᵀx + c̃ (P = RᵀR, q̃ = q − Rᵀr, c̃ = c + ½‖r‖²), weak duality gives, for
any multipliers ν (equality rows) and λ >= 0 (inequality rows), a lower bound on the
optimum f*:

.. math::

    d(\nu, \lambda) = \min_{\ell \le x \le u}\; f(x) + \nu^\top (A x - b) + \lambda^\top (C x - d) \;\le\; f^* .

When P is diagonal (every formulation but ``nnls``) the minimum over the box is closed
form, coordinate by coordinate: with c = q̃ + Aᵀν + Cᵀλ, x_j = clip(−c_j / p_j, ℓ_j, u_j)
for p_j > 0, and the bound on the side −sign(c_j) for p_j = 0 (the LP). When P is not
diagonal but positive definite (``nnls``, whose tie-break makes it so), the bound
multipliers enter too: with g = ∇f(x) + Aᵀν, μ_ℓ = max(g, 0), μ_u = max(−g, 0) (on finite
bounds only) and w = q̃ + Aᵀν + Cᵀλ − μ_ℓ + μ_u,

.. math::

    d = c̃ - \tfrac12 w^\top P^{-1} w - \nu^\top b - \lambda^\top d + \mu_\ell^\top \ell - \mu_u^\top u .

The multipliers are computed from the forces alone: ν solves the stationarity equations
on the coordinates strictly inside their bounds (least squares), λ = 0 unless the backend
gave duals (its equality duals are tried as a second ν). The duality gap f(x) − d, relative
to max(1, |f(x)|, |d|) in the scaled units of :class:`~eomopt.solvers.reductions.Scale`
(where the data are of order one), certifies x to that gap. Multiplier coefficients c_j
within 1e-12 (relative) of zero towards an infinite bound are taken as zero: that is the
rounding of ν, not a direction of descent.

Infeasibility. G F = T has no solution in a force box B = {ℓ <= F <= u} when some y
has y·T > h_B(y) = max_{F∈B} y·(G F) = Σ_j max(ℓ_j c_j, u_j c_j), c = Gᵀy (the LP dual,
Farkas' lemma without upper bounds). The candidate is y = T − G F* with F* the nearest
point (bounded least squares, :func:`scipy.optimize.lsq_linear`), tilted so that columns
with y·g_j = 0 to rounding and no upper bound get y·g_j < 0 strictly
(:func:`eomopt.checks.certify_direction`); then the check y·T − h_B(y) > 0
(:func:`eomopt.checks.farkas_gap`) is exact arithmetic on the returned y, and
(y·T − h_B(y)) / |y| (N·m) is a proven lower bound on |G F − T| over B.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eomopt.checks import certify_direction, farkas_gap, safe_norm
from eomopt.formulations.program import max_abs

#: Coefficients within this fraction of the largest are rounding towards an infinite bound.
ZERO_RTOL = 1e-12


@dataclass(frozen=True)
class DualBound:
    """A certified lower bound on a convex program's optimum.

    Attributes:
        value: f(x) at the candidate (scaled units).
        bound: d(ν, λ) <= f* (scaled units), -inf when no bound could be formed.
        gap: (value − bound) / max(1, |value|, |bound|) (dimensionless); inf without a bound.
    """

    value: float
    bound: float
    gap: float


def _box_min_separable(p, c, lo, hi) -> float:
    """Σ_j min over [lo_j, hi_j] of ½ p_j x² + c_j x (p_j >= 0); -inf when unbounded below."""
    quad = p > 0
    if quad.all():  # no linear coordinate: rounding of c cannot reach an infinite bound
        x = np.minimum(np.maximum(-c / p, lo), hi)
        return float(x @ (0.5 * p * x + c))
    c = np.where(np.abs(c) <= ZERO_RTOL * max(float(np.abs(c).max()), 1.0), 0.0, c)
    total = 0.0
    if quad.any():
        x = np.clip(-c[quad] / p[quad], lo[quad], hi[quad])
        total += float((0.5 * p[quad] * x * x + c[quad] * x).sum())
    lin = ~quad
    cl, ll, hl = c[lin], lo[lin], hi[lin]
    pos, neg = cl > 0, cl < 0
    if (pos & (ll == -np.inf)).any() or (neg & (hl == np.inf)).any():
        return -np.inf
    return total + float(cl[pos] @ ll[pos]) + float(cl[neg] @ hl[neg])


def _least_squares(M, v) -> np.ndarray:
    """argmin ‖M y − v‖ (normal equations when well posed, else lstsq)."""
    MtM = M.T @ M
    try:
        y = np.linalg.solve(MtM, M.T @ v)
        if np.all(np.isfinite(y)):
            return y
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(M, v, rcond=None)[0]


def _multipliers(program, x, grad, duals):
    """Candidate ν, lazily: the backend's equality duals, then stationarity on the coordinates
    strictly inside their bounds (two thresholds); with none inside, ν = 0 and least squares."""
    if not program.n_eq:
        yield np.zeros(0)
        return
    eq = None if duals is None else duals.eq
    if eq is not None and np.shape(eq) == (program.n_eq,) and all(map(math.isfinite, eq.tolist())):
        yield np.asarray(eq, dtype=float)
    width = max(max_abs(x), 1.0)
    tried = False
    for tol in (1e-9, 1e-6):
        inside = (x - program.lower > tol * width) & (program.upper - x > tol * width)
        if program.integrality.any():
            inside &= ~program.integrality
        if inside.any():
            tried = True
            yield _least_squares(program.A[:, inside].T, -grad[inside])
    if not tried:  # every coordinate at a bound (x = 0 of a homogeneous program): ν = 0 first
        yield np.zeros(program.n_eq)
        yield _least_squares(program.A.T, -grad)


def dual_bound(program, x, duals=None) -> DualBound:
    """Lower bound on the optimum of a convex (or relaxed mixed-integer) program at x (see the module docstring).

    Multiplier candidates (the backend's, then computed ones) are tried in turn until one
    closes the gap to 1e-12.

    Args:
        program: the (scaled) Program.
        x: the candidate solution, shape (n,).
        duals: the backend's :class:`~eomopt.solvers.raw.Duals` of this program, or None.
    """
    x = np.asarray(x, dtype=float)
    qt = program.q_total
    ct = program.constant + (0.5 * float(program.r @ program.r) if program.r.size else 0.0)
    if program.separable:
        half = 0.5 * program.p_diagonal * x
        value = float(x @ (half + qt)) + ct  # ½ xᵀPx + q̃ᵀx + c̃
        grad = half + half + qt
    else:
        value = program.objective(x)
        grad = program.P @ x + qt
    lam = None
    if program.n_ineq:
        lam = np.zeros(program.n_ineq)
        if duals is not None and duals.ineq is not None and duals.ineq.shape == lam.shape:
            lam = np.maximum(np.asarray(duals.ineq, dtype=float), 0.0)
        grad = grad + program.C.T @ lam
        q_lam = qt + program.C.T @ lam
        lam_d = float(lam @ program.d)
    else:
        q_lam, lam_d = qt, 0.0
    best = -np.inf
    lo, hi = program.lower, program.upper
    if program.separable:
        p = program.p_diagonal
        for nu in _multipliers(program, x, grad, duals):
            c = q_lam + program.A.T @ nu if nu.size else q_lam
            d = ct - float(nu @ program.b) - lam_d + _box_min_separable(p, c, lo, hi)
            best = max(best, d)
            if _gap(value, best) <= 1e-12:
                break
    else:
        try:
            L = np.linalg.cholesky(program.P)
        except np.linalg.LinAlgError:
            return DualBound(value, -np.inf, np.inf)
        for nu in _multipliers(program, x, grad, duals):
            g = grad + program.A.T @ nu if nu.size else grad
            mu_lo = np.where(np.isfinite(lo), np.maximum(g, 0.0), 0.0)
            mu_hi = np.where(np.isfinite(hi), np.maximum(-g, 0.0), 0.0)
            w = (q_lam + program.A.T @ nu if nu.size else q_lam) - mu_lo + mu_hi
            z = np.linalg.solve(L, w)
            d = (ct - 0.5 * float(z @ z) - float(nu @ program.b) - lam_d
                 + float(mu_lo[mu_lo > 0] @ lo[mu_lo > 0]) - float(mu_hi[mu_hi > 0] @ hi[mu_hi > 0]))
            best = max(best, d)
            if _gap(value, best) <= 1e-12:
                break
    return DualBound(value, best, _gap(value, best))


def _gap(value: float, bound: float) -> float:
    if not math.isfinite(bound):
        return math.inf
    return max(value - bound, 0.0) / max(1.0, abs(value), abs(bound))


# --- infeasibility ----------------------------------------------------------------------
@dataclass(frozen=True)
class FarkasCertificate:
    """Proof that no F in a box reaches the torque.

    Attributes:
        y: unit direction in torque space, shape (3,).
        gap_Nm: y·T − h_B(y) (N·m) > 0, a lower bound on |G F − T| over the box.
    """

    y: np.ndarray
    gap_Nm: float


def farkas_certificate(G, torque, lower, upper) -> FarkasCertificate | None:
    """A Farkas certificate that G F = T has no solution with lower <= F <= upper, or None.

    Works in scaled units (G / max|G|, T / τ), so it is invariant to the magnitudes of the
    torque and the moment arms; returns None when the nearest point reaches T, or when
    no strict certificate survives rounding.
    """
    from scipy.optimize import lsq_linear

    G = np.asarray(G, dtype=float)
    T = np.asarray(torque, dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    cols = upper > lower
    g = float(np.max(np.abs(G)))
    if g == 0:
        return _certify(G, T, lower, upper, T.copy())
    base = G[:, ~cols] @ lower[~cols] if (~cols).any() else np.zeros(3)
    target = T - base  # fixed muscles carry their fixed force
    tau = max(float(np.max(np.abs(target))), g * float(np.max(np.abs(lower[cols]), initial=0.0)))
    if tau == 0:
        return None  # T is reached by the fixed forces with the free ones at zero
    if not cols.any():
        return _certify(G, T, lower, upper, target)
    Gh = G[:, cols] / g
    th = target / tau
    s = g / tau
    with np.errstate(over="ignore", under="ignore"):
        lo, hi = lower[cols] * s, upper[cols] * s
    res = lsq_linear(Gh, th, bounds=(lo, hi), method="bvls", tol=1e-15, lsmr_tol=None)
    y = th - Gh @ res.x
    ny = safe_norm(y)
    if not ny > 1e-12 * max(1.0, safe_norm(th)):
        return None
    got = certify_direction(Gh, th, y / ny, lo, hi)  # tilted where it touches an unbounded column
    return _certify(G, T, lower, upper, y / ny if got is None else got[0])


def _certify(G, T, lower, upper, y) -> FarkasCertificate | None:
    gap = farkas_gap(G, T, y, lower, upper)
    if not gap > 0:
        return None
    y = np.asarray(y, dtype=float)
    return FarkasCertificate(y / safe_norm(y), float(gap))
