"""Tests of eomopt.exact.certify: KKT figures and Farkas certificates, rechecked with plain numpy."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from exact_cases import TORQUE_NM, farkas_holds, geometry, packed, support_h

from eomopt.exact import certify, solve_batch
from eomopt.exact.layout import W_FIG, W_LAM, W_X


def _figures(G, T, F, lam_si, **kw):
    """The KKT figures of (F, λ) computed by the engine's certificate, in its units."""
    D, W, IW, am, k, etau, E = packed(G, T, **kw)
    W[W_X, :6] = np.ldexp(F, -k)
    W[W_LAM, :3] = np.ldexp(lam_si, etau - E)
    ok = certify.kkt_figures(D, W, am, W_X, W_LAM, 0, W_FIG)
    return ok, W[W_FIG, :5].copy()


def test_optimum_has_figures_at_rounding_level():
    """The engine's own answer has every figure below 1e-14."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = np.array([1e-5, 0.0, 1e-5])
    res = solve_batch(G[None], T[None], fallback=None)
    ok, fig = _figures(G, T, res.forces[0], res.multipliers[0])
    assert ok and np.all(np.abs(fig) <= 1e-14)


def test_wrong_multiplier_fails_dual_feasibility():
    """The right forces with a multiplier of the wrong sign are not certified."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = np.array([1e-5, 0.0, 1e-5])
    res = solve_batch(G[None], T[None], fallback=None)
    ok, fig = _figures(G, T, res.forces[0], -res.multipliers[0])
    assert not ok and (fig[2] > certify.DUAL_RTOL or fig[3] > certify.COMPL_RTOL)


def test_torque_residual_fails_primal_check():
    """Forces that miss the torque by 1e-9 relative fail the primal check."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = np.array([1e-5, 0.0, 1e-5])
    res = solve_batch(G[None], T[None], fallback=None)
    ok, fig = _figures(G, T * (1 + 1e-9), res.forces[0], res.multipliers[0])
    assert not ok and fig[0] > certify.PRIMAL_RTOL


def test_bound_violation_is_caught():
    """A force below its lower bound fails the bound check."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = np.array([1e-5, 0.0, 1e-5])
    res = solve_batch(G[None], T[None], fallback=None)
    F = res.forces[0].copy()
    F[np.argmin(F)] -= 1e-6 * np.abs(F).max()
    ok, fig = _figures(G, T, F, res.multipliers[0])
    assert not ok and fig[1] > certify.BOUND_RTOL


def test_nnls_residual_is_accepted_and_a_wrong_direction_refused():
    """For LR + SR and T = +z: y = +z is refused (SR has a +z moment); the nnls residual (scipy) is a proof."""
    from scipy.optimize import nnls

    G = geometry("kim2020", (0, 0, 0))[0]
    active = np.array([1, 0, 1, 0, 0, 0], bool)
    T = np.array([0.0, 0.0, TORQUE_NM])
    D, W, IW, am, k, etau, E = packed(G, T, active=active)
    assert not certify.farkas_check(D, am, 0.0, 0.0, 1.0)[0]
    A, b = D[:3, :6][:, active], D[3, :3]
    x, _ = nnls(A, b)
    y = b - A @ x
    valid, gap = certify.certify_infeasible(D, am, W, IW, *y, W_LAM, 3)
    assert valid and gap > 0
    assert farkas_holds(G, T, W[W_LAM, 3:6], np.zeros(6), np.full(6, np.inf), active)


def test_farkas_check_refuses_a_direction_that_touches_an_unbounded_column():
    """y orthogonal to an active column without upper bound is not a proof (the sign is unproven)."""
    G = np.zeros((3, 6))
    G[:, 0] = [1.0, 0.0, 0.0]
    G[:, 1] = [0.0, 1.0, 0.0]
    active = np.array([1, 1, 0, 0, 0, 0], bool)
    T = np.array([0.0, 0.0, 1.0]) * TORQUE_NM
    D, W, IW, am, *_ = packed(G, T, active=active)
    valid, _ = certify.farkas_check(D, am, 1e-20, 0.0, 1.0)  # y·g_LR > 0: h = inf
    assert not valid
    valid, _ = certify.farkas_check(D, am, 0.0, 0.0, 1.0)    # y·g_LR = 0 exactly: proven (exact zeros)
    assert valid


def test_farkas_check_refuses_balanced_sets():
    """No direction certifies a set that balances T (random directions, plain numpy agrees)."""
    G = geometry("kim2020", (0, 0, 0))[0]
    active = np.array([0, 1, 0, 1, 1, 0], bool)
    F = np.array([0, 0.3e-3, 0, 1.0e-3, 1.2e-3, 0])
    T = G @ F
    D, W, IW, am, *_ = packed(G, T, active=active)
    rng = np.random.default_rng(1)
    for y in rng.normal(size=(500, 3)):
        valid, _ = certify.farkas_check(D, am, *y)
        assert not valid and not farkas_holds(G, T, y, np.zeros(6), np.full(6, np.inf), active)


def test_bounded_gap_matches_plain_support_function():
    """With Hill-like bounds the engine's gap is (y·T − h(y)) / ‖y‖ of plain numpy, in N·m."""
    G = geometry("kim2020", (10, 5, 0))[0]
    lower, upper = np.full(6, 1e-3), np.full(6, 2e-3)
    T = np.array([0.0, 0.0, 1.0])
    res = solve_batch(G[None], T[None], lower=lower, upper=upper, fallback=None)
    assert res.status[0] == "infeasible"
    y = res.farkas[0]
    gap = (y @ T - support_h(G, y, lower, upper, np.ones(6, bool))) / np.linalg.norm(y)
    np.testing.assert_allclose(res.farkas_gap[0], gap, rtol=1e-12)


def test_tolerances_are_stated():
    """The certificate's tolerances are module constants at or below 1e-10."""
    assert max(certify.PRIMAL_RTOL, certify.BOUND_RTOL, certify.DUAL_RTOL, certify.COMPL_RTOL,
               certify.GAP_RTOL) <= 1e-10


def test_each_figure_alone_withdraws_the_certificate():
    """within_tolerances: all five figures at half their tolerance pass; any one alone at ten times fails."""
    tols = [certify.PRIMAL_RTOL, certify.BOUND_RTOL, certify.DUAL_RTOL, certify.COMPL_RTOL, certify.GAP_RTOL]
    W = np.zeros((2, 8))
    W[0, :5] = 0.5 * np.array(tols)
    assert certify.within_tolerances(W, 0)
    for k, name in enumerate(certify.FIGURES):
        W[1, :5] = 0.5 * np.array(tols)
        W[1, k] = 10 * tols[k]
        assert not certify.within_tolerances(W, 1), name
        W[1, k] = np.nan
        assert not certify.within_tolerances(W, 1), f"{name} NaN"
    W[1, :5] = 0.5 * np.array(tols)
    W[1, 4] = -10 * certify.GAP_RTOL  # a negative gap as large is as wrong
    assert not certify.within_tolerances(W, 1)


def test_a_primal_residual_three_times_the_tolerance_fails():
    """Forces missing T by 3e-12 of max(Σ‖g_i‖|F_i|, ‖T‖) (numpy) fail the primal check of PRIMAL_RTOL = 1e-12."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = np.array([1e-5, 0.0, 1e-5])
    res = solve_batch(G[None], T[None], fallback=None)
    F = res.forces[0]
    made = max(np.linalg.norm(G, axis=0) @ np.abs(F), np.linalg.norm(T))
    e = 3e-12 * made / np.linalg.norm(T)  # T (1 + e) is 3e-12 of the torque made away from G F
    T2 = T * (1 + e)
    assert 2e-12 < np.linalg.norm(G @ F - T2) / max(made, np.linalg.norm(T2)) < 4e-12
    D, W, IW, am, k, etau, E = packed(G, T2)
    W[W_X, :6] = np.ldexp(F, -k)
    W[W_LAM, :3] = np.ldexp(res.multipliers[0], etau - E)
    ok = certify.kkt_figures(D, W, am, W_X, W_LAM, 0, W_FIG)
    assert not ok and 2e-12 < W[W_FIG, 0] < 4e-12


def test_a_direction_whose_product_only_rounds_to_zero_is_refused():
    """y·g = 2⁻¹⁰⁴ > 0 exactly (fractions) but 0 in floats, on a column without upper bound: h(y) = +inf, no proof."""
    g = np.array([1 + 2.0**-52, 1.0, 0.0])
    y = np.array([1 + 2.0**-52, -(1 + 2.0**-51), 1.0])
    exact = sum(Fraction(a) * Fraction(b) for a, b in zip(g, y))
    assert exact == Fraction(1, 2**104) and float(g[0] * y[0] + g[1] * y[1] + g[2] * y[2]) == 0.0
    G = np.zeros((3, 6))
    G[:, 0] = g
    active = np.array([1, 0, 0, 0, 0, 0], bool)
    D, W, IW, am, *_ = packed(G, np.array([0.0, 0.0, 1.0]), active=active)
    valid, _ = certify.farkas_check(D, am, *y)
    assert not valid
