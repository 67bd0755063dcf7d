"""Writing files: atomic text and CSV writers shared by every command and report.

Low in the stack (it imports only pandas, lazily): the analyses write their checkpoints
and tables through it without importing ``report``.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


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


def write_csv(frame, path, *, columns=None) -> Path:
    """Write ``frame`` to ``path`` atomically (see :func:`write_text_atomic`).

    Floats are written with 17 significant digits (``%.17g``) so that equal inputs give
    byte-identical files.
    """
    if columns is not None:
        frame = frame[list(columns)]
    text = frame.to_csv(index=False, float_format="%.17g", lineterminator="\n")
    return write_text_atomic(path, text)
