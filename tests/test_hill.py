"""Thelen force-length curves and the Hill force bounds."""

import dataclasses

import numpy as np
import pytest

from eomopt.mechanics.hill import active_force_length, hill_bounds, optimal_lengths, passive_force_length
from eomopt.mechanics.orientation import Orientation
from eomopt.mechanics.paths import muscle_geometry, path_lengths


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


def test_tendon_slack_length_takes_its_share_of_the_path(kim):
    """With a tendon slack length l_s the fibres take l − l_s: the bounds follow l~ = (l − l_s) / l_opt."""
    muscles = tuple(dataclasses.replace(m, tendon_slack_length=0.005, optimal_length=0.035) for m in kim.muscles)
    model = kim.replace(muscles=muscles)
    lengths = path_lengths(model, (20, 0, 0))
    l_norm = (lengths - 0.005) / 0.035
    bounds = hill_bounds(model, (20, 0, 0))
    scale = model.f0 / model.tension_scale
    np.testing.assert_allclose(bounds.lower, scale * passive_force_length(l_norm), rtol=1e-15)
    np.testing.assert_allclose(bounds.upper, scale * (active_force_length(l_norm) + passive_force_length(l_norm)),
                               rtol=1e-15)


def test_pennation_keeps_the_fibre_height(kim):
    """With pennation α₀ the fibre is √((l_opt sin α₀)² + (l − l_s)²) long and pulls with cos α along the tendon."""
    alpha0 = np.radians(20)
    muscles = tuple(dataclasses.replace(m, pennation_angle=alpha0, optimal_length=0.04) for m in kim.muscles)
    model = kim.replace(muscles=muscles)
    along = path_lengths(model)
    fibre = np.hypot(0.04 * np.sin(alpha0), along)
    l_norm, cos_a = fibre / 0.04, along / fibre
    bounds = hill_bounds(model)
    scale = model.f0 / model.tension_scale * cos_a
    np.testing.assert_allclose(bounds.upper, scale * (active_force_length(l_norm) + passive_force_length(l_norm)),
                               rtol=1e-14)


def test_a_path_shorter_than_its_tendon_carries_no_force(kim):
    """l ≤ l_s: the rigid tendon is slack, both bounds are zero."""
    muscles = tuple(dataclasses.replace(m, tendon_slack_length=0.2) for m in kim.muscles)
    bounds = hill_bounds(kim.replace(muscles=muscles), lengths=[0.05] * 6, l_opt=[0.04] * 6)
    assert (bounds.lower == 0).all() and (bounds.upper == 0).all()


def test_a_path_exactly_as_long_as_its_tendon_carries_no_force(kim):
    """l = l_s: no fibre length is left, the tendon is just slack and both bounds are zero (not f_L(0) F0)."""
    muscles = tuple(dataclasses.replace(m, tendon_slack_length=0.03) for m in kim.muscles)
    bounds = hill_bounds(kim.replace(muscles=muscles), lengths=[0.03] * 6, l_opt=[0.01] * 6)
    assert (bounds.lower == 0).all() and (bounds.upper == 0).all()


def test_overstretched_fibre_in_a_batch_names_the_muscle(kim):
    """hill_bounds of (N, 6) lengths (the sweep's batched geometry) names the muscle of a fibre stretched beyond the limit."""
    import dataclasses

    from eomopt.errors import ProblemError
    from eomopt.mechanics.hill import MAX_NORMALISED_LENGTH
    from eomopt.mechanics.paths import batch_geometry

    muscles = tuple(dataclasses.replace(m, optimal_length=1e-6) if m.name == "IO" else m for m in kim.muscles)
    model = dataclasses.replace(kim, muscles=muscles)
    lengths = batch_geometry(model, np.array([[0.0, 0, 0], [10, 0, 0], [-10, 5, 0]])).lengths
    assert lengths[:, 5].min() / 1e-6 > MAX_NORMALISED_LENGTH  # the oracle: IO is overstretched everywhere
    with pytest.raises(ProblemError, match="muscle IO, field 'optimal_length'"):
        hill_bounds(model, lengths=lengths)


def test_a_fibre_just_beyond_the_stretch_limit_is_refused(kim):
    """l~ = 11 (> MAX_NORMALISED_LENGTH = 10) raises a ProblemError; l~ = 9.5 still has finite bounds."""
    from eomopt.errors import ProblemError

    assert np.isfinite(hill_bounds(kim, lengths=[0.095] * 6, l_opt=[0.01] * 6).upper).all()
    with pytest.raises(ProblemError, match="11 times its optimal length"):
        hill_bounds(kim, lengths=[0.11] * 6, l_opt=[0.01] * 6)


def test_passive_curve_has_thelens_published_shape():
    """f_PE = (exp(k_PE (l~ − 1)/ε0) − 1)/(exp(k_PE) − 1), Thelen 2003 Eq. 3 with k_PE = 5, ε0 = 0.6, at five stretches."""
    k_pe, e0 = 5.0, 0.6  # Thelen (2003), J Biomech Eng 125:70, Table 1 (young adults)
    stretch = np.array([1.05, 1.2, 1.3, 1.45, 1.8])
    expected = (np.exp(k_pe * (stretch - 1) / e0) - 1) / (np.exp(k_pe) - 1)
    np.testing.assert_allclose(passive_force_length(stretch), expected, rtol=1e-14)
    assert passive_force_length(1.3) == pytest.approx(0.0758582, rel=1e-6)  # (e^2.5 − 1)/(e^5 − 1)


def test_active_curve_has_thelens_published_shape():
    """f_L = exp(−(l~ − 1)²/γ), γ = 0.45 (Thelen 2003 Eq. 2), at five lengths."""
    lengths = np.array([0.5, 0.8, 1.1, 1.3, 1.6])
    np.testing.assert_allclose(active_force_length(lengths), np.exp(-(lengths - 1) ** 2 / 0.45), rtol=1e-14)
