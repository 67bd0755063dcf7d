"""Where the chunks of a sweep run: in this process, in a local process pool, or on dask.

Every engine maps a top-level function over chunk tasks and yields the results *as they
complete*, in any order; the runner checkpoints each one and assembles the table by case
order, so the engine never changes the output.

* ``local``: ``workers == 1`` runs the chunks one after the other in this process;
  ``workers > 1`` uses a :class:`concurrent.futures.ProcessPoolExecutor` (spawned
  processes, one chunk at a time each).
* ``dask``: a :class:`distributed.Client`. Without a scheduler address a
  :class:`distributed.LocalCluster` with ``workers`` single-threaded worker processes is
  started (and stopped at the end); with ``scheduler="tcp://host:8786"`` the chunks go to
  that existing cluster. To use a real cluster: start ``dask scheduler`` on one machine and
  ``dask worker tcp://host:8786 --nthreads 1`` on each of the others, with the same
  eomopt version installed everywhere (``pip install eomopt``, or this checkout), then
  run ``eomopt sweep SPEC.toml --output out.csv --executor dask --scheduler tcp://host:8786``.
  Problem files are read by the client and shipped to the workers inside the task, so the
  workers need no copy of them. Byte-identical results across machines assume the same
  numpy / solver builds on every worker.

Workers never outlive the process that started them. A local worker (and a LocalCluster's
worker) asks Linux to SIGKILL it when its parent dies (``prctl(PR_SET_PDEATHSIG)``), and
on every platform a daemon thread in the worker checks once a second that its parent is
still there, and exits when it is not. When the parent is killed (SIGKILL, or SIGTERM
handled like Ctrl-C by the CLI) its workers are gone within about a second, and with them
the last holders of the pipes of multiprocessing's resource tracker, which then exits too.
On an interruption (Ctrl-C, SIGTERM, an exception) the local engine terminates its workers
instead of waiting for their chunks; what was checkpointed is kept.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from eomopt.errors import InputError

log = logging.getLogger(__name__)

ENGINES = ("local", "dask")


#: Seconds between two checks of a worker's watch thread that its parent is alive.
PARENT_WATCH_INTERVAL_S = 1.0
#: Linux prctl option: signal to receive when the parent dies.
_PR_SET_PDEATHSIG = 1


def _die_with_parent_linux() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies; True if it is set."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes
        import signal

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int, interval: float) -> None:
    """Exit this process as soon as its parent is gone (the parent's pid is no longer ours)."""
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)  # nothing to clean up: the parent checkpoints, a lost chunk is recomputed
        time.sleep(interval)


def worker_initializer(parent_pid: int, interval: float = PARENT_WATCH_INTERVAL_S) -> None:
    """Run in every local worker process (and dask worker) at start-up: die with the parent.

    Args:
        parent_pid: the pid of the process that starts the worker.
        interval: seconds between two checks of the watch thread.
    """
    _die_with_parent_linux()
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid, interval), name="eomopt-parent-watch",
                     daemon=True).start()


def default_workers() -> int:
    """Worker processes used when none is given: the number of CPUs."""
    return max(1, os.cpu_count() or 1)


class LocalEngine:
    """Chunks in this process (1 worker) or in a pool of spawned processes.

    Args:
        workers: number of processes (1 = run in this process).
    """

    name = "local"

    def __init__(self, workers: int = 1):
        self.workers = int(workers)
        self._pool = None
        self._interrupted = False
        if self.workers > 1:
            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             mp_context=multiprocessing.get_context("spawn"),
                                             initializer=worker_initializer, initargs=(os.getpid(),))

    def map_unordered(self, fn, payload, tasks):
        """Yield ``fn(payload, *task)`` for every task, in completion order."""
        if self._pool is None:
            for task in tasks:
                yield fn(payload, *task)
            return
        pending = set()
        tasks = list(tasks)
        # Keep at most 2 chunks per worker queued, so that an interrupted run loses little.
        it = iter(tasks)
        for task in it:
            pending.add(self._pool.submit(fn, payload, *task))
            if len(pending) >= 2 * self.workers:
                break
        finished = False
        self._interrupted = True
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                    nxt = next(it, None)
                    if nxt is not None:
                        pending.add(self._pool.submit(fn, payload, *nxt))
            finished = True
            self._interrupted = False
        finally:
            if not finished:  # interrupted (Ctrl-C, SIGTERM, an error): do not wait for running chunks
                self.terminate()

    def terminate(self):
        """Stop the worker processes now, without waiting for the chunks they run."""
        if self._pool is None:
            return
        processes = list(getattr(self._pool, "_processes", {}).values())
        for p in processes:
            if p.is_alive():
                p.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
        for p in processes:
            p.join(timeout=5)
        self._pool = None

    def close(self):
        """Stop the worker processes: after their chunks, or at once when a map was interrupted."""
        if self._interrupted:
            self.terminate()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def describe(self) -> str:
        return f"local engine, {self.workers} worker{'s' if self.workers != 1 else ''}"


class DaskEngine:
    """Chunks on a dask.distributed cluster.

    Args:
        workers: worker processes of the LocalCluster started when ``scheduler`` is None.
        scheduler: address of an existing scheduler (``tcp://host:8786``), or None.
    """

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        from distributed import Client, LocalCluster

        self.scheduler = scheduler
        self._cluster = None
        if scheduler:
            self.client = Client(scheduler)
        else:
            self._cluster = LocalCluster(
                n_workers=int(workers or default_workers()), threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.WARNING,
            )
            self.client = Client(self._cluster)
            # the LocalCluster's worker processes die with this process, like the local engine's
            self.client.run(worker_initializer, os.getpid())
        self.workers = len(self.client.scheduler_info().get("workers", {})) or (workers or 0)
        log.info("dask client %s, %d workers", self.client.dashboard_link if self._cluster is None else "local",
                 self.workers)

    def map_unordered(self, fn, payload, tasks):
        """Yield ``fn(payload, *task)`` for every task, in completion order."""
        from distributed import as_completed

        tasks = list(tasks)
        if not tasks:
            return
        shared = self.client.scatter(payload, broadcast=False, hash=False)
        futures = [self.client.submit(fn, shared, *task, pure=False) for task in tasks]
        try:
            for fut in as_completed(futures):
                result = fut.result()
                fut.release()
                yield result
        finally:
            for fut in futures:
                fut.cancel()

    def close(self):
        """Close the client, and the LocalCluster if this engine started it (quietly)."""
        quiet = logging.getLogger("distributed")
        level = quiet.level
        if self._cluster is not None and not log.isEnabledFor(logging.DEBUG):
            quiet.setLevel(logging.WARNING)  # "closing scheduler" chatter of our own cluster
        try:
            self.client.close()
            if self._cluster is not None:
                self._cluster.close()
                self._cluster = None
        finally:
            quiet.setLevel(level)

    def describe(self) -> str:
        where = self.scheduler or "a LocalCluster"
        return f"dask engine on {where}, {self.workers} workers"


def make_engine(name: str = "local", *, workers: int | None = None, scheduler: str | None = None):
    """Build an engine by name.

    Args:
        name: ``local`` or ``dask``.
        workers: number of worker processes (default: the number of CPUs; ignored with a scheduler).
        scheduler: dask scheduler address (``dask`` engine only).

    Raises:
        InputError: unknown engine, a non-positive worker count, or a scheduler with the local engine.
    """
    if name not in ENGINES:
        raise InputError(f"unknown engine '{name}'; expected one of {', '.join(ENGINES)}")
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise InputError(f"--workers must be a positive integer, got {workers!r}")
    if name == "local":
        if scheduler:
            raise InputError("--scheduler needs --executor dask")
        return LocalEngine(workers or default_workers())
    return DaskEngine(workers, scheduler)
