"""Thelen force-length curves and the Hill force bounds."""

import numpy as np
import pytest

from eomopt.mechanics.hill import active_force_length, hill_bounds, optimal_lengths, passive_force_length
from eomopt.mechanics.orientation import Orientation
from eomopt.mechanics.paths import muscle_geometry


def test_active_curve_peaks_at_optimal_length():
    """f_L(1) = 1 and f_L falls off on both sides."""
    assert active_force_length(1.0) == pytest.approx(1.0)
    assert active_force_length(0.8) < 1 and active_force_length(1.2) < 1


def test_active_curve_value():
    """f_L(1.3) = exp(−0.09 / 0.45)."""
    assert active_force_length(1.3) == pytest.approx(np.exp(-0.09 / 0.45))


def test_passive_curve_is_zero_when_slack():
    """f_PE = 0 for l~ <= 1."""
    assert np.all(passive_force_length([0.5, 0.9, 1.0]) == 0)


def test_passive_curve_reaches_one_at_sixty_percent_strain():
    """f_PE(1.6) = 1 (ε0 = 0.6)."""
    assert passive_force_length(1.6) == pytest.approx(1.0)


def test_bounds_at_primary_are_zero_to_f0(kim):
    """At primary position l~ = 1: 0 <= tension <= F0, i.e. F <= F0 / λ in moment mode."""
    b = hill_bounds(kim)
    assert np.allclose(b.lower, 0)
    assert np.allclose(b.upper, kim.f0 / kim.strengths)


def test_default_f0_is_lambda_times_150_gf(kim):
    """F0 defaults to λ × 1.471 N (the UPAT model's values)."""
    assert np.allclose(kim.f0, kim.strengths * 1.471)


def test_optimal_length_defaults_to_primary_path_length(kim):
    """l_opt defaults to the path length at primary position."""
    assert np.allclose(optimal_lengths(kim), muscle_geometry(kim).lengths)


def test_stretched_antagonist_gets_passive_lower_bound(kim):
    """In adduction the stretched LR has a positive passive lower bound, MR none."""
    b = hill_bounds(kim, Orientation.from_fick(25, 0, 0))
    assert b.lower[0] > 0 and b.lower[1] == 0
    assert np.all(b.upper >= b.lower)


def test_capacity_mode_bounds_are_physical_tensions(kim):
    """In capacity mode the bounds on F are F0 times the curves."""
    model = kim.replace(strength_mode="capacity")
    assert np.allclose(hill_bounds(model).upper, model.f0)
