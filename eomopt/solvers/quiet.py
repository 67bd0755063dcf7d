"""Silence what solvers print from C code straight to file descriptor 1.

HiGHS prints a copyright banner the first time it is created in a process, whatever its
output options, and OSQP prints "Polishing not needed"; either would corrupt tables the
CLI prints and CSV written to stdout. Python's ``sys.stdout`` redirection cannot catch
them, so fd 1 itself is pointed at /dev/null for the duration of a solver call.
"""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def quiet_fd1(enabled: bool = True):
    """Redirect file descriptor 1 to /dev/null inside the block (no-op when not enabled)."""
    if not enabled:
        yield
        return
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):  # no usable fd 1 (closed stdout, some embedded interpreters)
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
