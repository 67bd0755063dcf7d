"""Sweep engines: worker processes never outlive the sweep that started them.

The tests start a real ``eomopt sweep`` with two local workers in a new session, kill the
main process alone (SIGKILL, then SIGTERM), and check that no process of the session —
workers, multiprocessing's resource tracker — is left a few seconds later.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import write_spec

from eomopt.analysis.sweep import engines

ROOT = Path(__file__).resolve().parents[1]

#: A sweep whose chunks each take many seconds (63-subset searches), so that a worker
#: left behind is still computing when the test looks.
SLOW = """\
[sweep]
name = "slow"
task = "search"
[axes]
problems = ["kim2020"]
motions = "all"
[axes.orientation]
mode = "listing"
yaw_deg = { start = -30, stop = 30, step = 2 }
pitch_deg = { start = -30, stop = 30, step = 2 }
[run]
chunk_size = 400
"""

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")


def _session_members(sid: int) -> list[int]:
    """Pids of the live (non-zombie) processes of session ``sid``."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if fields[0] != "Z" and int(fields[3]) == sid:
            pids.append(int(entry))
    return pids


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat[stat.rindex(")") + 2:].split()[1]) == pid:
                out.append(int(entry))
    return out


def _start_sweep(tmp_path) -> subprocess.Popen:
    spec = write_spec(tmp_path, SLOW, "slow.toml")
    cmd = [sys.executable, "-m", "eomopt.cli.main", "sweep", str(spec), "--output", str(tmp_path / "slow.csv"),
           "--workers", "2", "--no-progress"]
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    # stderr to a file, not a pipe: a pipe held open by a surviving worker would block the test
    with open(tmp_path / "stderr.txt", "wb") as err:
        return subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=err,
                                start_new_session=True)


def _maps(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return ""


def _wait_for_workers(proc, n=2, bound=300.0) -> list[int]:
    """Wait until the sweep has ``n`` workers running eomopt's engine (numba's extension mapped in each).

    A condition, not a clock: ``bound`` only turns a sweep that never gets there into a failure.
    """
    deadline = time.monotonic() + bound
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the sweep stopped early"
        kids = [k for k in _children(proc.pid) if "resource_tracker" not in _cmdline(k)]
        if len(kids) >= n and all("/numba/" in _maps(k) for k in kids):
            return kids
        time.sleep(0.1)
    raise AssertionError("the sweep never started its workers")


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _survivors(sid: int, bound: float = 30.0) -> list[str]:
    """Wait until session ``sid`` has no live process; the command lines of those left after ``bound`` s.

    The test waits for the condition (every process gone); ``bound`` only tells a leaked worker, still
    computing, from a slow exit on a loaded machine.
    """
    deadline = time.monotonic() + bound
    while True:
        left = _session_members(sid)
        if not left or time.monotonic() > deadline:
            return [_cmdline(p) for p in left]
        time.sleep(0.1)


def _cleanup(sid: int):
    try:
        os.killpg(sid, signal.SIGKILL)
    except ProcessLookupError:
        pass


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_workers_exit_when_the_sweep_is_killed(tmp_path, sig):
    """Killing the main process of a 2-worker sweep (SIGKILL or SIGTERM) leaves no worker or resource tracker, and no resource-tracker warning."""
    proc = _start_sweep(tmp_path)
    sid = proc.pid
    try:
        _wait_for_workers(proc)
        os.kill(proc.pid, sig)  # the main process only, as a scheduler or the OOM killer would
        proc.wait(timeout=300)
        left = _survivors(sid)
        assert not left, f"processes left after {sig.name}: {left}"
        err = (tmp_path / "stderr.txt").read_text()
        # the pool holds no named semaphores: the resource tracker has nothing to clean up and stays quiet
        assert "resource_tracker" not in err and "leaked" not in err, err
        if sig == signal.SIGTERM:
            assert proc.returncode == 143 and "eomopt sweep: terminated" in err, err
    finally:
        _cleanup(sid)


def test_worker_initializer_exits_when_the_parent_is_gone(monkeypatch):
    """A worker started after its parent died exits at once (the race before prctl)."""
    exited = []
    monkeypatch.setattr(os, "_exit", lambda code: exited.append(code))
    monkeypatch.setattr(engines.threading, "Thread", lambda **kw: type("T", (), {"start": lambda self: None})())
    engines.worker_initializer(parent_pid=os.getppid() + 1)
    assert exited == [1]


def test_local_pool_returns_results_and_reports_a_dead_worker():
    """The pipe pool yields every result; a worker that dies mid-chunk is a WorkerDied (exit code 1), not a hang."""
    import operator

    from eomopt.analysis.sweep.engines import LocalEngine, WorkerDied

    engine = LocalEngine(2)
    try:
        assert sorted(engine.map_unordered(operator.add, 10, [(i,) for i in range(5)])) == [10, 11, 12, 13, 14]
        with pytest.raises(WorkerDied, match="ended without returning its chunk") as exc:
            list(engine.map_unordered(os._exit, 3, [()]))  # the worker calls os._exit(3)
        assert exc.value.exit_code == 1
    finally:
        engine.close()
