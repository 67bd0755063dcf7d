"""Sweep checkpoints and locks: a damaged chunk is recomputed, never resumed; one sweep per output."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import write_spec

from eomopt.analysis.sweep import load_spec, run_sweep
from eomopt.analysis.sweep import runner as runner_mod
from eomopt.analysis.sweep.cases import chunks, expand
from eomopt.analysis.sweep.checkpoints import (
    ROWS,
    TIMINGS,
    Checkpoints,
    OutputLock,
    SweepLockedError,
    chunk_arrays,
    chunk_digest,
    lock_path,
)
from eomopt.analysis.sweep.columns import Columns
from eomopt.cli.main import main
from eomopt.errors import EomoptError

ROOT = Path(__file__).resolve().parents[1]

SPEC = """\
[sweep]
name = "ckpt"
task = "solve"
[axes]
problems = ["kim2020"]
motions = ["adduction", "depression", "elevation"]
formulations = ["l2", "l1"]
muscles = ["all", "MR+SR+IR"]
[axes.orientation]
mode = "listing"
yaw_deg = [-10, 10]
[run]
chunk_size = 4
"""


_SPEC = []


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The spec and the bytes of its uninterrupted run."""
    folder = tmp_path_factory.mktemp("ckpt")
    path = write_spec(folder, SPEC, "spec.toml")
    spec = load_spec(path)
    _SPEC[:] = [spec]
    out = folder / "reference.csv"
    run_sweep(spec, out, workers=1, progress=False)
    return spec, out.read_bytes()


def _interrupted(spec, out, monkeypatch, n_done=4) -> Path:
    """Run the sweep until ``n_done`` chunks are checkpointed, then stop it like Ctrl-C; return the folder."""
    real = runner_mod.run_chunk
    calls = []

    def stop_after(payload, chunk, cases):
        if len(calls) == n_done:
            raise KeyboardInterrupt
        calls.append(chunk)
        return real(payload, chunk, cases)

    monkeypatch.setattr(runner_mod, "run_chunk", stop_after)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, workers=1, progress=False)
    monkeypatch.setattr(runner_mod, "run_chunk", real)
    ckpt = out.with_name(out.name + ".ckpt")
    assert len(list(ckpt.glob("chunk-*.npz"))) == n_done
    return ckpt


def _edit(path: Path, fn):
    """Change a chunk file's content with ``fn(meta, rows, timings)``, keeping its old digest."""
    tables = (runner_mod.SweepSchema.of(_SPEC[0]).table, runner_mod.SweepSchema.of(_SPEC[0]).timing_table)
    with np.load(path, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(arrays["meta"].tobytes())
    rows, timings = Columns.decode(tables[0], arrays, ROWS), Columns.decode(tables[1], arrays, TIMINGS)
    fn(meta, rows, timings)
    new = chunk_arrays(meta["chunk"], meta["fingerprint"], meta["cases"], rows, timings)
    new["digest"] = arrays["digest"]
    with open(path, "wb") as fh:
        np.savez(fh, **new)


def _change_a_digit(meta, rows, timings):
    text = repr(float(rows.data["force_MR_N"][0]))  # e.g. 0.0010734...: change its 5th character, a digit
    assert text[4].isdigit()
    rows.data["force_MR_N"][0] = float(text[:4] + str((int(text[4]) + 1) % 10) + text[5:])


def _change_a_set_name(meta, rows, timings):
    rows.data["support"][1] = "LR+SR+IO"


def _edit_the_index(meta, rows, timings):
    meta["chunk"] = 9


def _remove_a_row(meta, rows, timings):
    for block in (rows, timings):
        keep = np.arange(len(block)) != 2
        block.cases = block.cases[keep]
        for c in block.table.columns:
            v = block.data[c.name]
            block.data[c.name] = [x for x, k in zip(v, keep) if k] if c.dtype == "str" else v[keep]


@pytest.mark.parametrize("damage", [_change_a_digit, _change_a_set_name, _edit_the_index, _remove_a_row],
                         ids=["changed-digit", "changed-set-name", "edited-index", "removed-row"])
def test_damaged_chunk_is_recomputed_with_a_warning(reference, tmp_path, monkeypatch, caplog, damage):
    """A chunk edited inside (a digit, a set name, its index, a row removed) is recomputed on resume, with a warning."""
    spec, data = reference
    out = tmp_path / "o.csv"
    ckpt = _interrupted(spec, out, monkeypatch)
    _edit(ckpt / "chunk-000001.npz", damage)
    with caplog.at_level(logging.WARNING, logger="eomopt.analysis.sweep.checkpoints"):
        run = run_sweep(spec, out, resume=True, workers=1, progress=False)
    assert out.read_bytes() == data
    assert (run.chunks_resumed, run.chunks_run) == (3, 3)
    warned = [r.getMessage() for r in caplog.records if "chunk-000001.npz" in r.getMessage()]
    assert warned and "recomputed" in warned[0]


def test_chunk_copied_under_another_number_is_recomputed(reference, tmp_path, monkeypatch):
    """A valid chunk file renamed to another chunk's number (digest intact) is not taken for that chunk."""
    spec, data = reference
    out = tmp_path / "o.csv"
    ckpt = _interrupted(spec, out, monkeypatch, n_done=2)
    (ckpt / "chunk-000004.npz").write_bytes((ckpt / "chunk-000000.npz").read_bytes())
    run = run_sweep(spec, out, resume=True, workers=1, progress=False)
    assert out.read_bytes() == data and run.chunks_resumed == 2


def test_truncated_chunk_is_recomputed(reference, tmp_path, monkeypatch):
    """A half-written chunk (a truncated .npz) is recomputed on resume."""
    spec, data = reference
    out = tmp_path / "o.csv"
    ckpt = _interrupted(spec, out, monkeypatch)
    p = ckpt / "chunk-000002.npz"
    p.write_bytes(p.read_bytes()[:100])
    run_sweep(spec, out, resume=True, workers=1, progress=False)
    assert out.read_bytes() == data


def test_load_names_the_chunk_and_says_how_to_recover(reference, tmp_path):
    """A chunk damaged after start() checked it makes load() raise a message naming the chunk and --resume."""
    spec, _ = reference
    chunk_list = chunks(expand(spec), spec.chunk_size)
    schema = runner_mod.SweepSchema.of(spec)
    tables = (schema.table, schema.timing_table)
    first = Checkpoints(tmp_path / "o.csv", spec.fingerprint(), len(chunk_list), spec.chunk_size, tables)
    first.start(False, chunk_list=chunk_list)
    first.write(runner_mod.run_chunk(_payload(spec), 0, chunk_list[0]))
    ckpt = Checkpoints(tmp_path / "o.csv", spec.fingerprint(), len(chunk_list), spec.chunk_size, tables)
    assert ckpt.start(True, chunk_list=chunk_list) == {0}
    _edit(ckpt.path(0), _change_a_set_name)
    with pytest.raises(EomoptError, match=r"chunk 0 .* digest.*--resume to recompute it"):
        ckpt.load(0, chunk_list[0])


def test_load_decodes_a_chunk_checked_by_start_without_checking_it_again(reference, tmp_path, monkeypatch):
    """On resume each checkpoint is checked once (start) and decoded once (load); the chunk this run wrote is
    decoded from its arrays, not read back."""
    spec, _ = reference
    chunk_list = chunks(expand(spec), spec.chunk_size)
    schema = runner_mod.SweepSchema.of(spec)
    tables = (schema.table, schema.timing_table)
    first = Checkpoints(tmp_path / "o.csv", spec.fingerprint(), len(chunk_list), spec.chunk_size, tables)
    first.start(False, chunk_list=chunk_list)
    result = runner_mod.run_chunk(_payload(spec), 0, chunk_list[0])
    first.write(result)
    reads = []
    real_read = Checkpoints.read
    monkeypatch.setattr(Checkpoints, "read", staticmethod(lambda p: reads.append(p) or real_read(p)))
    fresh_rows, _ = first.load(0, chunk_list[0])
    assert reads == []  # from the arrays it wrote
    ckpt = Checkpoints(tmp_path / "o.csv", spec.fingerprint(), len(chunk_list), spec.chunk_size, tables)
    checks = []
    real_decode = Checkpoints._decode
    monkeypatch.setattr(Checkpoints, "_decode", lambda self, *a, **k: checks.append(1) or real_decode(self, *a, **k))
    assert ckpt.start(True, chunk_list=chunk_list) == {0} and len(checks) == 1
    rows, _ = ckpt.load(0, chunk_list[0])
    assert len(checks) == 1 and len(reads) == 2  # read by start and by load, checked by start only
    assert rows.csv_text(17) == fresh_rows.csv_text(17)


def test_chunk_digest_covers_every_value():
    """The digest changes with any value, dtype or name of a chunk's arrays and not with their order."""
    arrays = {"meta": np.frombuffer(b'{"chunk":0}', np.uint8), "r.x": np.array([1.5, 2.0]), "r.n": np.array([1, 2])}
    reordered = dict(reversed(list(arrays.items())))
    assert chunk_digest(arrays) == chunk_digest(reordered)
    assert chunk_digest(arrays) != chunk_digest({**arrays, "r.x": np.array([1.5000000000000002, 2.0])})
    assert chunk_digest(arrays) != chunk_digest({**arrays, "r.n": np.array([1, 2], dtype=np.int32)})
    renamed = {("r.y" if k == "r.x" else k): v for k, v in arrays.items()}
    assert chunk_digest(arrays) != chunk_digest(renamed)


def _payload(spec):
    from eomopt.analysis.sweep.runner import SweepSchema
    from eomopt.model.problem_file import load_problem

    return {"spec": spec, "fingerprint": spec.fingerprint(), "schema": SweepSchema.of(spec),
            "models": [load_problem(p) for p in spec.problems]}


# --- locks ---------------------------------------------------------------------------------------
def test_second_sweep_on_the_same_output_is_refused(tmp_path, capsys):
    """While a sweep holds the output's lock, a second one exits 2 with a clear message and creates nothing."""
    spec = write_spec(tmp_path, SPEC, "spec.toml")
    out = tmp_path / "o.csv"
    with OutputLock(out):
        assert main(["sweep", str(spec), "--output", str(out), "--workers", "1"]) == 2
        err = capsys.readouterr().err
        assert "another sweep" in err and str(out) in err and "Nothing was changed" in err
        assert not out.exists() and not out.with_name("o.csv.ckpt").exists()
    assert not lock_path(out).exists()  # released and removed
    assert main(["sweep", str(spec), "--output", str(out), "--workers", "1", "--no-progress"]) == 0


def test_lock_of_a_killed_sweep_is_not_stale(tmp_path):
    """A sweep SIGKILLed while it holds the lock does not block the next run (the kernel releases flock)."""
    spec = write_spec(tmp_path, SPEC.replace("chunk_size = 4", "chunk_size = 1"), "spec.toml")
    out = tmp_path / "o.csv"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "eomopt.cli.main", "sweep", str(spec), "--output", str(out),
                             "--workers", "1"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not list(out.with_name("o.csv.ckpt").glob("chunk-*.npz")):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.01)
        with pytest.raises(SweepLockedError, match=r"another sweep \(pid \d+\)"):
            OutputLock(out).acquire()
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert lock_path(out).exists()  # left by the killed run, but not locked
    run = run_sweep(load_spec(spec), out, resume=True, workers=1, progress=False)
    assert run.chunks_resumed >= 1 and out.exists() and not lock_path(out).exists()


def test_lock_is_exclusive_between_processes(tmp_path):
    """A lock held by another process refuses this one; it is free again once that process exits."""
    out = tmp_path / "o.csv"
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(ROOT)!r})
        from eomopt.analysis.sweep.checkpoints import OutputLock
        with OutputLock({str(out)!r}):
            print("locked", flush=True)
            sys.stdin.readline()
    """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(SweepLockedError):
            OutputLock(out).acquire()
    finally:
        holder.communicate("\n", timeout=30)
    with OutputLock(out):
        pass


class _Chunks:
    """A stand-in for Checkpoints.load: chunk i's rows are ``rows[i]``, no timings."""

    def __init__(self, table, timing_table, rows):
        self.parts = [Columns.from_rows(table, [i] * len(r), r) for i, r in enumerate(rows)]
        self.empty = Columns.from_rows(timing_table, [], [])

    def load(self, i, chunk):
        return self.parts[i], self.empty


def _writer_rows(spec_text, tmp_path):
    """The writer of a two-case sweep and its two rows as row dicts (one per chunk)."""
    from conftest import sweep_items, sweep_payload
    from eomopt.analysis.sweep.tasks import TASKS

    spec = load_spec(write_spec(tmp_path, spec_text))
    payload = sweep_payload(spec)
    outcome = TASKS[spec.task].run(payload, sweep_items(payload))
    return payload["schema"], [outcome[i][0] for i in sorted(outcome)]


def test_writer_refuses_a_key_row_repeated_in_another_chunk(tmp_path):
    """Two chunks whose rows carry the same keys are refused (the whole table's check, chunk by chunk)."""
    from eomopt.analysis.sweep.runner import _Writer

    schema, rows = _writer_rows("""
        [sweep]
        name = "dup"
        task = "solve"
        [axes]
        problems = ["kim2020"]
        motions = ["adduction", "abduction"]
        formulations = ["l2"]
        """, tmp_path)
    fine = _Writer(_Chunks(schema.table, schema.timing_table, rows), [[0], [1]], schema, None)
    assert len(list(fine.ready({0, 1}))) == 2
    twice = _Writer(_Chunks(schema.table, schema.timing_table, [rows[0], rows[0]]), [[0], [1]], schema, None)
    with pytest.raises(EomoptError, match="duplicate key rows"):
        list(twice.ready({0, 1}))

