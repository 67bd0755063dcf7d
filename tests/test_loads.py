"""The load of a force problem in search and sweeps: recorded in every row, and the orbit's torque added."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import sweep_items, sweep_payload

from eomopt.analysis.search import search_subsets
from eomopt.analysis.sweep import tasks
from eomopt.analysis.sweep.cases import case_keys, expand
from eomopt.analysis.sweep.spec import spec_from_dict
from eomopt.cli.main import main
from eomopt.errors import InputError, SweepSpecError
from eomopt.mechanics.motions import motion_torque
from eomopt.mechanics.orientation import Orientation
from eomopt.model.problem_file import load_problem


def _elastic(model, yaw):
    th = Orientation.listing(yaw, 0).rotvec
    return (model.orbital_stiffness + model.orbital_cubic_stiffness * th @ th) * th


def test_search_hold_rows_record_the_orbit_torque():
    """search with the hold load targets k_p θ + k_c |θ|² θ at the gaze and says so in every row."""
    model = load_problem("upat-physiological")
    rows = search_subsets(model, orientation=Orientation.listing(-20, 0), load="hold").rows()
    expected = _elastic(model, -20)
    for r in rows:
        assert r["load"] == "hold" and r["motion"] == "hold"
        np.testing.assert_allclose([r[f"load_{a}_Nm"] for a in "xyz"], expected, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose([r[f"target_{a}_Nm"] for a in "xyz"], expected, rtol=1e-12, atol=1e-18)


def test_search_orbital_adds_the_orbit_to_the_motion():
    """search with the orbital load: target = I α a + the elastic torque at the orientation; inertial rows say 0."""
    model = load_problem("upat-physiological")
    orb = search_subsets(model, motion="adduction", orientation=Orientation.listing(15, 0), load="orbital").rows()[0]
    ine = search_subsets(model, motion="adduction", orientation=Orientation.listing(15, 0)).rows()[0]
    np.testing.assert_allclose([orb[f"target_{a}_Nm"] for a in "xyz"],
                               motion_torque(model, "adduction") + _elastic(model, 15), rtol=1e-12)
    assert ine["load"] == "inertial" and [ine[f"load_{a}_Nm"] for a in "xyz"] == [0.0, 0.0, 0.0]


def test_search_hold_refuses_a_motion():
    """The hold load is static fixation: a motion with it is refused."""
    with pytest.raises(InputError, match="static fixation"):
        search_subsets(load_problem("kim2020"), motion="adduction", load="hold")


def test_search_command_takes_load(tmp_path, capsys):
    """eomopt search --load hold writes rows with the load column."""
    import pandas as pd

    out = tmp_path / "s.csv"
    assert main(["search", "--problem", "upat-physiological", "--load", "hold", "--orientation", "0,15,0",
                 "--max-size", "3", "--output", str(out)]) == 0
    frame = pd.read_csv(out)
    assert set(frame["load"]) == {"hold"} and len(frame) == 41
    assert "load hold" in capsys.readouterr().out






def _spec(task, **extra):
    body = {"sweep": {"name": "t", "task": task},
            "axes": {"problems": ["upat-physiological"], "motions": ["adduction", "depression"],
                     "loads": ["inertial", "orbital"],
                     "orientation": {"mode": "listing", "yaw_deg": [-20, 10], "pitch_deg": [0]}, **extra}}
    if task == "search":
        body["search"] = {"rows": "subsets", "max_size": 3}
    return spec_from_dict(body)


def test_sweep_load_axis_doubles_the_cases_and_keys_them():
    """axes.loads is an axis: twice the cases, each keyed by its load; the default spec's fingerprint ignores it."""
    spec = _spec("solve")
    cases = expand(spec)
    assert len(cases) == spec.n_cases == 2 * 2 * 2
    assert [case_keys(spec, c, magnitude_Nm=1.0)["load"] for c in cases[:4]] == ["inertial"] * 2 + ["orbital"] * 2
    plain = spec_from_dict({"sweep": {"name": "t", "task": "solve"}, "axes": {"problems": ["kim2020"]}})
    assert "loads" not in plain.describe()


def test_sweep_refuses_hold_naming_the_key():
    """'hold' has no motion: the spec error names axes.loads and the fixation-tension study."""
    with pytest.raises(SweepSpecError, match="fixation-tension") as info:
        _spec("solve", loads=["hold"])
    assert "axes.loads" in str(info.value)


def test_sweep_solve_orbital_rows_batch_equal_case_rows():
    """Batched solve rows under both loads equal each case's own row, and the orbital target adds the orbit."""
    spec = _spec("solve", formulations=["l2"], solvers=["exact"])
    payload = sweep_payload(spec)
    items = sweep_items(payload)
    batch = tasks.TASKS["solve"].run_batch(payload, items)
    model = payload["models"][0]
    for it in items:
        (alone,), _ = tasks.TASKS["solve"].run_one(payload, it)
        (row,), _ = batch[it.case.index]
        elastic = _elastic(model, it.keys["yaw_deg"]) if it.keys["load"] == "orbital" else np.zeros(3)
        target = motion_torque(model, it.keys["motion"]) + elastic
        for r in (row, alone):
            assert r["load"] == it.keys["load"]
            np.testing.assert_allclose([r[f"target_{a}_Nm"] for a in "xyz"], target, rtol=1e-12)
            np.testing.assert_allclose([r[f"load_{a}_Nm"] for a in "xyz"], elastic, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose([row[f"force_{m}_N"] for m in ("LR", "MR", "SR")],
                                   [alone[f"force_{m}_N"] for m in ("LR", "MR", "SR")], rtol=1e-9, atol=1e-15)


def test_sweep_search_orbital_rows_batch_equal_case_rows():
    """Batched search rows under the orbital load equal each case's own search (targets and balance)."""
    spec = _spec("search")
    payload = sweep_payload(spec)
    items = [it for it in sweep_items(payload) if it.keys["load"] == "orbital"]
    batch = tasks.TASKS["search"].run_batch(payload, items)
    for it in items:
        alone, _ = tasks.TASKS["search"].run_one(payload, it)
        rows, _ = batch[it.case.index]
        assert [r["balanced"] for r in rows] == [r["balanced"] for r in alone]
        for a, b in zip(rows, alone):
            assert a["load"] == b["load"] == "orbital"
            np.testing.assert_allclose([a[f"target_{x}_Nm"] for x in "xyz"], [b[f"target_{x}_Nm"] for x in "xyz"],
                                       rtol=1e-12)
