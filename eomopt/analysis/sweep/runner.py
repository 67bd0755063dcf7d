"""Running a sweep: chunks, checkpoints, resume, failed cases as rows, one tidy CSV.

:func:`run_sweep` expands a :class:`~eomopt.analysis.sweep.spec.SweepSpec` into its cases
(:mod:`~eomopt.analysis.sweep.cases`), cuts them into chunks of ``run.chunk_size`` cases
and hands the chunks to an engine (:mod:`~eomopt.analysis.sweep.engines`). A worker returns
its chunk's rows as columns (:mod:`~eomopt.analysis.sweep.columns`: one array per declared
column, checked against the task's schema), and each finished chunk is written to
``FILE.csv.ckpt/chunk-NNNNNN.npz`` (temporary file, then rename), next to a manifest
holding the spec's fingerprint. When every chunk is there the table is written *from the
checkpoint files* — always, also in an uninterrupted run — chunk after chunk in case
order, straight from the columns into the CSV (temporary file, then rename: only one
chunk is in memory at a time, never a Python dict per row); the checkpoints are
then removed. Each chunk carries a digest of its content, checked on resume, and a lock
keeps a second sweep off the same output (see :mod:`~eomopt.analysis.sweep.checkpoints`).
Hence:

* killed at any moment (SIGKILL included) and run again with ``resume=True``, a sweep
  re-runs only the chunks with no checkpoint and writes the same bytes as an
  uninterrupted run: no lost, duplicated or half-written rows;
* the engine, the number of workers and the order chunks finish in never change the
  bytes: rows are ordered by case (the key columns, each axis in the order of the spec);
  every random draw is seeded per case (see :class:`~eomopt.analysis.sweep.spec.Perturbation`).
  This assumes deterministic solvers. In two runs of the quick formulation comparison
  (5832 solves by every installed solver) only ProxQP (proxsuite 0.8, through cvxpy and
  qpsolvers alike) differed: 43 rows, in the last bits of the forces. A spec using it
  reproduces to ~1e-15 relative, not byte for byte; the search and gaze-field studies
  (HiGHS, Clarabel) are byte-identical run to run;
* a case that fails — solver error, inaccurate answer, an invalid perturbed anatomy, an
  exception in the task — is a row with its ``status`` and ``message``; the sweep goes on.

Timings (build, solve and wall time per case) change from run to run, so they are not in
the table: they go to the sidecar ``FILE.timing.csv`` (same key columns), which is the
only output that is not reproducible byte for byte.

Tasks (:mod:`~eomopt.analysis.sweep.tasks`, each runs a whole chunk as a batch):

* ``solve``: one row per case, columns :data:`eomopt.tables.SOLVE` without
  the timings, plus ``sample``, ``magnitude_Nm`` and ``sigma_mm``. The geometry of a
  chunk is computed in one vectorised call per anatomy; the cases of a (formulation,
  ``exact``) pair are solved in one call of the exact engine, those of any other solver
  by one :class:`~eomopt.solvers.engine.ForceSolver` per (formulation, solver, rtol) per
  worker thread, built once and re-solved for every case.
* ``search``: the checked, vectorised 63-subset search of
  :func:`eomopt.analysis.search.search_many` on the whole chunk (exact engine, LP path for
  the subsets it cannot settle); ``rows = "summary"``: one row per case
  (:data:`SEARCH_SUMMARY_COLUMNS`), ``rows = "subsets"``: one row per tested subset
  (:data:`eomopt.tables.SEARCH`).
* ``simulate``: :func:`eomopt.analysis.simulate.simulate` per case, one summary row
  (:data:`SIMULATE_COLUMNS`).

Statuses: the solve task's rows carry the Solution status (``optimal``, ``inaccurate``,
``infeasible``, ``torque_not_met``, ``bounds_violated``, ``error``, ...); search rows the
search's (``ok``, ``unproven``, ``error``); simulate rows ``ok``, or ``fallback`` when some
steps took the ``nnls`` forces because the formulation found none. Any task adds
``invalid_model`` (the perturbed anatomy breaks a model check; ``message`` says which)
and ``error`` (the task raised; ``message`` holds the exception).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from eomopt.analysis.sweep.cases import Case, case_keys, chunks, expand
from eomopt.analysis.sweep.checkpoints import (  # noqa: F401 - SweepLockedError re-exported
    Checkpoints,
    OutputLock,
    SweepLockedError,
    timing_path,
)
from eomopt.analysis.sweep.engines import make_engine
from eomopt.analysis.sweep.tasks import (  # noqa: F401 - re-exported
    ERROR,
    INVALID_MODEL,
    TASKS,
    Resolved,
    models_of,
    search_summary,
    simulate_magnitude,
    target_of,
)
from eomopt.errors import EomoptError, InputError
from eomopt.files import write_parts_atomic
from eomopt.tables import (
    CASE_KEYS,
    CASE_TIME,
    SEARCH,
    SEARCH_SUMMARY,
    SIGMA,
    SIMULATE_SUMMARY,
    SOLVE,
    SWEEP_KEYS,
    TIMING,
    Table,
)

log = logging.getLogger(__name__)

#: Columns written to the timing sidecar only (they differ between runs).
TIMING_COLUMNS = tuple(c.name for c in TIMING)

#: Columns of the solve task after the case keys (SOLVE's, timings removed).
SOLVE_RESULT = SOLVE.derive("sweep-solve", drop=[*CASE_KEYS["solve"], *TIMING_COLUMNS], keys=(), prefix=(SIGMA,))
SEARCH_SUMMARY_COLUMNS = SEARCH_SUMMARY.names
SIMULATE_COLUMNS = SIMULATE_SUMMARY.names


@dataclass(frozen=True)
class SweepSchema:
    """The table of a sweep, derived from the declarations in :mod:`eomopt.tables`.

    Attributes:
        table: the sweep's :class:`~eomopt.tables.Table` (key columns first).
        timing: columns of the timing sidecar.
    """

    table: Table
    timing: tuple[str, ...]
    timing_table: Table | None = None

    @classmethod
    def of(cls, spec) -> "SweepSchema":
        """The schema of a spec's task."""
        keys = list(SWEEP_KEYS[spec.task])
        timing = [c.name for c in keys] + [CASE_TIME.name]
        if spec.task == "solve":
            rest = SOLVE_RESULT
            timing += list(TIMING_COLUMNS)
        elif spec.task == "search":
            if spec.options["rows"] == "summary":
                rest = SEARCH_SUMMARY
            else:
                keys.append(SEARCH.column("muscles"))
                rest = SEARCH.derive("sweep-search", prefix=(SIGMA,), keys=())
        else:
            rest = SIMULATE_SUMMARY
        names = {c.name for c in keys}
        columns = (*keys, *(c for c in rest.columns if c.name not in names))
        table = Table(f"sweep-{spec.task}", columns, tuple(c.name for c in keys),
                      f"one row per case of a {spec.task} sweep")
        case_keys_ = list(SWEEP_KEYS[spec.task])
        timing_table = Table(f"sweep-{spec.task}-timing",
                             (*case_keys_, CASE_TIME, *(TIMING if spec.task == "solve" else ())),
                             tuple(c.name for c in case_keys_), "one row per case: its timings")
        return cls(table, tuple(timing), timing_table)

    @property
    def columns(self) -> tuple[str, ...]:
        """Every column, in order."""
        return tuple(self.table.names)

    @property
    def keys(self) -> tuple[str, ...]:
        """The key columns (unique per row), a prefix of ``columns``."""
        return self.table.keys

    @property
    def types(self) -> dict:
        """dtype of each column."""
        return self.table.dtypes

    def blank(self) -> dict:
        """A row with every non-key column empty: '' / NaN / 0 / False."""
        return self.table.blank()

    def check_row(self, row: dict, where: str) -> dict:
        """Return ``row`` restricted to the schema, values coerced; raise on a missing column or a bad type."""
        return self.table.check_row(row, where)

    def frame(self, rows: list[dict]) -> pd.DataFrame:
        """DataFrame of validated rows with the declared dtypes; keys checked unique."""
        return self.table.frame(rows)


# --- worker side --------------------------------------------------------------------------
def run_chunk(payload: dict, chunk: int, cases: list[Case]) -> dict:
    """Run the cases of one chunk (in a worker); never raises for a failing case.

    Args:
        payload: ``{"spec", "fingerprint", "models", "schema"}`` (see :func:`run_sweep`).
        chunk: chunk number.
        cases: the chunk's cases.

    Returns:
        ``{"chunk", "fingerprint", "cases": [first, last], "rows": [[case, row], ...],
        "timings": [[case, {...}], ...]}`` with JSON-ready values.
    """
    with _quiet_solvers():
        return _run_chunk(payload, chunk, cases)


@contextlib.contextmanager
def _quiet_solvers():
    """Inside a sweep a failing solver is a row: silence its per-case warnings and logs."""
    engine_log = logging.getLogger("eomopt.solvers.engine")
    level = engine_log.level
    if not engine_log.isEnabledFor(logging.DEBUG):
        engine_log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            yield
    finally:
        engine_log.setLevel(level)


def _run_chunk(payload: dict, chunk: int, cases: list[Case]) -> dict:
    from eomopt.analysis.sweep.checkpoints import chunk_arrays
    from eomopt.analysis.sweep.columns import Columns

    spec, schema = payload["spec"], payload["schema"]
    start = time.perf_counter()
    models = models_of(payload, cases)
    keys_of = _KeysOf(spec, payload)
    items = [Resolved(case, keys_of(case), models[case.problem, case.sample]) for case in cases]
    rows, outcomes = TASKS[spec.task].run_columns(payload, items)
    # A batch's wall time, shared by its cases (the sidecar's case_time_s).
    per_case = (time.perf_counter() - start) / len(cases)
    timing = schema.timing_table
    data = {c.name: [it.keys[c.name] for it in items] for c in timing.columns if c.name in timing.keys}
    data["case_time_s"] = [per_case] * len(items)
    for c in TIMING_COLUMNS:
        if c in timing:
            data[c] = [float(outcomes.get(it.case.index, {}).get(c, math.nan)) for it in items]
    timings = Columns.from_rows(timing, [it.case.index for it in items],
                                [dict(zip(data, values)) for values in zip(*data.values())], "sweep timing")
    first, last = cases[0].index, cases[-1].index
    return {"chunk": chunk, "fingerprint": payload["fingerprint"], "cases": [first, last],
            "arrays": chunk_arrays(chunk, payload["fingerprint"], (first, last), rows, timings)}


class _KeysOf:
    """case_keys of the cases of a chunk: the magnitude and the axis values computed once per
    combination of axes, the sample added per case."""

    def __init__(self, spec, payload):
        self.spec, self.payload, self.cache = spec, payload, {}

    def __call__(self, case: Case) -> dict:
        key = case._replace(index=0, sample=0)
        base = self.cache.get(key)
        if base is None:
            spec, model = self.spec, self.payload["models"][case.problem]
            try:
                magnitude = simulate_magnitude(spec, model) if spec.task == "simulate" else \
                    target_of(spec, case, model)[1]
            except EomoptError:
                magnitude = math.nan
            base = self.cache[key] = case_keys(spec, case, magnitude_Nm=magnitude)
        return {**base, "sample": int(case.sample)}


# --- driver ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepRun:
    """What a sweep did.

    Attributes:
        output: the CSV written.
        timing: the timing sidecar written.
        n_cases: number of cases.
        n_rows: rows in the table.
        statuses: number of rows per status.
        chunks_run: chunks computed by this call.
        chunks_resumed: chunks taken from checkpoints.
        elapsed_s: wall time of this call (s).
        engine: description of the engine.
    """

    output: Path
    timing: Path
    n_cases: int
    n_rows: int
    statuses: dict
    chunks_run: int
    chunks_resumed: int
    elapsed_s: float
    engine: str


#: Cases of the search task per worker process below which another process does not pay:
#: the checked search costs about a millisecond per case, a spawned worker seconds to start
#: (interpreter, numpy, scipy, numba and the engine's cache) on 2 cores.
SEARCH_CASES_PER_PROCESS = 5000


def workers_for(spec, n_cases: int) -> int:
    """Worker processes when none is asked for: every CPU, except for a search sweep too small to
    pay for their start-up (one per :data:`SEARCH_CASES_PER_PROCESS` cases, at least one)."""
    cpus = os.cpu_count() or 1
    if spec.task == "search":
        return max(1, min(cpus, n_cases // SEARCH_CASES_PER_PROCESS))
    return cpus


def run_sweep(spec, output, *, resume: bool = False, engine: str = "local", workers: int | None = None,
              scheduler: str | None = None, progress: bool | None = None,
              precision: int | None = None) -> SweepRun:
    """Run a sweep and write its table.

    Args:
        spec: a SweepSpec (see :func:`eomopt.analysis.sweep.spec.load_spec`).
        output: the CSV file to write.
        resume: re-use the checkpoints of an interrupted run of the same spec.
        engine: ``local`` or ``dask``.
        workers: worker processes (default: number of CPUs, at most one per chunk; for a search
            sweep at most one per SEARCH_CASES_PER_PROCESS cases, see :func:`workers_for`).
        scheduler: address of an existing dask scheduler (``dask`` engine).
        progress: ``False``: none; ``None`` or ``True``: a bar on a terminal or in a
            notebook, log lines on the ``eomopt.progress`` logger otherwise
            (:class:`eomopt.progress.Progress`).
        precision: significant digits of the floats in the CSV (default 17, which
            round-trips, or that of an enclosing :func:`eomopt.files.float_precision`); the
            checkpoints always keep every bit, so a resumed run equals an uninterrupted one
            at any precision.

    Returns:
        SweepRun.

    Raises:
        SweepLockedError: another sweep is writing the same output.
        OutputError: the output, its timing sidecar or its checkpoints cannot be written.
    """
    from eomopt.model.problem_file import load_problem
    from eomopt.progress import Progress

    t0 = time.perf_counter()
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    output = Path(output)
    schema = SweepSchema.of(spec)
    cases = expand(spec)
    chunk_list = chunks(cases, spec.chunk_size)
    fingerprint = spec.fingerprint()
    ckpt = Checkpoints(output, fingerprint, len(chunk_list), spec.chunk_size, (schema.table, schema.timing_table))
    output.parent.mkdir(parents=True, exist_ok=True)
    with OutputLock(output):
        for stale in output.parent.glob(f".{output.name}.*.tmp"):
            stale.unlink(missing_ok=True)  # a write_csv killed before its rename
        done = ckpt.start(resume, spec.file, chunk_list)
        todo = [i for i in range(len(chunk_list)) if i not in done]
        payload = {"spec": spec, "fingerprint": fingerprint, "schema": schema,
                   "models": [load_problem(p) for p in spec.problems]}
        done_cases = sum(len(chunk_list[i]) for i in done)
        log.info("sweep %s: %d cases in %d chunks, %d already done", spec.name, len(cases), len(chunk_list),
                 len(done))
        writer = _Writer(ckpt, chunk_list, schema, precision)
        engine_used = ["in-process"]

        def body():
            """The CSV, chunk by chunk in case order, read back from each checkpoint as soon as it and every
            chunk before it are written (while the workers go on with the next ones)."""
            yield writer.header()
            yield from writer.ready(done)
            if todo:
                n_workers = min(workers or workers_for(spec, sum(len(chunk_list[i]) for i in todo)), len(todo))
                eng = make_engine(engine, workers=n_workers, scheduler=scheduler)
                engine_used[0] = eng.describe()
                try:
                    with Progress(len(cases), initial=done_cases, unit="cases", desc=spec.name,
                                  enabled=progress) as bar:
                        for result in eng.map_unordered(run_chunk, payload, [(i, chunk_list[i]) for i in todo]):
                            ckpt.write(result)
                            bar.update(result["cases"][1] - result["cases"][0] + 1)
                            yield from writer.ready({result["chunk"]})
                finally:
                    eng.close()
            if writer.next != len(chunk_list):
                raise EomoptError(f"sweep {spec.name}: chunk {writer.next} was never computed")

        parts = body()
        try:
            write_parts_atomic(output, parts)
        finally:
            parts.close()  # a failed write stops the workers now (the generator's finally), not at garbage collection
        tpath = writer.write_timings(timing_path(output))
        statuses = writer.statuses
        description = engine_used[0]
        ckpt.remove()
    run = SweepRun(output, tpath, len(cases), sum(statuses.values()), dict(sorted(statuses.items())),
                   len(todo), len(done), time.perf_counter() - t0, description)
    log.info("sweep %s: wrote %d rows to %s in %.1f s (%s)", spec.name, run.n_rows, output, run.elapsed_s,
             description)
    return run


class _Writer:
    """The CSV text of the chunks, in case order, read from their checkpoints (see :func:`run_sweep`);
    counts the rows per status and keeps the timing sidecar's text (one short line per case).
    Only one chunk's columns are in memory at a time."""

    def __init__(self, ckpt, chunk_list, schema, precision):
        from eomopt.files import _PRECISION, _check_precision

        self.ckpt, self.chunk_list, self.schema = ckpt, chunk_list, schema
        self.row_digits = _check_precision(_PRECISION.get() if precision is None else precision)
        self.timing_digits = _PRECISION.get()
        self.statuses: dict = {}
        self.timing_parts: list = []
        self.next = 0
        self._written: set = set()
        self._key_hashes: set = set()  # 64-bit hashes of the key rows already written (duplicates across chunks)

    def header(self) -> str:
        return ",".join(self.schema.columns) + "\n"

    def ready(self, chunks):
        """Note ``chunks`` as checkpointed; yield the text of every chunk now next in case order."""
        self._written.update(chunks)
        while self.next in self._written:
            i = self.next
            rows, timings = self.ckpt.load(i, self.chunk_list[i])
            self._check_keys(rows)
            for status in rows.data["status"]:
                self.statuses[status] = self.statuses.get(status, 0) + 1
            self.timing_parts.append(timings.csv_text(self.timing_digits).encode("utf-8"))
            self._written.discard(i)
            self.next += 1
            yield rows.csv_text(self.row_digits)

    def _check_keys(self, rows) -> None:
        """Refuse key rows that repeat, within this chunk (exactly) or across chunks (by a 64-bit hash of the
        key row: a false alarm needs a hash collision, odds about n² / 2⁶⁵, 1e-8 for 10⁶ rows), as the whole
        table's check did when it was held in memory (:meth:`eomopt.tables.Table.frame`)."""
        keys = list(self.schema.keys)
        if not keys or not len(rows):
            return
        frame = pd.DataFrame({k: rows.data[k] for k in keys})
        dup = frame.duplicated(keep=False)
        hashes = pd.util.hash_pandas_object(frame, index=False).to_numpy().tolist()
        if not dup.any():
            seen = [h in self._key_hashes for h in hashes]
            dup = pd.Series(seen)
        if dup.any():
            raise EomoptError(f"{self.schema.table.name} table: duplicate key rows, e.g. "
                              f"{frame[dup.to_numpy()].iloc[0].to_dict()}")
        self._key_hashes.update(hashes)

    def write_timings(self, path) -> Path:
        from eomopt.files import write_parts_atomic

        return write_parts_atomic(path, [(",".join(self.schema.timing_table.names) + "\n").encode("utf-8"),
                                         *self.timing_parts])
