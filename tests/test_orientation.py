"""Fick angles, rotation vectors and Listing's law."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eomopt.errors import InputError
from eomopt.mechanics.orientation import Orientation, as_orientation, listing_roll, parse_orientation

angles = st.floats(-40, 40)


def test_positive_yaw_turns_gaze_nasally():
    """Positive yaw (adduction) turns the line of sight towards −x (nasal, right eye)."""
    assert Orientation.from_fick(10, 0, 0).gaze[0] < 0


def test_positive_pitch_turns_gaze_up():
    """Positive pitch (elevation) turns the line of sight towards +z."""
    assert Orientation.from_fick(0, 10, 0).gaze[2] > 0


def test_positive_roll_is_extorsion():
    """Positive roll turns the top of the globe (+z) temporally (+x): extorsion."""
    top = Orientation.from_fick(0, 0, 10).rotation.apply([0, 0, 1])
    assert top[0] > 0


def test_fick_sequence_is_yaw_then_pitch_about_rotated_x():
    """Yaw about z first, then pitch about the rotated x axis."""
    o = Orientation.from_fick(30, 20, 0)
    g = o.gaze
    assert np.degrees(np.arcsin(g[2])) == pytest.approx(20)
    assert np.degrees(np.arctan2(-g[0], g[1])) == pytest.approx(30)


@settings(max_examples=50, deadline=None)
@given(angles, angles, angles)
def test_fick_round_trip(yaw, pitch, roll):
    """Fick angles survive a round trip through the rotation."""
    assert np.allclose(Orientation.from_fick(yaw, pitch, roll).fick(), [yaw, pitch, roll], atol=1e-9)


def test_listing_example_of_the_data_sheet():
    """θ = φ = 20° gives ψ ≈ −3.56° (docs/conventions.md §6)."""
    assert Orientation.listing(20, 20).fick()[2] == pytest.approx(-3.56, abs=5e-3)
    assert listing_roll(20, 20) == pytest.approx(-3.56, abs=5e-3)


@settings(max_examples=50, deadline=None)
@given(angles, angles)
def test_listing_rotation_vector_has_no_torsion(yaw, pitch):
    """Under Listing's law the rotation vector has no y (torsional) component."""
    o = Orientation.listing(yaw, pitch)
    assert abs(o.rotvec[1]) < 1e-12
    assert o.fick()[2] == pytest.approx(listing_roll(yaw, pitch), abs=1e-9)


def test_from_gaze_points_the_line_of_sight():
    """from_gaze points the line of sight along the requested direction."""
    g = np.array([0.3, 0.9, -0.2])
    assert np.allclose(Orientation.from_gaze(g).gaze, g / np.linalg.norm(g))


def test_rotvec_round_trip():
    """from_rotvec and rotvec are inverse."""
    v = np.array([0.1, -0.05, 0.2])
    assert np.allclose(Orientation.from_rotvec(v).rotvec, v)


@pytest.mark.parametrize("bad", ["1,2", "a,b,c", "1,2,3,4", "nan,0,0"])
def test_parse_orientation_rejects_bad_text(bad):
    """Malformed --orientation text raises InputError."""
    with pytest.raises(InputError):
        parse_orientation(bad)


def test_non_finite_fick_angles_are_rejected():
    """Non-finite Fick angles raise InputError."""
    with pytest.raises(InputError, match="finite"):
        Orientation.from_fick(np.inf, 0, 0)


def test_as_orientation_accepts_two_angles():
    """Two angles mean (yaw, pitch) with zero roll."""
    assert np.allclose(as_orientation([5, 6]).fick(), [5, 6, 0])


def test_zero_gaze_is_rejected():
    """A zero gaze vector raises InputError."""
    with pytest.raises(InputError):
        Orientation.from_gaze([0, 0, 0])
