"""Writing tables: atomic CSV files and readable console tables."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pandas as pd

from eomopt.model.muscles import MUSCLES


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically: a temporary file in the same folder, then a rename.

    Readers never see a half-written file, and a crash leaves the old file (or none).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file normal permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_csv(frame: pd.DataFrame, path, *, columns=None) -> Path:
    """Write ``frame`` to ``path`` atomically (see :func:`write_text_atomic`).

    Floats are written with 17 significant digits (``%.17g``) so that equal inputs give
    byte-identical files.
    """
    if columns is not None:
        frame = frame[list(columns)]
    text = frame.to_csv(index=False, float_format="%.17g", lineterminator="\n")
    return write_text_atomic(path, text)


def forces_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Readable view: case, status, forces in mN, residual, support."""
    view = pd.DataFrame({
        "motion": frame["motion"],
        "formulation": frame["formulation"],
        "solver": frame["solver"],
        "status": frame["status"],
    })
    for m in MUSCLES:
        # round, then add 0.0, so that -1e-17 prints as 0.0000 rather than -0.0000
        view[f"{m} mN"] = (frame[f"force_{m}_N"] * 1e3).map(lambda v: f"{round(v, 4) + 0.0:9.4f}")
    view["|GF-T|/|T|"] = frame["residual_rel"].map(lambda v: f"{v:.1e}")
    view["support"] = frame["support"]
    return view


def print_forces_table(frame: pd.DataFrame, stream) -> None:
    """Print :func:`forces_table` of ``frame`` to ``stream``."""
    if frame.empty:
        print("(no cases)", file=stream)
        return
    first = frame.iloc[0]
    print(f"problem {first['problem']}, orientation (yaw, pitch, roll) = "
          f"({first['yaw_deg']:.2f}, {first['pitch_deg']:.2f}, {first['roll_deg']:.2f}) deg, "
          f"hill bounds {'on' if first['hill'] else 'off'}, muscles {first['muscles']}", file=stream)
    print(forces_table(frame).to_string(index=False), file=stream)
