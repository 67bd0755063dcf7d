"""Output faults on the command line: refused before any work, never a device replaced, one line.

Read-only folders are tested three ways, because the tests usually run as root and root
ignores permission bits: (1) a real read-only tmpfs mounted in a private mount namespace
(``unshare -m``; skipped where mounting is not allowed), (2) a ``chmod 555`` folder for a
non-root user (the test user itself, or uid 65534 through ``setpriv`` when running as
root; skipped when that user cannot run this Python), and (3) in-process, with the
operating system's EROFS simulated (tests/test_files.py).
"""

from __future__ import annotations

import os
import resource
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from conftest import write_spec

from eomopt.cli.main import main

ROOT = Path(__file__).resolve().parents[1]

SPEC = """\
[sweep]
name = "out"
task = "solve"
[axes]
problems = ["kim2020"]
motions = ["adduction"]
"""


def _no_work(monkeypatch):
    """Make every command's work fail the test if it starts."""
    def work(*args, **kwargs):
        raise AssertionError("the command started its work before checking its output path")

    import eomopt.analysis.cases
    import eomopt.analysis.search
    import eomopt.analysis.simulate
    import eomopt.analysis.sweep.runner
    import eomopt.cli.geometry
    import eomopt.model.osim
    import eomopt.paper.evaluation
    import eomopt.tools.reproduce

    for module, name in [(eomopt.analysis.cases, "solve_cases"), (eomopt.analysis.search, "search_subsets"),
                         (eomopt.analysis.simulate, "simulate"), (eomopt.analysis.sweep.runner, "run_sweep"),
                         (eomopt.paper.evaluation, "evaluate_paper"), (eomopt.tools.reproduce, "reproduce"),
                         (eomopt.cli.geometry, "geometry_rows"), (eomopt.model.osim, "read_osim")]:
        monkeypatch.setattr(module, name, work)


def _argv(command, target, spec):
    return {
        "solve": ["solve", "--motion", "adduction", "--output", target],
        "search": ["search", "--motion", "adduction", "--max-size", "1", "--output", target],
        "sweep": ["sweep", str(spec), "--output", target],
        "paper": ["paper", "--output", target],
        "simulate": ["simulate", "--motion", "adduction", "--output", target],
        "reproduce": ["reproduce", "--output-dir", target],
        "geometry": ["geometry", "--output", target],
        "convert": ["convert", "upat-v1", "--output", target],
        "simulate --sto": ["simulate", "--motion", "adduction", "--sto", target],
        "solve --sto": ["solve", "--motion", "adduction", "--sto", target],
    }[command]


FILE_COMMANDS = ("solve", "search", "sweep", "paper", "geometry", "convert", "simulate --sto", "solve --sto")
DIR_COMMANDS = ("simulate", "reproduce")


@pytest.mark.parametrize("command", FILE_COMMANDS + DIR_COMMANDS)
@pytest.mark.parametrize("target", ["/dev/null", "/dev/full", "a directory / a file"])
def test_unwritable_output_is_refused_before_any_work(command, target, tmp_path, monkeypatch, capsys):
    """--output onto a device, onto a folder (file commands) or onto a file (folder commands): exit 2, one line, no work."""
    if target.startswith("/dev/") and not os.path.exists(target):
        pytest.skip(f"{target} does not exist here")
    spec = write_spec(tmp_path, SPEC, "spec.toml")
    if target.startswith("a directory"):
        if command in FILE_COMMANDS:
            target = str(tmp_path)
        else:
            target = str(tmp_path / "spec.toml")
    _no_work(monkeypatch)
    assert main(_argv(command, target, spec)) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    option = "--sto" if command.endswith("--sto") else "--output"
    assert len(err.splitlines()) == 1 and err.startswith(f"eomopt {command.split()[0]}: error: {option}")
    assert repr(target) in err and "Traceback" not in err
    if target.startswith("/dev/"):
        assert "character device" in err and stat.S_ISCHR(os.stat(target).st_mode)
    assert captured.out == ""


def test_sweep_refuses_a_checkpoint_path_that_is_a_file(tmp_path, capsys):
    """A file where the sweep's checkpoint folder goes is refused (exit 2) before any work."""
    spec = write_spec(tmp_path, SPEC, "spec.toml")
    (tmp_path / "o.csv.ckpt").write_text("not a folder")
    assert main(["sweep", str(spec), "--output", str(tmp_path / "o.csv")]) == 2
    assert "o.csv.ckpt" in capsys.readouterr().err and not (tmp_path / "o.csv").exists()


def _run(cmd, **kwargs):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120, **kwargs)


def _can_mount_privately() -> bool:
    if not sys.platform.startswith("linux") or shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c",
                            "mount -t tmpfs -o ro,size=64k tmpfs /mnt"], capture_output=True)
    return probe.returncode == 0


@pytest.mark.skipif(not _can_mount_privately(), reason="needs unshare -m and permission to mount a tmpfs")
@pytest.mark.parametrize("command", ["solve", "sweep", "simulate"])
def test_read_only_mount_is_refused_before_any_work(command, tmp_path):
    """On a real read-only file system (a tmpfs mounted ro, also for root) the command exits 2 with EROFS named."""
    ro = tmp_path / "ro"
    ro.mkdir()
    spec = write_spec(tmp_path, SPEC, "spec.toml")
    target = str(ro / ("out" if command == "simulate" else "out.csv"))
    inner = " ".join([f"exec {sys.executable} -m eomopt.cli.main",
                      *(f"'{a}'" for a in _argv(command, target, spec))])
    proc = _run(["unshare", "-m", "--propagation", "private", "sh", "-c",
                 f"mount -t tmpfs -o ro,size=64k tmpfs {ro} && {inner}"])
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Read-only file system" in proc.stderr
    assert proc.stdout == ""


def _unprivileged_prefix() -> list[str] | None:
    """How to run this Python as a user that permission bits apply to, or None."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        return None
    prefix = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
    probe = subprocess.run([*prefix, sys.executable, "-c", f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
                            "import eomopt.cli.main"], capture_output=True)
    return prefix if probe.returncode == 0 else None


@pytest.mark.skipif(_unprivileged_prefix() is None,
                    reason="running as root and no unprivileged user can run this Python (e.g. it lives in /root)")
def test_read_only_folder_is_refused_for_a_normal_user(tmp_path):
    """For a user without write permission on the folder, --output there exits 2 before any work."""
    folder = Path(tempfile.mkdtemp(dir="/tmp"))
    try:
        folder.chmod(0o555)
        proc = _run([*_unprivileged_prefix(), sys.executable, "-m", "eomopt.cli.main", "solve", "--motion",
                     "adduction", "--output", str(folder / "out.csv")])
        assert proc.returncode == 2 and "Permission denied" in proc.stderr and proc.stdout == ""
    finally:
        folder.chmod(0o755)
        shutil.rmtree(folder)


def test_file_size_limit_gives_one_line_and_keeps_the_old_file(tmp_path):
    """Past RLIMIT_FSIZE the write fails: exit 1, one line saying so, the previous file unchanged, no temp file."""
    out = tmp_path / "out.csv"
    out.write_text("previous\n")

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (2048, 2048))

    # Clarabel: the exact engine (the default) would compile its kernels here when their disk cache is stale,
    # and under the limit it cannot write them back (tests/test_exact_batch.py: it then runs from memory)
    proc = _run([sys.executable, "-m", "eomopt.cli.main", "solve", "--motion", "all", "--formulation", "l2,l1",
                 "--solver", "clarabel", "--output", str(out)], preexec_fn=limit, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "File too large" in proc.stderr and "file-size limit" in proc.stderr and str(out) in proc.stderr
    assert out.read_text() == "previous\n" and sorted(os.listdir(tmp_path)) == ["out.csv"]


def test_output_errors_in_a_library_call_name_the_file(tmp_path):
    """The library raises OutputError too (not a bare OSError): run_sweep into a FIFO."""
    from eomopt.analysis.sweep import load_spec, run_sweep
    from eomopt.errors import OutputError

    spec = write_spec(tmp_path, SPEC, "spec.toml")
    fifo = tmp_path / "o.csv"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="FIFO"):
        run_sweep(load_spec(spec), fifo, workers=1, progress=False)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
