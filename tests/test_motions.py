"""Primitive motions and their default torque."""

import numpy as np
import pytest

from eomopt.errors import InputError
from eomopt.mechanics.motions import (
    MOTIONS,
    constant_acceleration,
    default_magnitude,
    motion_torque,
    parse_motions,
    parse_torque,
)


def test_axes_follow_the_data_sheet():
    """Elevation +x, extorsion +y, adduction +z and their opposites."""
    assert np.allclose(MOTIONS["elevation"], [1, 0, 0]) and np.allclose(MOTIONS["depression"], [-1, 0, 0])
    assert np.allclose(MOTIONS["extorsion"], [0, 1, 0]) and np.allclose(MOTIONS["intorsion"], [0, -1, 0])
    assert np.allclose(MOTIONS["adduction"], [0, 0, 1]) and np.allclose(MOTIONS["abduction"], [0, 0, -1])


def test_default_acceleration_is_10_degrees_in_100_ms():
    """α = 2θ/t² ≈ 34.9 rad/s²."""
    assert constant_acceleration() == pytest.approx(34.9066, rel=1e-4)


def test_default_torque_of_the_paper_globe(kim):
    """T = I α ≈ 1.506e-5 N·m for the kim2020 globe."""
    assert default_magnitude(kim) == pytest.approx(1.506e-5, rel=1e-3)
    assert np.allclose(motion_torque(kim, "abduction"), [0, 0, -default_magnitude(kim)])


def test_all_expands_to_six_motions():
    """'all' is the six primitive motions."""
    assert parse_motions("all") == list(MOTIONS)


@pytest.mark.parametrize("bad", ["up", "elevation,sideways", ""])
def test_unknown_motion_is_rejected(bad):
    """An unknown motion name raises InputError naming the allowed ones."""
    with pytest.raises(InputError, match="elevation"):
        parse_motions(bad)


@pytest.mark.parametrize("bad", ["1,2", "x,y,z", "1,2,inf"])
def test_bad_torque_text_is_rejected(bad):
    """A malformed --torque raises InputError."""
    with pytest.raises(InputError):
        parse_torque(bad)


@pytest.mark.parametrize("bad", [0.0, -1e-5, float("nan")])
def test_non_positive_magnitude_is_rejected(kim, bad):
    """The torque magnitude must be positive and finite."""
    with pytest.raises(InputError):
        motion_torque(kim, "elevation", bad)


def test_non_positive_duration_is_rejected():
    """A non-positive duration raises InputError."""
    with pytest.raises(InputError):
        constant_acceleration(10, 0)
