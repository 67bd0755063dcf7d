"""Running a sweep: chunks, checkpoints, resume, failed cases as rows, one tidy CSV.

:func:`run_sweep` expands a :class:`~eomopt.analysis.sweep.spec.SweepSpec` into its cases
(:mod:`~eomopt.analysis.sweep.cases`), cuts them into chunks of ``run.chunk_size`` cases
and hands the chunks to an engine (:mod:`~eomopt.analysis.sweep.engines`). A worker returns
its chunk's rows as columns (:mod:`~eomopt.analysis.sweep.columns`: one array per declared
column, checked against the task's schema), and each finished chunk is written to
``FILE.csv.ckpt/chunk-NNNNNN.npz`` (temporary file, then rename), next to a manifest
holding the spec's fingerprint. The table is written *from the checkpoints* — always, also
in an uninterrupted run — chunk after chunk in case order as soon as a chunk and every
chunk before it are checkpointed, straight from the columns into the CSV (temporary file,
then rename: a few chunks in memory at a time, never a Python dict per row): a chunk this
run wrote from the arrays it wrote to its file (the same bytes), a resumed one read back
from its file; the checkpoints are then removed. Each chunk carries a digest of its
content, checked on resume, and a lock keeps a second sweep off the same output (see
:mod:`~eomopt.analysis.sweep.checkpoints`). Hence:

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
import json
import logging
import math
import os
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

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
    add_phase,
    key_columns,
    magnitude_of,
    models_of,
    phase,
    phases,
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

    def frame(self, rows: list[dict]) -> "pd.DataFrame":  # noqa: F821 - pandas is imported by the table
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
    import numpy as np

    from eomopt.analysis.sweep.checkpoints import chunk_arrays
    from eomopt.analysis.sweep.columns import NUMPY, Columns, Text

    spec, schema = payload["spec"], payload["schema"]
    start = time.perf_counter()
    task = TASKS[spec.task]
    with phases() as spent:
        task_start = time.perf_counter()
        got = None
        try:
            got = task.chunk_columns(payload, cases)  # the array path of a population chunk, if it fits
        except Exception as exc:  # noqa: BLE001 - the model path below runs the chunk instead
            log.info("chunk %d: the array path failed (%s: %s); running it through the models", chunk,
                     type(exc).__name__, exc)
            spent.clear()
        before_task = set()  # phases measured outside the task's call
        if got is None:
            spent.clear()
            with phase("anatomies"):
                models = models_of(payload, cases)
            with phase("case keys"):
                keys_of = _KeysOf(spec, payload)
                items = [Resolved(case, keys_of(case), models[case.problem, case.sample]) for case in cases]
            before_task = {"anatomies", "case keys"}
            task_start = time.perf_counter()
            got = task.run_columns(payload, items)
        rows, outcomes = got
        inside = sum(v for k, v in spent.items() if k not in before_task)
        add_phase("task, other", time.perf_counter() - task_start - inside)
    # A batch's wall time, shared by its cases (the sidecar's case_time_s).
    per_case = (time.perf_counter() - start) / len(cases)
    timing = schema.timing_table
    # straight into columns: the key values from the cases' axes, the timings floats
    data = key_columns(payload, cases, timing.keys)
    data["case_time_s"] = np.full(len(cases), per_case)
    for c in TIMING_COLUMNS:
        if c in timing:
            data[c] = np.array([float(outcomes.get(case.index, {}).get(c, math.nan)) for case in cases])
    data = {c.name: Text.of(data[c.name]) if c.dtype == "str" else np.asarray(data[c.name], dtype=NUMPY[c.dtype])
            for c in timing.columns}
    timings = Columns(timing, [case.index for case in cases], data)
    first, last = cases[0].index, cases[-1].index
    encode_start = time.perf_counter()
    arrays = chunk_arrays(chunk, payload["fingerprint"], (first, last), rows, timings)
    spent["chunk encoding"] = time.perf_counter() - encode_start
    return {"chunk": chunk, "fingerprint": payload["fingerprint"], "cases": [first, last], "arrays": arrays,
            "phases": spent, "wall_s": time.perf_counter() - start}


class _KeysOf:
    """case_keys of the cases of a chunk: the magnitude and the axis values computed once per
    combination of axes, the sample added per case."""

    def __init__(self, spec, payload):
        self.spec, self.payload, self.cache = spec, payload, {}

    def __call__(self, case: Case) -> dict:
        key = case[1:2] + case[3:]  # every axis but the index and the sample
        base = self.cache.get(key)
        if base is None:
            spec = self.spec
            magnitude = magnitude_of(spec, self.payload["models"][case.problem], case)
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
        phases: seconds by phase: this process's (cases, checkpoint writing, reading and decoding,
            CSV text and writing, key check, worker start-up) and the chunks' (anatomies, case
            keys, geometry and targets, the compiled search, its re-check and LP path, rows,
            chunk encoding, the task's other work), these summed over every chunk and worker
            (so they may add up to more than ``elapsed_s`` with several workers).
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
    phases: dict = field(default_factory=dict)


#: Cases of the search task per worker process below which another process does not pay. In one
#: process the compiled search already runs on every CPU (its threads, :mod:`eomopt.exact.parallel`);
#: a worker process parallelises only the numpy and Python around it (the re-check, the rows,
#: the anatomies), about 0.1-0.3 ms per case, against seconds of start-up per worker (interpreter,
#: numpy, scipy, numba, the engine's cache) and the pickling of every chunk. Measured in one
#: window on the shared 2 cores (load 7-8): the 61 x 61 gaze field (22,326 cases) 6.7-8.4 s in
#: process against 19.6-25.4 s on 2 workers, the 1000-anatomy robustness (18,018) 9.0 s against
#: 22.1 s, 10^4 population anatomies (60,006) 15.5-24.5 s against 28.8-29.3 s. So only the
#: 10^5-anatomy population (600,006 cases) gets worker processes by default.
SEARCH_CASES_PER_PROCESS = 100_000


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
        spent = writer.phases  # seconds by phase: the workers' (summed over chunks) and this process's
        spent["cases, checkpoints found and problems"] = time.perf_counter() - t0
        engine_used = ["in-process"]

        def body():
            """The CSV, chunk by chunk in case order, read back from each checkpoint as soon as it and every
            chunk before it are written (while the workers go on with the next ones)."""
            yield writer.header()
            yield from writer.ready(done)
            if todo:
                n_workers = min(workers or workers_for(spec, sum(len(chunk_list[i]) for i in todo)), len(todo))
                started = time.perf_counter()
                eng = make_engine(engine, workers=n_workers, scheduler=scheduler)
                engine_used[0] = eng.describe()
                first = True
                try:
                    with Progress(len(cases), initial=done_cases, unit="cases", desc=spec.name,
                                  enabled=progress) as bar:
                        for result in eng.map_unordered(run_chunk, payload, [(i, chunk_list[i]) for i in todo]):
                            if first and (getattr(eng, "workers", 1) > 1 or engine != "local"):
                                # the first chunk's wait beyond its own time: starting the workers (imports)
                                spent["worker start-up"] = max(0.0, time.perf_counter() - started
                                                               - float(result.get("wall_s", 0.0)))
                            first = False
                            for name, seconds in result.get("phases", {}).items():
                                spent[name] = spent.get(name, 0.0) + seconds
                            with _timed(spent, "checkpoint writing"):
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
        with _timed(spent, "CSV writing"):
            tpath = writer.write_timings(timing_path(output))
        statuses = writer.statuses
        description = engine_used[0]
        with _timed(spent, "checkpoint writing"):
            ckpt.remove()
    run = SweepRun(output, tpath, len(cases), sum(statuses.values()), dict(sorted(statuses.items())),
                   len(todo), len(done), time.perf_counter() - t0, description, dict(spent))
    log.info("sweep %s: wrote %d rows to %s in %.1f s (%s)", spec.name, run.n_rows, output, run.elapsed_s,
             description)
    log.info("sweep %s: time by phase (s; the workers' summed over their chunks) %s", spec.name,
             json.dumps({k: round(v, 3) for k, v in run.phases.items()}))
    return run


@contextlib.contextmanager
def _timed(spent: dict, name: str):
    start = time.perf_counter()
    try:
        yield
    finally:
        spent[name] = spent.get(name, 0.0) + time.perf_counter() - start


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
        self.phases: dict = {}

    def header(self) -> str:
        from eomopt.analysis.sweep.columns import csv_header

        return csv_header(self.schema.table)

    def ready(self, chunks):
        """Note ``chunks`` as checkpointed; yield the text of every chunk now next in case order."""
        self._written.update(chunks)
        while self.next in self._written:
            i = self.next
            with _timed(self.phases, "checkpoint reading and decoding"):
                rows, timings = self.ckpt.load(i, self.chunk_list[i])
            with _timed(self.phases, "key check"):
                self._check_keys(rows)
            for status, k in rows.counts("status").items():
                self.statuses[status] = self.statuses.get(status, 0) + k
            with _timed(self.phases, "CSV text"):
                self.timing_parts.append(timings.csv_text(self.timing_digits).encode("utf-8"))
                text = rows.csv_text(self.row_digits)
            self._written.discard(i)
            self.next += 1
            yield text

    def _check_keys(self, rows) -> None:
        """Refuse key rows that repeat, within this chunk (exactly) or across chunks (by a 64-bit hash of the
        key row: a false alarm needs a hash collision, odds about n² / 2⁶⁵, 1e-8 for 10⁶ rows), as the whole
        table's check did when it was held in memory (:meth:`eomopt.tables.Table.frame`). Floats are compared
        by their bits (NaN equals NaN, as there)."""
        import numpy as np

        from eomopt.analysis.sweep.columns import Text

        keys = list(self.schema.keys)
        if not keys or not len(rows):
            return
        columns = []
        for k in keys:
            v = rows.data[k]
            if isinstance(v, Text):
                columns.append(v.tolist())
            elif isinstance(v, np.ndarray) and v.dtype == np.float64:
                columns.append((v + 0.0).view(np.int64).tolist())  # + 0.0: -0.0 as 0.0, as pandas compares
            else:
                columns.append(np.asarray(v).tolist())
        key_rows = list(zip(*columns))
        hashes = [hash(r) for r in key_rows]
        dup = None
        if len(set(key_rows)) != len(key_rows):
            seen: set = set()
            dup = next(k for k, r in enumerate(key_rows) if r in seen or seen.add(r))
        else:
            dup = next((k for k, h in enumerate(hashes) if h in self._key_hashes), None)
        if dup is not None:
            example = {k: rows.data[k][dup] if isinstance(rows.data[k], Text) else
                       np.asarray(rows.data[k])[dup].item() for k in keys}
            raise EomoptError(f"{self.schema.table.name} table: duplicate key rows, e.g. {example}")
        self._key_hashes.update(hashes)

    def write_timings(self, path) -> Path:
        from eomopt.analysis.sweep.columns import csv_header

        return write_parts_atomic(path, [csv_header(self.schema.timing_table).encode("utf-8"), *self.timing_parts])
