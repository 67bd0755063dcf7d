"""Sweep tasks: a batch gives the rows each case gives on its own, and failures stay per case."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import sweep_items, sweep_payload

from eomopt.analysis.sweep import tasks
from eomopt.analysis.sweep.spec import spec_from_dict
from eomopt.errors import InputError, ProblemError
from eomopt.model.problem_file import load_problem




def _spec(task, **axes):
    base = {"problems": ["kim2020"], "motions": ["adduction", "depression", "intorsion"], "hill": [False, True],
            "orientation": {"mode": "listing", "yaw_deg": [-20, 0, 25], "pitch_deg": [-10, 15]}}
    base.update(axes)
    body = {"sweep": {"name": "t", "task": task}, "axes": base}
    if task == "search":
        body["search"] = {"rows": "summary", "max_size": 6}
    return spec_from_dict(body)


def _same(a: dict, b: dict, force_rtol: float = 1e-9):
    """Rows equal up to rounding: strings exactly, torques to 1e-12 |T|, forces to force_rtol max |F|, others 1e-9."""
    assert a.keys() == b.keys()
    tnorm = math.hypot(*(b[f"target_{x}_Nm"] for x in "xyz"))
    fmax = max((abs(v) for k, v in b.items() if k.startswith(("force_", "tension_")) and not math.isnan(v)),
               default=0.0)
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and isinstance(y, float):
            if math.isnan(x) or math.isnan(y):
                assert math.isnan(x) and math.isnan(y), k
                continue
            tol = 1e-12 * tnorm if k.endswith("_Nm") else force_rtol * fmax if k.endswith("_N") else 1e-12
            assert x == pytest.approx(y, rel=force_rtol, abs=tol), k
        else:
            assert x == y, k


@pytest.mark.parametrize("solvers", [["exact"], ["clarabel"]])
def test_solve_batch_rows_equal_case_rows(solvers):
    """Batched geometry and solves give each case the row it gets alone (exact and a general solver)."""
    spec = _spec("solve", formulations=["l2", "l1", "nnls"], solvers=solvers, muscles=["all", "MR+SR+IR"])
    payload = sweep_payload(spec)
    items = sweep_items(payload)
    batch = tasks.TASKS["solve"].run_batch(payload, items)
    for it in items:
        (alone,), _ = tasks.TASKS["solve"].run_one(payload, it)
        (row,), _ = batch[it.case.index]
        # The batched geometry equals the per-case one to rounding; an interior-point solver's answer
        # moves with it by its own accuracy (Clarabel: ~1e-7 relative), the exact engine's does not.
        _same(row, alone, 1e-9 if solvers == ["exact"] else 1e-5)


def test_search_summary_batch_equals_full_search():
    """The summary from the vectorised search equals the summary of the full per-case search."""
    spec = _spec("search")
    payload = sweep_payload(spec)
    items = sweep_items(payload)
    batch = tasks.TASKS["search"].run_batch(payload, items)
    for it in items:
        (alone,), _ = tasks.TASKS["search"].run_one(payload, it)
        (row,), _ = batch[it.case.index]
        for k in ("n_balanced", "n_minimal", "minimal_sets", "balanced_sets", "best_set", "best_size", "status"):
            assert row[k] == alone[k], k
        for k in ("best_cost_l2", "best_cost_l1", "best_margin", "force_MR_N"):
            assert row[k] == pytest.approx(alone[k], rel=1e-7, nan_ok=True), k


def test_search_summary_respects_max_size():
    """max_size = 1 tests the six single muscles only: nothing balances a primitive motion."""
    spec = spec_from_dict({"sweep": {"name": "t", "task": "search"}, "axes": {"problems": ["kim2020"]},
                           "search": {"rows": "summary", "max_size": 1}})
    payload = sweep_payload(spec)
    out = tasks.TASKS["search"].run_batch(payload, sweep_items(payload))
    assert all(rows[0]["n_balanced"] == 0 and rows[0]["minimal_sets"] == "" for rows, _ in out.values())


def test_failing_case_in_a_batch_is_its_own_row(monkeypatch):
    """One case whose problem cannot be built is an error row; the rest of the batch is solved."""
    spec = _spec("solve", formulations=["l2"], solvers=["exact"])
    payload = sweep_payload(spec)
    items = sweep_items(payload)
    real_torque, real_one = tasks._target_torque, tasks.SolveTask.run_one

    def bad_torque(model, target):
        if target.get("motion") == "intorsion":
            raise InputError("no torque for you")
        return real_torque(model, target)

    def bad_one(self, payload, it):
        if it.keys["motion"] == "intorsion":
            raise ValueError("still no torque")
        return real_one(self, payload, it)

    monkeypatch.setattr(tasks, "_target_torque", bad_torque)
    monkeypatch.setattr(tasks.SolveTask, "run_one", bad_one)
    out = tasks.TASKS["solve"].run(payload, items)
    rows = {it.case.index: out[it.case.index][0][0] for it in items}
    assert {r["status"] for r in rows.values() if r["motion"] != "intorsion"} == {"optimal"}
    bad = [r for r in rows.values() if r["motion"] == "intorsion"]
    assert bad and all(r["status"] == "error" and r["message"] == "ValueError: still no torque" for r in bad)


def test_invalid_model_is_a_row():
    """An invalid perturbed anatomy gives invalid_model rows without solving."""
    spec = _spec("solve", formulations=["l2"], solvers=["exact"])
    payload = sweep_payload(spec)
    items = [tasks.Resolved(it.case, it.keys, ProblemError("pulley inside the globe")) for it in sweep_items(payload)]
    out = tasks.TASKS["solve"].run(payload, items)
    assert {rows[0]["status"] for rows, _ in out.values()} == {"invalid_model"}


def test_batch_summary_orders_minimal_sets_by_cost():
    """minimal_sets is sorted by l2 cost, and best_set is the cheapest."""
    spec = _spec("search", hill=[False])
    payload = sweep_payload(spec)
    out = tasks.TASKS["search"].run_batch(payload, sweep_items(payload))
    for rows, _ in out.values():
        row = rows[0]
        if row["n_minimal"]:
            assert row["best_set"] == row["minimal_sets"].split(";")[0]
            assert np.isfinite(row["best_cost_l2"])


def test_search_subset_rows_batch_equal_case_rows():
    """rows = "subsets": the batched rows of each case equal those of its own search."""
    spec = spec_from_dict({"sweep": {"name": "t", "task": "search"},
                           "axes": {"problems": ["kim2020"], "motions": ["adduction", "elevation"],
                                    "hill": [False, True],
                                    "orientation": {"mode": "listing", "yaw_deg": [-15, 10], "pitch_deg": [5]}},
                           "search": {"rows": "subsets", "max_size": 3}})
    payload = sweep_payload(spec)
    items = sweep_items(payload)
    batch = tasks.TASKS["search"].run_batch(payload, items)
    for it in items:
        alone, _ = tasks.TASKS["search"].run_one(payload, it)
        rows, _ = batch[it.case.index]
        assert len(rows) == len(alone) == 41
        for a, b in zip(rows, alone):
            _same(a, b, 1e-9)


def test_batched_geometry_equals_per_anatomy_geometry():
    """The one-call geometry of many perturbed anatomies equals each anatomy's own, bit for bit."""
    spec = spec_from_dict({"sweep": {"name": "t", "task": "search"}, "search": {"rows": "summary"},
                           "axes": {"problems": ["kim2020"], "motions": ["adduction", "depression"], "hill": [False],
                                    "orientation": {"mode": "listing", "yaw_deg": [-20, 0, 25],
                                                    "pitch_deg": [-10, 15]}},
                           "perturbation": {"samples": 6, "sigma_mm": 0.5, "seed": 4}})
    payload = sweep_payload(spec)
    groups = list(tasks._groups([it for it in sweep_items(payload) if it.valid]).values())
    batched = tasks._batched_geometry(spec, groups)
    assert len(groups) > 2 and all(g is not None for g in batched)
    for group, geo in zip(groups, batched):
        own = tasks._geometry(spec, group[0].model, group)
        assert geo.index == own.index
        for attr in ("angles", "G", "lengths", "tangent_points"):
            assert getattr(geo, attr).tobytes() == getattr(own, attr).tobytes(), attr


def _summary_of(batch, i: int, tested: np.ndarray) -> dict:
    """The oracle: search_summary's fields of case i of a SearchMany, one case at a time from its arrays."""
    from eomopt.exact.search import ROW_STATUSES
    from eomopt.tables import FORCE_COLUMNS

    labels, sizes = tasks._LABELS, tasks._SIZES
    bal = batch.balanced[i] & tested
    mini = batch.minimal[i] & tested
    counts = np.bincount(batch.status_code[i][tested], minlength=len(ROW_STATUSES))
    bad = dict(sorted((ROW_STATUSES[c], int(n)) for c, n in enumerate(counts) if c != 0 and n))
    cost = batch.cost_l2[i]
    order = sorted(np.flatnonzero(mini), key=lambda s: (cost[s], labels[s]))
    out = {"n_balanced": int(bal.sum()), "n_minimal": len(order),
           "minimal_sets": ";".join(labels[s] for s in order),
           "balanced_sets": ";".join(labels[s] for s in np.flatnonzero(bal)),
           "status": "error" if "error" in bad else ("unproven" if bad else "ok"),
           "message": ", ".join(f"{v} subsets {k}" for k, v in bad.items())}
    if order:
        s = order[0]
        out.update(best_set=labels[s], best_size=int(sizes[s]), best_cost_l2=float(cost[s]),
                   best_cost_l1=float(batch.cost_l1[i, s]), best_margin=float(batch.margin[i, s]))
        out.update({c: float(v) for c, v in zip(FORCE_COLUMNS, batch.forces[i, s])})
    return out


@pytest.mark.parametrize("max_size", [6, 4])
def test_summary_columns_equal_the_summary_of_each_case_bit_for_bit(max_size):
    """The columnar summary rows of a perturbed search batch (invalid anatomies included) equal a per-case
    summary of the same search arrays (and add_tensions) value for value, bit for bit."""
    spec = spec_from_dict({"sweep": {"name": "t", "task": "search"},
                           "search": {"rows": "summary", "max_size": max_size},
                           "axes": {"problems": ["kim2020"], "motions": "all", "hill": [False]},
                           "perturbation": {"samples": 12, "sigma_mm": 2.0, "seed": 5}})
    payload = sweep_payload(spec)
    items = sweep_items(payload)
    block, _ = tasks.TASKS["search"].run_columns(payload, items)
    assert block.cases.tolist() == [it.case.index for it in items]
    assert any(not it.valid for it in items)  # σ = 2 mm: some invalid anatomies, as rows too
    want = {it.case.index: tasks.failed_row(payload["schema"], it.keys, tasks.INVALID_MODEL, it.model, payload)
            for it in items if not it.valid}
    tested = tasks._SIZES <= max_size
    for todo, batch, _ in tasks.TASKS["search"]._searches(payload, [it for it in items if it.valid], {}):
        k = 0
        for _, model, _, members, *_ in todo:
            for it in members:
                row = payload["schema"].blank()
                row.update(_summary_of(batch, k, tested))
                tasks.add_tensions(row, model)
                row.update(it.keys)
                want[it.case.index] = row
                k += 1
    assert len({want[i]["balanced_sets"] for i in want}) > 1
    for k, it in enumerate(items):
        row = want[it.case.index]
        row["sigma_mm"] = tasks.sigma_of(spec, it.case.sample)
        for c in payload["schema"].table.columns:
            got = block.data[c.name][k]
            if c.dtype == "float":
                assert np.float64(row[c.name]).tobytes() == np.float64(got).tobytes(), (c.name, it.case)
            else:
                assert row[c.name] == got, (c.name, it.case)


@pytest.mark.parametrize("task, axes", [
    ("solve", {"formulations": ["l2", "l1"], "solvers": ["exact"], "muscles": ["all", "MR+SR+IR"],
               "loads": ["inertial", "orbital"], "magnitudes_Nm": [1e-5, 2e-5]}),
    ("search", {"hill": [False, True]}),
])
def test_key_columns_equal_case_keys(task, axes):
    """The columnar key values of a chunk's cases equal case_keys of each case (types, values, every bit)."""
    from eomopt.analysis.sweep.cases import case_keys, expand

    body = {"sweep": {"name": "t", "task": task}, "perturbation": {"samples": 2, "sigma_mm": 0.5},
            "axes": {"problems": ["kim2020", "seekid"], "motions": ["adduction", "intorsion"],
                     "orientation": {"mode": "listing", "yaw_deg": [-20, 5], "pitch_deg": [10]}, **axes}}
    spec = spec_from_dict(body)
    payload = sweep_payload(spec)
    cases = expand(spec)[3:]
    names = [c.name for c in payload["schema"].timing_table.columns if c.name in payload["schema"].timing_table.keys]
    got = tasks.key_columns(payload, cases, names)
    for k, case in enumerate(cases):
        magnitude = tasks.magnitude_of(spec, payload["models"][case.problem], case)
        want = case_keys(spec, case, magnitude_Nm=magnitude)
        for name in names:
            value = got[name][k]
            assert type(value.item() if isinstance(value, np.generic) else value) is type(want[name]), name
            assert np.asarray(value).tobytes() == np.asarray(want[name]).tobytes() if isinstance(want[name], float) \
                else value == want[name], name


def test_population_chunk_array_path_equals_the_model_path_bit_for_bit():
    """A population chunk's rows from arrays (no model per anatomy) are the model path's, byte for byte in the
    CSV: the nominal anatomy, perturbed ones and invalid ones (σ = 2 mm) alike."""
    from eomopt.analysis.sweep.cases import expand

    spec = spec_from_dict({"sweep": {"name": "t", "task": "search"}, "search": {"rows": "summary", "max_size": 6},
                           "axes": {"problems": ["kim2020", "seekid"], "motions": "all", "hill": [False]},
                           "perturbation": {"samples": 10, "sigma_mm": 2.0, "seed": 5, "include_nominal": True}})
    payload = sweep_payload(spec)
    items = sweep_items(payload)
    assert any(not it.valid for it in items) and any(it.case.sample == 0 for it in items)
    want, want_t = tasks.TASKS["search"].run_columns(payload, items)
    got, got_t = tasks.TASKS["search"].chunk_columns(payload, expand(spec))
    assert got.csv_text(17) == want.csv_text(17)
    assert got_t.keys() == want_t.keys() and {k for k, v in got_t.items() if v} == {k for k, v in want_t.items() if v}


def test_population_array_path_leaves_other_chunks_to_the_models():
    """Hill bounds, several orientations, subset rows or a single anatomy: no array path (None)."""
    from eomopt.analysis.sweep.cases import expand

    base = {"sweep": {"name": "t", "task": "search"}, "search": {"rows": "summary"},
            "axes": {"problems": ["kim2020"], "motions": ["adduction"], "hill": [False]},
            "perturbation": {"samples": 3, "sigma_mm": 0.5}}
    for change in ({"axes": {**base["axes"], "hill": [True]}},
                   {"axes": {**base["axes"], "orientation": {"mode": "listing", "yaw_deg": [0, 10]}}},
                   {"search": {"rows": "subsets"}}, {"perturbation": {"samples": 1, "sigma_mm": 0.5}}):
        spec = spec_from_dict({**base, **change})
        assert tasks.TASKS["search"].chunk_columns(sweep_payload(spec), expand(spec)) is None, change


def test_field_chunk_array_path_equals_the_model_path_bit_for_bit():
    """A chunk of the files' own anatomies over a gaze field (two problems): rows from arrays, byte for byte
    the model path's."""
    from eomopt.analysis.sweep.cases import expand

    spec = spec_from_dict({"sweep": {"name": "t", "task": "search"}, "search": {"rows": "summary", "max_size": 4},
                           "axes": {"problems": ["kim2020", "volkmann"], "motions": ["adduction", "elevation"],
                                    "orientation": {"mode": "listing", "yaw_deg": [-25, 0, 20],
                                                    "pitch_deg": [-15, 10]}}})
    payload = sweep_payload(spec)
    cases = expand(spec)[1:]  # a chunk need not start at an orientation's first case
    items = [it for it in sweep_items(payload) if it.case.index >= 1]
    want, want_t = tasks.TASKS["search"].run_columns(payload, items)
    got, got_t = tasks.TASKS["search"].chunk_columns(payload, cases)
    assert got.csv_text(17) == want.csv_text(17) and got_t.keys() == want_t.keys()
