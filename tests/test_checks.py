"""eomopt.checks: the certificate arithmetic, against independent oracles and against the kernel's own copies."""

from __future__ import annotations

import math

import numpy as np
import pytest
from exact_cases import DERANDOMISED, TORQUE_NM, cases, geometry, packed, support_h
from hypothesis import given
from hypothesis import strategies as st

from eomopt import checks
from eomopt.errors import InputError


def _touching(G, T, i, j):  # noqa: D401
    """A unit y with y·g_i = y·g_j = 0 (to rounding) and y·T > 0: the normal of the facet (g_i, g_j)."""
    y = np.cross(G[:, i], G[:, j])
    y = y if y @ T > 0 else -y
    return y / np.linalg.norm(y)


# --- norms, tolerances ----------------------------------------------------------------------
def test_safe_norm_neither_overflows_nor_underflows():
    """|(1e160, 1e160, 0)| = √2 1e160 and |(1e-200, 0, 0)| = 1e-200, where the squares leave the float range."""
    assert checks.safe_norm([1e160, 1e160, 0.0]) == pytest.approx(math.sqrt(2) * 1e160)
    assert checks.safe_norm([1e-200, 0.0, 0.0]) == pytest.approx(1e-200)
    assert checks.safe_norm([]) == 0.0


@pytest.mark.parametrize("value", [1e-6, 0.5, "1e-9"])
def test_check_rtol_accepts_numbers_between_0_and_1(value):
    """A tolerance strictly between 0 and 1 is returned as a float."""
    assert checks.check_rtol(value) == float(value)


@pytest.mark.parametrize("value", [0, 1, 1.5, -1e-6, math.nan, math.inf, "x", None, True])
def test_check_rtol_refuses_everything_else(value):
    """0, 1, negatives, NaN, inf, non-numbers and booleans raise InputError naming rtol."""
    with pytest.raises(InputError, match="rtol must be a number between 0 and 1"):
        checks.check_rtol(value)


def test_within_rtol_fails_for_nan():
    """A NaN figure never passes its tolerance; the tolerance itself passes."""
    assert checks.within_rtol(1e-6, 1e-6) and not checks.within_rtol(1.1e-6, 1e-6)
    assert not checks.within_rtol(math.nan, 1e-6)


# --- support function and Farkas gap ----------------------------------------------------------
@DERANDOMISED
@given(case=cases(), y=st.lists(st.floats(-1, 1), min_size=3, max_size=3),
       active=st.lists(st.booleans(), min_size=6, max_size=6))
def test_support_function_equals_the_lp_maximum(case, y, active):
    """h(y) equals max y·(G F) over the box computed by an LP (HiGHS), +inf where the LP is unbounded."""
    G, _, lower, upper = case
    y, act = np.array(y), np.array(active)
    h = checks.support_function(G, y, lower, upper, act)
    ref = support_h(G, y, lower, upper, act)
    assert h == ref or abs(h - ref) <= 1e-12 * (np.abs(y @ G) @ np.where(np.isfinite(upper), upper, lower))


def test_farkas_gap_is_negative_for_a_direction_that_does_not_separate():
    """y with y·T < h(y) proves nothing: the gap is negative (a check on |y·T − h| would accept it)."""
    G = np.eye(3, 6)
    lower, upper = np.zeros(6), np.full(6, 1.0)
    T = np.array([0.5, 0.0, 0.0])  # reachable: F_0 = 0.5
    y = np.array([1.0, 0.0, 0.0])  # h(y) = 1 > y·T = 0.5
    assert checks.farkas_gap(G, T, y, lower, upper) == pytest.approx(-0.5)
    assert checks.farkas_gap(G, np.array([2.0, 0, 0]), y, lower, upper) == pytest.approx(1.0)


def test_farkas_gap_of_a_zero_or_nan_direction_is_minus_infinity():
    """A zero or non-finite y proves nothing."""
    G, T = np.eye(3, 6), np.ones(3)
    assert checks.farkas_gap(G, T, np.zeros(3)) == -math.inf
    assert checks.farkas_gap(G, T, np.array([np.nan, 0, 0])) == -math.inf


# --- tilt --------------------------------------------------------------------------------------
@DERANDOMISED
@given(case=cases(hill=False), triple=st.sampled_from([(0, 2, 4), (1, 3, 5), (2, 3, 4), (0, 1, 5), (0, 3, 4)]))
def test_tilt_makes_the_touching_columns_strictly_negative(case, triple):
    """On a facet (g_i, g_j) of the cone of {i, j, k}: after the tilt y·g_i, y·g_j < 0 strictly, y·g_k < 0 and y·T > 0."""
    G, _, _, _ = case
    i, j, k = triple
    y = np.cross(G[:, i], G[:, j])
    y = y / np.linalg.norm(y) * (-1.0 if y @ G[:, k] > 0 else 1.0)
    T = y + 0.1 * (G[:, i] / np.linalg.norm(G[:, i]) + G[:, j] / np.linalg.norm(G[:, j]))
    active = np.isin(np.arange(6), triple)
    t = checks.tilt(G, y, T, active=active)
    c = t @ G / np.linalg.norm(G, axis=0)
    assert (c[list(triple)] < 0).all() and t @ T > 0
    assert checks.farkas_gap(G, T, t, active=active) > 0


def test_tilt_leaves_a_strict_direction_alone():
    """Without a touching column y is returned as it is."""
    G = -np.eye(3, 6) - 0.1
    y = np.array([1.0, 1.0, 1.0])
    assert checks.tilt(G, y, np.ones(3)) is y


# --- the kernel's copies -------------------------------------------------------------------------
def test_the_kernels_tilt_constants_are_the_numpy_modules():
    """exact.certify keeps compiled-in copies of the tilt's constants; they equal eomopt.checks'."""
    from eomopt.exact import certify

    assert (certify.TILT_ZERO, certify.TILT_STEP, certify.TILT_ATOL) == (
        checks.TILT_ZERO, checks.TILT_STEP, checks.TILT_ATOL)


@DERANDOMISED
@given(case=cases(), pair=st.sampled_from([(0, 2), (1, 3), (2, 4), (0, 1, 2), (1, 2, 3, 4)]),
       bounded_too=st.booleans())
def test_the_kernels_tilt_equals_the_numpy_tilt(case, pair, bounded_too):
    """exact.certify.tilt (numba, scaled units) and eomopt.checks.tilt give the same direction."""
    from eomopt.exact import certify
    from eomopt.exact.layout import D_A, D_B, D_L, D_U

    G, T, lower, upper = case
    D, W, IW, am, *_ = packed(G, T, lower, upper)
    A, b = D[D_A:D_A + 3, :6].copy(), D[D_B, :3].copy()
    lo, up = D[D_L, :6].copy(), D[D_U, :6].copy()
    y = _touching(A, b, pair[0], pair[1]) if len(pair) == 2 else b - A[:, list(pair)] @ np.ones(len(pair))
    ok, *t = certify.tilt(D, am, W, IW, *y, bounded_too)
    mine = checks.tilt(A, y, b, lo, up, bounded_too=bounded_too)
    if ok:
        np.testing.assert_allclose(t, mine, rtol=1e-9, atol=1e-12 * np.linalg.norm(y))
    else:
        assert mine is y or np.allclose(mine, y, rtol=0, atol=1e-9 * np.linalg.norm(y))


@DERANDOMISED
@given(case=cases(), y=st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_the_kernels_farkas_check_is_never_more_lenient_than_numpy(case, y):
    """What the kernel's guarded check accepts, the plain numpy check accepts, with the same gap (scaled units)."""
    from eomopt.exact import certify
    from eomopt.exact.layout import D_A, D_B, D_L, D_U

    G, T, lower, upper = case
    D, _, _, am, *_ = packed(G, T, lower, upper)
    y = np.array(y)
    if not np.linalg.norm(y) > 1e-6:
        return
    valid, gap = certify.farkas_check(D, am, *y)
    mine = checks.farkas_gap(D[D_A:D_A + 3, :6], D[D_B, :3], y, D[D_L, :6], D[D_U, :6])
    if valid:
        assert mine > 0 and mine == pytest.approx(gap, rel=1e-12)
    elif math.isfinite(gap):
        assert mine == pytest.approx(gap, rel=1e-9, abs=1e-15)


def test_the_engines_infeasibility_gap_is_the_numpy_gap():
    """An infeasible case: the engine's farkas_gap (N·m) is eomopt.checks.farkas_gap of its certificate."""
    from eomopt.exact import solve_batch

    G = geometry("kim2020", (10, 5, 0))[0]
    lower, upper = np.full(6, 1e-3), np.full(6, 2e-3)
    T = np.array([0.0, 0.0, 100 * TORQUE_NM])
    res = solve_batch(G[None], T[None], lower=lower, upper=upper)
    assert res.status[0] == "infeasible"
    assert res.farkas_gap[0] == pytest.approx(checks.farkas_gap(G, T, res.farkas[0], lower, upper), rel=1e-12)
