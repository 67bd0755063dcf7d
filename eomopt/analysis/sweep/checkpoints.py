"""Checkpoints of a sweep, and the lock that keeps two sweeps off the same output.

A sweep writing ``FILE.csv`` keeps its finished chunks in ``FILE.csv.ckpt/``:

* ``manifest.json``: the spec's fingerprint, the number of chunks, the chunk size and the
  checkpoint format; ``--resume`` refuses a folder written for another spec;
* ``chunk-NNNNNN.json``: one finished chunk — its number, the fingerprint, its first and
  last case, its rows and timings, and ``digest``, the SHA-256 of all of these in
  canonical JSON (sorted keys, no spaces; floats as Python writes them, which read back
  to the same bits).

On resume every chunk file is checked before it is used: readable JSON, the right
fingerprint, the digest of its content, its number matching its file name, its cases
those of that chunk, and one or more rows per case in case order. A chunk that fails any
check — a digit or a set name changed inside it, its index edited, a row removed, a
half-written or foreign file — is logged with a warning saying what is wrong, deleted and
recomputed; it is never resumed into the CSV. What is written therefore always equals an
uninterrupted run, byte for byte.

The lock: a run holds an exclusive ``flock`` on ``FILE.csv.lock`` (next to the output)
from before it touches the checkpoints until it has written the CSV; a second sweep on
the same output is refused at once with :class:`SweepLockedError` (exit code 2) and
touches nothing. The kernel releases the lock when the process dies, SIGKILL included,
so a lock is never stale; the lock file is removed when the run ends. Where ``flock`` is
not available (Windows) runs are not locked.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

from eomopt.errors import EomoptError, SweepSpecError
from eomopt.files import write_text_atomic

log = logging.getLogger(__name__)

#: Version of the checkpoint files (2: chunks carry a content digest).
FORMAT = 2


class SweepLockedError(EomoptError):
    """Another sweep is writing the same output file."""


def chunk_digest(data: dict) -> str:
    """SHA-256 of a chunk's content (every key but ``digest``) in canonical JSON."""
    body = {k: v for k, v in data.items() if k != "digest"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class Checkpoints:
    """The checkpoint folder ``FILE.csv.ckpt`` of an output file.

    Args:
        output: the sweep's CSV file.
        fingerprint: the spec's fingerprint.
        n_chunks: number of chunks.
        chunk_size: cases per chunk.
    """

    MANIFEST = "manifest.json"

    def __init__(self, output: Path, fingerprint: str, n_chunks: int, chunk_size: int):
        self.dir = checkpoint_dir(output)
        self.manifest = {"fingerprint": fingerprint, "n_chunks": n_chunks, "chunk_size": chunk_size,
                         "format": FORMAT}

    def path(self, chunk: int) -> Path:
        return self.dir / f"chunk-{chunk:06d}.json"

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
        for p in sorted(self.dir.glob("chunk-*.json")):
            index = self._index_of(p)
            data = self.read(p)
            problem = "it is not readable JSON" if data is None else \
                self.check(data, index, None if chunk_list is None or index is None or index >= len(chunk_list)
                           else chunk_list[index])
            if problem is None and chunk_list is not None and (index is None or index >= len(chunk_list)):
                problem = f"this sweep has {len(chunk_list)} chunks"
            if problem is not None:
                log.warning("checkpoint %s is corrupt (%s): deleting it; its chunk is recomputed", p, problem)
                p.unlink(missing_ok=True)
                continue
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
        if not isinstance(data, dict):
            return "not a JSON object"
        if data.get("digest") != chunk_digest(data):
            return "its content does not match its digest: it was edited or damaged"
        if data.get("fingerprint") != self.manifest["fingerprint"]:
            return "it was written for another spec"
        if data.get("chunk") != index:
            return f"it holds chunk {data.get('chunk')!r}, not chunk {index}"
        rows = data.get("rows")
        if not isinstance(rows, list) or not all(isinstance(r, list) and len(r) == 2 for r in rows):
            return "its rows are malformed"
        if cases is not None:
            first, last = cases[0].index, cases[-1].index
            if data.get("cases") != [first, last]:
                return f"it holds cases {data.get('cases')!r}, not [{first}, {last}]"
            seen = [c for c, _ in rows]
            if sorted(set(seen)) != [c.index for c in cases] or seen != sorted(seen):
                return "it does not hold one or more rows per case, in case order"
            timings = data.get("timings")
            if not isinstance(timings, list) or [t[0] for t in timings] != [c.index for c in cases]:
                return "its timings do not match its cases"
        return None

    def write(self, result: dict):
        data = dict(result)
        data["digest"] = chunk_digest(data)
        write_text_atomic(self.path(result["chunk"]), json.dumps(data, allow_nan=True, separators=(",", ":")),
                          what="checkpoint")

    @staticmethod
    def read(path: Path) -> dict | None:
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            log.warning("ignoring unreadable checkpoint %s: %s", path, exc)
            return None

    def collect(self, chunk_list) -> tuple[list[dict], list]:
        """Rows and timings of every chunk, in case order; raise if one is missing or corrupt."""
        rows, timings = [], []
        for i, cases in enumerate(chunk_list):
            data = self.read(self.path(i))
            problem = "it is missing or unreadable" if data is None else self.check(data, i, cases)
            if problem is not None:
                raise EomoptError(f"checkpoint of chunk {i} in {self.dir} is corrupt ({problem}); run the same "
                                  "command again with --resume to recompute it, or without --resume to start over")
            rows += [r for _, r in data["rows"]]
            timings += data["timings"]
        return rows, timings

    def remove(self):
        """Delete the checkpoint files this runner writes, then the folder."""
        if not self.dir.exists():
            return
        for p in [*self.dir.glob("chunk-*.json"), *self.dir.glob(".*.tmp"), self.dir / self.MANIFEST]:
            p.unlink(missing_ok=True)
        try:
            self.dir.rmdir()
        except OSError:
            log.warning("left %s in place: it holds files eomopt did not write", self.dir)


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
