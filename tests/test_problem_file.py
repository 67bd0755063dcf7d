"""Tests of eomopt.model.problem_file: bundled problems, units, validation, round trip."""

from __future__ import annotations

import dataclasses
import hashlib
import re

import numpy as np
import pytest

from eomopt.errors import ProblemError
from eomopt.model import (
    DEFAULT_PROBLEM,
    MUSCLES,
    PROBLEMS_DIR,
    EyeModel,
    dump_problem,
    load_problem,
    problem_hash,
    resolve_problem,
)

BASE = DEFAULT_PROBLEM.read_text(encoding="utf-8")
LR_BODY = BASE.split("[muscles.LR]\n")[1].split("\n\n")[0] + "\n"
IO_BLOCK = "[muscles.IO]\n" + BASE.split("[muscles.IO]\n")[1]


def _write(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _variant(old, new):
    assert BASE.count(old) == 1, old
    return BASE.replace(old, new)


def _assert_close(a: EyeModel, b: EyeModel, tol=1e-12):
    assert (a.name, a.wrap_mode, a.strength_mode, a.provenance) == (b.name, b.wrap_mode, b.strength_mode, b.provenance)
    assert a.mass == pytest.approx(b.mass, abs=tol) and a.radius == pytest.approx(b.radius, abs=tol)
    for ma, mb in zip(a.muscles, b.muscles, strict=True):
        assert ma.name == mb.name
        for key in ("origin", "insertion", "pulley"):
            np.testing.assert_allclose(getattr(ma, key), getattr(mb, key), rtol=0, atol=tol)
        for key in ("strength", "wrap_radius", "optimal_length", "f0"):
            va, vb = getattr(ma, key), getattr(mb, key)
            assert (va is None and vb is None) or va == pytest.approx(vb, abs=tol)


# --- bundled problems -----------------------------------------------------------------
@pytest.mark.parametrize("name", ["kim2020", "seekid", "volkmann"])
def test_bundled_problem_loads(name):
    """Each bundled problem loads into a six-muscle model named after its file."""
    model = load_problem(name)
    assert model.name == name
    assert tuple(m.name for m in model.muscles) == MUSCLES
    assert model.provenance and model.source == str(PROBLEMS_DIR / f"{name}.toml")


def test_default_problem_is_kim2020():
    """DEFAULT_PROBLEM points at the bundled kim2020.toml."""
    assert DEFAULT_PROBLEM == PROBLEMS_DIR / "kim2020.toml" and DEFAULT_PROBLEM.is_file()


def test_si_conversion():
    """kim2020 is converted from mm and g to m and kg."""
    model = load_problem("kim2020")
    np.testing.assert_allclose(model.muscles[0].origin, [-0.013, -0.034, -0.001], rtol=0, atol=1e-15)
    assert model.mass == pytest.approx(0.0075, abs=1e-15)
    assert model.radius == pytest.approx(0.01199, abs=1e-15)


@pytest.mark.parametrize(
    "muscle, key, expected",
    [
        ("SO", "pulley", (-15.27, 11.00, 11.75)),
        ("IO", "insertion", (8.00, -9.18, 0.00)),
        ("IO", "pulley", (-13.00, 10.00, -15.46)),
        ("LR", "pulley", (12.00, -8.00, -0.33)),
        ("MR", "pulley", (-14.00, -5.00, 0.14)),
        ("SR", "origin", (-15.00, -31.76, 3.60)),
        ("MR", "strength", 1.07),
        ("SO", "strength", 0.41),
    ],
)
def test_kim2020_matches_eye_geometry_section_1(muscle, key, expected):
    """kim2020 values equal docs/conventions.md section 1 (mm, signed)."""
    m = load_problem("kim2020").muscles[MUSCLES.index(muscle)]
    scale = 1.0 if key == "strength" else 1e3
    np.testing.assert_allclose(np.asarray(getattr(m, key)) * scale, expected, rtol=0, atol=1e-12)


def test_seekid_values():
    """seekid uses section 2: globe 11.994 mm, MR strength 1.04, IO pulley (-0.5, -2.5, -13)."""
    model = load_problem("seekid")
    assert model.radius == pytest.approx(11.994e-3, abs=1e-15)
    assert model.muscles[1].strength == 1.04
    np.testing.assert_allclose(model.muscles[5].pulley * 1e3, (-0.5, -2.5, -13.0), atol=1e-12)


def test_volkmann_pulley_is_origin():
    """In volkmann every pulley is the origin and the globe radius is 12.439 mm."""
    model = load_problem("volkmann")
    assert model.radius == pytest.approx(12.439e-3, abs=1e-15)
    np.testing.assert_array_equal(model.points("pulley"), model.points("origin"))


def test_metres_and_kilograms_accepted(tmp_path):
    """A file in m and kg is taken as is."""
    def in_si(match):  # the same numbers written in m and kg
        return match.group(1) + re.sub(r"-?\d+\.?\d*", lambda n: repr(float(n.group(0)) / 1000), match.group(2))

    text = _variant('{ length = "mm", mass = "g" }', '{ length = "m", mass = "kg" }')
    text = re.sub(r"^((?:origin|insertion|pulley|mass|radius) = )(.*)$", in_si, text, flags=re.M)
    model = load_problem(_write(tmp_path, text))
    np.testing.assert_array_equal(model.muscles[0].origin, [-0.013, -0.034, -0.001])
    assert model.mass == 0.0075 and model.radius == 0.01199


def test_optional_fields_converted(tmp_path):
    """wrap_radius and optimal_length are converted from mm; f0 stays in N."""
    text = _variant("strength = 1.00\n", "strength = 1.00\nwrap_radius = 12.5\noptimal_length = 40.0\nf0 = 2.0\n")
    lr = load_problem(_write(tmp_path, text)).muscles[0]
    assert (lr.wrap_radius, lr.optimal_length, lr.f0) == pytest.approx((0.0125, 0.040, 2.0), abs=1e-15)


# --- resolve_problem and problem_hash -------------------------------------------------
@pytest.mark.parametrize("spec", ["kim2020", "kim2020.toml"])
def test_resolve_bundled_name(spec):
    """A bundled name, with or without .toml, resolves into PROBLEMS_DIR."""
    assert resolve_problem(spec) == PROBLEMS_DIR / "kim2020.toml"


def test_resolve_existing_path_as_given(tmp_path):
    """An existing path is returned unchanged."""
    path = _write(tmp_path, BASE, name="kim2020.toml")
    assert resolve_problem(path) == path and resolve_problem(str(path)) == path


def test_resolve_missing_file_lists_bundled(tmp_path):
    """A missing file raises ProblemError naming it and listing the bundled problems."""
    spec = str(tmp_path / "nope.toml")
    with pytest.raises(ProblemError) as info:
        resolve_problem(spec)
    assert info.value.file == spec
    assert "file not found; bundled problems: kim2020, seekid, upat-physiological, volkmann" in str(info.value)


def test_problem_hash():
    """problem_hash is the SHA-256 of the bytes; short=True keeps 12 hex digits."""
    full = hashlib.sha256(DEFAULT_PROBLEM.read_bytes()).hexdigest()
    assert problem_hash(DEFAULT_PROBLEM) == full
    assert problem_hash("kim2020", short=True) == full[:12]


# --- bad input ------------------------------------------------------------------------
_LINE_OF_MASS = BASE.splitlines().index("mass = 7.5") + 1

# (id, text, muscle, field, fragment of the message)
BAD = [
    ("toml-syntax", _variant("mass = 7.5", "mass = = 7.5"), None, None, f"invalid TOML: Invalid value (at line {_LINE_OF_MASS}"),
    ("unknown-top-key", 'colour = "blue"\n' + BASE, None, "colour", "allowed keys: problem, globe, muscles"),
    ("missing-globe", _variant("[globe]\nmass = 7.5\nradius = 11.99\n", ""), None, "globe", "missing key 'globe'"),
    ("problem-not-table", "problem = 1\n" + BASE.split("[problem]")[0] + BASE.split("strength_mode = \"moment\"\n")[1],
     None, "problem", "expected a table [problem]"),
    ("unknown-problem-key", _variant('strength_mode = "moment"', 'strength_mode = "moment"\nauthor = "x"'), None, "author",
     "allowed keys: name, provenance, units, wrap_mode, strength_mode"),
    ("missing-name", _variant('name = "kim2020"\n', ""), None, "name", "missing key 'name' in [problem]"),
    ("name-not-string", _variant('name = "kim2020"', "name = 5"), None, "name", "expected a string"),
    ("missing-units", _variant('units = { length = "mm", mass = "g" }\n', ""), None, "units", "missing key 'units'"),
    ("unknown-units-key", _variant('mass = "g" }', 'mass = "g", time = "s" }'), None, "units.time", "allowed keys: length, mass"),
    ("missing-mass-unit", _variant(', mass = "g" }', " }"), None, "units.mass", "missing key 'mass'"),
    ("unknown-length-unit", _variant('length = "mm"', 'length = "cm"'), None, "units.length", "unknown unit 'cm'; expected one of mm, m"),
    ("unknown-mass-unit", _variant('mass = "g"', 'mass = "lb"'), None, "units.mass", "unknown unit 'lb'; expected one of g, kg"),
    ("bad-wrap-mode", _variant('wrap_mode = "insertion"', 'wrap_mode = "spherical"'), None, "wrap_mode",
     "insertion, eyeball, sphere"),
    ("unknown-globe-key", _variant("radius = 11.99", "radius = 11.99\ndensity = 1.0"), None, "density", "allowed keys: mass, radius"),
    ("missing-radius", _variant("radius = 11.99\n", ""), None, "radius", "missing key 'radius' in [globe]"),
    ("mass-string", _variant("mass = 7.5", 'mass = "7.5"'), None, "mass", "expected a number"),
    ("mass-negative", _variant("mass = 7.5", "mass = -7.5"), None, "mass", "from 1e-06 kg to 1 kg"),
    ("mass-nan", _variant("mass = 7.5", "mass = nan"), None, "mass", "finite"),
    ("radius-zero", _variant("radius = 11.99", "radius = 0.0"), None, "radius", "from 1e-06 m to 1 m"),
    ("radius-inf", _variant("radius = 11.99", "radius = inf"), None, "radius", "finite"),
    ("muscles-not-table", "muscles = 3\n" + BASE.split("[muscles.LR]")[0], None, "muscles", "expected a table of muscles"),
    ("muscle-not-table", "muscles.LR = 1\n" + _variant("[muscles.LR]\n" + LR_BODY, ""), "LR", None,
     "expected a table [muscles.LR]"),
    ("unknown-muscle-key", _variant("strength = 1.00\n", "strength = 1.00\ncolour = 1\n"), "LR", "colour",
     "allowed keys: origin, insertion, pulley, strength, wrap_radius, optimal_length, f0"),
    ("missing-muscle-key", _variant("strength = 0.41\n", ""), "SO", "strength", "missing key 'strength' in [muscles.SO]"),
    ("vector-too-short", _variant("origin = [-13.00, -34.00, -1.00]", "origin = [-13.00, -34.00]"), "LR", "origin", "3 numbers"),
    ("vector-too-long", _variant("insertion = [2.76, 6.46, 10.25]", "insertion = [2.76, 6.46, 10.25, 1.0]"), "SR", "insertion", "3 numbers"),
    ("vector-not-array", _variant("insertion = [2.76, 6.46, 10.25]", "insertion = 2.76"), "SR", "insertion", "expected an array"),
    ("vector-string", _variant("insertion = [-9.65, 8.84, 0.00]", 'insertion = [-9.65, "a", 0.00]'), "MR", "insertion", "expected an array"),
    ("vector-bool", _variant("insertion = [-9.65, 8.84, 0.00]", "insertion = [-9.65, true, 0.00]"), "MR", "insertion", "expected an array"),
    ("vector-nan", _variant("pulley = [-5.16, -10.78, 10.00]", "pulley = [-5.16, nan, 10.00]"), "SR", "pulley", "finite"),
    ("vector-inf", _variant("origin = [-17.00, -31.76, -2.40]", "origin = [-17.00, -inf, -2.40]"), "IR", "origin", "finite"),
    ("strength-string", _variant("strength = 1.00", 'strength = "1.00"'), "LR", "strength", "expected a number"),
    ("strength-bool", _variant("strength = 1.00", "strength = true"), "LR", "strength", "expected a number"),
    ("strength-inf", _variant("strength = 1.00", "strength = inf"), "LR", "strength", "finite"),
    ("strength-zero", _variant("strength = 0.38", "strength = 0"), "IO", "strength", "from 1e-06 to 1e+06"),
    ("wrap-radius-negative", _variant("strength = 1.00\n", "strength = 1.00\nwrap_radius = -1.0\n"), "LR", "wrap_radius",
     "from 1e-06 m to 1 m"),
    ("f0-nan", _variant("strength = 1.00\n", "strength = 1.00\nf0 = nan\n"), "LR", "f0", "finite"),
    ("duplicate-muscle", BASE + "\n[muscles.LR]\n" + LR_BODY, "LR", None, "Cannot declare ('muscles', 'LR') twice"),
    ("duplicate-by-case", BASE + "\n[muscles.lr]\n" + LR_BODY, "LR", None, "defined twice ('LR' and 'lr'"),
    ("unknown-muscle", BASE + "\n[muscles.XR]\n" + LR_BODY, "XR", "name", "unknown muscle; expected one of LR, MR, SR, IR, SO, IO"),
    ("lowercase-muscle", _variant("[muscles.LR]", "[muscles.lr]"), "lr", "name", "unknown muscle"),
    ("missing-muscle", _variant(IO_BLOCK, ""), "IO", None, "muscle missing"),
    ("pulley-inside-globe", _variant("pulley = [12.00, -8.00, -0.33]", "pulley = [5.0, 0.0, 0.0]"), "LR", "pulley", "inside the globe"),
    ("insertion-at-pulley", _variant("pulley = [-13.00, 10.00, -15.46]", "pulley = [8.00, -9.18, 0.00]"), "IO", "pulley",
     "coincides with the pulley"),
]


@pytest.mark.parametrize("text, muscle, field, fragment", [case[1:] for case in BAD], ids=[case[0] for case in BAD])
def test_bad_input_raises_problem_error(tmp_path, text, muscle, field, fragment):
    """A malformed problem file raises ProblemError naming the file, muscle and field."""
    path = _write(tmp_path, text)
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    err, msg = info.value, str(info.value)
    assert (err.file, err.muscle, err.field) == (str(path), muscle, field)
    assert msg.startswith(str(path)) and fragment in msg
    if muscle:
        assert f"muscle {muscle}" in msg
    if field:
        assert f"field '{field}'" in msg


def test_not_utf8_raises_problem_error(tmp_path):
    """A file that is not UTF-8 text raises ProblemError naming the file."""
    path = tmp_path / "p.toml"
    path.write_bytes(b'name = "\xff"\n')
    with pytest.raises(ProblemError, match="not UTF-8") as info:
        load_problem(path)
    assert info.value.file == str(path)


# --- dump_problem ---------------------------------------------------------------------
@pytest.mark.parametrize("name", ["kim2020", "seekid", "volkmann"])
def test_round_trip_bundled(tmp_path, name):
    """load(dump(m)) reproduces each bundled model to 1e-12."""
    model = load_problem(name)
    _assert_close(load_problem(dump_problem(model, tmp_path / "out.toml")), model)


def test_round_trip_perturbed_with_options(tmp_path):
    """A perturbed model with optional fields, modes and a tricky provenance round-trips."""
    base = load_problem("kim2020")
    lr = dataclasses.replace(base.muscles[0], pulley=base.muscles[0].pulley + 1.234567e-4, wrap_radius=0.0125,
                             optimal_length=0.04, f0=1.9)
    model = base.replace(muscles=(lr, *base.muscles[1:]), wrap_mode="eyeball", strength_mode="capacity",
                         provenance='perturbed "LR"\nline 2 \\ tab\t é')
    _assert_close(load_problem(dump_problem(model, tmp_path / "out.toml")), model)


# --- optional fields of OpenSim models, ranges (issue 11) --------------------------------------
SPHERE_FIELDS = (
    'wrap_mode = "insertion"', 'wrap_mode = "sphere"\nmirrored = true',
)


def _sphere_file(tmp_path):
    """kim2020 as an OpenSim-style sphere model with every new optional field."""
    text = _variant(*SPHERE_FIELDS).replace(
        "radius = 11.99\n", "radius = 11.99\ninertia = 430.0\n\n[orbit]\nstiffness = 0.002\ndamping = 0.001\n", 1)
    text = text.replace("strength = 1.00\n", "strength = 1.00\nwrap_radius = 10.0\nwrap_centre = [0.1, -0.2, 0.05]\n"
                        "tendon_slack_length = 8.4\npennation_deg = 5.0\nvia_points = [[-2.0, -25.0, 0.0]]\n", 1)
    return _write(tmp_path, text)


def test_new_optional_fields_are_read_in_si(tmp_path):
    """inertia (g·mm²), [orbit] gains, mirrored, wrap_centre, via_points, tendon slack and pennation are read."""
    model = load_problem(_sphere_file(tmp_path))
    assert model.wrap_mode == "sphere" and model.mirrored
    assert model.inertia == pytest.approx(430e-9, rel=1e-15)
    assert (model.orbital_stiffness, model.orbital_damping) == (0.002, 0.001)
    lr = model.muscles[0]
    np.testing.assert_allclose(lr.wrap_centre, [1e-4, -2e-4, 5e-5], rtol=1e-15)
    np.testing.assert_allclose(lr.via_points, [[-0.002, -0.025, 0.0]], rtol=1e-15)
    assert lr.tendon_slack_length == pytest.approx(0.0084) and lr.pennation_angle == pytest.approx(np.radians(5))


def test_new_optional_fields_round_trip(tmp_path):
    """dump_problem writes the new fields and load_problem reads back the same model."""
    model = load_problem(_sphere_file(tmp_path))
    again = load_problem(dump_problem(model, tmp_path / "again.toml"))
    _assert_close(again, model)
    for key in ("inertia", "orbital_stiffness", "orbital_damping", "mirrored"):
        assert getattr(again, key) == pytest.approx(getattr(model, key), rel=1e-15)
    a, b = model.muscles[0], again.muscles[0]
    np.testing.assert_allclose(b.wrap_centre, a.wrap_centre, rtol=1e-15)
    np.testing.assert_allclose(b.via_points, a.via_points, rtol=1e-15)
    assert (b.tendon_slack_length, b.pennation_angle) == pytest.approx((a.tendon_slack_length, a.pennation_angle))


def test_dump_of_a_bundled_problem_writes_no_new_fields(tmp_path):
    """Existing files keep their meaning: a dump of kim2020 has none of the new optional fields."""
    text = dump_problem(load_problem("kim2020"), tmp_path / "k.toml").read_text()
    for key in ("[orbit]", "inertia", "mirrored", "via_points", "wrap_centre", "tendon_slack_length", "pennation"):
        assert key not in text


@pytest.mark.parametrize("old, new, muscle, field, fragment", [
    ("radius = 11.99", "radius = 1e308", None, "radius", "from 1e-06 m to 1 m, got 1e+305 m"),
    ("radius = 11.99", "radius = 1e-320", None, "radius", "from 1e-06 m to 1 m"),
    ("pulley = [12.00, -8.00, -0.33]", "pulley = [1e200, -8.00, -0.33]", "LR", "pulley", "within ±1 m"),
    ("mass = 7.5", "mass = 1e300", None, "mass", "from 1e-06 kg to 1 kg"),
    ("strength = 1.00", "strength = 1e9", "LR", "strength", "from 1e-06 to 1e+06"),
    ("strength = 1.00", "strength = 1e-12", "LR", "strength", "from 1e-06 to 1e+06"),
    ("strength = 1.00\n", "strength = 1.00\nf0 = 1e9\n", "LR", "f0", "from 1e-06 N to 10000 N"),
    ("strength = 1.00\n", "strength = 1.00\noptimal_length = 1e-9\n", "LR", "optimal_length", "from 1e-06 m"),
    ("strength = 1.00\n", "strength = 1.00\npennation_deg = 90.0\n", "LR", "pennation_angle", "below 1.5708 rad"),
    ("radius = 11.99\n", "radius = 11.99\ninertia = -1.0\n", None, "inertia", "from 1e-15 kg·m²"),
    ("radius = 11.99\n", "radius = 11.99\n\n[orbit]\nstiffness = -0.1\n", None, "orbital_stiffness", "from 0 N·m/rad"),
])
def test_numbers_out_of_their_stated_range_are_problem_errors(tmp_path, old, new, muscle, field, fragment):
    """Overflowing, underflowing and absurd numbers are refused with a ProblemError naming the field and range."""
    path = _write(tmp_path, _variant(old, new))
    with pytest.raises(ProblemError) as info:
        load_problem(path)
    assert info.value.muscle == muscle and info.value.field == field and fragment in str(info.value), str(info.value)


def test_subnormal_radius_names_the_radius_not_a_torque(tmp_path):
    """radius = 1e-320 is reported as a radius problem, before any torque is computed."""
    path = _write(tmp_path, _variant("radius = 11.99", "radius = 1e-320"))
    with pytest.raises(ProblemError, match="field 'radius'") as info:
        load_problem(path)
    assert "torque" not in str(info.value)


def test_pulley_far_away_is_refused_not_a_zero_column(tmp_path):
    """A pulley at 1e200 mm is refused instead of silently zeroing the muscle's column of G."""
    with pytest.raises(ProblemError, match="pulley"):
        load_problem(_write(tmp_path, _variant("pulley = [12.00, -8.00, -0.33]", "pulley = [1e200, -8.00, -0.33]")))


def test_wrap_centre_needs_the_sphere_wrap_mode(tmp_path):
    """A wrap centre in the legacy insertion mode is refused."""
    path = _write(tmp_path, _variant("strength = 1.00\n", "strength = 1.00\nwrap_centre = [0.1, 0.0, 0.0]\n"))
    with pytest.raises(ProblemError, match='wrap_mode = "sphere"'):
        load_problem(path)


def test_orbit_path_through_the_sphere_is_refused(tmp_path):
    """In sphere mode an origin → pulley segment through the wrap sphere is refused (eomopt wraps the last leg only)."""
    text = _variant(*SPHERE_FIELDS).replace("strength = 1.00\n", "strength = 1.00\nvia_points = [[0.0, 0.0, 14.0], "
                                            "[0.0, -2.0, -14.0]]\n", 1)
    with pytest.raises(ProblemError, match="passes through the wrap sphere") as info:
        load_problem(_write(tmp_path, text))
    assert info.value.muscle == "LR"


def test_mirrored_must_be_a_boolean(tmp_path):
    """mirrored = "yes" is refused."""
    with pytest.raises(ProblemError, match="true or false"):
        load_problem(_write(tmp_path, _variant('wrap_mode = "insertion"', 'wrap_mode = "insertion"\nmirrored = "yes"')))
