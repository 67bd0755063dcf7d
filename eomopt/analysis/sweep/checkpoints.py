"""Checkpoints of a sweep, and the lock that keeps two sweeps off the same output.

A sweep writing ``FILE.csv`` keeps its finished chunks in ``FILE.csv.ckpt/``:

* ``manifest.json``: the spec's fingerprint, the number of chunks, the chunk size and the
  checkpoint format; ``--resume`` refuses a folder written for another spec;
* ``chunk-NNNNNN.npz``: one finished chunk, columnar (numpy ``.npz``, no pickles): ``meta``
  (its number, the fingerprint, its first and last case, as JSON), its rows and its
  timings as one array per declared column (:class:`~eomopt.analysis.sweep.columns.Columns`:
  floats as float64, every bit kept; text as UTF-8 with one code per row), and ``digest``,
  the SHA-256 of every other array's name, dtype, shape and bytes, in name order.

On resume every chunk file is checked before it is used: a readable ``.npz``, the right
fingerprint, the digest of its content, its number matching its file name, its cases
those of that chunk, every declared column present with its dtype, and one or more rows
per case in case order. A chunk that fails any check — a digit or a set name changed
inside it, its index edited, a row removed, a half-written or foreign file — is logged
with a warning saying what is wrong, deleted and recomputed; it is never resumed into the
CSV. What is written therefore always equals an uninterrupted run, byte for byte.

The lock: a run holds an exclusive ``flock`` on ``FILE.csv.lock`` (next to the output)
from before it touches the checkpoints until it has written the CSV; a second sweep on
the same output is refused at once with :class:`SweepLockedError` (exit code 2) and
touches nothing. The kernel releases the lock when the process dies, SIGKILL included,
so a lock is never stale; the lock file is removed when the run ends. Where ``flock`` is
not available (Windows) runs are not locked.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import zipfile
from pathlib import Path

import numpy as np

from eomopt.analysis.sweep.columns import Columns
from eomopt.errors import EomoptError, SweepSpecError
from eomopt.files import write_bytes_atomic, write_text_atomic

log = logging.getLogger(__name__)

#: Version of the checkpoint files (2: JSON chunks with a content digest; 3: columnar .npz chunks).
FORMAT = 3
#: Prefixes of the rows' and the timings' arrays in a chunk file.
ROWS, TIMINGS = "r.", "t."


class SweepLockedError(EomoptError):
    """Another sweep is writing the same output file."""


def chunk_digest(arrays: dict) -> str:
    """SHA-256 of a chunk's arrays (every one but ``digest``): name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        if name == "digest":
            continue
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def chunk_arrays(chunk: int, fingerprint: str, cases: tuple[int, int], rows: Columns, timings: Columns) -> dict:
    """The arrays of a chunk file (without its digest): meta, rows and timings."""
    meta = json.dumps({"chunk": int(chunk), "fingerprint": fingerprint, "cases": [int(cases[0]), int(cases[1])]},
                      sort_keys=True)
    return {"meta": np.frombuffer(meta.encode("utf-8"), dtype=np.uint8), **rows.encode(ROWS),
            **timings.encode(TIMINGS)}


def _meta(arrays) -> dict | None:
    try:
        meta = json.loads(np.asarray(arrays["meta"], dtype=np.uint8).tobytes().decode("utf-8"))
    except (KeyError, ValueError, TypeError):
        return None
    return meta if isinstance(meta, dict) else None


class Checkpoints:
    """The checkpoint folder ``FILE.csv.ckpt`` of an output file.

    Args:
        output: the sweep's CSV file.
        fingerprint: the spec's fingerprint.
        n_chunks: number of chunks.
        chunk_size: cases per chunk.
        tables: the rows' and the timings' :class:`~eomopt.tables.Table` (the sweep's schema:
            ``schema.table, schema.timing_table``); a chunk is checked against them.
    """

    MANIFEST = "manifest.json"

    def __init__(self, output: Path, fingerprint: str, n_chunks: int, chunk_size: int, tables=None):
        self.dir = checkpoint_dir(output)
        self.manifest = {"fingerprint": fingerprint, "n_chunks": n_chunks, "chunk_size": chunk_size,
                         "format": FORMAT}
        self.tables = tables
        self._verified: dict = {}  # chunk -> the file's (inode, size, mtime) when start() checked it
        self._fresh: dict = {}  # chunk -> the arrays this run just wrote, until load() takes them

    def path(self, chunk: int) -> Path:
        return self.dir / f"chunk-{chunk:06d}.npz"

    def start(self, resume: bool, spec_file=None, chunk_list=None) -> set[int]:
        """Prepare the folder; return the chunks already done and valid (resume) or an empty set.

        Args:
            resume: re-use the checkpoints found.
            spec_file: the spec's file, for messages.
            chunk_list: the cases of every chunk; each checkpoint is checked against its chunk.
        """
        if self.dir.exists() and not resume:
            log.info("discarding checkpoints in %s (run with --resume to use them)", self.dir)
            self.remove()
        if self.dir.exists():
            try:
                found = json.loads((self.dir / self.MANIFEST).read_text(encoding="utf-8"))
            except (OSError, ValueError):
                found = None
            if found is not None and found != self.manifest:
                raise SweepSpecError(
                    f"the checkpoints in {self.dir} were written for another spec, other problem files or "
                    f"another eomopt version; run without --resume to start over", file=spec_file)
            if found is None:
                log.warning("checkpoint folder %s has no readable manifest; starting over", self.dir)
                self.remove()
        self.dir.mkdir(parents=True, exist_ok=True)
        for stale in self.dir.glob(".*.tmp"):
            stale.unlink(missing_ok=True)
        if not (self.dir / self.MANIFEST).exists():
            write_text_atomic(self.dir / self.MANIFEST, json.dumps(self.manifest, sort_keys=True), what="checkpoint")
        done = set()
        for p in sorted(self.dir.glob("chunk-*.npz")):
            index = self._index_of(p)
            data = self.read(p)
            problem = "it is not a readable .npz file" if data is None else \
                self.check(data, index, None if chunk_list is None or index is None or index >= len(chunk_list)
                           else chunk_list[index])
            if problem is None and chunk_list is not None and (index is None or index >= len(chunk_list)):
                problem = f"this sweep has {len(chunk_list)} chunks"
            if problem is not None:
                log.warning("checkpoint %s is corrupt (%s): deleting it; its chunk is recomputed", p, problem)
                p.unlink(missing_ok=True)
                continue
            self._verified[index] = _signature(p)
            done.add(index)
        return done

    @staticmethod
    def _index_of(path: Path) -> int | None:
        try:
            return int(path.stem.split("-", 1)[1])
        except (IndexError, ValueError):
            return None

    def check(self, data, index, cases=None) -> str | None:
        """What is wrong with the content of the checkpoint of chunk ``index``, or None if it is valid."""
        return self._decode(data, index, cases)[0]

    def _decode(self, data, index, cases=None):
        """(problem or None, rows, timings) of a chunk file's arrays."""
        if not isinstance(data, dict):
            return "not a set of arrays", None, None
        digest = data.get("digest")
        try:
            stored = np.asarray(digest, dtype=np.uint8).tobytes().decode("ascii") if digest is not None else None
        except (ValueError, TypeError):
            stored = None
        if stored != chunk_digest(data):
            return "its content does not match its digest: it was edited or damaged", None, None
        meta = _meta(data)
        if meta is None:
            return "its meta record is unreadable", None, None
        if meta.get("fingerprint") != self.manifest["fingerprint"]:
            return "it was written for another spec", None, None
        if meta.get("chunk") != index:
            return f"it holds chunk {meta.get('chunk')!r}, not chunk {index}", None, None
        rows = timings = None
        if self.tables is not None:
            try:
                rows = Columns.decode(self.tables[0], data, ROWS)
                timings = Columns.decode(self.tables[1], data, TIMINGS)
            except EomoptError as exc:
                return f"its rows are malformed ({exc})", None, None
        if cases is not None:
            first, last = cases[0].index, cases[-1].index
            if meta.get("cases") != [first, last]:
                return f"it holds cases {meta.get('cases')!r}, not [{first}, {last}]", None, None
            if rows is not None:
                seen = rows.cases
                want = np.fromiter((c.index for c in cases), dtype=np.int64, count=len(cases))
                if len(seen) == 0 or np.any(np.diff(seen) < 0) or not np.array_equal(np.unique(seen), want):
                    return "it does not hold one or more rows per case, in case order", None, None
                if not np.array_equal(timings.cases, want):
                    return "its timings do not match its cases", None, None
        return None, rows, timings

    #: Chunks written by this run whose arrays are kept for :meth:`load` (the others it reads back).
    KEEP_FRESH = 8

    def write(self, result: dict):
        """Write a worker's result (``{"chunk", "arrays"}``, see :func:`chunk_arrays`) with its digest; its arrays
        stay in memory for :meth:`load` (up to :data:`KEEP_FRESH` chunks waiting for an earlier one)."""
        arrays = dict(result["arrays"])
        arrays["digest"] = np.frombuffer(chunk_digest(arrays).encode("ascii"), dtype=np.uint8)
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        write_bytes_atomic(self.path(result["chunk"]), buf.getvalue(), what="checkpoint")
        self._fresh[result["chunk"]] = arrays
        while len(self._fresh) > self.KEEP_FRESH:
            self._fresh.pop(max(self._fresh))  # the last in case order waits longest: read back from its file

    @staticmethod
    def read(path: Path) -> dict | None:
        """The arrays of a chunk file, or None (with a warning) when it cannot be read."""
        try:
            with np.load(path, allow_pickle=False) as f:
                return {k: f[k] for k in f.files}
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
            log.warning("ignoring unreadable checkpoint %s: %s", path, exc)
            return None

    def load(self, i: int, cases) -> tuple[Columns, Columns]:
        """(rows, timings) of chunk ``i`` (its ``cases``), decoded once; raise if it is missing or corrupt.

        A chunk this run wrote is decoded from the arrays it wrote (the file holds the same bytes); one
        that :meth:`start` checked is read back and decoded without checking it again, unless its file
        changed since (then it is checked in full, as every other).
        """
        if self.tables is None:
            raise EomoptError("the checkpoints were opened without the sweep's tables")
        data = self._fresh.pop(i, None)
        trusted = data is not None
        if data is None:
            path = self.path(i)
            sig = _signature(path)
            trusted = sig is not None and self._verified.pop(i, None) == sig
            data = self.read(path)
        if data is None:
            problem, rows, timings = "it is missing or unreadable", None, None
        elif trusted:
            try:
                problem, rows, timings = (None, Columns.decode(self.tables[0], data, ROWS),
                                          Columns.decode(self.tables[1], data, TIMINGS))
            except EomoptError as exc:
                problem, rows, timings = f"its rows are malformed ({exc})", None, None
        else:
            problem, rows, timings = self._decode(data, i, cases)
        if problem is not None:
            raise EomoptError(f"checkpoint of chunk {i} in {self.dir} is corrupt ({problem}); run the same "
                              "command again with --resume to recompute it, or without --resume to start over")
        return rows, timings

    def remove(self):
        """Delete the checkpoint files this runner writes (and the JSON chunks of eomopt's earlier checkpoint
        format), then the folder."""
        if not self.dir.exists():
            return
        for p in [*self.dir.glob("chunk-*.npz"), *self.dir.glob("chunk-*.json"), *self.dir.glob(".*.tmp"),
                  self.dir / self.MANIFEST]:
            p.unlink(missing_ok=True)
        try:
            self.dir.rmdir()
        except OSError:
            log.warning("left %s in place: it holds files eomopt did not write", self.dir)


def _signature(path: Path):
    """(inode, size, modification time in ns) of a file, None when it is missing (a changed file is checked again)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns)


def checkpoint_dir(output) -> Path:
    """The checkpoint folder of an output: ``FILE.csv.ckpt`` next to it."""
    output = Path(output)
    return output.with_name(output.name + ".ckpt")


def timing_path(output) -> Path:
    """The timing sidecar of an output file: ``FILE.timing.csv``."""
    output = Path(output)
    return output.with_name(output.stem + ".timing" + (output.suffix or ".csv"))


def lock_path(output) -> Path:
    """The lock file of an output: ``FILE.csv.lock`` next to it."""
    output = Path(output)
    return output.with_name(output.name + ".lock")


class OutputLock:
    """An exclusive, non-blocking ``flock`` on ``FILE.csv.lock`` while a sweep writes ``FILE.csv``.

    Use as a context manager; entering raises :class:`SweepLockedError` when another
    process holds the lock.
    """

    def __init__(self, output):
        self.output = Path(output)
        self.path = lock_path(output)
        self._fd = None

    def acquire(self) -> "OutputLock":
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: no flock, runs are not locked
            return self
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            except OSError as exc:
                from eomopt.errors import OutputError

                raise OutputError(f"cannot create the lock file {self.path}: {exc.strerror}", path=self.output,
                                  what="--output") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = _read_holder(fd)
                os.close(fd)
                raise SweepLockedError(
                    f"another sweep{holder} is writing {self.output} (lock {self.path}); wait for it to finish or "
                    "stop it, or write to another --output. Nothing was changed.") from None
            # the file may have been removed by the run that held it just before we locked it: retry
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)  # while still locked: a waiting run re-checks the inode
        finally:
            os.close(self._fd)  # releases the flock
            self._fd = None

    def __enter__(self) -> "OutputLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read_holder(fd: int) -> str:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
    except OSError:
        return ""
    return f" (pid {text})" if text.isdigit() else ""
