"""Where the chunks of a sweep run: in this process, in a local process pool, or on dask.

Every engine maps a top-level function over chunk tasks and yields the results *as they
complete*, in any order; the runner checkpoints each one and assembles the table by case
order, so the engine never changes the output.

* ``local``: ``workers == 1`` runs the chunks one after the other in this process;
  ``workers > 1`` uses a pool of spawned processes, one chunk at a time each, fed through
  pipes (no semaphores, so a SIGKILL leaves nothing for the resource tracker to clean up),
  each with one BLAS / OpenMP thread (:data:`WORKER_THREAD_ENV`, as dask's workers).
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

from eomopt.errors import EomoptError, InputError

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


#: Thread counts of the BLAS / OpenMP libraries in a local worker process (as dask's workers have them):
#: the workers already use every CPU, and OpenBLAS threads that wait by spinning cost a third more
#: CPU time in the population sweep on 2 cores.
WORKER_THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _single_threaded_libraries() -> None:
    """In a fresh worker process, before numpy is imported: one BLAS / OpenMP thread (unless the user set one)."""
    if "numpy" in sys.modules:  # too late: the libraries read these at load time
        return
    for name, value in WORKER_THREAD_ENV.items():
        os.environ.setdefault(name, value)


def _pool_worker(conn, parent_pid: int, interval: float) -> None:
    """A local worker process: run ``(fn, payload, task)`` messages from ``conn`` until ``None``.

    Each reply is ``(True, result)`` or ``(False, exception)``.
    """
    import signal

    _single_threaded_libraries()

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it stops the workers
    worker_initializer(parent_pid, interval)
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):  # the parent closed its end or is gone
            return
        if message is None:
            return
        fn, payload, task = message
        try:
            reply = (True, fn(payload, *task))
        except BaseException as exc:  # returned to the parent, raised there
            reply = (False, exc)
        try:
            conn.send(reply)
        except Exception as exc:  # an unpicklable result or exception: say what it was
            conn.send((False, RuntimeError(f"a sweep worker could not return its result: {exc!r}; "
                                           f"the chunk gave {type(reply[1]).__name__}")))


class WorkerDied(EomoptError):
    """A local worker process ended without returning its chunk (killed, out of memory, a crash).

    A fault of the machine, not of the input: exit code 1. The chunks checkpointed are kept.
    """

    exit_code = 1


class _PipePool:
    """Spawned worker processes, each fed one chunk at a time through its own pipe.

    Not a :class:`concurrent.futures.ProcessPoolExecutor`: its queues hold five named POSIX
    semaphores, which multiprocessing's resource tracker must unlink when the main process
    is killed (SIGKILL), and it then printed "There appear to be 5 leaked semaphore objects"
    on stderr. Pipes are plain file descriptors, which the kernel closes; nothing is left
    to clean up.
    """

    def __init__(self, workers: int):
        ctx = multiprocessing.get_context("spawn")
        self._workers = []
        for _ in range(workers):
            parent_end, child_end = ctx.Pipe(duplex=True)
            proc = ctx.Process(target=_pool_worker, args=(child_end, os.getpid(), PARENT_WATCH_INTERVAL_S),
                               daemon=True, name="eomopt-sweep-worker")
            proc.start()
            child_end.close()
            self._workers.append((proc, parent_end))

    def map_unordered(self, fn, payload, tasks):
        """Yield ``fn(payload, *task)`` for every task, in completion order (one chunk per worker at a time)."""
        from multiprocessing.connection import wait as wait_ready

        it = iter(tasks)
        busy = {}

        def send(proc, conn, task):
            try:
                conn.send((fn, payload, task))
            except OSError:  # BrokenPipeError: the worker is gone (not the CLI's closed stdout)
                proc.join(timeout=1)
                raise WorkerDied(f"a sweep worker (pid {proc.pid}) ended before it took its chunk (exit code "
                                 f"{proc.exitcode}); run the same command with --resume") from None
            busy[conn] = proc

        for proc, conn in self._workers:
            task = next(it, None)
            if task is None:
                break
            send(proc, conn, task)
        while busy:
            for conn in wait_ready(list(busy)):
                proc = busy.pop(conn)
                try:
                    ok, value = conn.recv()
                except (EOFError, OSError):
                    proc.join(timeout=1)
                    raise WorkerDied(f"a sweep worker (pid {proc.pid}) ended without returning its chunk "
                                     f"(exit code {proc.exitcode}); run the same command with --resume") from None
                if not ok:
                    raise value
                task = next(it, None)
                if task is not None:
                    send(proc, conn, task)
                yield value

    def close(self, *, now: bool = False):
        """Stop the workers: ask them to finish (after their chunk), or terminate them at once."""
        for proc, conn in self._workers:
            if now:
                if proc.is_alive():
                    proc.terminate()
            else:
                try:
                    conn.send(None)
                except OSError:
                    pass
        for proc, conn in self._workers:
            proc.join(timeout=None if not now else 5)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
            conn.close()
        self._workers = []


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
            self._pool = _PipePool(self.workers)

    def map_unordered(self, fn, payload, tasks):
        """Yield ``fn(payload, *task)`` for every task, in completion order."""
        if self._pool is None:
            for task in tasks:
                yield fn(payload, *task)
            return
        finished = False
        self._interrupted = True
        try:
            yield from self._pool.map_unordered(fn, payload, tasks)
            finished = True
            self._interrupted = False
        finally:
            if not finished:  # interrupted (Ctrl-C, SIGTERM, an error): do not wait for running chunks
                self.terminate()

    def terminate(self):
        """Stop the worker processes now, without waiting for the chunks they run."""
        if self._pool is None:
            return
        self._pool.close(now=True)
        self._pool = None

    def close(self):
        """Stop the worker processes: after their chunks, or at once when a map was interrupted."""
        if self._interrupted:
            self.terminate()
        if self._pool is not None:
            self._pool.close()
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
