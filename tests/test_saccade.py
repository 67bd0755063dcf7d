"""Motion profiles: the main-sequence saccade and its simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eomopt.analysis.simulate import simulate
from eomopt.errors import InputError
from eomopt.mechanics.saccade import constant_profile, peak_to_mean, peak_velocity_deg_s, saccade_profile
from eomopt.model import load_problem


@pytest.mark.parametrize("amplitude, peak", [(5, 213.0), (15, 352.0), (30, 455.0), (40, 502.0), (60, 502.0),
                                             (10, 282.5)])
def test_peak_velocity_is_the_main_sequence(amplitude, peak):
    """Hopf et al.'s 213, 352, 455 °/s at 5°, 15°, 30°, linear between, saturating at 502 °/s from 40°."""
    assert peak_velocity_deg_s(amplitude) == pytest.approx(peak, rel=1e-12)


def test_peak_velocity_below_five_degrees_rises_linearly_from_rest():
    """Below 5° the main sequence is the line from (0°, 0 °/s) to (5°, 213 °/s): 2° peaks at 85.2 °/s."""
    assert peak_velocity_deg_s(2.0) == pytest.approx(213.0 * 2.0 / 5.0, rel=1e-12)


@pytest.mark.parametrize("amplitude", [0.0, -3.0, float("nan")])
def test_peak_velocity_refuses_an_amplitude_that_is_not_positive(amplitude):
    """A saccade of 0°, a negative or a NaN amplitude is refused with an InputError."""
    with pytest.raises(InputError, match="positive"):
        peak_velocity_deg_s(amplitude)


def test_constant_profile_is_the_papers_uniform_acceleration():
    """φ = ½ α t², φ' = α t, φ'' = α: 10° in 0.1 s from rest (α = 2 · 10° / (0.1 s)²)."""
    alpha = 2 * math.radians(10.0) / 0.1**2
    p = constant_profile(alpha, 0.1)
    t = np.array([0.0, 0.025, 0.05, 0.1])
    np.testing.assert_allclose(p.angle(t), 0.5 * alpha * t**2, rtol=1e-15)
    np.testing.assert_allclose(p.velocity(t), alpha * t, rtol=1e-15)
    np.testing.assert_allclose(p.acceleration(t), alpha, rtol=1e-15)
    assert p.amplitude == pytest.approx(math.radians(10.0), rel=1e-14)
    assert p.peak_velocity == pytest.approx(math.radians(200.0), rel=1e-14)  # the paper's 200 °/s at the end


def test_ten_degree_saccade_lasts_45_to_60_ms():
    """A 10° saccade lasts within the measured 45–60 ms and peaks at its interpolated 282.5 °/s."""
    p = saccade_profile(10.0)
    assert 0.045 <= p.duration <= 0.060
    assert math.degrees(p.peak_velocity) == pytest.approx(282.5)


def test_peak_to_mean_matches_a_numerical_integral():
    """Q = 1 / mean of (4 s (1 − s))^p, checked by quadrature."""
    s = np.linspace(0, 1, 200001)
    mean = np.trapezoid((4 * s * (1 - s)) ** 1.25, s)
    assert peak_to_mean() == pytest.approx(1 / mean, rel=1e-8)


@pytest.mark.parametrize("amplitude", [5.0, 20.0])
def test_profile_is_consistent(amplitude):
    """φ' and φ'' are the derivatives of φ (central differences); φ(D) = A, at rest at both ends."""
    p = saccade_profile(amplitude)
    t = np.linspace(0.02, 0.98, 25) * p.duration
    h = 1e-7
    np.testing.assert_allclose((p.angle(t + h) - p.angle(t - h)) / (2 * h), p.velocity(t), rtol=1e-6)
    np.testing.assert_allclose((p.velocity(t + h) - p.velocity(t - h)) / (2 * h), p.acceleration(t), rtol=1e-5,
                               atol=1e-6 * p.accel)
    assert p.angle(p.duration) == pytest.approx(math.radians(amplitude), rel=1e-12)
    assert p.velocity(0.0) == 0.0 and p.velocity(p.duration) == 0.0 and p.acceleration(0.0) == 0.0
    assert np.max(p.acceleration(np.linspace(0, p.duration, 4001))) == pytest.approx(p.accel, rel=1e-5)


def test_simulated_saccade_reaches_its_amplitude():
    """A balanced set follows the profile: a 10° abduction saccade ends at 10° after its own duration."""
    model = load_problem("kim2020")
    res = simulate(model, motion="abduction", profile="saccade", angle_deg=10.0, formulation="l2",
                   freeze_geometry=True, rtol=1e-7, atol=1e-10)
    s = res.summary
    assert s["profile"] == "saccade" and s["duration_s"] == pytest.approx(saccade_profile(10.0).duration)
    assert s["final_angle_deg"] == pytest.approx(10.0, abs=1e-5) and s["off_axis_deg"] < 1e-9
    peak = res.history[["omega_x_rad_s", "omega_y_rad_s", "omega_z_rad_s"]].abs().to_numpy().max()
    assert math.degrees(peak) == pytest.approx(282.5, rel=1e-6)  # the 101 output points include D/2


def test_simulated_orbital_load_is_the_orbit_torque():
    """With load='orbital' the history's load is k_p θ + k_c |θ|² θ + k_v ω of the model's [orbit]."""
    model = load_problem("upat-physiological")
    res = simulate(model, motion="adduction", load="orbital", n_steps=10)
    h = res.history.iloc[-1]
    th = np.array([h[f"rotvec_{a}_rad"] for a in "xyz"])
    om = np.array([h[f"omega_{a}_rad_s"] for a in "xyz"])
    expected = (model.orbital_stiffness + model.orbital_cubic_stiffness * th @ th) * th + model.orbital_damping * om
    np.testing.assert_allclose([h[f"load_{a}_Nm"] for a in "xyz"], expected, rtol=1e-12, atol=1e-18)
    assert res.summary["load"] == "orbital" and res.summary["cubic_Nm_per_rad3"] == model.orbital_cubic_stiffness


@pytest.mark.parametrize("kwargs, match", [
    (dict(load="hold"), "static fixation"),
    (dict(load="inertial", orbital_load=True), "contradicts"),
    (dict(profile="saccade", accel=30.0), "amplitude"),
    (dict(profile="ramp"), "constant, saccade"),
])
def test_simulate_refuses_what_is_not_a_motion(kwargs, match):
    """hold, contradictory load switches, a saccade with an acceleration and unknown profiles are refused."""
    with pytest.raises(InputError, match=match):
        simulate(load_problem("kim2020"), motion="adduction", **kwargs)
