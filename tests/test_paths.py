"""Muscle paths, the tangent-point model and the moment matrix G."""

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from eomopt.mechanics.orientation import Orientation
from eomopt.mechanics.paths import moment_matrix, muscle_geometry
from eomopt.model.muscles import MUSCLES

# Table 1 main actions: (muscle, axis index, sign). Axes: x elevation, y extorsion, z adduction.
MAIN_ACTIONS = [
    ("MR", 2, +1), ("LR", 2, -1),
    ("SR", 0, +1), ("SR", 1, -1), ("SR", 2, +1),
    ("IR", 0, -1), ("IR", 1, +1), ("IR", 2, +1),
    ("SO", 1, -1), ("SO", 0, -1), ("SO", 2, -1),
    ("IO", 1, +1), ("IO", 0, +1), ("IO", 2, -1),
]


@pytest.mark.parametrize("muscle,axis,sign", MAIN_ACTIONS)
def test_primary_columns_carry_table1_signs(kim, muscle, axis, sign):
    """At primary position each column of G has the sign of the paper's Table 1 actions."""
    G = moment_matrix(kim)
    assert np.sign(G[axis, MUSCLES.index(muscle)]) == sign


def test_every_muscle_wraps_at_primary_position(anatomy):
    """At primary position every muscle of every bundled anatomy wraps on the globe."""
    assert muscle_geometry(anatomy).wrapping.all()


def test_wrapping_moment_has_the_wrapping_radius(kim):
    """While wrapping, the moment per unit tension has norm r_i and is normal to the muscle plane."""
    geo = muscle_geometry(kim)
    assert np.allclose(np.linalg.norm(geo.arms, axis=0), kim.wrap_radii)
    for i, m in enumerate(kim.muscles):
        assert abs(geo.arms[:, i] @ m.pulley) < 1e-15
        assert abs(geo.arms[:, i] @ geo.insertions[i]) < 1e-15


def test_tangent_point_is_tangent(kim):
    """The segment from the tangent point to the pulley is perpendicular to the radius."""
    geo = muscle_geometry(kim)
    for i, m in enumerate(kim.muscles):
        t = geo.tangent_points[i]
        assert np.linalg.norm(t) == pytest.approx(kim.wrap_radii[i])
        assert abs(t @ (m.pulley - t)) < 1e-12


def test_column_scale_is_lambda_in_moment_mode(kim):
    """In the default strength mode the columns of G are λ times the moment arms."""
    geo = muscle_geometry(kim)
    assert np.allclose(geo.G, geo.arms * kim.strengths)


def test_capacity_mode_keeps_physical_arms(kim):
    """In capacity mode G holds the physical moment arms."""
    geo = muscle_geometry(kim.replace(strength_mode="capacity"))
    assert np.allclose(geo.G, geo.arms)


def test_eyeball_mode_scales_moment_not_direction(kim):
    """The eyeball wrapping radius rescales each moment but keeps its direction."""
    a = muscle_geometry(kim).arms
    b = muscle_geometry(kim.replace(wrap_mode="eyeball")).arms
    cos = np.sum(a * b, axis=0) / np.linalg.norm(a, axis=0) / np.linalg.norm(b, axis=0)
    assert np.allclose(cos, 1.0)
    assert np.allclose(np.linalg.norm(b, axis=0), kim.radius)


def test_insertion_turns_with_the_globe(kim):
    """The insertion is rotated with the globe; pulley and origin are not."""
    o = Orientation.from_fick(15, -5, 3)
    geo = muscle_geometry(kim, o)
    assert np.allclose(geo.insertions, o.rotation.apply(kim.points("insertion")))


def _unwrap_yaw(model, i, lo, hi):
    """Yaw (deg) at which muscle i stops wrapping, between lo and hi."""
    def gap(yaw):
        geo = muscle_geometry(model, Orientation.from_fick(yaw, 0, 0))
        m = model.muscles[i]
        p, P, r = geo.insertions[i], m.pulley, model.wrap_radii[i]
        return np.arccos(p @ P / (r * np.linalg.norm(P))) - np.arccos(r / np.linalg.norm(P))
    return brentq(gap, lo, hi, xtol=1e-13)


def test_lateral_rectus_unwraps_in_strong_abduction(kim):
    """LR wraps at primary position and no longer wraps in strong abduction (the transition exists)."""
    assert muscle_geometry(kim, Orientation.from_fick(-60, 0, 0)).wrapping[0] == np.False_
    assert muscle_geometry(kim).wrapping[0]


def test_moment_matrix_is_continuous_through_unwrapping(kim):
    """G and the path length are continuous where LR stops wrapping."""
    yaw = _unwrap_yaw(kim, 0, -80, 0)
    eps = 1e-7
    before = muscle_geometry(kim, Orientation.from_fick(yaw + eps, 0, 0))
    after = muscle_geometry(kim, Orientation.from_fick(yaw - eps, 0, 0))
    assert before.wrapping[0] and not after.wrapping[0]
    assert np.allclose(before.arms[:, 0], after.arms[:, 0], atol=1e-9 * kim.radius)
    assert before.lengths[0] == pytest.approx(after.lengths[0], abs=1e-10)


def _fd_arms(model, orientation, h=1e-6):
    """−∂l/∂θ about each world axis by central differences (m)."""
    out = np.empty((3, 6))
    for k in range(3):
        axis = np.eye(3)[k]
        plus = Orientation(Rotation.from_rotvec(h * axis) * orientation.rotation)
        minus = Orientation(Rotation.from_rotvec(-h * axis) * orientation.rotation)
        out[k] = -(muscle_geometry(model, plus).lengths - muscle_geometry(model, minus).lengths) / (2 * h)
    return out


@pytest.mark.parametrize("fick", [(0, 0, 0), (20, 10, -5), (-25, -15, 4), (-70, 0, 0), (10, 35, 0)])
def test_moment_arm_is_minus_length_derivative(anatomy, fick):
    """The unscaled moment arm about each axis equals −∂l/∂θ, wrapping or not."""
    o = Orientation.from_fick(*fick)
    assert np.allclose(muscle_geometry(anatomy, o).arms, _fd_arms(anatomy, o), atol=1e-9)


def test_length_derivative_holds_in_eyeball_mode(kim):
    """−∂l/∂θ matches the moment arms also with the paper's single globe radius."""
    model = kim.replace(wrap_mode="eyeball")
    o = Orientation.from_fick(-30, 12, 0)
    assert np.allclose(muscle_geometry(model, o).arms, _fd_arms(model, o), atol=1e-9)


def test_path_length_at_primary_is_plausible(kim):
    """Path lengths at primary position are 3–8 cm (origin → pulley → globe)."""
    lengths = muscle_geometry(kim).lengths
    assert np.all((lengths > 0.03) & (lengths < 0.08))


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_angle = st.floats(-35, 35)


@settings(max_examples=40, deadline=None)
@given(_angle, _angle, st.floats(-10, 10))
def test_moment_arm_is_minus_length_derivative_anywhere(kim, yaw, pitch, roll):
    """Property: at any orientation in the ±35° field the moment arms equal −∂l/∂θ."""
    o = Orientation.from_fick(yaw, pitch, roll)
    assert np.allclose(muscle_geometry(kim, o).arms, _fd_arms(kim, o), atol=2e-9)
