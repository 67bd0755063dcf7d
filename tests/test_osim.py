"""Reading OpenSim .osim models (eomopt.model.osim): mapping, both formats, left eye, malformed files, convert."""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from eomopt.cli.main import main
from eomopt.errors import ProblemError
from eomopt.mechanics.paths import batch_geometry
from eomopt.model import MUSCLES, load_problem
from eomopt.model.osim import LEFT_EYE_FRAME, RIGHT_EYE_FRAME, muscle_identity, read_osim
from eomopt.model.problem_file import BUNDLED_OSIM, PROBLEMS_DIR, bundled_problems, resolve_problem

V1, V4 = (PROBLEMS_DIR / BUNDLED_OSIM[k] for k in ("upat-v1", "upat-v4"))
FILES = {"v1": V1, "v4": V4}
GRID = np.array([(y, p, r) for y in (-30, 0, 30) for p in (-30, 0, 30) for r in (-10, 0, 10)], dtype=float)


# --- helpers: XML edits of the bundled files --------------------------------------------------
def _edit(version: str, tmp_path, fn, name="edited.osim"):
    """The bundled UPAT file of ``version`` with ``fn(root)`` applied, written to tmp_path."""
    tree = ET.parse(FILES[version])
    fn(tree.getroot())
    path = tmp_path / name
    tree.write(path, encoding="UTF-8", xml_declaration=True)
    return path


def _named(root, tag, name):
    return next(el for el in root.iter(tag) if el.get("name") == name)


def _muscle(root, name="r_Lateral_Rectus"):
    return _named(root, "Millard2012EquilibriumMuscle", name)


def _point(root, muscle, suffix):
    return next(p for p in _muscle(root, muscle).iter("PathPoint") if p.get("name").endswith(suffix))


def _set_body(point, body):
    """Put a path point on another body (3.x <body>, 4.x socket)."""
    el = point.find("body")
    if el is not None:
        el.text = body
    else:
        point.find("socket_parent_frame_connectee_name").text = f"../../../{body}"


def _remove(root, el):
    for parent in root.iter():
        if el in list(parent):
            parent.remove(el)
            return


# --- bundled models and the mapping ------------------------------------------------------------
def test_bundled_osim_names_resolve_and_are_listed():
    """upat-v1 and upat-v4 resolve to the shipped files and are listed among the bundled problems."""
    assert resolve_problem("upat-v1") == V1 and resolve_problem("upat-v4") == V4
    assert {"upat-v1", "upat-v4", "kim2020"} <= set(bundled_problems())
    with pytest.raises(ProblemError, match="upat-v1, upat-v4"):
        resolve_problem("no-such-problem")


def test_load_problem_reads_osim_files():
    """load_problem dispatches .osim paths and bundled names to the OpenSim reader."""
    model = load_problem(V1)
    assert model.name == "upat-v1" and model.wrap_mode == "sphere" and model.strength_mode == "capacity"
    assert load_problem("upat-v4").name == "upat-v4"


def test_frame_mapping_is_a_proper_rotation_onto_eomopt_axes():
    """OpenSim x (anterior) → eomopt y, y (superior) → z, z (right = temporal of the right eye) → x; det +1."""
    M = RIGHT_EYE_FRAME
    np.testing.assert_array_equal(M @ [1, 0, 0], [0, 1, 0])
    np.testing.assert_array_equal(M @ [0, 1, 0], [0, 0, 1])
    np.testing.assert_array_equal(M @ [0, 0, 1], [1, 0, 0])
    assert np.linalg.det(M) == pytest.approx(1.0) and np.linalg.det(LEFT_EYE_FRAME) == pytest.approx(-1.0)


def test_frame_mapping_fits_the_file_points():
    """The LR origin (-0.034, 0.0006, -0.013) in OpenSim is (-13, -34, 0.6) mm in eomopt; insertions are anatomical."""
    model = load_problem("upat-v1")
    np.testing.assert_allclose(model.muscles[0].origin, [-0.013, -0.034, 0.0006], rtol=0, atol=1e-18)
    ins = {m.name: m.insertion for m in model.muscles}
    assert ins["LR"][0] > 0 and ins["MR"][0] < 0  # temporal, nasal
    assert ins["SR"][2] > 0 and ins["IR"][2] < 0  # above, below
    assert all(ins[m][1] > 0 for m in ("LR", "MR", "SR", "IR"))  # recti insert in front of the equator
    assert ins["SO"][1] < 0 and ins["IO"][1] < 0  # obliques behind it
    so = model.muscles[MUSCLES.index("SO")].pulley
    assert so[0] < 0 and so[1] > 0 and so[2] > 0  # the trochlea: nasal, anterior, superior


def test_joint_axes_map_to_yaw_pitch_roll():
    """The UPAT joint's y, z, x axes become yaw (+z), pitch (+x), roll (+y) with positive signs."""
    imp = read_osim(V1)
    assert imp.coordinates == (("r_eye_add_abd", 1), ("r_eye_sup_inf", 1), ("r_eye_inc_exc", 1))
    assert imp.eye == "right" and not imp.model.mirrored


def test_muscle_names_map_onto_the_six():
    """Each UPAT muscle goes to its eomopt name."""
    assert read_osim(V4).muscle_names == {
        "LR": "r_Lateral_Rectus", "MR": "r_Medial_Rectus", "SR": "r_Superior_Rectus",
        "IR": "r_Inferior_Rectus", "SO": "r_Superior_Oblique", "IO": "r_Inferior_Oblique"}


@pytest.mark.parametrize("name, code, side", [
    ("r_Lateral_Rectus", "LR", "right"), ("l_Medial_Rectus", "MR", "left"), ("rectus_superior_r", "SR", "right"),
    ("InferiorRectus", "IR", None), ("obliquus superior", "SO", None), ("r_Inferior_Oblique", "IO", "right"),
    ("LR", "LR", None), ("r_SO", "SO", "right"), ("RIO", "IO", "right"), ("levator_palpebrae", None, None),
])
def test_muscle_identity_from_names(name, code, side):
    """English, Latin and abbreviated names give the muscle and the side."""
    assert muscle_identity(name) == (code, side)


def test_muscle_parameters_are_read():
    """F0, optimal fibre length, tendon slack length, pennation and the globe's mass and inertia come from the file."""
    model = load_problem("upat-v1")
    np.testing.assert_allclose(model.f0, [1.471, 1.574, 1.1768, 1.4269, 0.6031, 0.559], rtol=0, atol=1e-15)
    lr = model.muscles[0]
    assert (lr.optimal_length, lr.tendon_slack_length, lr.pennation_angle) == (0.04898, 0.0084, 0.0)
    assert model.mass == 0.0075 and model.inertia == 4.32e-7 and model.radius == 0.012
    np.testing.assert_allclose(model.strengths, model.f0 / 1.471, rtol=1e-15)


def test_orbital_gains_from_springs_and_expressions():
    """v1's SpringGeneralizedForce gives k_p = 0.002225, k_v = 0; v4's expression gives k_v = 0.002 too."""
    v1, v4 = load_problem("upat-v1"), load_problem("upat-v4")
    assert (v1.orbital_stiffness, v1.orbital_damping) == (0.002225, 0.0)
    assert (v4.orbital_stiffness, v4.orbital_damping) == (0.002225, 0.002)


def test_cubic_orbital_term_is_read_from_the_expression():
    """v4's −34.5297e-4 q³ gives k_c = 3.45297e-3 N·m/rad³ (the hold load uses it); v1's linear spring gives 0."""
    v1, v4 = load_problem("upat-v1"), load_problem("upat-v4")
    assert v4.orbital_cubic_stiffness == pytest.approx(34.5297e-4, rel=1e-12)
    assert v1.orbital_cubic_stiffness == 0.0


def test_both_format_generations_give_the_same_geometry():
    """v1 (3.x) and v4 (4.x) describe the same muscle paths."""
    a, b = batch_geometry(load_problem("upat-v1"), GRID), batch_geometry(load_problem("upat-v4"), GRID)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    np.testing.assert_array_equal(a.moment_arms, b.moment_arms)


def test_ignored_elements_are_logged_one_line_each(caplog):
    """Controllers, constraints, markers, meshes and the other eye are each named in one logged line."""
    with caplog.at_level(logging.INFO, logger="eomopt.model.osim"):
        imp = read_osim(V4)
    lines = [r.getMessage() for r in caplog.records if r.name == "eomopt.model.osim"]
    for needle in ("FixationController 'fixation_controller'", "CoordinateCouplerConstraint 'l_eye_add_abd_con'",
                   "Marker 'r_eye_marker'", "Mesh 'ground_skull.vtp'", "Body 'l_eye'"):
        assert sum(needle in line for line in lines) >= 1, needle
    assert len(imp.ignored) == sum("ignored" in line for line in lines)


def test_provenance_carries_the_mapping_and_the_credit():
    """The model's provenance states the frame, the name mapping and the licence credit."""
    text = load_problem("upat-v1").provenance
    for needle in ("(x, y, z) = (z, x, y) of OpenSim ground", "r_Medial_Rectus → MR", "CCBY 4.0",
                   "arXiv:1807.07332", "yaw = +r_eye_add_abd"):
        assert needle in text


# --- left eye -----------------------------------------------------------------------------------
def left_eye_file(tmp_path):
    """UPAT v1 with its muscles moved to the left eye: mirrored about the mid-sagittal plane z = -0.031 m."""
    def fn(root):
        r_eye, l_eye = _named(root, "Body", "r_eye"), _named(root, "Body", "l_eye")
        wraps = r_eye.find("WrapObjectSet")
        r_eye.remove(wraps)
        l_eye.append(wraps)
        for coord in l_eye.iter("Coordinate"):
            coord.find("locked").text = "false"
        for mu in list(root.iter("Millard2012EquilibriumMuscle")):
            mu.set("name", "l_" + mu.get("name")[2:])
            for pt in mu.iter("PathPoint"):
                x, y, z = (float(v) for v in pt.find("location").text.split())
                if pt.find("body").text == "ground":
                    pt.find("location").text = f"{x!r} {y!r} {-0.062 - z!r}"
                else:
                    pt.find("body").text = "l_eye"
                    pt.find("location").text = f"{x!r} {y!r} {-z!r}"
    return _edit("v1", tmp_path, fn, "left.osim")


def test_left_eye_is_mirrored_into_the_right_eye_frame(tmp_path):
    """A left eye reads as the mirror image: the right eye's points, flagged mirrored, yaw and roll signs flipped."""
    right, left = read_osim(V1), read_osim(left_eye_file(tmp_path))
    assert left.eye == "left" and left.model.mirrored and "mirrored from a left eye" in left.model.provenance
    assert left.coordinates == (("l_eye_add_abd", -1), ("l_eye_sup_inf", 1), ("l_eye_inc_exc", -1))
    for a, b in zip(right.model.muscles, left.model.muscles):
        for key in ("origin", "pulley", "insertion"):
            np.testing.assert_allclose(getattr(b, key), getattr(a, key), rtol=0, atol=1e-15)


def test_mirrored_flag_survives_conversion(tmp_path):
    """eomopt convert of a left eye writes mirrored = true, and the problem file loads with it."""
    out = tmp_path / "left.toml"
    assert main(["convert", str(left_eye_file(tmp_path)), "--output", str(out)]) == 0
    assert "mirrored = true" in out.read_text() and load_problem(out).mirrored


# --- conversion ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["upat-v1", "upat-v4"])
def test_converted_problem_file_gives_the_same_numbers(tmp_path, name, capsys):
    """eomopt convert writes a problem file whose lengths, moment arms and parameters equal the .osim's to 1e-12."""
    out = tmp_path / f"{name}.toml"
    assert main(["convert", name, "--output", str(out)]) == 0
    assert "r_Lateral_Rectus → LR" in capsys.readouterr().out
    a, b = load_problem(name), load_problem(out)
    ga, gb = batch_geometry(a, GRID), batch_geometry(b, GRID)
    np.testing.assert_allclose(gb.lengths, ga.lengths, rtol=0, atol=1e-12)
    np.testing.assert_allclose(gb.moment_arms, ga.moment_arms, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.f0, a.f0, rtol=0, atol=1e-12)
    for key in ("mass", "radius", "inertia", "orbital_stiffness", "orbital_damping"):
        assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-12)
    assert (b.wrap_mode, b.strength_mode, b.provenance) == (a.wrap_mode, a.strength_mode, a.provenance)
    for ma, mb in zip(a.muscles, b.muscles):
        for key in ("optimal_length", "tendon_slack_length", "pennation_angle", "wrap_radius"):
            assert getattr(mb, key) == pytest.approx(getattr(ma, key), abs=1e-15)


# --- malformed files ------------------------------------------------------------------------------
def _no_eye_joint(root):
    joint = _named(root, "CustomJoint", "Right_Eye_Joint")
    _remove(root, joint)


def _swap_axes(root):
    joint = _named(root, "CustomJoint", "Right_Eye_Joint")
    ax = {ta.get("name"): ta for ta in joint.iter("TransformAxis")}
    a, b = ax["rotation1"].find("axis"), ax["rotation2"].find("axis")
    a.text, b.text = b.text, a.text


def _set_text(tag, name, child, text):
    def fn(root):
        _named(root, tag, name).find(child).text = text
    return fn


BAD = [  # (id, edit, element fragment, message fragment)
    ("no-eye-joint", _no_eye_joint, "r_eye", "no eye joint: expected a joint whose child is the eye body 'r_eye'"),
    ("insertion-on-ground", lambda r: _set_body(_point(r, "r_Lateral_Rectus", "Insertion-P3"), "ground"),
     "r_Lateral_Rectus/PathPointSet", "expected the insertion (last path point) on the eye"),
    ("missing-wrap-object", lambda r: next(_muscle(r).iter("wrap_object")).__setattr__("text", "no_such_wrap"),
     "r_Lateral_Rectus/PathWrapSet/wrap_object", "missing wrap object 'no_such_wrap'"),
    ("nan-coordinate", lambda r: _point(r, "r_Lateral_Rectus", "Origin-P1").find("location").__setattr__(
        "text", "nan 0.0006 -0.013"), "RLR-Origin-P1/location", "expected finite numbers"),
    ("duplicate-muscles", lambda r: _muscle(r, "r_Medial_Rectus").set("name", "r_Lateral_Rectus_copy"),
     "r_Lateral_Rectus_copy", "duplicate muscles"),
    ("non-spherical-ellipsoid", _set_text("WrapEllipsoid", "right_eye_wrap", "dimensions", "0.012 0.012 0.013"),
     "right_eye_wrap/dimensions", "non-spherical ellipsoid"),
    ("other-axis-order", _swap_axes, "rotation1/axis", "expected the rotations in Fick order"),
    ("missing-muscle", lambda r: _remove(r, _muscle(r, "r_Inferior_Oblique")), "ForceSet", "missing IO"),
    ("insertion-inside-sphere", _set_text("WrapEllipsoid", "right_eye_wrap", "dimensions", "0.0125 0.0125 0.0125"),
     "insertion", "inside its wrap sphere"),
    ("moving-path-point", lambda r: _point(r, "r_Lateral_Rectus", "Pulley-P2").__setattr__("tag", "MovingPathPoint"),
     "RRL-Pulley-P2", "expected fixed PathPoints"),
    ("wrap-cylinder", lambda r: _named(r, "WrapEllipsoid", "right_eye_wrap").__setattr__("tag", "WrapCylinder"),
     "right_eye_wrap", "expected a WrapSphere or a WrapEllipsoid with equal axes"),
    ("not-a-custom-joint", lambda r: _named(r, "CustomJoint", "Right_Eye_Joint").__setattr__("tag", "BallJoint"),
     "Right_Eye_Joint", "expected the eye joint to be a CustomJoint"),
    ("scaled-coordinate", lambda r: next(ta for ta in _named(r, "CustomJoint", "Right_Eye_Joint").iter(
        "TransformAxis") if ta.get("name") == "rotation2").find(".//coefficients").__setattr__("text", "2 0"),
     "rotation2/function/coefficients", "expected coefficients 1 0"),
    ("anisotropic-inertia", lambda r: next(el for el in _named(r, "Body", "r_eye") if el.tag in (
        "inertia_xx", "inertia")).__setattr__("text", "5e-7" if r.get("Version") == "30000" else
                                               "5e-7 4.32e-7 4.32e-7 0 0 0"), "r_eye/inertia",
     "expected an isotropic inertia"),
]


@pytest.mark.parametrize("version", ["v1", "v4"])
@pytest.mark.parametrize("edit, element, fragment", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_malformed_osim_raises_problem_error(tmp_path, version, edit, element, fragment):
    """Each malformed file raises a ProblemError naming the file, the element and what was expected."""
    path = _edit(version, tmp_path, edit)
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    message = str(info.value)
    assert str(path) in message and element in message and fragment in message, message


@pytest.mark.parametrize("text, fragment", [
    ("this is not XML", "not valid XML"), ("<Model name='x'/>", "expected <OpenSimDocument> holding a <Model>"),
    ("", "not valid XML"),
])
def test_non_opensim_files_raise_problem_error(tmp_path, text, fragment):
    """A file that is not an OpenSim document is refused with a clear message."""
    path = tmp_path / "bad.osim"
    path.write_text(text)
    with pytest.raises(ProblemError, match=fragment):
        load_problem(path)


@pytest.mark.parametrize("command", [["convert", "{p}", "--output", "{o}"], ["geometry", "--problem", "{p}"],
                                     ["solve", "--problem", "{p}", "--motion", "adduction"]])
@pytest.mark.parametrize("edit, element, fragment", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_cli_refuses_a_malformed_osim_with_one_line(tmp_path, capsys, command, edit, element, fragment):
    """convert, geometry and solve exit 2 with one line on stderr naming the file for each malformed model."""
    path = _edit("v4", tmp_path, edit)
    argv = [a.format(p=path, o=tmp_path / "out.toml") for a in command]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err and str(path) in err
    assert not (tmp_path / "out.toml").exists()
