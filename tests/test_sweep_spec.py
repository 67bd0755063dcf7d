"""Sweep specs: parsing, validation messages that name the key, case expansion, perturbations."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import write_spec

from eomopt.analysis.sweep import expand, load_spec
from eomopt.analysis.sweep.cases import case_keys
from eomopt.analysis.sweep.spec import Perturbation
from eomopt.errors import ProblemError, SweepSpecError
from eomopt.mechanics.orientation import listing_roll
from eomopt.model import PROBLEMS_DIR, load_problem
from eomopt.model.muscles import MUSCLES

SWEEPS = sorted((PROBLEMS_DIR / "sweeps").glob("*.toml"))

BASE = """\
[sweep]
name = "t"
task = "solve"

[axes]
problems = ["kim2020"]
motions = ["adduction", "depression"]
formulations = ["l2", "l1"]

[axes.orientation]
mode = "listing"
yaw_deg = { start = -10, stop = 10, step = 10 }
pitch_deg = [0, 5]
"""


def _spec(tmp_path, text, name="s.toml"):
    return write_spec(tmp_path, text, name)


def _error(tmp_path, text) -> SweepSpecError:
    with pytest.raises(SweepSpecError) as info:
        load_spec(_spec(tmp_path, text))
    return info.value


@pytest.mark.parametrize("path", SWEEPS, ids=lambda p: p.stem)
def test_bundled_specs_load(path):
    spec = load_spec(path)
    assert spec.n_cases == len(expand(spec)) > 0


def test_expansion_is_ordered_and_deterministic(tmp_path):
    spec = load_spec(_spec(tmp_path, BASE))
    cases = expand(spec)
    assert len(cases) == 2 * 3 * 2 * 2 == spec.n_cases
    assert [c.index for c in cases] == list(range(len(cases)))
    assert cases == expand(load_spec(_spec(tmp_path, BASE, "again.toml")))
    keys = [case_keys(spec, c, magnitude_Nm=1.0) for c in cases]
    # innermost axis is the (formulation, solver) pair, outermost the problem / motion
    assert [k["formulation"] for k in keys[:4]] == ["l2", "l1", "l2", "l1"]
    assert [k["motion"] for k in keys[::12]] == ["adduction", "depression"]
    assert [k["yaw_deg"] for k in keys[:12:4]] == [-10.0, 0.0, 10.0]
    for k in keys:  # Listing's law sets the roll
        assert k["roll_deg"] == pytest.approx(listing_roll(k["yaw_deg"], k["pitch_deg"]), abs=1e-12)
    assert len({tuple(k.values()) for k in keys}) == len(keys)


def test_range_values_are_exact(tmp_path):
    spec = load_spec(_spec(tmp_path, BASE.replace("pitch_deg = [0, 5]",
                                                  "pitch_deg = { start = -0.3, stop = 0.3, step = 0.1 }")))
    assert spec.orientation.pitch_deg == (-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3)


@pytest.mark.parametrize("old, new, key, words", [
    ('task = "solve"', 'task = "solve"\ncolour = "red"', "sweep.colour", "allowed keys: name, task, description"),
    ('motions = ["adduction", "depression"]', 'motion = ["adduction"]', "axes.motion", "allowed keys"),
    ('mode = "listing"', 'mode = "listing"\nroll = [0]', "axes.orientation.roll", "allowed keys: mode"),
    ("[axes]", "[run]\nchunksize = 3\n\n[axes]", "run.chunksize", "allowed keys: chunk_size"),
])
def test_unknown_key_is_named(tmp_path, old, new, key, words):
    err = _error(tmp_path, BASE.replace(old, new))
    assert err.key == key and key in str(err) and words in str(err)
    assert "s.toml" in str(err)


@pytest.mark.parametrize("rng, key, words", [
    ("{ start = -10, stop = 10, step = 0 }", "axes.orientation.yaw_deg.step", "step must be > 0"),
    ("{ start = 10, stop = -10, step = 5 }", "axes.orientation.yaw_deg.stop", "below start"),
    ("{ start = 0, stop = 10, step = 3 }", "axes.orientation.yaw_deg.step", "not a whole number"),
    ("{ start = 0, stop = 10 }", "axes.orientation.yaw_deg.step", "missing required key"),
    ("{ start = -95, stop = 0, step = 5 }", "axes.orientation.yaw_deg", "between -90 and 90"),
])
def test_bad_range_is_named(tmp_path, rng, key, words):
    err = _error(tmp_path, BASE.replace("{ start = -10, stop = 10, step = 10 }", rng))
    assert err.key == key and words in str(err)


@pytest.mark.parametrize("old, new, key", [
    ('motions = ["adduction", "depression"]', "motions = []", "axes.motions"),
    ('formulations = ["l2", "l1"]', "formulations = []", "axes.formulations"),
    ("pitch_deg = [0, 5]", "pitch_deg = []", "axes.orientation.pitch_deg"),
    ('formulations = ["l2", "l1"]', 'formulations = ["l2"]\nhill = []', "axes.hill"),
    ('problems = ["kim2020"]', "problems = []", "axes.problems"),
    ('formulations = ["l2", "l1"]', 'formulations = ["l2"]\nmuscles = []', "axes.muscles"),
])
def test_empty_axis_is_named(tmp_path, old, new, key):
    err = _error(tmp_path, BASE.replace(old, new))
    assert err.key == key and "empty axis" in str(err)


def test_missing_problem_file_is_named(tmp_path):
    err = _error(tmp_path, BASE.replace('problems = ["kim2020"]', 'problems = ["kim2020", "nowhere/eye.toml"]'))
    assert err.key == "axes.problems" and "nowhere/eye.toml" in str(err) and "kim2020" in str(err)


def test_problem_relative_to_spec_and_invalid_problem(tmp_path):
    text = (PROBLEMS_DIR / "kim2020.toml").read_text(encoding="utf-8")
    (tmp_path / "mine.toml").write_text(text.replace('name = "kim2020"', 'name = "mine"'), encoding="utf-8")
    spec = load_spec(_spec(tmp_path, BASE.replace('problems = ["kim2020"]', 'problems = ["mine.toml", "kim2020"]')))
    assert spec.problem_names == ("mine", "kim2020")
    (tmp_path / "bad.toml").write_text(text.replace("mass = 7.5", "mass = -7.5"), encoding="utf-8")
    err = _error(tmp_path, BASE.replace('problems = ["kim2020"]', 'problems = ["bad.toml"]'))
    assert err.key == "axes.problems" and "mass" in str(err)
    err = _error(tmp_path, BASE.replace('problems = ["kim2020"]', 'problems = ["kim2020", "mine.toml", "kim2020"]'))
    assert err.key == "axes.problems" and "twice" in str(err)


@pytest.mark.parametrize("old, new, key, words", [
    ('task = "solve"', 'task = "optimise"', "sweep.task", "'solve', 'search', 'simulate'"),
    ('formulations = ["l2", "l1"]', 'formulations = ["l3"]', "axes.formulations", "'l2'"),
    ('formulations = ["l2", "l1"]', 'formulations = ["l2"]\nsolvers = ["gurobi-x"]', "axes.solvers",
     "clarabel"),
    ('formulations = ["l2", "l1"]', 'formulations = ["cardinality"]\nsolvers = ["clarabel"]', "axes.solvers",
     "scip"),
    ('motions = ["adduction", "depression"]', 'motions = ["upwards"]', "axes.motions", "'elevation'"),
    ('motions = ["adduction", "depression"]', 'motions = ["adduction"]\ntorques = [[0, 0, 1]]', "axes.torques",
     "not both"),
    ('motions = ["adduction", "depression"]', "torques = [[0, 0, 0]]", "axes.torques", "zero"),
    ('motions = ["adduction", "depression"]', "torques = [[0, 1]]", "axes.torques", "3 finite numbers"),
    ('formulations = ["l2", "l1"]', 'formulations = ["l2"]\nmuscles = ["MR+XX"]', "axes.muscles", "LR, MR"),
    ('formulations = ["l2", "l1"]', 'formulations = ["l2"]\nhill = ["yes"]', "axes.hill", "true or false"),
    ('formulations = ["l2", "l1"]', 'formulations = ["l2"]\nmagnitudes_Nm = [-1.0]', "axes.magnitudes_Nm",
     "positive"),
    ('mode = "listing"', 'mode = "helmholtz"', "axes.orientation.mode", "'listing', 'fick'"),
    ('mode = "listing"', 'mode = "listing"\nroll_deg = [5]', "axes.orientation.roll_deg", "mode = 'fick'"),
])
def test_bad_values_name_key_and_allowed_values(tmp_path, old, new, key, words):
    err = _error(tmp_path, BASE.replace(old, new))
    assert err.key == key and words in str(err)


def test_task_sections_and_axes_must_match_the_task(tmp_path):
    err = _error(tmp_path, BASE + "\n[search]\nmax_size = 3\n")
    assert err.key == "search" and "does not apply to task 'solve'" in str(err)
    search = BASE.replace('task = "solve"', 'task = "search"')
    err = _error(tmp_path, search)
    assert err.key == "axes.formulations" and "task 'search'" in str(err)
    err = _error(tmp_path, search.replace('formulations = ["l2", "l1"]\n', "") + "\n[search]\nmax_size = 7\n")
    assert err.key == "search.max_size" and "between 1 and 6" in str(err)
    err = _error(tmp_path, search.replace('formulations = ["l2", "l1"]\n', "") + '\n[search]\nrows = "few"\n')
    assert err.key == "search.rows" and "'subsets', 'summary'" in str(err)


def test_perturbation_errors(tmp_path):
    for block, key in [("samples = 0\nsigma_mm = 0.5", "perturbation.samples"),
                       ("samples = 3\nsigma_mm = -1", "perturbation.sigma_mm"),
                       ('samples = 3\nsigma_mm = 0.5\npoints = ["origin", "tendon"]', "perturbation.points"),
                       ("samples = 3\nsigma_mm = 0.5\npoints = []", "perturbation.points"),
                       ("sigma_mm = 0.5", "perturbation.samples")]:
        err = _error(tmp_path, BASE + "\n[perturbation]\n" + block + "\n")
        assert err.key == key, (block, str(err))


def test_invalid_toml_and_missing_spec(tmp_path):
    err = _error(tmp_path, BASE + "\n[axes]\n")
    assert "invalid TOML" in str(err)
    with pytest.raises(SweepSpecError, match="not found"):
        load_spec(tmp_path / "absent.toml")


def test_perturbation_is_seeded_per_sample():
    model = load_problem("kim2020")
    p = Perturbation(samples=5, sigma_mm=0.5, seed=1)
    a, b = p.apply(model, 3), p.apply(model, 3)
    assert a == b and a != model and p.apply(model, 0) is model
    assert p.apply(model, 4) != a
    moved = np.abs(a.points("pulley") - model.points("pulley"))
    assert 0 < moved.max() < 5e-3
    # the draw does not depend on which points are moved
    only = Perturbation(samples=5, sigma_mm=0.5, seed=1, points=("pulley",)).apply(model, 3)
    np.testing.assert_array_equal(only.points("pulley"), a.points("pulley"))
    np.testing.assert_array_equal(only.points("origin"), model.points("origin"))
    assert Perturbation(samples=5, sigma_mm=0.5, seed=2).apply(model, 3) != a


@pytest.mark.parametrize("points, muscles", [(("origin", "pulley", "insertion"), tuple(MUSCLES)),
                                             (("pulley",), ("MR", "SO"))])
def test_apply_many_equals_apply(points, muscles):
    """apply_many's models (array-checked) equal apply's bit for bit, and invalid samples raise the same error."""
    from eomopt.mechanics.paths import batch_geometry

    model = load_problem("kim2020")
    p = Perturbation(samples=80, sigma_mm=2.0, seed=3, points=points, muscles=muscles)
    samples = list(range(0, 81))
    many = p.apply_many(model, samples)
    invalid = 0
    for s, got in zip(samples, many):
        try:
            want = p.apply(model, s)
        except ProblemError as exc:
            invalid += 1
            assert isinstance(got, ProblemError) and str(got) == str(exc)
            continue
        assert got == want
        for attr in ("wrap_radii", "wrap_insertions", "wrap_centres", "fixed_lengths", "f0", "column_scale"):
            assert getattr(got, attr).tobytes() == getattr(want, attr).tobytes(), attr
        assert batch_geometry(got, np.zeros((1, 3))).G.tobytes() == batch_geometry(want, np.zeros((1, 3))).G.tobytes()
    if points == ("origin", "pulley", "insertion"):
        assert 0 < invalid < len(samples)  # both paths exercised


def test_moved_models_leaves_borderline_copies_to_the_dataclasses():
    """A copy failing or near a check (here a pulley on its wrap sphere) is left to the validated path (None)."""
    from eomopt.model.eye import moved_models

    model = load_problem("kim2020")
    pts = np.stack([model.points(k) for k in ("origin", "pulley", "insertion")], axis=1)[None].repeat(3, axis=0)
    ins = pts[1, 0, 2]
    pts[1, 0, 1] = ins * (1.0 + 1e-9)  # LR pulley just outside the sphere of radius |insertion|
    pts[2, 0, 1] = np.nan
    out = moved_models(model, pts)
    assert out[0] == model and out[1] is None and out[2] is None


# --- sizes counted before anything is expanded ------------------------------------------------
_BOUNDED = """\
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))
from eomopt.analysis.sweep import load_spec
from eomopt.errors import SweepSpecError
try:
    load_spec(sys.argv[1])
except SweepSpecError as exc:
    print(exc)
"""


def _load_bounded(path):
    """load_spec in a subprocess limited to 3 GiB and 60 s: an expansion would blow either."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    return subprocess.run([sys.executable, "-c", _BOUNDED, str(path)], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, PYTHONPATH=str(root)))


@pytest.mark.parametrize("step", ["1e-300", "5e-324"])
def test_range_with_a_tiny_step_is_refused_before_expanding(tmp_path, step):
    """yaw_deg = {start=-30, stop=30, step=1e-300} is refused from its count (6e301 values), in bounded memory."""
    path = _spec(tmp_path, BASE.replace("yaw_deg = { start = -10, stop = 10, step = 10 }",
                                        f"yaw_deg = {{ start = -30, stop = 30, step = {step} }}"))
    proc = _load_bounded(path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "key 'axes.orientation.yaw_deg.step'" in proc.stdout and "use a larger step" in proc.stdout


def test_case_count_of_large_axes_is_computed_arithmetically(tmp_path):
    """Two 600 001-value ranges (3.6e11 cases) are refused from the product of their lengths, in bounded memory."""
    path = _spec(tmp_path, BASE.replace("yaw_deg = { start = -10, stop = 10, step = 10 }",
                                        "yaw_deg = { start = -30, stop = 30, step = 0.0001 }")
                 .replace("pitch_deg = [0, 5]", "pitch_deg = { start = -30, stop = 30, step = 0.0001 }"))
    proc = _load_bounded(path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    n_cases = 600_001 ** 2 * 2 * 2  # yaw x pitch x motions x formulations
    assert f"expands to {n_cases} cases, more than 5000000" in proc.stdout


def test_range_count_matches_its_values():
    """Range.count() is the number of values() (both ends included)."""
    from eomopt.analysis.sweep.spec import Range

    for start, stop, step in [(-30, 30, 5), (0, 0, 1), (0.1, 0.3, 0.1), (-1, 1, 0.25)]:
        r = Range(start, stop, step)
        assert r.count() == len(r.values())


def test_spec_by_bundled_name(tmp_path, monkeypatch):
    """load_spec('gaze-field') loads the bundled problems/sweeps/gaze-field.toml; a typo lists the bundled specs."""
    monkeypatch.chdir(tmp_path)
    assert load_spec("gaze-field").file == str(PROBLEMS_DIR / "sweeps" / "gaze-field.toml")
    with pytest.raises(SweepSpecError, match="sweep spec not found; bundled specs: .*gaze-field"):
        load_spec("gaze-feld")


def test_all_solvers_pairs_a_formulation_only_with_solvers_that_take_it(tmp_path):
    """solvers = "all": the exact engine is paired with physiological (it has a kernel), not physiological-tonic."""
    from eomopt.solvers.registry import available_solvers

    text = BASE.replace('formulations = ["l2", "l1"]',
                        'formulations = ["physiological", "physiological-tonic"]\nsolvers = "all"')
    pairs = load_spec(_spec(tmp_path, text)).pairs
    assert ("physiological", "exact") in pairs and ("physiological-tonic", "exact") not in pairs
    assert ("physiological-tonic", "clarabel") in pairs and "exact" in available_solvers()


def test_a_listed_solver_that_refuses_the_formulation_is_not_paired(tmp_path):
    """solvers = ["exact"] for physiological-tonic alone: no usable solver, an error naming the field."""
    text = BASE.replace('formulations = ["l2", "l1"]', 'formulations = ["physiological-tonic"]\nsolvers = ["exact"]')
    err = _error(tmp_path, text)
    assert "axes.solvers" in str(err) and "physiological-tonic" in str(err)
