r"""The tasks of a sweep: each runs a *batch* of resolved cases (a chunk) and returns rows.

A :class:`Resolved` case is a :class:`~eomopt.analysis.sweep.cases.Case` with its key
values and its (perturbed) model, or the ProblemError that makes that model invalid. A
task turns a list of them into rows of the sweep's table, one list per case:

* :class:`SolveTask` groups the cases by anatomy, computes the geometry (G, path lengths,
  Hill bounds, pull directions) of all of a group's orientations in one vectorised call
  (:func:`eomopt.mechanics.paths.batch_geometry`), and solves every (formulation, solver)
  pair's cases in one call of the exact engine when the solver is ``exact``
  (:meth:`eomopt.solvers.engine.ForceSolver.solve_many`), or case by case with one ForceSolver per
  pair, built once per worker thread, for any other solver;
* :class:`SearchTask` does the same geometry and hands a group's targets to the
  vectorised, checked 63-subset search (:func:`eomopt.analysis.search.search_many`: the
  exact engine, its answers re-checked in numpy, and the LP path for a target it cannot
  settle); summary rows come straight from its arrays, subset rows from
  :func:`eomopt.analysis.search.batch_rows`. A chunk of summary rows without Hill bounds
  under the inertial load — a population of perturbed anatomies at one orientation, or the
  files' own anatomies over a gaze field — takes an array path from its cases alone
  (:meth:`SearchTask.chunk_columns`: no model, key dict or :class:`Resolved` per case; the
  same bits, tested), and any chunk it does not clear goes the model path;
* :class:`SimulateTask` simulates case by case (a trajectory is sequential), with the
  worker's prebuilt ForceSolver.

Whatever happens in a batch, each case gets its rows: a batch that raises is re-run case
by case, and a case that raises is a row with status ``error`` (``invalid_model`` for an
invalid perturbed anatomy). A case's rows equal those of the per-case path
(:meth:`Task.run_one`) to rounding; which of the two paths ran (a batch that raises runs
its chunk case by case) can change the last bits. Chunks are fixed by the spec and every
path is deterministic, so resumed runs stay byte-identical.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from eomopt.analysis.sweep.cases import Case
from eomopt.errors import EomoptError, ProblemError
from eomopt.model.muscles import MUSCLES, N_MUSCLES, parse_muscles, subset_label, subset_mask
from eomopt.model.source import file_source
from eomopt.solvers.result import DEFAULT_RTOL
from eomopt.tables import FORCE_COLUMNS

log = logging.getLogger(__name__)

#: Status of a case whose perturbed anatomy is invalid (e.g. a pulley inside the globe).
INVALID_MODEL = "invalid_model"
#: Status of a case whose task raised.
ERROR = "error"


# --- per-thread state -----------------------------------------------------------------------
_LOCAL = threading.local()


def _state() -> dict:
    """Per-thread caches: built solvers, recently used (perturbed) models, file sources."""
    st = getattr(_LOCAL, "state", None)
    if st is None:
        st = _LOCAL.state = {"solvers": {}, "batch": {}, "models": OrderedDict(), "sources": {}}
    return st


@contextlib.contextmanager
def phase(name: str):
    """Add the wall time of the block to phase ``name`` of the chunk this thread runs (see :func:`phases`)."""
    start = time.perf_counter()
    try:
        yield
    finally:
        add_phase(name, time.perf_counter() - start)


def add_phase(name: str, seconds: float) -> None:
    """Add ``seconds`` to phase ``name`` of the chunk this thread runs (nothing outside :func:`phases`)."""
    got = _state().get("phases")
    if got is not None:
        got[name] = got.get(name, 0.0) + seconds


@contextlib.contextmanager
def phases():
    """Collect the phase timings (s) of the chunk run inside the block into the dict it yields."""
    st = _state()
    outer = st.get("phases")
    st["phases"] = collected = {}
    try:
        yield collected
    finally:
        st["phases"] = outer


def force_solver(formulation: str, solver: str, rtol: float):
    """The ForceSolver of this thread for (formulation, solver, rtol), built on first use."""
    from eomopt.solvers.engine import ForceSolver

    cache = _state()["solvers"]
    key = (formulation, solver, float(rtol))
    if key not in cache:
        cache[key] = ForceSolver(formulation, solver, rtol=rtol)
    return cache[key]


def batch_solver(formulation: str, rtol: float):
    """The exact engine's ForceSolver of this thread for (formulation, rtol), built on first use (its ``solve_many``
    solves a chunk's cases in one kernel call); QPs and LPs fall back to Clarabel, the enumerated subsets to none."""
    from eomopt.formulations import get_formulation
    from eomopt.solvers.engine import ForceSolver

    cache = _state()["batch"]
    key = (formulation, float(rtol))
    if key not in cache:
        form = get_formulation(formulation)
        cache[key] = ForceSolver(form, "exact", rtol=rtol, fallback="clarabel" if form.kind in ("qp", "lp") else None)
    return cache[key]


def model_of(payload, problem: int, sample: int):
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


def models_of(payload, cases) -> dict:
    """The (perturbed) model of every anatomy of a chunk, by (problem, sample): :func:`model_of`'s
    models, with a problem's perturbed samples built and checked in one array pass
    (:meth:`eomopt.analysis.sweep.spec.Perturbation.apply_many`)."""
    spec = payload["spec"]
    wanted: dict = {}
    for case in cases:
        wanted.setdefault(case.problem, {})[case.sample] = None
    out = {}
    for problem, samples in wanted.items():
        if spec.perturbation is None or len(samples) < 2:
            out.update({(problem, s): model_of(payload, problem, s) for s in samples})
            continue
        models = spec.perturbation.apply_many(payload["models"][problem], list(samples))
        out.update({(problem, s): m for s, m in zip(samples, models)})
    return out


def source_row(payload, problem: int) -> dict:
    """``problem_path`` and ``problem_sha256`` of a problem file (hashed once per thread)."""
    cache = _state()["sources"]
    path = payload["spec"].problems[problem]
    if path not in cache:
        cache[path] = file_source(path).row()
    return cache[path]


def clean(message: str, payload) -> str:
    """One line, at most 300 characters, with problem paths shortened to file names."""
    for path in payload["spec"].problems:
        message = message.replace(str(path), path.name)
    return message.splitlines()[0][:300] if message else ""


def target_of(spec, case, model) -> tuple[dict, float]:
    """force_problem target arguments of a case and the torque magnitude used (N·m)."""
    from eomopt.mechanics.motions import default_magnitude

    magnitude = spec.magnitudes_Nm[case.magnitude]
    if spec.motions is not None:
        used = default_magnitude(model) if magnitude is None else magnitude
        return {"motion": spec.motions[case.target], "magnitude": magnitude}, float(used)
    vec = np.array(spec.torques[case.target], dtype=float)
    used = float(np.linalg.norm(vec)) if magnitude is None else magnitude
    return {"torque": vec, "magnitude": magnitude}, float(used)


def magnitude_of(spec, model, case) -> float:
    """The ``magnitude_Nm`` key of a case (N·m): the torque magnitude used, NaN when its target cannot be built."""
    try:
        return simulate_magnitude(spec, model) if spec.task == "simulate" else target_of(spec, case, model)[1]
    except EomoptError:
        return math.nan


def key_columns(payload, cases, names) -> dict:
    """The key columns ``names`` of ``cases`` as :func:`~eomopt.analysis.sweep.cases.case_keys` gives them, but
    as arrays and :class:`~eomopt.analysis.sweep.columns.Text` straight from the cases' axis positions."""
    from eomopt.analysis.sweep.columns import Text

    spec = payload["spec"]
    pos = case_positions(cases)
    f = {name: pos[:, k] for k, name in enumerate(Case._fields)}
    out = {}
    for name in names:
        if name == "problem":
            out[name] = Text(f["problem"], spec.problem_names)
        elif name == "sample":
            out[name] = f["sample"].copy()
        elif name == "motion":
            out[name] = Text(f["target"], spec.target_labels())
        elif name == "magnitude_Nm":
            combos, inverse = np.unique(pos[:, [1, 3, 4]], axis=0, return_inverse=True)
            values = [magnitude_of(spec, payload["models"][int(p)], _AxisCase(int(p), int(t), int(m)))
                      for p, t, m in combos]
            out[name] = np.array(values, dtype=np.float64)[np.asarray(inverse).reshape(-1)]
        elif name == "load":
            out[name] = Text(f["load"], spec.loads)
        elif name in ("yaw_deg", "pitch_deg", "roll_deg"):
            angles = np.array(spec.orientation.angles(), dtype=np.float64).reshape(-1, 3)
            out[name] = angles[f["orientation"], ("yaw_deg", "pitch_deg", "roll_deg").index(name)]
        elif name == "hill":
            out[name] = np.array([bool(h) for h in spec.hill], dtype=bool)[f["hill"]]
        elif name == "muscles":
            out[name] = Text(f["muscles"], spec.muscles)
        elif name in ("formulation", "solver"):
            out[name] = Text(f["pair"], [pair[0 if name == "formulation" else 1] for pair in spec.pairs])
        else:
            raise EomoptError(f"sweep: no key column {name!r}")
    return out


def case_positions(cases) -> np.ndarray:
    """The Case fields of ``cases`` as an int64 array, one row per case (np.array of the tuples is 20x slower)."""
    width = len(Case._fields)
    return np.fromiter(itertools.chain.from_iterable(cases), dtype=np.int64,
                       count=len(cases) * width).reshape(len(cases), width)


class _AxisCase(NamedTuple):
    """The axes target_of reads of a case."""

    problem: int
    target: int
    magnitude: int


def load_torque_of(model, load: str, orientation) -> np.ndarray:
    """The orbit's part of a case's target torque (N·m): its elastic torque at the orientation for the
    ``orbital`` load (the eye at rest), 0 for ``inertial`` (:mod:`eomopt.mechanics.orbit`)."""
    from eomopt.mechanics.orbit import OrbitalTissue, load_torque

    return load_torque(load, OrbitalTissue.of(model), orientation.rotvec)


def _target_torque(model, target: dict) -> np.ndarray:
    """The torque (N·m) force_problem builds from these target arguments."""
    from eomopt.formulations.problem import target_torque

    return target_torque(model, **target)


def failed_row(schema, keys, status, exc, payload) -> dict:
    """A row with the case's keys, a status and the exception as its message."""
    row = schema.blank()
    row.update(keys)
    if "muscles" in schema.keys and "muscles" not in keys:
        row["muscles"] = ""
    row["status"] = status
    row["message"] = clean(f"{type(exc).__name__}: {exc}", payload)
    return row


class Resolved(NamedTuple):
    """A case with its key values and its model (or the ProblemError that makes it invalid).

    A named tuple (a population chunk makes thousands: a frozen dataclass cost more to build than the
    case's share of the search).
    """

    case: object
    keys: dict
    model: object

    @property
    def valid(self) -> bool:
        """The model is a model (not a ProblemError)."""
        return not isinstance(self.model, ProblemError)


#: What a task returns for one case: its rows and its timings (s).
Outcome = tuple[list, dict]


def _split_invalid(payload, items: list[Resolved]) -> tuple[dict[int, Outcome], list[Resolved]]:
    """({case index: the failed row of an invalid perturbed model}, the valid items, in order)."""
    out: dict[int, Outcome] = {}
    valid = []
    for it in items:
        if it.valid:
            valid.append(it)
        else:
            out[it.case.index] = ([failed_row(payload["schema"], it.keys, INVALID_MODEL, it.model, payload)], {})
    return out, valid


class Task:
    """Base class: run a batch, falling back to one case at a time when the batch raises."""

    def run(self, payload, items: list[Resolved]) -> dict[int, Outcome]:
        """Rows and timings of every case, by case index (never raises for a failing case)."""
        out, valid = _split_invalid(payload, items)
        if valid:
            try:
                out.update(self.run_batch(payload, valid))
            except Exception as exc:  # noqa: BLE001 - a failing batch is re-run case by case
                log.info("batch of %d cases failed (%s: %s); running them one by one", len(valid),
                         type(exc).__name__, exc)
                for it in valid:
                    out[it.case.index] = self.run_safely(payload, it)
        return out

    def run_columns(self, payload, items: list[Resolved]):
        """The rows of every case as :class:`~eomopt.analysis.sweep.columns.Columns` of the sweep's
        table (``sigma_mm`` filled in), in case order, and the timings by case index."""
        return columns_of(payload, items, self.run(payload, items))

    def chunk_columns(self, payload, cases: list):
        """:meth:`run_columns` of a whole chunk from its cases alone, when the task has an array path for it
        (see :meth:`SearchTask.chunk_columns`); None: resolve the cases and call :meth:`run_columns`."""
        return None

    def run_safely(self, payload, it: Resolved) -> Outcome:
        """One case; an exception becomes an ``error`` row."""
        try:
            return self.run_one(payload, it)
        except Exception as exc:  # noqa: BLE001 - a failing case is a row, the sweep goes on
            log.warning("case %d (%s) failed: %s: %s", it.case.index, it.keys, type(exc).__name__, exc)
            return [failed_row(payload["schema"], it.keys, ERROR, exc, payload)], {}

    def run_batch(self, payload, items: list[Resolved]) -> dict[int, Outcome]:
        """Every case of the batch (default: one by one)."""
        return {it.case.index: self.run_safely(payload, it) for it in items}

    def run_one(self, payload, it: Resolved) -> Outcome:  # pragma: no cover - abstract
        raise NotImplementedError

    def geometries(self, payload, items: list[Resolved], out: dict):
        """(group, model, geometry) per anatomy of the batch; a group whose batched geometry fails
        (a degenerate path somewhere) is run case by case into ``out`` instead."""
        groups = list(_groups(items).values())
        batched = _batched_geometry(payload["spec"], groups) if len(groups) > 1 else [None] * len(groups)
        for group, geo in zip(groups, batched):
            model = group[0].model
            if geo is None:
                try:
                    geo = _geometry(payload["spec"], model, group)
                except EomoptError:
                    out.update({it.case.index: self.run_safely(payload, it) for it in group})
                    continue
            yield group, model, geo


def sigma_of(spec, sample: int) -> float:
    """The ``sigma_mm`` of a case: the perturbation's σ, 0 for the nominal anatomy (sample 0) or none."""
    return 0.0 if spec.perturbation is None or sample == 0 else float(spec.perturbation.sigma_mm)


def sigmas_of(spec, samples) -> np.ndarray:
    """:func:`sigma_of` of every sample."""
    samples = np.asarray(samples, dtype=np.int64)
    if spec.perturbation is None:
        return np.zeros(len(samples))
    return np.where(samples == 0, 0.0, float(spec.perturbation.sigma_mm))


def columns_of(payload, items: list[Resolved], outcomes: dict):
    """:meth:`Task.run_columns` of row outcomes: the rows of ``items`` found in ``outcomes``, checked
    against the table column by column, and their timings."""
    from eomopt.analysis.sweep.columns import Columns

    spec, table = payload["spec"], payload["schema"].table
    cases, rows, timings = [], [], {}
    for it in items:
        got = outcomes.get(it.case.index)
        if got is None:
            continue
        case_rows, timing = got
        sigma = sigma_of(spec, it.case.sample)
        for r in case_rows:
            r["sigma_mm"] = sigma
            rows.append(r)
            cases.append(it.case.index)
        timings[it.case.index] = timing
    return Columns.from_rows(table, cases, rows, "sweep"), timings


# --- geometry of a group of cases -------------------------------------------------------------
def _groups(items: list[Resolved]) -> dict:
    """Cases by anatomy (problem, sample), in order."""
    groups: dict = {}
    for it in items:
        groups.setdefault((it.case.problem, it.case.sample), []).append(it)
    return groups


@dataclass(frozen=True)
class _Geometry:
    """Batched geometry of a group's orientations: index of each orientation, and the arrays."""

    index: dict
    rotations: object
    angles: np.ndarray
    G: np.ndarray
    lengths: np.ndarray
    tangent_points: np.ndarray
    hill_lower: np.ndarray | None
    hill_upper: np.ndarray | None

    def orientation(self, j: int):
        """The Orientation of orientation j, with the Fick angles as given (the sweep's key values)."""
        from eomopt.mechanics.orientation import Orientation

        return Orientation(self.rotations[j], tuple(float(a) for a in self.angles[j]))


def _geometry(spec, model, group: list[Resolved]) -> _Geometry:
    """G, path lengths, tangent points and Hill bounds at every orientation of a group, in one call.

    Raises:
        ProblemError: a degenerate path at one of the orientations (the caller then goes case by case).
    """
    from eomopt.mechanics.hill import hill_bounds
    from eomopt.mechanics.orientation import fick_rotations, listing_rotations
    from eomopt.mechanics.paths import batch_geometry

    index, angles = _orientations(group)
    # All orientations as one stacked Rotation (one Orientation object per gaze cost more than the search).
    rotations = listing_rotations(angles[:, 0], angles[:, 1]) if spec.orientation.mode == "listing" \
        else fick_rotations(angles)
    geo = batch_geometry(model, rotations)
    if any(it.keys["hill"] for it in group):
        bounds = hill_bounds(model, lengths=geo.lengths)
        lower, upper = np.atleast_2d(bounds.lower), np.atleast_2d(bounds.upper)
    else:  # the Hill curves need the optimal lengths, i.e. the geometry at primary position: skip them
        lower = upper = None
    return _Geometry(index, rotations, angles, geo.G, geo.lengths, geo.tangent_points, lower, upper)


def _orientations(group: list[Resolved]) -> tuple[dict, np.ndarray]:
    """Index of each distinct orientation of a group (in order of first use) and their Fick angles."""
    index: dict = {}
    angles = []
    for it in group:
        o = it.case.orientation
        if o not in index:
            index[o] = len(angles)
            angles.append((it.keys["yaw_deg"], it.keys["pitch_deg"], it.keys["roll_deg"]))
    return index, np.array(angles)


def _batched_geometry(spec, groups: list[list[Resolved]]) -> list:
    """:func:`_geometry` of every group in one vectorised call (anatomies × orientations × muscles).

    Applies when no case needs Hill bounds and every group visits the same orientations (a
    population of anatomies); the arrays are those :func:`_geometry` computes, bit for bit
    (the same element-wise kernel). A group it does not settle (other orientations, a
    degenerate path somewhere) is ``None``: the caller computes it alone, as before.
    """
    from eomopt.mechanics.orientation import fick_rotations, listing_rotations
    from eomopt.mechanics.paths import wrap_paths

    out = [None] * len(groups)
    if any(it.keys["hill"] for g in groups for it in g):
        return out
    index, angles = _orientations(groups[0])
    same = [k for k, g in enumerate(groups) if _orientations(g)[0] == index]
    if len(same) < 2:
        return out
    rotations = listing_rotations(angles[:, 0], angles[:, 1]) if spec.orientation.mode == "listing" \
        else fick_rotations(angles)
    models = [groups[k][0].model for k in same]
    rot = rotations.as_matrix()  # (N, 3, 3)
    # per anatomy exactly the arrays of eomopt.mechanics.paths._geometry_arrays (one einsum over the
    # anatomies: the same sums of three products, tested bit for bit)
    insertions = np.einsum("nij,amj->anmi", rot, np.stack([m.wrap_insertions for m in models]))
    centres = np.einsum("nij,amj->anmi", rot, np.stack([m.wrap_centres for m in models]))
    paths = wrap_paths(np.stack([m.points("pulley") for m in models])[:, None], insertions,
                       np.stack([m.wrap_radii for m in models])[:, None], centres,
                       np.stack([m.fixed_lengths for m in models])[:, None])
    # G = arms × each anatomy's column scale, in one element-wise product (the same bits as one per anatomy)
    G = np.swapaxes(paths.arms, 2, 3) * np.stack([m.column_scale for m in models])[:, None, None, :]  # (A, N, 3, 6)
    bad = paths.degenerate.any(axis=(1, 2))
    for a, k in enumerate(same):
        if bad[a]:
            continue
        out[k] = _Geometry(index, rotations, angles, G[a], paths.lengths[a], paths.tangent_points[a], None, None)
    return out


# --- solve ------------------------------------------------------------------------------------
class SolveTask(Task):
    """The ``solve`` task (module docstring)."""

    def run_one(self, payload, it: Resolved) -> Outcome:
        from eomopt.analysis.cases import solution_extras
        from eomopt.formulations.problem import force_problem

        spec = payload["spec"]
        case, keys, model = it.case, it.keys, it.model
        formulation, solver = spec.pairs[case.pair]
        target, _ = target_of(spec, case, payload["models"][case.problem])
        subset = spec.muscles[case.muscles]
        fp = force_problem(model, orientation=spec.orientation.orientation(
            keys["yaw_deg"], keys["pitch_deg"], keys["roll_deg"]),
            hill=keys["hill"], muscles=None if subset == "all" else subset, load=keys["load"], **target)
        sol = self._solve_one(spec, formulation, solver, fp)
        return [self._row(payload, it, fp, sol, solution_extras(model, fp, sol, warn=False))], _times(sol)

    @staticmethod
    def _solve_one(spec, formulation, solver, fp):
        if solver == "exact":
            return batch_solver(formulation, spec.options["rtol"]).solve(fp)
        return force_solver(formulation, solver, spec.options["rtol"]).solve(fp)

    def run_batch(self, payload, items: list[Resolved]) -> dict[int, Outcome]:
        from eomopt.formulations.problem import ForceProblem
        from eomopt.mechanics.loading import InternalLoading, pull_directions, tensions

        spec = payload["spec"]
        out: dict[int, Outcome] = {}
        for group, model, geo in self.geometries(payload, items, out):
            f0 = model.f0 / model.tension_scale
            orientations = [geo.orientation(j) for j in range(len(geo.angles))]
            problems, by_pair = {}, {}
            for it in group:
                case = it.case
                j = geo.index[case.orientation]
                target, _ = target_of(spec, case, payload["models"][case.problem])
                subset = spec.muscles[case.muscles]
                active = np.ones(N_MUSCLES, dtype=bool) if subset == "all" else subset_mask(parse_muscles(subset))
                hill = it.keys["hill"]
                try:
                    lt = load_torque_of(model, it.keys["load"], orientations[j])
                    problems[case.index] = (ForceProblem(
                        G=geo.G[j], torque=_target_torque(model, target) + lt,
                        lower=geo.hill_lower[j] if hill else np.zeros(N_MUSCLES),
                        upper=geo.hill_upper[j] if hill else np.full(N_MUSCLES, np.inf),
                        active=active, f0=f0, motion=target.get("motion"), orientation=orientations[j],
                        load=it.keys["load"], load_torque=lt), j)
                except EomoptError:
                    out[case.index] = self.run_safely(payload, it)
                    continue
                by_pair.setdefault(case.pair, []).append(it)
            for pair, members in by_pair.items():
                formulation, solver = spec.pairs[pair]
                fps = [problems[it.case.index][0] for it in members]
                if solver == "exact":
                    try:
                        sols = batch_solver(formulation, spec.options["rtol"]).solve_many(fps)
                    except EomoptError:  # e.g. a formulation that cannot apply: each case says why
                        out.update({it.case.index: self.run_safely(payload, it) for it in members})
                        continue
                else:
                    sols = []
                    for it, fp in zip(members, fps):
                        try:
                            sols.append(force_solver(formulation, solver, spec.options["rtol"]).solve(fp))
                        except EomoptError:
                            sols.append(None)
                for it, fp, sol in zip(members, fps, sols):
                    if sol is None:
                        out[it.case.index] = self.run_safely(payload, it)
                        continue
                    j = problems[it.case.index][1]
                    # eomopt.mechanics.loading.internal_loading, on the batched geometry
                    loading = InternalLoading(tensions(model, sol.forces), pull_directions(model, geo.tangent_points[j]),
                                              geo.G[j] * sol.forces[None, :], model.f0)
                    out[it.case.index] = [self._row(payload, it, fp, sol, loading.row())], _times(sol)
        return out

    @staticmethod
    def _row(payload, it: Resolved, fp, sol, extras: dict) -> dict:
        row = payload["schema"].blank()
        row.update({k: v for k, v in sol.row().items() if k in row})
        row.update({k: v for k, v in extras.items() if k in row})
        from eomopt.analysis.cases import load_row  # the load and activation columns (issue 16)

        row.update({k: v for k, v in load_row(fp, sol).items() if k in row})
        row.update(source_row(payload, it.case.problem))  # the sample column says if it was perturbed
        row.update(it.keys)
        row["message"] = clean(row["message"], payload)
        return row


def _times(sol) -> dict:
    return {"build_time_s": sol.build_time_s, "solve_time_s": sol.solve_time_s}


# --- search -----------------------------------------------------------------------------------
#: The 63 subsets in the search's canonical order (by size, then lexicographic), their sizes and labels.
_SUBSETS = [c for k in range(1, N_MUSCLES + 1) for c in itertools.combinations(range(N_MUSCLES), k)]
_SIZES = np.array([len(s) for s in _SUBSETS])
_LABELS = [subset_label(s) for s in _SUBSETS]


def search_summary(rows: list[dict]) -> dict:
    """One summary of the subset rows of a search case (:data:`eomopt.tables.SEARCH_SUMMARY`).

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


def add_tensions(row: dict, model) -> dict:
    """Fill a summary row's ``tension_{m}_N`` from its ``force_{m}_N``: t = tension_scale ∘ F (N), as in SOLVE."""
    for m, scale in zip(MUSCLES, model.tension_scale):
        f = row.get(f"force_{m}_N")
        if f is not None and np.isfinite(f):
            row[f"tension_{m}_N"] = float(f) * float(scale)
    return row


class SearchTask(Task):
    """The ``search`` task (module docstring)."""

    def run_one(self, payload, it: Resolved) -> Outcome:
        from eomopt.analysis import search

        spec, schema = payload["spec"], payload["schema"]
        case, keys = it.case, it.keys
        target, _ = target_of(spec, case, payload["models"][case.problem])
        orientation = spec.orientation.orientation(keys["yaw_deg"], keys["pitch_deg"], keys["roll_deg"])
        result = search.search_subsets(it.model, orientation=orientation, hill=keys["hill"],
                                       max_size=spec.options["max_size"], rtol=spec.options["rtol"],
                                       load=keys["load"], **target)
        if spec.options["rows"] == "summary":
            row = schema.blank()
            row.update(search_summary(result.rows()))
            add_tensions(row, it.model)
            row.update(keys)
            return [row], {}
        source = source_row(payload, case.problem)
        rows = []
        for r in result.rows():
            row = schema.blank()
            row.update({k: v for k, v in r.items() if k in row})
            row.update(keys, muscles=r["muscles"], **source)
            rows.append(row)
        return rows, {}

    def run_columns(self, payload, items: list[Resolved]):
        """Summary rows straight from the search's arrays into columns (no dict per row); subset rows
        as :class:`Task` does."""
        from eomopt.analysis.sweep.columns import Columns

        if payload["spec"].options["rows"] != "summary":
            return super().run_columns(payload, items)
        schema = payload["schema"]
        out, valid = _split_invalid(payload, items)
        blocks, timings = [], {}
        if valid:
            try:
                for todo, batch, timing in self._searches(payload, valid, out):
                    with phase("rows"):
                        block = summary_columns(payload, todo, batch)
                    blocks.append(block)
                    timings.update(dict.fromkeys(block.cases.tolist(), timing))
            except Exception as exc:  # noqa: BLE001 - a failing batch is re-run case by case
                log.info("batch of %d cases failed (%s: %s); running them one by one", len(valid),
                         type(exc).__name__, exc)
                blocks, timings = [], {}
                out.update({it.case.index: self.run_safely(payload, it) for it in valid})
        rest, rest_timings = columns_of(payload, items, out)
        timings.update(rest_timings)
        return Columns.concat(schema.table, [rest, *blocks]), timings

    def chunk_columns(self, payload, cases: list):
        """A population chunk's summary rows straight from arrays, or None when the chunk does not fit.

        Fits: summary rows of perturbed anatomies at one orientation, no Hill bounds, the inertial load,
        two or more anatomies. The perturbed points of every anatomy of the chunk, their checks and their
        geometry are whole-array passes (:func:`eomopt.model.eye.moved_arrays`, the einsum and path
        kernel of :func:`_batched_geometry`), with no model, case-key dict or Resolved per case; the
        targets are computed once per (problem, motion, magnitude) and the search is one call over the
        chunk. Every array is the one the per-model path builds (the same operations), so the rows are
        the same bits (tested). A chunk with an anatomy the array checks do not clear, or a degenerate
        path, returns None: the caller runs it through the models, as before.
        """
        from eomopt.analysis.sweep.spec import POINTS
        from eomopt.mechanics.orientation import fick_rotations, listing_rotations
        from eomopt.mechanics.paths import wrap_paths
        from eomopt.model.eye import moved_arrays

        spec = payload["spec"]
        pert = spec.perturbation
        if spec.options["rows"] != "summary" or any(spec.hill) or set(spec.loads) != {"inertial"}:
            return None
        if pert is None:
            return self._field_columns(payload, cases)
        if len(spec.orientation.angles()) != 1:
            return None
        start = time.perf_counter()
        pos = case_positions(cases)
        anatomies, first, inverse = np.unique(pos[:, 1:3], axis=0, return_index=True, return_inverse=True)
        inverse = np.asarray(inverse).reshape(-1)
        if len(anatomies) < 2:
            return None
        order = np.argsort(first, kind="stable")  # anatomies in case order
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        anatomy_of_case = rank[inverse]
        anatomies = anatomies[order]
        keys = tuple(p for p in POINTS if p in pert.points)
        parts = []  # per problem: (anatomy numbers, pulley, wrap radii, insertions, centres, fixed lengths)
        invalid = {}  # anatomy number -> ProblemError
        for problem in np.unique(anatomies[:, 0]).tolist():
            model = payload["models"][problem]
            where = np.flatnonzero(anatomies[:, 0] == problem)
            samples = anatomies[where, 1].tolist()
            moving = [k for k, smp in enumerate(samples) if smp != 0]
            pulley = np.broadcast_to(model.points("pulley"), (len(samples), N_MUSCLES, 3)).copy()
            radii = np.broadcast_to(model.wrap_radii, (len(samples), N_MUSCLES)).copy()
            ins = np.broadcast_to(model.wrap_insertions, (len(samples), N_MUSCLES, 3)).copy()
            fixed = np.broadcast_to(model.fixed_lengths, (len(samples), N_MUSCLES)).copy()
            if moving:
                base = np.stack([model.points(p) for p in keys], axis=1)  # (6, k, 3)
                noise = np.stack([pert._noise(model, samples[k]) for k in moving])[
                    :, :, [POINTS.index(p) for p in keys]]
                mask = np.array([m.name in pert.muscles for m in model.muscles])
                pts = np.where(mask[None, :, None, None], base[None] + noise, base[None])
                arrays = moved_arrays(model, pts, keys)
                if arrays is None:
                    return None
                for j, k in enumerate(moving):
                    if not arrays["ok"][j]:
                        try:
                            pert.apply(model, samples[k])
                        except ProblemError as exc:
                            invalid[int(where[k])] = exc
                            continue
                        return None  # valid, but too close to a check for the array pass: the model path
                mv = np.array(moving)
                pulley[mv] = arrays["pulley"]
                radii[mv] = arrays["wrap_radii"]
                ins[mv] = arrays["wrap_insertions"]
                fixed[mv] = arrays["fixed_lengths"]
            parts.append((where, pulley, radii, ins, np.broadcast_to(model.wrap_centres, ins.shape), fixed))
        add_phase("anatomies", time.perf_counter() - start)
        start = time.perf_counter()
        n_anat = len(anatomies)
        take = np.concatenate([w for w, *_ in parts])
        back = np.empty(n_anat, dtype=np.int64)
        back[take] = np.arange(n_anat)

        def stacked(k):
            return np.concatenate([part[k] for part in parts])[back]

        valid_anat = np.ones(n_anat, dtype=bool)
        valid_anat[list(invalid)] = False
        angles = np.array(spec.orientation.angles(), dtype=float).reshape(-1, 3)
        rotations = listing_rotations(angles[:, 0], angles[:, 1]) if spec.orientation.mode == "listing" \
            else fick_rotations(angles)
        rot = rotations.as_matrix()
        # _batched_geometry's operations on the anatomies' arrays (the same bits as through their models)
        sel = np.flatnonzero(valid_anat)
        insertions = np.einsum("nij,amj->anmi", rot, stacked(3)[sel])
        centres = np.einsum("nij,amj->anmi", rot, stacked(4)[sel])
        paths = wrap_paths(stacked(1)[sel][:, None], insertions, stacked(2)[sel][:, None], centres,
                           stacked(5)[sel][:, None])
        if paths.degenerate.any():
            return None
        scales = np.stack([payload["models"][int(p)].column_scale for p in anatomies[sel, 0]])
        G_anat = np.swapaxes(paths.arms, 2, 3) * scales[:, None, None, :]  # (A, 1, 3, 6)
        slot = np.full(n_anat, -1, dtype=np.int64)
        slot[sel] = np.arange(len(sel))
        case_slot = slot[anatomy_of_case]
        good = np.flatnonzero(case_slot >= 0)
        bad = np.flatnonzero(case_slot < 0).tolist()
        return self._search_block(payload, cases, good, G_anat[case_slot[good], 0], bad,
                                  [invalid[int(anatomy_of_case[k])] for k in bad], start)

    def _field_columns(self, payload, cases: list):
        """:meth:`chunk_columns` of a chunk of the files' own anatomies (no perturbation): per problem the
        geometry of the chunk's orientations in one call (:func:`_geometry`'s, the same bits), no key dict
        or Resolved per case. None when a path is degenerate somewhere (the model path says where)."""
        from eomopt.mechanics.orientation import fick_rotations, listing_rotations
        from eomopt.mechanics.paths import batch_geometry

        spec = payload["spec"]
        start = time.perf_counter()
        problems = np.fromiter((c.problem for c in cases), dtype=np.int64, count=len(cases))
        orients = np.fromiter((c.orientation for c in cases), dtype=np.int64, count=len(cases))
        all_angles = spec.orientation.angles()
        G = np.empty((len(cases), 3, N_MUSCLES))
        for problem in dict.fromkeys(problems.tolist()):
            rows = np.flatnonzero(problems == problem)
            used, first, inverse = np.unique(orients[rows], return_index=True, return_inverse=True)
            order = np.argsort(first, kind="stable")  # the orientations in order of first use, as _orientations
            rank = np.empty(len(order), dtype=np.int64)
            rank[order] = np.arange(len(order))
            angles = np.array([tuple(float(a) for a in all_angles[int(o)]) for o in used[order]], dtype=float)
            rotations = listing_rotations(angles[:, 0], angles[:, 1]) if spec.orientation.mode == "listing" \
                else fick_rotations(angles)
            try:
                geo = batch_geometry(payload["models"][problem], rotations)
            except EomoptError:
                return None
            G[rows] = geo.G[rank[np.asarray(inverse).reshape(-1)]]
        return self._search_block(payload, cases, np.arange(len(cases)), G, [], [], start)

    def _search_block(self, payload, cases, good, G, bad, errors, start):
        """The summary Columns and timings of a chunk: the searched rows ``good`` (their G, (n, 3, 6)) and
        the ``invalid_model`` rows ``bad`` (with their ProblemErrors); ``start``: when the geometry began."""
        from eomopt.analysis.search import search_many
        from eomopt.analysis.sweep.cases import case_keys
        from eomopt.analysis.sweep.columns import Columns

        spec = payload["spec"]
        good_cases = [cases[k] for k in np.asarray(good).tolist()]
        # the targets: once per (problem, motion, magnitude); the model enters through its inertia only
        torques: dict = {}
        T = np.array([_cached_target(torques, spec, payload, c, payload["models"][c.problem]) for c in good_cases])
        T = T.reshape(len(good_cases), 3) + np.zeros((len(good_cases), 3))
        per_problem = {p: (float(m.inertia), np.asarray(m.tension_scale, dtype=float))
                       for p, m in enumerate(payload["models"])}
        inertia = np.array([per_problem[c.problem][0] for c in good_cases])
        add_phase("geometry and targets", time.perf_counter() - start)
        blocks, timings = [], {}
        if good_cases:
            start = time.perf_counter()
            batch = search_many(G, T, lower=None, upper=None, rtol=spec.options["rtol"], inertia=inertia,
                                max_size=spec.options["max_size"])
            took = time.perf_counter() - start
            kernel = min(float(getattr(batch, "elapsed_s", 0.0) or 0.0), took)
            add_phase("search: compiled search_batch", kernel)
            add_phase("search: re-check and LP path", took - kernel)
            start = time.perf_counter()
            scale = np.stack([per_problem[c.problem][1] for c in good_cases]).reshape(len(good_cases), N_MUSCLES)
            blocks.append(_summary_block(payload, good_cases, scale, batch))
            timing = {"solve_time_s": took / len(good_cases)}
            timings = {c.index: timing for c in good_cases}
            add_phase("rows", time.perf_counter() - start)
        if bad:
            rows = []
            for k, exc in zip(bad, errors):
                c = cases[k]
                keys = case_keys(spec, c, magnitude_Nm=magnitude_of(spec, payload["models"][c.problem], c))
                row = failed_row(payload["schema"], keys, INVALID_MODEL, exc, payload)
                row["sigma_mm"] = sigma_of(spec, c.sample)
                rows.append(row)
                timings[c.index] = {}
            blocks.append(Columns.from_rows(payload["schema"].table, [cases[k].index for k in bad], rows, "sweep"))
        return Columns.concat(payload["schema"].table, blocks), timings

    def _searches(self, payload, items: list[Resolved], out: dict):
        """(todo, batch, timing) per bound kind: the checked search of the targets of every anatomy of
        the batch in one call; cases whose geometry fails go case by case into ``out``."""
        from eomopt.analysis.search import search_many

        spec = payload["spec"]
        max_size = spec.options["max_size"]
        # the targets of every anatomy of the batch, then one checked search per bound kind over all
        # of them (a search call per perturbed anatomy cost more than its six targets' search)
        parts = {False: [], True: []}
        torques: dict = {}
        started = time.perf_counter()
        for group, model, geo in self.geometries(payload, items, out):
            by_hill: dict = {}
            for it in group:
                by_hill.setdefault(bool(it.keys["hill"]), []).append(it)
            for hill, members in sorted(by_hill.items()):
                index = geo.index
                js = [index[it.case.orientation] for it in members]
                # the inertial load adds nothing: no Orientation per case for it (they cost more than the search)
                loads = np.zeros((len(members), 3))
                for m, (it, j) in enumerate(zip(members, js)):
                    if it.keys["load"] != "inertial":
                        loads[m] = load_torque_of(model, it.keys["load"], geo.orientation(j))
                # the target depends on the model through its inertia only (target_torque): once per value
                T = np.array([_cached_target(torques, spec, payload, it.case, model) for it in members]) + loads
                parts[hill].append((group, model, geo, members, js, T, loads))
        add_phase("geometry and targets", time.perf_counter() - started)
        for hill, todo in parts.items():
            if not todo:
                continue
            G = np.concatenate([geo.G[js] for _, _, geo, _, js, _, _ in todo])
            T = np.concatenate([t for *_, t, _ in todo])
            lower = np.concatenate([geo.hill_lower[js] for _, _, geo, _, js, _, _ in todo]) if hill else None
            upper = np.concatenate([geo.hill_upper[js] for _, _, geo, _, js, _, _ in todo]) if hill else None
            inertia = np.concatenate([np.full(len(members), float(model.inertia))
                                      for _, model, _, members, _, _, _ in todo])
            start = time.perf_counter()
            # Checked arrays; a subset the engine cannot settle was settled by the LP path.
            batch = search_many(G, T, lower=lower, upper=upper, rtol=spec.options["rtol"], inertia=inertia,
                                max_size=max_size)
            took = time.perf_counter() - start
            kernel = min(float(getattr(batch, "elapsed_s", 0.0) or 0.0), took)
            add_phase("search: compiled search_batch", kernel)
            add_phase("search: re-check and LP path", took - kernel)
            yield todo, batch, {"solve_time_s": took / len(T)}

    def run_batch(self, payload, items: list[Resolved]) -> dict[int, Outcome]:
        from eomopt.analysis.search import batch_rows

        spec, schema = payload["spec"], payload["schema"]
        max_size = spec.options["max_size"]
        out: dict[int, Outcome] = {}
        for todo, batch, timing in self._searches(payload, items, out):
            if spec.options["rows"] == "summary":  # the rows of run_columns' summary columns
                block = summary_columns(payload, todo, batch)
                out.update((case, ([row], timing)) for case, row in zip(block.cases.tolist(), block.rows()))
                continue
            k = 0
            for group, model, geo, members, _, T, loads in todo:
                source = source_row(payload, group[0].case.problem)
                for m, it in enumerate(members):
                    keys = it.keys
                    base = {"problem": keys["problem"], "motion": keys["motion"], "yaw_deg": keys["yaw_deg"],
                            "pitch_deg": keys["pitch_deg"], "roll_deg": keys["roll_deg"], "hill": keys["hill"],
                            **{f"target_{a}_Nm": float(v) for a, v in zip("xyz", T[m])}, **source,
                            "load": keys["load"], **{f"load_{a}_Nm": float(v) for a, v in zip("xyz", loads[m])}}
                    rows = []
                    for r in batch_rows(batch, k, base=base, max_size=max_size):
                        row = schema.blank()
                        row.update({c: v for c, v in r.items() if c in row})
                        row.update(keys, muscles=r["muscles"])
                        rows.append(row)
                    out[it.case.index] = rows, timing
                    k += 1
        return out


def _cached_target(cache: dict, spec, payload, case, model) -> np.ndarray:
    """_target_torque of a case, computed once per (problem, target, magnitude, inertia) of a batch."""
    key = (case.problem, case.target, case.magnitude, float(model.inertia))
    t = cache.get(key)
    if t is None:
        t = cache[key] = _target_torque(model, target_of(spec, case, payload["models"][case.problem])[0])
    return t


def _pattern_text(patterns: np.ndarray, label):
    """:class:`~eomopt.analysis.sweep.columns.Text` of ``label(row)`` for every row of a 2-d array of small
    non-negative integers (< 256) or bools: ``label`` is called once per distinct row (rows compared as bytes)
    and no string is made per row."""
    from eomopt.analysis.sweep.columns import Text

    if len(patterns) == 0:
        return Text(np.zeros(0, np.int32), [])
    rows = np.ascontiguousarray(patterns, dtype=np.uint8)
    keys = rows.view(np.dtype((np.void, rows.shape[1]))).reshape(-1)
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return Text(np.asarray(inverse).reshape(-1), [label(patterns[i]) for i in first])


def summary_columns(payload, todo, batch):
    """The summary rows of a searched batch as Columns of the sweep's table: the values of the per-case
    summary (:func:`search_summary` of the same subsets' rows, with :func:`add_tensions`), from whole-array
    operations; the text columns as codes into their distinct values.

    Args:
        payload: the sweep's payload.
        todo: the batch's (group, model, geo, members, js, T, loads) records, in row order.
        batch: their :class:`eomopt.analysis.search.SearchMany`.
    """
    members = [it for *_, mem, _, _, _ in todo for it in mem]
    scale = np.concatenate([np.broadcast_to(np.asarray(model.tension_scale, dtype=float), (len(mem), N_MUSCLES))
                            for _, model, _, mem, _, _, _ in todo])
    return _summary_block(payload, [it.case for it in members], scale, batch)


def _summary_block(payload, cases: list, scale: np.ndarray, batch):
    """:func:`summary_columns` of the searched ``cases`` (in row order) with their tension scales (n, 6)."""
    from eomopt.analysis.sweep.columns import Columns, Text
    from eomopt.exact.search import ROW_STATUSES

    spec, table = payload["spec"], payload["schema"].table
    n = len(cases)
    tested = _SIZES <= spec.options["max_size"]
    bal = batch.balanced[:n] & tested
    mini = batch.minimal[:n] & tested
    codes = np.where(tested, batch.status_code[:n], 0)
    counts = np.stack([(codes == c).sum(axis=1) for c in range(len(ROW_STATUSES))], axis=1)
    n_bal, n_min = bal.sum(axis=1), mini.sum(axis=1)
    # minimal sets first, by increasing l2 cost, ties by label (search_summary's order)
    order_labels = np.argsort(np.array(_LABELS))
    rank = np.empty(len(_LABELS), dtype=np.int64)
    rank[order_labels] = np.arange(len(_LABELS))
    cost = np.asarray(batch.cost_l2[:n], dtype=float)
    order = np.lexsort((np.broadcast_to(rank, cost.shape), cost, ~mini), axis=-1)
    ordered = np.where(np.arange(len(_LABELS))[None, :] < n_min[:, None], order, len(_LABELS))

    def bad_of(count):
        return dict(sorted((ROW_STATUSES[c], int(k)) for c, k in enumerate(count) if c != 0 and k))

    def status_of(count):
        bad = bad_of(count)
        return "error" if "error" in bad else ("unproven" if bad else "ok")

    # one status and one message per distinct pattern of row statuses
    statuses = _pattern_text(counts, status_of)
    first = np.unique(statuses.codes, return_index=True)[1]
    messages = Text(statuses.codes, [", ".join(f"{v} subsets {k}" for k, v in bad_of(counts[i]).items())
                                     for i in first.tolist()])
    has = n_min > 0
    rows = np.arange(n)
    best = np.where(has, order[:, 0], 0)
    nan = np.full(n, np.nan)
    forces = np.where(has[:, None], batch.forces[rows, best], np.nan)
    with np.errstate(invalid="ignore", over="ignore"):
        tensions = np.where(np.isfinite(forces), forces * scale, np.nan)
    data = key_columns(payload, cases, table.keys)
    data.update({
        "sigma_mm": sigmas_of(spec, data["sample"] if "sample" in data else [c.sample for c in cases]),
        "status": statuses,
        "message": messages,
        "n_balanced": n_bal.astype(np.int64), "n_minimal": n_min.astype(np.int64),
        "minimal_sets": _pattern_text(ordered, lambda u: ";".join([_LABELS[t] for t in u[u < len(_LABELS)].tolist()])),
        "balanced_sets": _pattern_text(bal, lambda u: ";".join(_LABELS[t] for t in np.flatnonzero(u))),
        "best_set": Text(np.where(has, best, len(_LABELS)), _LABELS + [""]),
        "best_size": np.where(has, _SIZES[best], 0).astype(np.int64),
        "best_cost_l2": np.where(has, batch.cost_l2[rows, best], nan),
        "best_cost_l1": np.where(has, batch.cost_l1[rows, best], nan),
        "best_margin": np.where(has, batch.margin[rows, best], nan),
    })
    for j, m in enumerate(MUSCLES):
        data[f"force_{m}_N"] = forces[:, j]
        data[f"tension_{m}_N"] = tensions[:, j]
    for c in table.columns:
        if c.dtype != "str":
            data[c.name] = np.asarray(data[c.name], dtype={"float": np.float64, "int": np.int64,
                                                            "bool": np.bool_}[c.dtype])
        elif not all(type(v) is str for v in data[c.name].values):
            raise EomoptError(f"sweep: column {c.name} expects str")
    return Columns(table, [c.index for c in cases], data)


# --- simulate ---------------------------------------------------------------------------------
class SimulateTask(Task):
    """The ``simulate`` task: one summary row per case (module docstring)."""

    def run_one(self, payload, it: Resolved) -> Outcome:
        from eomopt.analysis.simulate import simulate

        spec, schema = payload["spec"], payload["schema"]
        case, keys = it.case, it.keys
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
        result = simulate(it.model, duration_s=opts["duration_s"],
                          force_solver=force_solver(formulation, solver, DEFAULT_RTOL),
                          muscles=None if subset == "all" else subset, hill=keys["hill"],
                          load=keys["load"],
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


#: The task of each kind.
TASKS = {"solve": SolveTask(), "search": SearchTask(), "simulate": SimulateTask()}


def simulate_magnitude(spec, model) -> float:
    """I·α (N·m) of the simulate task's target."""
    opts = spec.options
    alpha = opts.get("accel_rad_s2")
    if alpha is None:
        alpha = 2.0 * math.radians(opts["angle_deg"]) / opts["duration_s"] ** 2
    return float(model.inertia * alpha)


__all__ = ["ERROR", "INVALID_MODEL", "TASKS", "Resolved", "SearchTask", "SimulateTask", "SolveTask", "Task",
           "add_phase", "batch_solver", "case_positions", "columns_of", "force_solver", "key_columns", "magnitude_of",
           "models_of", "phase", "phases", "search_summary", "sigma_of", "sigmas_of", "summary_columns"]
