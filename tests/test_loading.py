"""Tests of eomopt.mechanics.loading: tensions, pull directions, net force, co-contraction, stiffness."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eomopt.formulations.problem import force_problem
from eomopt.mechanics.loading import (
    internal_loading,
    pull_directions,
    tension_stiffness,
    tensions,
    torque_jacobian,
    warn_if_exceeds_f0,
)
from eomopt.mechanics.paths import muscle_geometry
from eomopt.solvers.engine import ForceSolver
from eomopt.tables import LOADING_COLUMNS, TENSION_COLUMNS

ORIENT = Rotation.from_euler("ZXY", [10.0, 5.0, 0.0], degrees=True)


@pytest.fixture(scope="module")
def adduction(kim):
    """l2 forces of adduction at (10°, 5°, 0°) and the geometry there."""
    sol = ForceSolver("l2").solve(force_problem(kim, motion="adduction", orientation=ORIENT))
    return sol.forces, muscle_geometry(kim, ORIENT)


def test_tension_is_lambda_times_f_in_moment_mode(kim):
    """In moment strength mode the tension of muscle i is λ_i F_i."""
    f = np.linspace(1.0, 2.0, 6)
    np.testing.assert_array_equal(tensions(kim, f), f * kim.strengths)


def test_tension_is_f_in_capacity_mode(kim):
    """In capacity strength mode the tension is F itself."""
    f = np.linspace(1.0, 2.0, 6)
    np.testing.assert_array_equal(tensions(kim.replace(strength_mode="capacity"), f), f)


def test_directions_are_unit_and_point_to_the_pulley(kim, adduction):
    """u_i has norm 1 and points from the tangent point to the pulley."""
    _, geom = adduction
    u = pull_directions(kim, geom.tangent_points)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, rtol=1e-14)
    d = kim.points("pulley") - geom.tangent_points
    np.testing.assert_allclose(np.einsum("ij,ij->i", u, d), np.linalg.norm(d, axis=1), rtol=1e-14)


def test_pull_at_the_tangent_points_makes_the_torque(kim, adduction):
    """Σ E_i × t_i u_i equals G F: the pull where each muscle leaves the globe carries its whole moment."""
    forces, geom = adduction
    t = tensions(kim, forces)
    u = pull_directions(kim, geom.tangent_points)
    moment = np.cross(geom.tangent_points, t[:, None] * u).sum(axis=0)
    np.testing.assert_allclose(moment, geom.G @ forces, rtol=1e-9, atol=1e-15)


def test_net_force_is_the_sum_of_the_pulls(kim, adduction):
    """net_force_N is Σ t_i u_i and tension_total_N is Σ t_i."""
    forces, geom = adduction
    load = internal_loading(kim, forces, geom)
    t = tensions(kim, forces)
    u = pull_directions(kim, geom.tangent_points)
    np.testing.assert_allclose(load.net_force_N, (t[:, None] * u).sum(axis=0), rtol=1e-14)
    assert load.tension_total_N == pytest.approx(t.sum(), rel=1e-14)


def test_cocontraction_matches_its_definition(kim, adduction):
    """c_τ = 1 − |Σ τ_i| / Σ |τ_i| and c_f = 1 − |Σ t_i u_i| / Σ t_i, both in [0, 1]."""
    forces, geom = adduction
    load = internal_loading(kim, forces, geom)
    tau = geom.G * forces[None, :]
    expected = 1 - np.linalg.norm(tau.sum(axis=1)) / np.linalg.norm(tau, axis=0).sum()
    assert load.cocontraction_torque == pytest.approx(expected, rel=1e-12)
    t = tensions(kim, forces)
    assert load.cocontraction_force == pytest.approx(1 - np.linalg.norm(load.net_force_N) / t.sum(), rel=1e-12)
    assert 0 <= load.cocontraction_torque <= 1 and 0 <= load.cocontraction_force <= 1


def test_one_muscle_has_no_cocontraction(kim):
    """A single pulling muscle shares nothing and fights nothing: both indices are 0."""
    forces = np.array([0.0, 1e-3, 0.0, 0.0, 0.0, 0.0])
    load = internal_loading(kim, forces)
    assert load.cocontraction_torque == pytest.approx(0.0, abs=1e-15)
    assert load.cocontraction_force == pytest.approx(0.0, abs=1e-15)


def test_no_forces_give_nan_indices_and_no_flag(kim):
    """NaN forces (a failed solve) give NaN loading numbers and exceeds_f0 False."""
    row = internal_loading(kim, np.full(6, np.nan)).row()
    assert np.isnan(row["net_force_N"]) and np.isnan(row["cocontraction_torque"]) and row["exceeds_f0"] is False


def test_row_has_the_declared_columns(kim, adduction):
    """InternalLoading.row() gives exactly the tension and loading columns of eomopt.tables."""
    forces, geom = adduction
    assert list(internal_loading(kim, forces, geom).row()) == TENSION_COLUMNS + LOADING_COLUMNS


def test_exceeds_f0_is_flagged_and_logged(kim, caplog):
    """A tension above F0 sets exceeds_f0 and logs a warning naming the muscle."""
    sol = ForceSolver("l2").solve(force_problem(kim, torque=[0.0, 0.0, 1.0]))
    load = internal_loading(kim, sol.forces)
    over = load.tensions_N > kim.f0
    assert over[1]  # MR
    with caplog.at_level(logging.WARNING, logger="eomopt.mechanics.loading"):
        assert warn_if_exceeds_f0(load, "test")
    assert "MR" in caplog.text and load.row()["exceeds_f0"] is True


def test_stiffness_is_the_hessian_of_the_tension_potential(kim, adduction):
    """K equals the Hessian of Σ t_i l_i (second differences) and is symmetric."""
    forces, _ = adduction
    t = tensions(kim, forces)

    def potential(delta):
        return t @ muscle_geometry(kim, Rotation.from_rotvec(delta) * ORIENT).lengths

    h, eye = 1e-4, np.eye(3) * 1e-4
    hessian = np.array([[(potential(eye[a] + eye[b]) - potential(eye[a] - eye[b]) - potential(eye[b] - eye[a])
                          + potential(-eye[a] - eye[b])) / (4 * h * h) for b in range(3)] for a in range(3)])
    K = tension_stiffness(kim, forces, ORIENT)
    np.testing.assert_allclose(K, K.T, rtol=0, atol=0)
    np.testing.assert_allclose(K, hessian, rtol=1e-6, atol=1e-6 * np.abs(hessian).max())


def test_antisymmetric_part_of_the_torque_jacobian_is_half_the_torque(kim, adduction):
    """J − K = ½ [τ]×: the part of −∂τ/∂δ that only turns the torque with the globe."""
    forces, geom = adduction
    J = torque_jacobian(kim, forces, ORIENT)
    tau = geom.G @ forces
    cross = np.array([[0, -tau[2], tau[1]], [tau[2], 0, -tau[0]], [-tau[1], tau[0], 0]])
    np.testing.assert_allclose(0.5 * (J - J.T), 0.5 * cross, atol=1e-6 * np.abs(tau).max())


def test_pull_directions_agree_with_the_geometry(kim, adduction):
    """pull_directions equals the unit pull directions MuscleGeometry reports."""
    _, geom = adduction
    np.testing.assert_allclose(pull_directions(kim, geom.tangent_points), geom.directions, rtol=1e-12, atol=1e-15)
