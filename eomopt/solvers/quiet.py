"""Silence solver banners printed from C code straight to file descriptor 1.

HiGHS prints a copyright banner on stdout the first time it is created in a process,
whatever its output options; that would corrupt tables printed by the CLI.
"""

from __future__ import annotations

import contextlib
import os
import sys

_done: set[str] = set()


@contextlib.contextmanager
def first_call_quiet(key: str):
    """Redirect fd 1 to /dev/null during the first call for ``key`` in this process."""
    if key in _done:
        yield
        return
    _done.add(key)
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no usable fd 1 (some embedded interpreters)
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
