"""The sweep runner: byte-identical output whatever the engine, worker count or interruptions.

The kill-and-resume test SIGKILLs a real ``python -m eomopt.cli.main sweep`` process at
several points and checks that the resumed CSV equals an uninterrupted run byte for byte.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import numpy as np
import pytest
from conftest import write_spec

from eomopt.analysis.sweep import SweepSchema, load_spec, run_sweep
from eomopt.analysis.sweep import runner as runner_mod
from eomopt.analysis.sweep import tasks as tasks_mod
from eomopt.cli.main import main
from eomopt.errors import SweepSpecError
from eomopt.solvers.backends.cvxpy_ import CvxpyBackend
from eomopt.tables import FORCE_COLUMNS

ROOT = Path(__file__).resolve().parents[1]

#: 2 motions × 3 gazes × 2 formulations × 3 anatomies = 36 cases, chunks of 5.
TINY = """\
[sweep]
name = "tiny"
task = "solve"

[axes]
problems = ["kim2020"]
motions = ["adduction", "depression"]
formulations = ["l2", "l1"]

[axes.orientation]
mode = "listing"
yaw_deg = { start = -10, stop = 10, step = 10 }
pitch_deg = [5]

[perturbation]
samples = 2
sigma_mm = 0.5
seed = 7
include_nominal = true

[run]
chunk_size = 5
"""

#: Long enough to be killed mid-way: 6 motions × 25 gazes × 2 formulations = 300 cases.
KILLABLE = """\
[sweep]
name = "killable"
task = "solve"

[axes]
problems = ["kim2020"]
motions = "all"
formulations = ["l2", "elastic"]

[axes.orientation]
mode = "listing"
yaw_deg = { start = -20, stop = 20, step = 10 }
pitch_deg = { start = -20, stop = 20, step = 10 }

[run]
chunk_size = 6
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny spec and the bytes of its uninterrupted in-process run."""
    folder = tmp_path_factory.mktemp("tiny")
    spec = load_spec(write_spec(folder, TINY))
    out = folder / "reference.csv"
    run = run_sweep(spec, out, workers=1, progress=False)
    assert run.n_cases == run.n_rows == 36 and run.chunks_run == 8
    return spec, out.read_bytes()


def test_table_follows_schema_sorted_and_keys_unique(tiny, tmp_path):
    spec, data = tiny
    path = tmp_path / "t.csv"
    path.write_bytes(data)
    frame = pd.read_csv(path, keep_default_na=False, na_values=[""])
    schema = SweepSchema.of(spec)
    assert tuple(frame.columns) == schema.columns
    assert not frame.duplicated(list(schema.keys)).any()
    assert list(frame["sample"].unique()) == [0, 1, 2]
    assert list(frame["sigma_mm"].unique()) == [0.0, 0.5]
    assert (frame["status"] == "optimal").all()
    # rows in case order: sample, then motion, gaze, formulation (innermost)
    assert list(frame["formulation"][:4]) == ["l2", "l1", "l2", "l1"]
    assert list(frame["yaw_deg"][:6:2]) == [-10.0, 0.0, 10.0]
    assert frame["sample"].is_monotonic_increasing
    # perturbed anatomies change the forces, the nominal one is that of `eomopt solve`
    nominal = frame[(frame["sample"] == 0) & (frame["formulation"] == "l2")]
    perturbed = frame[(frame["sample"] == 1) & (frame["formulation"] == "l2")]
    assert (nominal[FORCE_COLUMNS].to_numpy() != perturbed[FORCE_COLUMNS].to_numpy()).any()
    assert "build_time_s" not in frame.columns


def test_timings_go_to_the_sidecar(tmp_path):
    spec = load_spec(write_spec(tmp_path, TINY))
    run = run_sweep(spec, tmp_path / "t.csv", workers=1, progress=False)
    assert run.timing == tmp_path / "t.timing.csv"
    timing = pd.read_csv(run.timing)
    assert len(timing) == 36 and {"case_time_s", "build_time_s", "solve_time_s"} <= set(timing.columns)
    assert (timing["case_time_s"] > 0).all()


def test_one_worker_equals_two_workers(tiny, tmp_path):
    spec, data = tiny
    out = tmp_path / "two.csv"
    run = run_sweep(spec, out, engine="local", workers=2, progress=False)
    assert "2 workers" in run.engine
    assert out.read_bytes() == data
    assert not out.with_name("two.csv.ckpt").exists()


def test_dask_local_cluster_equals_local(tiny, tmp_path):
    spec, data = tiny
    out = tmp_path / "dask.csv"
    run = run_sweep(spec, out, engine="dask", workers=2, progress=False)
    assert "dask" in run.engine and run.chunks_run == 8
    assert out.read_bytes() == data


def test_dask_existing_scheduler_equals_local(tiny, tmp_path):
    import distributed

    spec, data = tiny
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out = tmp_path / "cluster.csv"
        run = run_sweep(spec, out, engine="dask", scheduler=cluster.scheduler_address, progress=False)
        assert cluster.scheduler_address in run.engine
        assert out.read_bytes() == data
        assert len(cluster.workers) == 2  # the engine closed its client, not the cluster


def test_resume_in_process_reuses_checkpoints(tiny, tmp_path, monkeypatch):
    spec, data = tiny
    out = tmp_path / "resume.csv"
    calls = []
    real = runner_mod.run_chunk

    def crash_after_three(payload, chunk, cases):
        if len(calls) == 3:
            raise KeyboardInterrupt  # like Ctrl-C in the middle of a sweep
        calls.append(chunk)
        return real(payload, chunk, cases)

    monkeypatch.setattr(runner_mod, "run_chunk", crash_after_three)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, workers=1, progress=False)
    assert not out.exists()
    ckpt = out.with_name("resume.csv.ckpt")
    assert len(list(ckpt.glob("chunk-*.npz"))) == 3
    monkeypatch.setattr(runner_mod, "run_chunk", real)
    run = run_sweep(spec, out, resume=True, workers=1, progress=False)
    assert (run.chunks_resumed, run.chunks_run) == (3, 5)
    assert out.read_bytes() == data and not ckpt.exists()


def test_resume_refuses_checkpoints_of_another_spec(tmp_path):
    out = tmp_path / "o.csv"
    ckpt = out.with_name("o.csv.ckpt")
    ckpt.mkdir()
    (ckpt / "manifest.json").write_text(json.dumps({"fingerprint": "0" * 64, "n_chunks": 1, "chunk_size": 5,
                                                    "format": 1}))
    spec = load_spec(write_spec(tmp_path, TINY))
    with pytest.raises(SweepSpecError, match="another spec"):
        run_sweep(spec, out, resume=True, workers=1, progress=False)
    run = run_sweep(spec, out, resume=False, workers=1, progress=False)  # starts over
    assert run.chunks_resumed == 0 and out.exists()


def test_solver_that_raises_gives_failed_rows_and_a_complete_sweep(tmp_path, monkeypatch):
    """A general solver that raises on some cases gives those cases error rows; the others are solved."""
    spec = load_spec(write_spec(tmp_path, TINY.replace('formulations = ["l2", "l1"]',
                                                   'formulations = ["l2", "l1"]\nsolvers = ["clarabel"]')))
    real = CvxpyBackend.solve

    def flaky(self, program, settings):
        if program.kind == "lp" and program.b[0] < 0:  # l1 on depression (torque along -x)
            raise RuntimeError("solver exploded")
        return real(self, program, settings)

    monkeypatch.setattr(CvxpyBackend, "solve", flaky)
    tasks_mod._LOCAL.__dict__.clear()  # fresh solvers in this thread
    out = tmp_path / "flaky.csv"
    run = run_sweep(spec, out, workers=1, progress=False)
    frame = pd.read_csv(out, keep_default_na=False, na_values=[""])
    failed = frame[frame["status"] != "optimal"]
    assert run.n_rows == 36 and run.statuses == {"error": 9, "optimal": 27}
    assert set(failed["motion"]) == {"depression"} and set(failed["formulation"]) == {"l1"}
    assert failed["message"].str.contains("RuntimeError: solver exploded").all()
    assert failed[FORCE_COLUMNS].isna().all().all()


def test_task_that_raises_gives_error_row(tiny, tmp_path, monkeypatch):
    """A batch that raises is re-run case by case, and a case that raises is an error row."""
    spec, _ = tiny

    class Broken(tasks_mod.SolveTask):
        def run_batch(self, payload, items):
            raise ValueError("batch broke")

        def run_one(self, payload, it):
            if it.keys["yaw_deg"] == 0.0:
                raise ValueError("bad case")
            return super().run_one(payload, it)

    monkeypatch.setitem(tasks_mod.TASKS, "solve", Broken())
    out = tmp_path / "broken.csv"
    run = run_sweep(spec, out, workers=1, progress=False)
    frame = pd.read_csv(out, keep_default_na=False, na_values=[""])
    assert run.statuses == {"error": 12, "optimal": 24}
    assert (frame.loc[frame["yaw_deg"] == 0, "message"] == "ValueError: bad case").all()


def test_invalid_perturbed_anatomy_is_a_row(tmp_path):
    spec = load_spec(write_spec(tmp_path, TINY.replace("sigma_mm = 0.5", "sigma_mm = 8.0")))
    out = tmp_path / "wild.csv"
    run = run_sweep(spec, out, workers=1, progress=False)
    frame = pd.read_csv(out, keep_default_na=False, na_values=[""])
    bad = frame[frame["status"] == "invalid_model"]
    assert run.n_rows == 36 and len(bad) > 0
    assert bad["message"].str.startswith("ProblemError: kim2020.toml").all()  # path shortened
    assert (frame.loc[frame["sample"] == 0, "status"] == "optimal").all()


def test_search_and_simulate_tasks(tmp_path):
    search = """\
        [sweep]
        name = "s"
        task = "search"
        [axes]
        problems = ["kim2020"]
        motions = ["adduction", "depression"]
        [search]
        max_size = 3
        rows = "{rows}"
    """
    rows = run_sweep(load_spec(write_spec(tmp_path, search.format(rows="subsets"), "a.toml")), tmp_path / "a.csv",
                     workers=1, progress=False)
    assert rows.n_cases == 2 and rows.n_rows == 2 * 41
    summary = run_sweep(load_spec(write_spec(tmp_path, search.format(rows="summary"), "b.toml")),
                        tmp_path / "b.csv", workers=1, progress=False)
    a = pd.read_csv(tmp_path / "a.csv", keep_default_na=False, na_values=[""])
    b = pd.read_csv(tmp_path / "b.csv", keep_default_na=False, na_values=[""])
    assert summary.n_rows == 2 and list(b["motion"]) == ["adduction", "depression"]
    for _, row in b.iterrows():
        sub = a[(a["motion"] == row["motion"]) & a["minimal"]]
        assert set(row["minimal_sets"].split(";")) == set(sub["muscles"])
        best = sub.loc[sub["cost_l2"].idxmin()]
        assert row["best_set"] == best["muscles"] and row["best_margin"] == pytest.approx(best["margin"], rel=1e-9)
    sim = """\
        [sweep]
        name = "m"
        task = "simulate"
        [axes]
        problems = ["kim2020"]
        motions = ["adduction"]
        muscles = ["MR+SR+IR"]
        [simulate]
        angle_deg = 10.0
        duration_s = 0.1
        dt_s = 0.01
    """
    run = run_sweep(load_spec(write_spec(tmp_path, sim, "m.toml")), tmp_path / "m.csv", workers=1, progress=False)
    m = pd.read_csv(tmp_path / "m.csv", keep_default_na=False, na_values=[""])
    assert run.n_rows == 1 and m.loc[0, "status"] == "ok"
    assert m.loc[0, "final_angle_deg"] == pytest.approx(10.0, abs=0.05)
    assert m.loc[0, "off_axis_deg"] < 1e-6


def test_cli_sweep_and_its_errors(tmp_path, capsys):
    spec = write_spec(tmp_path, TINY)
    assert main(["sweep", str(spec), "--output", str(tmp_path / "c.csv"), "--workers", "1"]) == 0
    assert "36 cases, 36 rows" in capsys.readouterr().out
    bad = write_spec(tmp_path, TINY.replace("[run]", "[run]\nspeed = 3"), "bad.toml")
    assert main(["sweep", str(bad), "--output", str(tmp_path / "d.csv")]) == 2
    err = capsys.readouterr().err
    assert "key 'run.speed'" in err and "allowed keys: chunk_size" in err
    assert not (tmp_path / "d.csv").exists() and not (tmp_path / "d.csv.ckpt").exists()
    assert main(["sweep", str(spec), "--output", str(tmp_path / "e.csv"), "--scheduler", "tcp://x:1"]) == 2
    assert "--scheduler needs --executor dask" in capsys.readouterr().err


# --- kill and resume -------------------------------------------------------------------------
def _sweep_process(spec: Path, out: Path, *, resume: bool) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "eomopt.cli.main", "sweep", str(spec), "--output", str(out), "--workers", "1"]
    if resume:
        cmd.append("--resume")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)


def _kill_when(proc: subprocess.Popen, ckpt: Path, n_chunks: int, timeout: float = 60.0) -> int:
    """SIGKILL the process once ``n_chunks`` checkpoints exist (0: once the manifest does)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return -1  # finished before the kill point
        have = len(list(ckpt.glob("chunk-*.npz"))) if ckpt.exists() else -1
        if (n_chunks == 0 and (ckpt / "manifest.json").exists()) or (n_chunks > 0 and have >= n_chunks):
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            return have
        time.sleep(0.002)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    raise AssertionError("the sweep never reached the kill point")


def test_sigkill_and_resume_is_byte_identical(tmp_path):
    spec_path = write_spec(tmp_path, KILLABLE)
    spec = load_spec(spec_path)
    reference = tmp_path / "reference.csv"
    run_sweep(spec, reference, workers=1, progress=False)
    n_chunks = math.ceil(spec.n_cases / spec.chunk_size)
    assert n_chunks == 50

    out = tmp_path / "killed.csv"
    ckpt = out.with_name("killed.csv.ckpt")
    kills = []
    # killed during start-up, right after the manifest, then at 8, 20 and 32 of the 50 chunks
    proc = _sweep_process(spec_path, out, resume=False)
    time.sleep(0.3)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    kills.append("start-up")
    for i, point in enumerate((0, 8, 20, 32)):
        proc = _sweep_process(spec_path, out, resume=i > 0)
        have = _kill_when(proc, ckpt, point)
        assert have != -1, proc.stderr.read().decode()
        kills.append(have)
        assert not out.exists()
        # checkpoints are whole .npz files: nothing half-written is left as a chunk
        for p in ckpt.glob("chunk-*.npz"):
            with np.load(p, allow_pickle=False) as f:
                assert "digest" in f.files
    assert len(list(ckpt.glob("chunk-*.npz"))) >= 32
    proc = _sweep_process(spec_path, out, resume=True)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr.decode()
    assert "chunks resumed" in stdout.decode()
    assert out.read_bytes() == reference.read_bytes(), kills
    assert not ckpt.exists()
    assert not list(tmp_path.glob(".killed.csv.*.tmp"))


def test_study_reports_from_tiny_sweeps(tmp_path):
    from eomopt.report import studies

    search = """\
        [sweep]
        name = "g"
        task = "search"
        [axes]
        problems = ["kim2020"]
        motions = ["adduction", "depression"]
        [axes.orientation]
        mode = "listing"
        yaw_deg = [-10, 10]
        pitch_deg = [0, 10]
        [perturbation]
        samples = 3
        sigma_mm = 0.5
        seed = 1
        include_nominal = true
        [search]
        max_size = 3
        rows = "summary"
    """
    run = run_sweep(load_spec(write_spec(tmp_path, search, "g.toml")), tmp_path / "g.csv", workers=1, progress=False)
    frame = studies.read_sweep(run.output)
    md, figures = studies.gaze_field_report(run.output, tmp_path / "fig")
    assert "| kim2020 | adduction |" in md and all(p.exists() and p.suffix in (".png", ".csv") for p in figures)
    table = studies.robustness_table(frame[(frame["yaw_deg"] == -10) & (frame["pitch_deg"] == 0)])
    assert (table["n"] == 3).all() and ((table["ci_low"] <= table["p_balanced"])
                                        & (table["p_balanced"] <= table["ci_high"])).all()
    lo, hi = studies.wilson_interval(3, 3)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.4385, abs=1e-3)  # Wilson, 95 %
    md, files = studies.robustness_report(run.output, tmp_path / "fig")
    assert "Wilson" in md and all(p.exists() for p in files)

    spec = load_spec(write_spec(tmp_path, TINY.replace('formulations = ["l2", "l1"]',
                                                   'formulations = ["l2", "l1"]\nsolvers = ["clarabel", "qpsolvers:daqp"]'),
                            "f.toml"))
    run = run_sweep(spec, tmp_path / "f.csv", workers=1, progress=False)
    md, table = studies.formulation_report(run.output, timing_csv=run.timing)
    assert "1e-06" in md and "clarabel: tol_gap_abs=1e-10" in md
    daqp = table[(table["formulation"] == "l2") & (table["solver"] == "qpsolvers:daqp")].iloc[0]
    assert daqp["success_rate"] == 1.0 and daqp["max_deviation"] < 1e-6 and daqp["median_time_ms"] > 0


def test_sweep_rows_carry_tensions_and_the_problem_source(tiny, tmp_path):
    """Solve sweep rows carry λ F tensions, loading and the problem file's path and SHA-256."""
    import hashlib

    from eomopt.model.problem_file import DEFAULT_PROBLEM
    from eomopt.model.source import file_source

    spec, data = tiny
    path = tmp_path / "t.csv"
    path.write_bytes(data)
    frame = pd.read_csv(path, keep_default_na=False, na_values=[""])
    assert (frame["problem_path"] == "problems/kim2020.toml").all()
    assert (frame["problem_sha256"] == hashlib.sha256(DEFAULT_PROBLEM.read_bytes()).hexdigest()).all()
    lam = {m.name: m.strength for m in _model_of(spec).muscles}
    for m, s in lam.items():
        assert (frame[f"tension_{m}_N"] - s * frame[f"force_{m}_N"]).abs().max() <= 1e-15
    assert frame["net_force_N"].notna().all() and not frame["exceeds_f0"].any()
    assert file_source("kim2020").sha256 == frame["problem_sha256"].iloc[0]


def _model_of(spec):
    from eomopt.model.problem_file import load_problem

    return load_problem(spec.problems[0])


def test_default_workers_start_processes_only_where_the_search_pays(monkeypatch):
    """Without --workers a search sweep gets one process per SEARCH_CASES_PER_PROCESS cases (1 to the CPUs)."""
    from types import SimpleNamespace

    monkeypatch.setattr(runner_mod.os, "cpu_count", lambda: 4)
    per = runner_mod.SEARCH_CASES_PER_PROCESS
    search, solve = SimpleNamespace(task="search"), SimpleNamespace(task="solve")
    assert [runner_mod.workers_for(search, n) for n in (1, per - 1, 2 * per, 100 * per)] == [1, 1, 2, 4]
    assert runner_mod.workers_for(solve, 1) == 4


def test_sweep_run_says_where_its_time_went(tmp_path):
    """SweepRun.phases holds this process's phases and the chunks' (anatomies, the search and its re-check,
    rows, encoding), each a non-negative number of seconds, adding up to at most the wall time in one process."""
    spec = load_spec(write_spec(tmp_path, """
        [sweep]
        name = "phases"
        task = "search"
        [axes]
        problems = ["kim2020"]
        motions = ["adduction", "elevation"]
        [perturbation]
        samples = 3
        sigma_mm = 0.5
        [search]
        rows = "summary"
        max_size = 3
        """))
    run = run_sweep(spec, tmp_path / "o.csv", workers=1, progress=False)
    for name in ("anatomies", "geometry and targets", "search: compiled search_batch",
                 "search: re-check and LP path", "rows", "chunk encoding", "checkpoint writing",
                 "checkpoint reading and decoding", "CSV text"):
        assert name in run.phases and run.phases[name] >= 0, name
    assert sum(run.phases.values()) <= run.elapsed_s * 1.01 + 0.01
