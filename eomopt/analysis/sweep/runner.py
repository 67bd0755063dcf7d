"""Running a sweep: chunks, checkpoints, resume, failed cases as rows, one tidy CSV.

:func:`run_sweep` expands a :class:`~eomopt.analysis.sweep.spec.SweepSpec` into its cases
(:mod:`~eomopt.analysis.sweep.cases`), cuts them into chunks of ``run.chunk_size`` cases
and hands the chunks to an engine (:mod:`~eomopt.analysis.sweep.engines`). Each finished
chunk is written to ``FILE.csv.ckpt/chunk-NNNNNN.json`` (temporary file, then rename),
next to a manifest holding the spec's fingerprint. When every chunk is there the table
is assembled *from the checkpoint files* — always, also in an uninterrupted run — in case
order, validated against the task's schema and written with
:func:`eomopt.files.write_csv` (temporary file, then rename); the checkpoints are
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

Tasks:

* ``solve``: one row per case, columns :data:`eomopt.tables.SOLVE` without
  the timings, plus ``sample``, ``magnitude_Nm`` and ``sigma_mm``. One
  :class:`~eomopt.solvers.engine.ForceSolver` per (formulation, solver, rtol) per worker
  thread, built once and re-solved for every case.
* ``search``: :func:`eomopt.analysis.search.search_subsets` per case; ``rows = "subsets"``
  writes one row per tested subset (:data:`eomopt.tables.SEARCH`), ``rows = "summary"`` one row
  per case (:data:`SEARCH_SUMMARY_COLUMNS`).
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
import threading
import time
import warnings
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from eomopt.analysis import search
from eomopt.analysis.cases import solution_extras
from eomopt.analysis.sweep.cases import Case, case_keys, chunks, expand
from eomopt.analysis.sweep.checkpoints import (  # noqa: F401 - SweepLockedError re-exported
    Checkpoints,
    OutputLock,
    SweepLockedError,
    timing_path,
)
from eomopt.analysis.sweep.engines import make_engine
from eomopt.errors import EomoptError, InputError, ProblemError
from eomopt.files import write_csv
from eomopt.model.muscles import MUSCLES
from eomopt.model.source import file_source
from eomopt.solvers.result import DEFAULT_RTOL
from eomopt.tables import (
    CASE_KEYS,
    CASE_TIME,
    FORCE_COLUMNS,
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

#: Status of a case whose perturbed anatomy is invalid (e.g. a pulley inside the globe).
INVALID_MODEL = "invalid_model"
#: Status of a case whose task raised.
ERROR = "error"
#: Columns written to the timing sidecar only (they differ between runs).
TIMING_COLUMNS = tuple(c.name for c in TIMING)

#: Columns of the solve task after the case keys (SOLVE's, timings removed).
SOLVE_RESULT = SOLVE.derive("sweep-solve", drop=[*CASE_KEYS["solve"], *TIMING_COLUMNS], keys=(), prefix=(SIGMA,))
SOLVE_RESULT_COLUMNS = SOLVE_RESULT.names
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
        return cls(table, tuple(timing))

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
_LOCAL = threading.local()


def _state() -> dict:
    """Per-thread caches: built ForceSolvers and recently used (perturbed) models."""
    st = getattr(_LOCAL, "state", None)
    if st is None:
        st = _LOCAL.state = {"solvers": {}, "models": OrderedDict()}
    return st


def force_solver(formulation: str, solver: str, rtol: float):
    """The ForceSolver of this thread for (formulation, solver, rtol), built on first use."""
    from eomopt.solvers.engine import ForceSolver

    cache = _state()["solvers"]
    key = (formulation, solver, float(rtol))
    if key not in cache:
        cache[key] = ForceSolver(formulation, solver, rtol=rtol)
    return cache[key]


def _model(payload, problem: int, sample: int):
    """The (perturbed) model of a case, or the ProblemError that makes it invalid."""
    cache = _state()["models"]
    key = (payload["fingerprint"], problem, sample)
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    base = payload["models"][problem]
    spec = payload["spec"]
    try:
        model = base if spec.perturbation is None else spec.perturbation.apply(base, sample)
    except ProblemError as exc:
        model = exc
    cache[key] = model
    while len(cache) > 16:
        cache.popitem(last=False)
    return model


def _clean(message: str, payload) -> str:
    """One line, at most 300 characters, with problem paths shortened to file names."""
    for path in payload["spec"].problems:
        message = message.replace(str(path), path.name)
    return message.splitlines()[0][:300] if message else ""


def _target(spec, case: Case, model) -> tuple[dict, float]:
    """force_problem target arguments of a case and the torque magnitude used (N·m)."""
    from eomopt.mechanics.motions import default_magnitude

    magnitude = spec.magnitudes_Nm[case.magnitude]
    if spec.motions is not None:
        used = default_magnitude(model) if magnitude is None else magnitude
        return {"motion": spec.motions[case.target], "magnitude": magnitude}, float(used)
    vec = np.array(spec.torques[case.target], dtype=float)
    used = float(np.linalg.norm(vec)) if magnitude is None else magnitude
    return {"torque": vec, "magnitude": magnitude}, float(used)


def _solve_case(payload, case: Case, model, keys, schema):
    from eomopt.formulations.problem import force_problem

    spec = payload["spec"]
    formulation, solver = spec.pairs[case.pair]
    target, _ = _target(spec, case, payload["models"][case.problem])
    subset = spec.muscles[case.muscles]
    # The (formulation, solver) pair is the innermost axis: consecutive cases share a problem.
    st = _state()
    fp_key = (payload["fingerprint"], case.problem, case.sample, case.target, case.magnitude, case.orientation,
              case.hill, case.muscles)
    if st.get("fp_key") != fp_key:
        st["fp"] = force_problem(model, orientation=spec.orientation.orientation(
            keys["yaw_deg"], keys["pitch_deg"], keys["roll_deg"]),
            hill=keys["hill"], muscles=None if subset == "all" else subset, **target)
        st["fp_key"] = fp_key
    fp = st["fp"]
    sol = force_solver(formulation, solver, spec.options["rtol"]).solve(fp)
    row = schema.blank()
    row.update({k: v for k, v in sol.row().items() if k in row})
    row.update({k: v for k, v in solution_extras(model, fp, sol, warn=False).items() if k in row})
    row.update(file_source(spec.problems[case.problem]).row())  # the sample column says if it was perturbed
    row.update(keys)
    row["message"] = _clean(row["message"], payload)
    return [row], {"build_time_s": sol.build_time_s, "solve_time_s": sol.solve_time_s}


def _search_result(payload, case: Case, model, keys):
    spec = payload["spec"]
    target, _ = _target(spec, case, payload["models"][case.problem])
    orientation = spec.orientation.orientation(keys["yaw_deg"], keys["pitch_deg"], keys["roll_deg"])
    return search.search_subsets(model, orientation=orientation, hill=keys["hill"],
                                 max_size=spec.options["max_size"], rtol=spec.options["rtol"], **target)


def _search_case(payload, case: Case, model, keys, schema):
    result = _search_result(payload, case, model, keys)
    rows = []
    if payload["spec"].options["rows"] == "summary":
        row = schema.blank()
        row.update(search_summary(result.rows()))
        row.update(keys)
        return [row], {}
    source = file_source(payload["spec"].problems[case.problem]).row()  # the sample column says if perturbed
    for r in result.rows():
        row = schema.blank()
        row.update({k: v for k, v in r.items() if k in row})
        row.update(keys, muscles=r["muscles"], **source)
        if "status" not in r:
            row["status"] = "ok"
        rows.append(row)
    return rows, {}


def search_summary(rows: list[dict]) -> dict:
    """One summary of the subset rows of a search case (:data:`SEARCH_SUMMARY_COLUMNS`).

    ``minimal_sets`` lists the minimal balanced sets by increasing ``cost_l2`` (then
    label), joined by ``;``; ``balanced_sets`` every balanced subset tested, in the order
    of the search; ``best_set`` is the first minimal set (lowest l2 cost), with its
    costs, margin and l2 forces (N). ``status`` is ``ok`` when every subset was settled,
    ``unproven`` when some unbalanced subset's certificate failed its check, ``error``
    when a subset's solver failed (``message`` counts them).
    """
    statuses = [r.get("status", "ok") for r in rows]
    bad = {k: statuses.count(k) for k in sorted(set(statuses)) if k != "ok"}
    balanced = [r for r in rows if r["balanced"]]
    minimal = sorted((r for r in balanced if r["minimal"]), key=lambda r: (r["cost_l2"], r["muscles"]))
    out = {
        "n_balanced": len(balanced), "n_minimal": len(minimal),
        "minimal_sets": ";".join(r["muscles"] for r in minimal),
        "balanced_sets": ";".join(r["muscles"] for r in balanced),
        "status": "error" if "error" in bad else ("unproven" if bad else "ok"),
        "message": ", ".join(f"{v} subsets {k}" for k, v in bad.items()),
    }
    if minimal:
        best = minimal[0]
        out.update(best_set=best["muscles"], best_size=int(best["size"]), best_cost_l2=float(best["cost_l2"]),
                   best_cost_l1=float(best["cost_l1"]), best_margin=float(best["margin"]))
        out.update({c: float(best[c]) for c in FORCE_COLUMNS if c in best})
    return out


def _simulate_case(payload, case: Case, model, keys, schema):
    from eomopt.analysis.simulate import simulate

    spec = payload["spec"]
    opts = spec.options
    formulation, solver = spec.pairs[case.pair]
    subset = spec.muscles[case.muscles]
    kwargs = {"motion": spec.motions[case.target]} if spec.motions is not None else \
        {"torque_axis": list(spec.torques[case.target])}
    if "accel_rad_s2" in opts:
        kwargs["accel"] = opts["accel_rad_s2"]
    else:
        kwargs["angle_deg"] = opts["angle_deg"]
    if "dt_s" in opts:
        kwargs["n_steps"] = max(1, int(round(opts["duration_s"] / opts["dt_s"])))
    result = simulate(model, duration_s=opts["duration_s"],
                      force_solver=force_solver(formulation, solver, DEFAULT_RTOL),
                      muscles=None if subset == "all" else subset, hill=keys["hill"],
                      orbital_load=opts["orbital_load"],
                      start=spec.orientation.orientation(keys["yaw_deg"], keys["pitch_deg"], keys["roll_deg"]),
                      **kwargs)
    s = result.summary
    row = schema.blank()
    row.update({k: v for k, v in s.items() if k in row and not isinstance(v, (dict, list))})
    for m in MUSCLES:
        row[f"force_{m}_N"] = float(s["final_forces_N"][m])
    row["step_statuses"] = ";".join(f"{k}:{v}" for k, v in sorted(s.get("statuses", {}).items()))
    row.update(keys, status="ok" if not s.get("fallback_solves") else "fallback")
    return [row], {}


_TASKS = {"solve": _solve_case, "search": _search_case, "simulate": _simulate_case}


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
    spec, schema = payload["spec"], payload["schema"]
    task = _TASKS[spec.task]
    rows, timings = [], []
    for case in cases:
        start = time.perf_counter()
        base = payload["models"][case.problem]
        try:
            _, magnitude = _target(spec, case, base)
            if spec.task == "simulate":
                magnitude = _simulate_magnitude(spec, base)
        except EomoptError:
            magnitude = math.nan
        keys = case_keys(spec, case, magnitude_Nm=magnitude)
        model = _model(payload, case.problem, case.sample)
        timing = {}
        if isinstance(model, ProblemError):
            case_rows = [_failed_row(schema, keys, INVALID_MODEL, model, payload)]
        else:
            try:
                case_rows, timing = task(payload, case, model, keys, schema)
            except Exception as exc:  # noqa: BLE001 - a failing case is a row, the sweep goes on
                log.warning("case %d (%s) failed: %s: %s", case.index, keys, type(exc).__name__, exc)
                case_rows = [_failed_row(schema, keys, ERROR, exc, payload)]
        sigma = 0.0 if spec.perturbation is None or case.sample == 0 else spec.perturbation.sigma_mm
        for r in case_rows:
            r["sigma_mm"] = sigma
            rows.append([case.index, schema.check_row(r, f"case {case.index}")])
        timing["case_time_s"] = time.perf_counter() - start
        timings.append([case.index, timing])
    return {"chunk": chunk, "fingerprint": payload["fingerprint"], "cases": [cases[0].index, cases[-1].index],
            "rows": rows, "timings": timings}


def _simulate_magnitude(spec, model) -> float:
    """I·α (N·m) of the simulate task's target."""
    opts = spec.options
    alpha = opts.get("accel_rad_s2")
    if alpha is None:
        alpha = 2.0 * math.radians(opts["angle_deg"]) / opts["duration_s"] ** 2
    return float(model.inertia * alpha)


def _failed_row(schema, keys, status, exc, payload) -> dict:
    row = schema.blank()
    row.update(keys)
    if "muscles" in schema.keys and "muscles" not in keys:
        row["muscles"] = ""
    row["status"] = status
    row["message"] = _clean(f"{type(exc).__name__}: {exc}", payload)
    return row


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


def run_sweep(spec, output, *, resume: bool = False, engine: str = "local", workers: int | None = None,
              scheduler: str | None = None, progress: bool | None = None,
              precision: int | None = None) -> SweepRun:
    """Run a sweep and write its table.

    Args:
        spec: a SweepSpec (see :func:`eomopt.analysis.sweep.spec.load_spec`).
        output: the CSV file to write.
        resume: re-use the checkpoints of an interrupted run of the same spec.
        engine: ``local`` or ``dask``.
        workers: worker processes (default: number of CPUs, at most one per chunk).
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
    ckpt = Checkpoints(output, fingerprint, len(chunk_list), spec.chunk_size)
    output.parent.mkdir(parents=True, exist_ok=True)
    with OutputLock(output):
        for stale in output.parent.glob(f".{output.name}.*.tmp"):
            stale.unlink(missing_ok=True)  # a write_csv killed before its rename
        done = ckpt.start(resume, spec.file, chunk_list)
        todo = [i for i in range(len(chunk_list)) if i not in done]
        payload = {"spec": spec, "fingerprint": fingerprint, "schema": schema,
                   "models": [load_problem(p) for p in spec.problems]}
        done_cases = sum(len(chunk_list[i]) for i in done)
        description = "in-process"
        log.info("sweep %s: %d cases in %d chunks, %d already done", spec.name, len(cases), len(chunk_list),
                 len(done))
        if todo:
            n_workers = min(workers or os.cpu_count() or 1, len(todo))
            eng = make_engine(engine, workers=n_workers, scheduler=scheduler)
            description = eng.describe()
            try:
                with Progress(len(cases), initial=done_cases, unit="cases", desc=spec.name,
                              enabled=progress) as bar:
                    for result in eng.map_unordered(run_chunk, payload, [(i, chunk_list[i]) for i in todo]):
                        ckpt.write(result)
                        bar.update(result["cases"][1] - result["cases"][0] + 1)
            finally:
                eng.close()
        rows, timings = ckpt.collect(chunk_list)
        frame = schema.frame(rows)
        write_csv(frame, output, columns=schema.columns, precision=precision)
        tpath = _write_timings(spec, schema, cases, timings, output, payload)
        ckpt.remove()
    statuses = frame["status"].value_counts().sort_index().to_dict()
    run = SweepRun(output, tpath, len(cases), len(frame), {str(k): int(v) for k, v in statuses.items()},
                   len(todo), len(done), time.perf_counter() - t0, description)
    log.info("sweep %s: wrote %d rows to %s in %.1f s (%s)", spec.name, run.n_rows, output, run.elapsed_s,
             description)
    return run


def _write_timings(spec, schema, cases, timings, output, payload) -> Path:
    rows = []
    for (index, timing), case in zip(timings, cases):
        if index != case.index:
            raise EomoptError("timing records are out of order")
        base = payload["models"][case.problem]
        try:
            magnitude = _simulate_magnitude(spec, base) if spec.task == "simulate" else _target(spec, case, base)[1]
        except EomoptError:
            magnitude = math.nan
        row = case_keys(spec, case, magnitude_Nm=magnitude)
        row.update({c: float(timing.get(c, math.nan)) for c in schema.timing if c not in row})
        rows.append(row)
    frame = pd.DataFrame(rows, columns=list(schema.timing))
    return write_csv(frame, timing_path(output))
