"""How the exact engine's kernels are compiled: one decorator for kernels, one for entry points.

Every kernel is ``numba.njit(nogil=True, error_model="numpy")``:

* ``nogil``: the batch drivers release the GIL, so :mod:`eomopt.exact.parallel` runs
  them on several threads (no numba ``parallel=True``: its parfor passes cost compile
  time, and its default threading layer aborts on concurrent launches from several
  Python threads, which sweeps and dask workers do).
* ``error_model="numpy"``: a division by zero gives inf/NaN instead of raising, so the
  kernels need no exception paths; every result is checked anyway.

Compiling the engine takes tens of seconds (numba's type inference of ~2,000 lines), far
too long for each CLI invocation, so the two *entry points* (the batch driver and the
search driver, decorated with :data:`entry`) are cached on disk. numba's cache alone is
not safe here: its index is stamped with the source file of the cached function only, so
a change in a kernel in another module would silently reuse stale machine code. The
stamp of each entry point is therefore replaced by a digest of every source file of
:mod:`eomopt.exact` (plus the eomopt and numba versions): any change recompiles.
Where the cache lives is numba's choice: next to the sources when they are writable,
else the user-wide cache directory (``~/.cache/numba``), so a read-only install works;
when no directory is writable, or numba's cache internals are not the expected ones, or
``EOMOPT_NUMBA_CACHE=0`` is set, the entry points are compiled in each process instead.
Internal kernels are never cached themselves (their code is linked into the entry points).
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path

import numba

log = logging.getLogger(__name__)

#: The decorator of every internal kernel.
jit = numba.njit(cache=False, nogil=True, error_model="numpy")


def _package_digest() -> bytes:
    """sha256 of every source file of eomopt.exact, the eomopt version and the numba version."""
    from eomopt import __version__

    h = hashlib.sha256(f"eomopt {__version__} numba {numba.__version__}".encode())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.digest()


def caching_enabled() -> bool:
    """Whether entry points may use numba's on-disk cache (``EOMOPT_NUMBA_CACHE=0`` disables it)."""
    return os.environ.get("EOMOPT_NUMBA_CACHE", "1").strip().lower() not in ("0", "false", "no", "off")


def entry(func):
    """Decorate an entry point: cached on disk with a package-wide stamp (module docstring)."""
    if caching_enabled():
        try:
            disp = numba.njit(cache=True, nogil=True, error_model="numpy")(func)
            cache_file = disp._cache._cache_file
            cache_file._source_stamp = (cache_file._source_stamp, _package_digest())
            return disp
        except Exception as exc:  # no writable cache directory, or other numba internals
            log.info("numba cache unavailable for %s (%s); compiling in process", func.__name__, exc)
    return numba.njit(cache=False, nogil=True, error_model="numpy")(func)
