"""eomopt.checks: the edge cases that decide a certificate (exact zeros, a gap of exactly zero), each against
a hand computation or scipy's LP. These kill one-line mutants of the checks that the random cases of
tests/test_checks.py leave alive (``ci > 0`` → ``ci >= 0``, ``gap > 0`` → ``gap >= 0``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from eomopt import checks

#: Two unbounded columns e_x and e_y (N·m per N): the torques they make with F >= 0 are the quadrant z = 0.
PLANE = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])


def test_support_function_of_a_direction_orthogonal_to_unbounded_columns_is_zero():
    """y = e_z has y·g_i = 0 exactly on both unbounded columns: h(y) = 0 (the LP's maximum), not +inf."""
    y = np.array([0.0, 0.0, 1.0])
    lp = linprog(-(y @ PLANE), bounds=[(0, None)] * 2, method="highs")
    assert lp.status == 0 and -lp.fun == 0.0
    assert checks.support_function(PLANE, y) == 0.0


def test_the_normal_of_the_plane_proves_a_torque_off_it_unreachable():
    """T = (1, 1, 2) lies 2 N·m off the plane z = 0 of the columns: y = e_z gives the gap 2 N·m (the distance)."""
    gap = checks.farkas_gap(PLANE, [1.0, 1.0, 2.0], [0.0, 0.0, 1.0])
    assert gap == pytest.approx(2.0, rel=1e-15)


def test_certify_direction_refuses_a_direction_whose_gap_is_exactly_zero():
    """Columns e_x, e_y with F <= 1 and T = (1, 5, 0): y = e_x has y·T = h(y) = 1, so it proves nothing."""
    T, y = np.array([1.0, 5.0, 0.0]), np.array([1.0, 0.0, 0.0])
    lower, upper = np.zeros(2), np.ones(2)
    assert checks.farkas_gap(PLANE, T, y, lower, upper) == 0.0  # y·T = 1, h(y) = max F_x = 1
    assert checks.certify_direction(PLANE, T, y, lower, upper) is None


def test_certify_direction_accepts_a_separating_direction_with_its_gap():
    """The same box and T = (1, 5, 0): y = e_y separates, y·T − h(y) = 5 − 1 = 4 N·m."""
    got = checks.certify_direction(PLANE, [1.0, 5.0, 0.0], [0.0, 1.0, 0.0], np.zeros(2), np.ones(2))
    assert got is not None
    np.testing.assert_allclose(got[0], [0.0, 1.0, 0.0])
    assert got[1] == pytest.approx(4.0, rel=1e-15)


@pytest.mark.parametrize("y", [[np.inf, 0.0, 0.0], [0.0, -np.inf, 1.0]])
def test_farkas_gap_of_an_infinite_direction_is_minus_infinity(y):
    """A direction with an infinite component proves nothing: its gap is −inf (not NaN, not +inf)."""
    assert checks.farkas_gap(PLANE, [1.0, 1.0, 2.0], y) == -np.inf
