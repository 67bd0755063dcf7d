"""Writers: only regular files, atomically, OS errors as one OutputError; stated float precision."""

from __future__ import annotations

import errno
import os
import stat
import tempfile

import numpy as np
import pandas as pd
import pytest

from eomopt import files
from eomopt.errors import OutputError
from eomopt.files import (
    REPORT_PRECISION,
    check_output_dir,
    check_output_file,
    write_csv,
    write_text_atomic,
)


def test_writer_refuses_a_directory(tmp_path):
    """Writing onto a directory raises OutputError naming it; the directory stays."""
    with pytest.raises(OutputError, match="it is a directory; eomopt writes regular files only"):
        write_text_atomic(tmp_path, "x")
    assert tmp_path.is_dir()


def test_writer_never_replaces_a_fifo(tmp_path):
    """A FIFO at the target is refused and left in place (not replaced by a regular file)."""
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="FIFO"):
        write_text_atomic(fifo, "x")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert os.listdir(tmp_path) == ["pipe.csv"]


@pytest.mark.parametrize("device", ["/dev/null", "/dev/full"])
def test_writer_never_replaces_a_device(device):
    """/dev/null and /dev/full are refused; the device node is still a character device afterwards."""
    if not os.path.exists(device):
        pytest.skip(f"{device} does not exist here")
    with pytest.raises(OutputError, match="character device"):
        write_text_atomic(device, "x")
    with pytest.raises(OutputError, match="character device"):
        check_output_file(device)
    assert stat.S_ISCHR(os.stat(device).st_mode)


def test_writer_follows_a_symlink_and_keeps_it(tmp_path):
    """A symbolic link is written through: its target gets the text, the link stays a link."""
    target = tmp_path / "real.csv"
    target.write_text("old")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    write_text_atomic(link, "new")
    assert link.is_symlink() and target.read_text() == "new"


def test_writer_keeps_the_mode_of_an_existing_file(tmp_path):
    """Rewriting a file keeps its permissions."""
    path = tmp_path / "t.csv"
    path.write_text("old")
    path.chmod(0o640)
    write_text_atomic(path, "new")
    assert stat.S_IMODE(path.stat().st_mode) == 0o640 and path.read_text() == "new"


@pytest.mark.parametrize("code, exit_code", [(errno.ENOSPC, 1), (errno.EFBIG, 1), (errno.EIO, 1)])
def test_write_fault_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch, code, exit_code):
    """A disk-full / size-limit / I/O error while writing: OutputError (exit 1), old file intact, no temp file."""
    path = tmp_path / "t.csv"
    path.write_text("old")

    def failing_fsync(fd):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(files.os, "fsync", failing_fsync)
    with pytest.raises(OutputError) as info:
        write_text_atomic(path, "new" * 1000)
    assert info.value.exit_code == exit_code and os.strerror(code) in str(info.value)
    assert path.read_text() == "old" and os.listdir(tmp_path) == ["t.csv"]


@pytest.mark.parametrize("code", [errno.EROFS, errno.EACCES])
def test_read_only_folder_is_refused_by_the_preflight_check(tmp_path, monkeypatch, code):
    """When the OS refuses to create a file (read-only mount, permissions), check_output_file says so (exit 2).

    Simulated by making mkstemp raise EROFS / EACCES: as root, permission bits alone would
    not stop the write (tests/test_cli_faults.py uses a real read-only mount).
    """
    def refuse(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    with pytest.raises(OutputError) as info:
        check_output_file(tmp_path / "sub" / "t.csv", what="--output")
    assert info.value.exit_code == 2
    assert f"cannot create files in {tmp_path}" in str(info.value) and os.strerror(code) in str(info.value)
    with pytest.raises(OutputError, match=os.strerror(code)):
        check_output_dir(tmp_path / "out")
    assert not (tmp_path / "sub").exists()  # the check creates no folder


def test_preflight_refuses_a_parent_that_is_a_file(tmp_path):
    """An output below a regular file (file.csv/x.csv) is refused before any work."""
    (tmp_path / "file.csv").write_text("x")
    with pytest.raises(OutputError, match="is not a directory"):
        check_output_file(tmp_path / "file.csv" / "x.csv")
    with pytest.raises(OutputError, match="it is a file, not a directory"):
        check_output_dir(tmp_path / "file.csv")


def test_preflight_leaves_nothing_behind(tmp_path):
    """A successful check creates no file or folder (the probe file is removed)."""
    assert check_output_file(tmp_path / "a" / "b.csv") == tmp_path / "a" / "b.csv"
    check_output_dir(tmp_path / "dir")
    assert os.listdir(tmp_path) == []


def test_report_precision_is_byte_stable_under_last_bit_noise():
    """Floats written with REPORT_PRECISION (10) give the same bytes after a few-ulp change; 17 digits do not."""
    rng = np.random.default_rng(1)
    values = rng.lognormal(size=2000) * 10.0 ** rng.integers(-8, 3, size=2000)
    noisy = values * (1 + 4 * np.finfo(float).eps * rng.choice([-1, 1], size=2000))
    a, b = pd.DataFrame({"x": values}), pd.DataFrame({"x": noisy})
    text = lambda f, p: f.to_csv(index=False, float_format=f"%.{p}g", lineterminator="\n")  # noqa: E731
    assert text(a, REPORT_PRECISION) == text(b, REPORT_PRECISION)
    assert text(a, 17) != text(b, 17)


def test_write_csv_precision_round_trips_at_17_digits(tmp_path):
    """The default precision (17) reads back every double exactly; precision 10 keeps 10 significant digits."""
    values = np.array([1 / 3, np.pi * 1e-7, -2.5e-300, 12345.678901234567])
    write_csv(pd.DataFrame({"x": values}), tmp_path / "full.csv")
    assert (pd.read_csv(tmp_path / "full.csv")["x"].to_numpy() == values).all()
    write_csv(pd.DataFrame({"x": values}), tmp_path / "ten.csv", precision=10)
    back = pd.read_csv(tmp_path / "ten.csv")["x"].to_numpy()
    np.testing.assert_allclose(back, values, rtol=5e-10)
    assert (tmp_path / "ten.csv").read_text().splitlines()[1] == "0.3333333333"
    with pytest.raises(ValueError, match="precision"):
        write_csv(pd.DataFrame({"x": values}), tmp_path / "bad.csv", precision=0)


def _constrained_figure():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4, 3), layout="constrained")
    ax = fig.subplots(1, 2)[0]
    ax.plot([0, 1, 2], [1, 0, 2], label="a line")
    ax.set(title="title", xlabel="x (s)", ylabel="y (N)")
    ax.legend()
    return fig


def test_png_is_drawn_once_with_the_bytes_of_savefig(tmp_path, monkeypatch):
    """save_figure draws a constrained-layout PNG once and writes the bytes savefig writes (savefig draws twice)."""
    import io

    from matplotlib.figure import Figure

    from eomopt.files import save_figure

    fig = _constrained_figure()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    draws = []
    original = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, renderer: (draws.append(1), original(self, renderer))[1])
    path = save_figure(_constrained_figure(), tmp_path / "f.png", dpi=80)
    assert path.read_bytes() == buf.getvalue() and len(draws) == 1
