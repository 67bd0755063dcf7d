"""Run a GIL-free batch kernel over chunks of cases on a few threads.

The kernels of :mod:`eomopt.exact.drivers` and :mod:`eomopt.exact.search` take
``(start, stop, *arrays)`` and write disjoint slices of their outputs, so chunks can run
concurrently on Python threads (numba ``nogil``). Small batches run inline: a thread
hand-off costs tens of microseconds, more than thousands of cases. A small batch of an
entry point that is not compiled yet runs interpreted (:func:`eomopt.exact.jit.runner`).
"""

from __future__ import annotations

import logging
import os
import threading
from concurrent.futures import ThreadPoolExecutor

from eomopt.exact.jit import runner

log = logging.getLogger(__name__)

#: Batches smaller than this run on the calling thread.
MIN_PARALLEL = 2048

_POOL: ThreadPoolExecutor | None = None
_LOCK = threading.Lock()


def available_threads() -> int:
    """CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


def _pool() -> ThreadPoolExecutor:
    global _POOL
    with _LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=max(available_threads(), 8), thread_name_prefix="eomopt-exact")
        return _POOL


def call(kernel, *args):
    """``kernel(*args)``, compiled in memory even when its on-disk cache cannot be written.

    numba adds a compiled kernel to its dispatcher before it saves it to the cache; a save that
    fails (a read-only install, a full disk, ``ulimit -f``) raises OSError after that, so the
    call is made again, with the kernel now in memory (and compiled again in the next process).
    """
    try:
        return kernel(*args)
    except OSError as exc:
        log.info("the exact engine's compiled code could not be cached on disk (%s); using it from memory", exc)
        return kernel(*args)


def run_chunks(kernel, n: int, args: tuple, threads: int | None = None, min_parallel: int = MIN_PARALLEL) -> None:
    """Call ``kernel(start, stop, *args)`` over [0, n) in contiguous chunks.

    Args:
        kernel: a nogil numba function.
        n: number of cases.
        args: the kernel's remaining arguments.
        threads: number of threads (default: every available CPU); 1 runs inline.
        min_parallel: batches below this size run inline.
    """
    nthreads = available_threads() if threads is None else max(1, int(threads))
    run = runner(kernel, n, (0, n, *args))
    if run is not kernel:  # not compiled yet, and little work: the interpreted kernels, inline
        call(run, 0, n, *args)  # a twin that raises compiles the kernel, whose cache save may fail too
        return
    if nthreads == 1 or n < min_parallel:
        call(kernel, 0, n, *args)
        return
    nchunks = min(n, 4 * nthreads)  # a few chunks per thread evens out slow cases
    bounds = [(n * j) // nchunks for j in range(nchunks + 1)]

    def worker(first: int) -> None:
        for j in range(first, nchunks, nthreads):
            call(kernel, bounds[j], bounds[j + 1], *args)

    futures = [_pool().submit(worker, t) for t in range(min(nthreads, nchunks))]
    for f in futures:
        f.result()
