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
    """Fick angles survive a round trip through the rotation (computed, not the stored ones)."""
    rotation = Orientation.from_fick(yaw, pitch, roll).rotation
    assert np.allclose(Orientation(rotation).fick(), [yaw, pitch, roll], atol=1e-9)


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
    assert np.allclose(Orientation(o.rotation).fick(), [yaw, pitch, listing_roll(yaw, pitch)], atol=1e-9)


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


def test_as_orientation_refuses_two_angles():
    """Two angles are refused: roll is not silently 0 (issue 19; the message says three are needed)."""
    with pytest.raises(InputError, match="needs 3 Fick angles"):
        as_orientation([5, 6])


def test_zero_gaze_is_rejected():
    """A zero gaze vector raises InputError."""
    with pytest.raises(InputError):
        Orientation.from_gaze([0, 0, 0])


# --- one rule for the Fick angles ---------------------------------------------------------
@pytest.mark.parametrize("angles", [(0, 90, 0), (0, -90, 0), (1e9, 0, 0), (0, 0, 90), (-90, 0, 0)])
def test_gimbal_lock_and_huge_angles_are_refused_without_a_warning(angles):
    """Pitch ±90° (gimbal lock) and |angle| >= 90° are refused with the rule, and no scipy warning leaks."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="strictly between -90 and 90 deg"):
            Orientation.from_fick(*angles)


def test_cli_refuses_what_sweeps_refuse(capsys):
    """--orientation 1e9,0,0 and 0,90,0 exit 2 with the same rule that sweep specs state."""
    from eomopt.cli.main import main
    from eomopt.mechanics.fick import FICK_RULE

    for text in ("1e9,0,0", "0,90,0"):
        assert main(["solve", "--motion", "adduction", "--orientation", text]) == 2
        err = capsys.readouterr().err
        assert FICK_RULE in err and "--orientation" in err


def test_sweep_spec_error_states_the_same_rule(tmp_path):
    """A sweep spec with pitch 90 is refused with the rule of eomopt.mechanics.fick."""
    from eomopt.analysis.sweep import load_spec
    from eomopt.errors import SweepSpecError
    from eomopt.mechanics.fick import FICK_RULE

    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\nname = "s"\ntask = "solve"\n[axes]\nproblems = ["kim2020"]\n'
                    'motions = ["adduction"]\n[axes.orientation]\nmode = "fick"\npitch_deg = [90]\n')
    with pytest.raises(SweepSpecError) as info:
        load_spec(spec)
    assert FICK_RULE in str(info.value) and "axes.orientation.pitch_deg" in str(info.value)


@pytest.mark.parametrize("command", ["solve", "search", "simulate"])
def test_help_states_the_fick_rule(command, capsys):
    """The --help of every command taking Fick angles states the rule."""
    from eomopt.cli.main import main
    from eomopt.mechanics.fick import FICK_RULE

    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert " ".join(FICK_RULE.split()) in " ".join(capsys.readouterr().out.split())


def test_orientation_keeps_the_angles_it_was_given():
    """fick() returns the given angles exactly, also where the rotation's own angles would differ."""
    o = Orientation.from_fick(30, 89.9999, 20)
    assert tuple(o.fick()) == (30.0, 89.9999, 20.0)
    assert o.fick_deg == (30.0, 89.9999, 20.0)
    assert Orientation.listing(20, 20).fick_deg[:2] == (20.0, 20.0)


def test_a_rotation_at_gimbal_lock_reports_angles_without_a_warning():
    """An Orientation from a rotation at pitch 90° (e.g. reached in a simulation) gives angles silently."""
    import warnings

    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        angles = Orientation(Rotation.from_euler("ZXY", [0, 90, 0], degrees=True)).fick()
    assert angles[1] == pytest.approx(90.0)


def test_listing_rotations_equal_one_at_a_time():
    """The vectorised Listing construction equals Orientation.listing gaze by gaze (to rounding)."""
    from eomopt.mechanics.orientation import listing_rotations

    yaws, pitches = np.meshgrid(np.arange(-30.0, 31.0, 7.5), np.arange(-30.0, 31.0, 5.0))
    stacked = listing_rotations(yaws.ravel(), pitches.ravel()).as_matrix()
    single = np.stack([Orientation.listing(y, p).matrix for y, p in zip(yaws.ravel(), pitches.ravel())])
    assert np.max(np.abs(stacked - single)) < 1e-15
    assert np.array_equal(stacked[(yaws.ravel() == 0) & (pitches.ravel() == 0)][0], np.eye(3))


def test_fick_rotations_equal_one_at_a_time():
    """The vectorised Fick construction equals Orientation.from_fick triple by triple."""
    from eomopt.mechanics.orientation import fick_rotations

    angles = np.array([[10.0, -5.0, 3.0], [-30.0, 25.0, -10.0], [0.0, 0.0, 0.0]])
    stacked = fick_rotations(angles).as_matrix()
    single = np.stack([Orientation.from_fick(*a).matrix for a in angles])
    assert np.max(np.abs(stacked - single)) < 1e-15
