"""The loads (eomopt.mechanics.orbit) and force_problem under them."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eomopt.errors import InputError
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import motion_torque
from eomopt.mechanics.orbit import G_PER_DEG_NM_PER_RAD, OrbitalTissue, load_torque, parse_load
from eomopt.mechanics.orientation import Orientation
from eomopt.model import load_problem

TISSUE = OrbitalTissue(stiffness=6.7e-3, cubic=3.5e-3, viscosity=2e-3)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_elastic_torque_is_the_gradient_of_the_energy(theta):
    """k_p θ + k_c |θ|² θ equals the central-difference gradient of ½ k_p |θ|² + ¼ k_c |θ|⁴."""
    th, h = np.array(theta), 1e-6
    grad = np.array([(TISSUE.energy(th + h * e) - TISSUE.energy(th - h * e)) / (2 * h) for e in np.eye(3)])
    assert np.allclose(TISSUE.elastic(th), grad, rtol=1e-6, atol=1e-12)


def test_restoring_torque_opposes_rotation_and_velocity():
    """The tissues' torque is −(k_p + k_c |θ|²) θ − k_v ω, computed by hand."""
    th, om = np.array([0.1, 0.0, -0.2]), np.array([0.0, 3.0, 0.0])
    expected = -(6.7e-3 + 3.5e-3 * 0.05) * th - 2e-3 * om
    assert np.allclose(TISSUE.restoring(th, om), expected, rtol=1e-14)


def test_load_torques_by_load():
    """inertial adds nothing, hold the elastic torque, orbital also the viscous one."""
    th, om = np.array([0.0, 0.0, 0.3]), np.array([0.0, 0.0, 5.0])
    assert np.array_equal(load_torque("inertial", TISSUE, th, om), np.zeros(3))
    assert np.allclose(load_torque("hold", TISSUE, th, om), [0, 0, 6.7e-3 * 0.3 + 3.5e-3 * 0.027])
    assert np.allclose(load_torque("orbital", TISSUE, th, om), [0, 0, 6.7e-3 * 0.3 + 3.5e-3 * 0.027 + 2e-3 * 5.0])


def test_one_gram_per_degree_in_si():
    """1 g/deg at r = 12 mm is 9.80665e-3 N × 0.012 m per (π/180) rad."""
    assert G_PER_DEG_NM_PER_RAD == pytest.approx(6.7426e-3, rel=1e-4)


@pytest.mark.parametrize("bad", ["nope", None, ""])
def test_parse_load_refuses_unknown_names(bad):
    """An unknown load is an InputError naming the choices."""
    with pytest.raises(InputError, match="inertial, orbital, hold"):
        parse_load(bad)


@pytest.mark.parametrize("field", ["stiffness", "cubic", "viscosity"])
def test_tissue_refuses_negative_gains(field):
    """A negative orbital gain is refused."""
    with pytest.raises(InputError, match=field):
        OrbitalTissue(**{field: -1.0})


def test_hold_problem_torque_at_a_pure_yaw():
    """hold at yaw θ (Listing, no pitch) asks the muscles for (k_p θ + k_c θ³) about +z, from the file's [orbit]."""
    model = load_problem("upat-physiological")
    fp = force_problem(model, load="hold", orientation=Orientation.listing(20, 0))
    th = np.radians(20)
    expected = model.orbital_stiffness * th + model.orbital_cubic_stiffness * th**3
    assert np.allclose(fp.torque, [0, 0, expected], rtol=1e-12, atol=1e-15)
    assert fp.load == "hold" and np.array_equal(fp.load_torque, fp.torque)


def test_orbital_problem_adds_the_orbit_to_the_motion():
    """orbital = the motion's I α plus k_p θ + k_c |θ|² θ + k_v ω."""
    model = load_problem("upat-physiological")
    om = np.array([0.0, 0.0, 2.0])
    fp = force_problem(model, motion="adduction", load="orbital", orientation=Orientation.listing(10, 0),
                       angular_velocity=om)
    tissue = OrbitalTissue.of(model)
    th = np.array([0, 0, np.radians(10)])
    assert np.allclose(fp.torque, motion_torque(model, "adduction") + tissue.elastic(th) + tissue.viscosity * om)
    assert np.allclose(fp.load_torque, tissue.elastic(th) + tissue.viscosity * om)


def test_inertial_is_the_default_and_unchanged():
    """Without a load the torque is the motion's alone and the load torque is zero."""
    model = load_problem("kim2020")
    fp = force_problem(model, motion="elevation", orientation=(10, 5, 0))
    assert fp.load == "inertial" and np.array_equal(fp.load_torque, np.zeros(3))
    assert np.array_equal(fp.torque, motion_torque(model, "elevation"))


def test_hold_refuses_a_motion():
    """hold is static fixation: a motion with it is refused."""
    with pytest.raises(InputError, match="static fixation"):
        force_problem(load_problem("kim2020"), motion="adduction", load="hold")


def test_model_defaults_to_upat_gains():
    """A model without [orbit] gets UPAT's k_p, k_c and k_v."""
    tissue = OrbitalTissue.of(load_problem("kim2020"))
    assert (tissue.stiffness, tissue.cubic, tissue.viscosity) == (2.225e-3, 3.453e-3, 2e-3)


def test_problem_file_cubic_stiffness_range(tmp_path):
    """[orbit] cubic_stiffness is read in N·m/rad³ and refused when negative, naming the field."""
    from eomopt.errors import ProblemError

    text = open(load_problem("upat-physiological").source, encoding="utf-8").read()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("cubic_stiffness = 0.003453", "cubic_stiffness = -1.0"))
    with pytest.raises(ProblemError, match="orbital_cubic_stiffness"):
        load_problem(bad)
