"""Sweep specifications: a TOML file naming the axes to cross and the task to run.

A spec is read with :func:`load_spec` into a :class:`SweepSpec` whose dataclasses check
everything in ``__post_init__``; every error is a :class:`~eomopt.errors.SweepSpecError`
naming the file, the key and the allowed values, and is raised before any case runs
(unknown key, wrong type, bad range, empty axis, missing or invalid problem file, a
solver that is not installed, ...). Schema (``problems/sweeps/example.toml``)::

    [sweep]
    name = "example"                 # required; written in reports
    task = "solve"                   # required: solve | search | simulate
    description = "..."              # optional

    [axes]
    problems = ["kim2020"]           # required: bundled names, or paths relative to the spec
    motions = "all"                  # "all" or a list of primitive motions ...
    # torques = [[0.0, 0.0, 1.5e-5]] # ... or a list of torque vectors (N·m), not both
    magnitudes_Nm = [1.5e-5]         # optional torque magnitudes (N·m); default I·α (10° in 0.1 s)
    hill = [false, true]             # optional, default [false]
    loads = ["inertial", "orbital"]  # optional, default ["inertial"]: the motion alone (the paper's)
                                     # or against the orbit's elastic torque at the orientation
                                     # (eomopt.mechanics.orbit; simulate: also k_v ω)
    formulations = ["l2", "l1"]      # solve / simulate: names or "all" (default ["l2"])
    solvers = "default"              # solve / simulate: "default" (the exact engine where the
                                     # formulation allows: l2, activation, elastic, l1, nnls; else
                                     # the kind's default), "all" (every installed solver that
                                     # can solve the formulation) or a list of names
    muscles = ["all", "MR+SR+IR"]    # solve / simulate: muscle subsets, default ["all"]

    [axes.orientation]               # optional, default primary position
    mode = "listing"                 # "listing" (gaze, Listing's-law torsion) or "fick"
    yaw_deg = { start = -30, stop = 30, step = 5 }   # a range (stop included) or a list
    pitch_deg = [0, 10]
    # roll_deg = [0]                 # "fick" mode only

    [perturbation]                   # optional: perturbed anatomies
    samples = 1000                   # samples 1..N per problem (sample 0 = the file's anatomy)
    sigma_mm = 0.5                   # standard deviation per coordinate (mm)
    points = ["origin", "pulley", "insertion"]
    muscles = "all"                  # which muscles are moved
    seed = 2026
    include_nominal = false          # also run sample 0

    [solve]                          # task options; only the section of the spec's task
    rtol = 1e-6                      # relative tolerance of eomopt's own checks

    [search]
    max_size = 6                     # largest subset tested
    rtol = 1e-9
    rows = "subsets"                 # "subsets": one row per subset; "summary": one per case

    [simulate]
    angle_deg = 10.0                 # final angle from rest (or accel_rad_s2)
    duration_s = 0.1
    dt_s = 0.001                     # optional fixed time step (s)
    orbital_load = false

    [run]
    chunk_size = 50                  # cases per checkpointed chunk

Cases are crossed in the order problems → samples → motions / torques → magnitudes → loads →
orientations (yaw outer, pitch, roll inner) → hill → muscles → (formulation, solver), each
axis in the order its values are written (ranges ascending).
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import math
import os
import tomllib
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from eomopt import __version__
from eomopt.errors import EomoptError, ProblemError, SweepSpecError
from eomopt.mechanics.fick import FICK_LIMIT_DEG, FICK_RULE
from eomopt.mechanics.motions import MOTIONS
from eomopt.model.muscles import MUSCLES, parse_muscles, subset_label
from eomopt.model.problem_file import PROBLEMS_DIR, bundled_problems, load_problem, problem_hash, resolve_problem

if TYPE_CHECKING:  # scipy is imported when an orientation is first needed
    from eomopt.mechanics.orientation import Orientation

log = logging.getLogger(__name__)

TASKS = ("solve", "search", "simulate")
ORIENTATION_MODES = ("listing", "fick")
POINTS = ("origin", "pulley", "insertion")
SEARCH_ROWS = ("subsets", "summary")

# Allowed keys of each table; True = required.
_TOP = {"sweep": True, "axes": True, "perturbation": False, "solve": False, "search": False, "simulate": False,
        "run": False}
_SWEEP = {"name": True, "task": True, "description": False}
_AXES = {"problems": True, "motions": False, "torques": False, "magnitudes_Nm": False, "orientation": False,
         "hill": False, "formulations": False, "solvers": False, "muscles": False, "loads": False}
#: Loads a sweep axis accepts (static fixation, ``hold``, has no motion: the ``fixation-tension`` study).
SWEEP_LOADS = ("inertial", "orbital")
_ORIENTATION = {"mode": True, "yaw_deg": False, "pitch_deg": False, "roll_deg": False}
_RANGE = {"start": True, "stop": True, "step": True}
_PERTURBATION = {"samples": True, "sigma_mm": True, "points": False, "muscles": False, "seed": False,
                 "include_nominal": False}
_TASK_OPTIONS = {
    "solve": {"rtol": False},
    "search": {"max_size": False, "rtol": False, "rows": False},
    "simulate": {"angle_deg": False, "accel_rad_s2": False, "duration_s": False, "dt_s": False,
                 "orbital_load": False},
}
_RUN = {"chunk_size": False}
#: Axes that only the force-solving tasks use.
_SOLVING_AXES = ("formulations", "solvers", "muscles")

#: Largest number of cases a spec may expand to (a typo guard, not a limit of the runner).
MAX_CASES = 5_000_000


# --- small validators -------------------------------------------------------------------
def _fail(message, file, key):
    raise SweepSpecError(message, file=file, key=key)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v, file, key, *, positive=False, nonneg=False) -> float:
    if not _is_number(v) or not math.isfinite(float(v)):
        _fail(f"expected a finite number, got {v!r}", file, key)
    v = float(v)
    if positive and v <= 0:
        _fail(f"expected a positive number, got {v:g}", file, key)
    if nonneg and v < 0:
        _fail(f"expected a number >= 0, got {v:g}", file, key)
    return v


def _integer(v, file, key, *, lo=None, hi=None) -> int:
    if not isinstance(v, int) or isinstance(v, bool):
        _fail(f"expected an integer, got {v!r}", file, key)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        bounds = f"between {lo} and {hi}" if hi is not None else f">= {lo}"
        _fail(f"expected an integer {bounds}, got {v}", file, key)
    return v


def _boolean(v, file, key) -> bool:
    if not isinstance(v, bool):
        _fail(f"expected true or false, got {v!r}", file, key)
    return v


def _choice(v, allowed, file, key) -> str:
    if not isinstance(v, str) or v not in allowed:
        _fail(f"expected one of {', '.join(map(repr, allowed))}, got {v!r}", file, key)
    return v


def _list(v, file, key, *, scalar_ok=True) -> list:
    """A TOML array (a scalar counts as a one-element list); never empty."""
    if not isinstance(v, list):
        if not scalar_ok:
            _fail(f"expected an array, got {v!r}", file, key)
        v = [v]
    if not v:
        _fail("empty axis: give at least one value", file, key)
    return v


def _unique(values, file, key):
    seen = set()
    for v in values:
        if v in seen:
            _fail(f"value {v!r} is listed twice", file, key)
        seen.add(v)


def _table(value, keys: dict, where: str, file, prefix: str) -> dict:
    if not isinstance(value, dict):
        _fail(f"expected a table {where}, got {value!r}", file, prefix.rstrip(".") or where)
    allowed = ", ".join(keys)
    for k in value:
        if k not in keys:
            _fail(f"unknown key in {where}; allowed keys: {allowed}", file, prefix + k)
    for k, required in keys.items():
        if required and k not in value:
            _fail(f"missing required key in {where}; required keys: "
                  f"{', '.join(n for n, r in keys.items() if r)}", file, prefix + k)
    return value


# --- dataclasses ------------------------------------------------------------------------
@dataclass(frozen=True)
class Range:
    """Evenly spaced values from ``start`` to ``stop`` (included) by ``step`` (same unit).

    Raises SweepSpecError when ``step <= 0``, ``stop < start``, the step does not land on
    ``stop`` (within 1e-9 of a step) or the range holds more than :data:`MAX_CASES` values;
    the number of values is computed arithmetically, never by expanding the range.
    """

    start: float
    stop: float
    step: float
    file: str | None = field(default=None, compare=False, repr=False)
    key: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        f, k = self.file, self.key
        for name in ("start", "stop", "step"):
            _number(getattr(self, name), f, f"{k}.{name}")
        if self.step <= 0:
            _fail(f"bad range: step must be > 0, got {self.step:g}", f, f"{k}.step")
        if self.stop < self.start:
            _fail(f"bad range: stop ({self.stop:g}) is below start ({self.start:g})", f, f"{k}.stop")
        n = (self.stop - self.start) / self.step
        if not math.isfinite(n) or n + 1 > MAX_CASES:
            _fail(f"bad range: {n + 1:.3g} values from {self.start:g} to {self.stop:g} by {self.step:g}, more than "
                  f"{MAX_CASES} (a sweep's limit); use a larger step", f, f"{k}.step")
        if abs(n - round(n)) > 1e-9:
            _fail(f"bad range: (stop - start) / step = {n:g} is not a whole number", f, f"{k}.step")

    def count(self) -> int:
        """Number of values (``start`` and ``stop`` included), without expanding the range."""
        return int(round((self.stop - self.start) / self.step)) + 1

    def values(self) -> tuple[float, ...]:
        """The values, rounded to 12 decimals so that 0.1 steps give 0.3, not 0.30000000000000004."""
        return tuple(round(self.start + i * self.step, 12) + 0.0 for i in range(self.count()))


@dataclass(frozen=True)
class OrientationAxis:
    """Orientations crossed by the sweep.

    Args:
        mode: ``listing``: each (yaw, pitch) is a gaze direction and the torsion follows
            Listing's law (the roll column holds the Fick roll the law gives); ``fick``:
            every (yaw, pitch, roll) of the three lists is crossed.
        yaw_deg, pitch_deg, roll_deg: Fick angles (deg).
    """

    mode: str = "listing"
    yaw_deg: tuple[float, ...] = (0.0,)
    pitch_deg: tuple[float, ...] = (0.0,)
    roll_deg: tuple[float, ...] = (0.0,)
    file: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        f = self.file
        _choice(self.mode, ORIENTATION_MODES, f, "axes.orientation.mode")
        for name in ("yaw_deg", "pitch_deg", "roll_deg"):
            key = f"axes.orientation.{name}"
            values = getattr(self, name)
            if not values:
                _fail("empty axis: give at least one angle", f, key)
            for v in values:
                v = _number(v, f, key)
                if abs(v) >= FICK_LIMIT_DEG:
                    _fail(f"{FICK_RULE} (pitch ±90 is gimbal lock); got {v:g}", f, key)
            _unique(values, f, key)
        if self.mode == "listing" and tuple(self.roll_deg) != (0.0,):
            _fail("roll follows Listing's law in mode 'listing'; use mode = 'fick' to set it",
                  f, "axes.orientation.roll_deg")

    def count(self) -> int:
        """Number of orientations, without listing them."""
        n = len(self.yaw_deg) * len(self.pitch_deg)
        return n if self.mode == "listing" else n * len(self.roll_deg)

    def angles(self) -> list[tuple[float, float, float]]:
        """(yaw, pitch, roll) in degrees of every orientation, in sweep order (computed once per axis)."""
        try:
            return list(_axis_angles(self))
        except TypeError:  # an axis built by hand with list fields is not hashable: compute it
            return self._angles()

    def _angles(self) -> list[tuple[float, float, float]]:
        if self.mode == "listing":
            from eomopt.mechanics.orientation import listing_roll  # scipy, once a spec is used

            return [(y, p, listing_roll(y, p) + 0.0) for y in self.yaw_deg for p in self.pitch_deg]
        return [(y, p, r) for y in self.yaw_deg for p in self.pitch_deg for r in self.roll_deg]

    def orientation(self, yaw: float, pitch: float, roll: float) -> Orientation:
        """The Orientation of one (yaw, pitch, roll) of :meth:`angles`."""
        from eomopt.mechanics.orientation import Orientation

        if self.mode == "listing":
            return Orientation.listing(yaw, pitch)
        return Orientation.from_fick(yaw, pitch, roll)


@functools.lru_cache(maxsize=64)
def _axis_angles(axis: OrientationAxis) -> tuple[tuple[float, float, float], ...]:
    # Every case's keys read them: Listing's law once per axis, not once per case (a tuple:
    # callers get a fresh list and cannot change the cached value).
    return tuple(axis._angles())


@dataclass(frozen=True)
class Perturbation:
    """Perturbed anatomies: Gaussian noise added to muscle points.

    Sample s of a problem moves every selected coordinate by an independent
    N(0, sigma_mm²) draw of ``numpy.random.default_rng([seed, crc32(problem name), s])``;
    a full (6 muscles × 3 points × 3 coordinates) block is always drawn, in the order
    LR..IO × origin, pulley, insertion × x, y, z, so a sample does not depend on which
    points or muscles are selected, on the chunking, or on the worker that runs it.

    Args:
        samples: number of perturbed samples per problem (numbered 1..samples).
        sigma_mm: standard deviation per coordinate (mm).
        points: which of origin, pulley, insertion move.
        muscles: which muscles move (names), default all.
        seed: the seed (non-negative integer).
        include_nominal: also run sample 0, the anatomy of the file.
    """

    samples: int
    sigma_mm: float
    points: tuple[str, ...] = POINTS
    muscles: tuple[str, ...] = MUSCLES
    seed: int = 0
    include_nominal: bool = False
    file: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        f = self.file
        _integer(self.samples, f, "perturbation.samples", lo=1, hi=10_000_000)
        _number(self.sigma_mm, f, "perturbation.sigma_mm", nonneg=True)
        if not self.points:
            _fail(f"empty axis: name at least one of {', '.join(POINTS)}", f, "perturbation.points")
        for p in self.points:
            _choice(p, POINTS, f, "perturbation.points")
        _unique(self.points, f, "perturbation.points")
        if not self.muscles:
            _fail(f"empty axis: name at least one of {', '.join(MUSCLES)}", f, "perturbation.muscles")
        for m in self.muscles:
            _choice(m, MUSCLES, f, "perturbation.muscles")
        _unique(self.muscles, f, "perturbation.muscles")
        _integer(self.seed, f, "perturbation.seed", lo=0)
        _boolean(self.include_nominal, f, "perturbation.include_nominal")

    def sample_ids(self) -> tuple[int, ...]:
        """Sample numbers run per problem (0 = nominal)."""
        first = 0 if self.include_nominal else 1
        return tuple(range(first, self.samples + 1))

    def apply(self, model, sample: int):
        """The perturbed model of a sample (sample 0: the model itself).

        Raises:
            ProblemError: the perturbed anatomy is invalid (e.g. a pulley inside the globe).
        """
        if sample == 0:
            return model
        noise = self._noise(model, sample)
        moved = []
        for i, m in enumerate(model.muscles):
            if m.name not in self.muscles:
                moved.append(m)
                continue
            points = {p: getattr(m, p) + noise[i, j] for j, p in enumerate(POINTS) if p in self.points}
            moved.append(m.moved(**points))
        return model.replace(muscles=tuple(moved))

    def _noise(self, model, sample: int) -> np.ndarray:
        """The (6 muscles × 3 points × 3 coordinates) draw of a sample (m)."""
        rng = np.random.default_rng([self.seed, zlib.crc32(model.name.encode("utf-8")), sample])
        return rng.normal(0.0, self.sigma_mm * 1e-3, size=(len(MUSCLES), len(POINTS), 3))

    def apply_many(self, model, samples) -> list:
        """:meth:`apply` of several samples: the same models (field by field, bit for bit), or the
        ProblemError of an invalid one, with the moved points checked in one array pass
        (:func:`eomopt.model.eye.moved_models`); a sample that pass cannot clear is built by
        :meth:`apply`."""
        from eomopt.model.eye import moved_models

        samples = list(samples)
        moving = [s for s in samples if s != 0]
        keys = tuple(p for p in POINTS if p in self.points)
        fast = {}
        if moving:
            base = np.stack([model.points(p) for p in keys], axis=1)  # (6, k, 3)
            noise = np.stack([self._noise(model, s) for s in moving])[:, :, [POINTS.index(p) for p in keys]]
            mask = np.array([m.name in self.muscles for m in model.muscles])
            pts = np.where(mask[None, :, None, None], base[None] + noise, base[None])
            fast = dict(zip(moving, moved_models(model, pts, keys)))
        out = []
        for s in samples:
            m = fast.get(s)
            if m is None:
                try:
                    m = self.apply(model, s)
                except ProblemError as exc:
                    m = exc
            out.append(m)
        return out


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep.

    Attributes:
        name: name of the sweep.
        task: ``solve``, ``search`` or ``simulate``.
        problems: resolved problem files.
        problem_names: the model name of each file (the ``problem`` column).
        motions: primitive motions, or None when torques are given.
        torques: torque vectors (N·m), or None when motions are given.
        magnitudes_Nm: torque magnitudes (N·m); ``None`` = the default I·α.
        orientation: the orientation axis.
        hill: Hill bounds off / on values.
        pairs: (formulation, solver) pairs (solve and simulate tasks).
        muscles: muscle subsets as labels (``"all"`` or ``"MR+SR+IR"``).
        perturbation: anatomical perturbations, or None.
        options: the task's options (see the module docstring), defaults filled in.
        chunk_size: cases per checkpointed chunk.
        file: the spec file.
        description: free text.
    """

    name: str
    task: str
    problems: tuple[Path, ...]
    problem_names: tuple[str, ...]
    motions: tuple[str, ...] | None = tuple(MOTIONS)
    torques: tuple[tuple[float, float, float], ...] | None = None
    magnitudes_Nm: tuple[float | None, ...] = (None,)
    orientation: OrientationAxis = field(default_factory=OrientationAxis)
    hill: tuple[bool, ...] = (False,)
    loads: tuple[str, ...] = ("inertial",)
    pairs: tuple[tuple[str, str], ...] = (("l2", "clarabel"),)
    muscles: tuple[str, ...] = ("all",)
    perturbation: Perturbation | None = None
    options: dict = field(default_factory=dict)
    chunk_size: int = 50
    file: str | None = field(default=None, compare=False)
    description: str = ""

    def __post_init__(self):
        f = self.file
        if not isinstance(self.name, str) or not self.name.strip():
            _fail("expected a non-empty string", f, "sweep.name")
        _choice(self.task, TASKS, f, "sweep.task")
        if not self.problems:
            _fail("empty axis: name at least one problem file", f, "axes.problems")
        _unique(self.problem_names, f, "axes.problems")
        if (self.motions is None) == (self.torques is None):
            _fail("give exactly one of axes.motions or axes.torques", f, "axes.motions")
        if self.motions is not None:
            if not self.motions:
                _fail("empty axis: name at least one motion", f, "axes.motions")
            for m in self.motions:
                _choice(m, tuple(MOTIONS), f, "axes.motions")
            _unique(self.motions, f, "axes.motions")
        else:
            if not self.torques:
                _fail("empty axis: give at least one torque vector", f, "axes.torques")
            for t in self.torques:
                if len(t) != 3 or not all(_is_number(v) and math.isfinite(v) for v in t):
                    _fail(f"expected vectors of 3 finite numbers (N·m), got {list(t)!r}", f, "axes.torques")
                if not any(t):
                    _fail("a torque vector is zero: nothing to balance", f, "axes.torques")
            _unique(self.target_labels(), f, "axes.torques")
        if not self.magnitudes_Nm:
            _fail("empty axis: give at least one magnitude", f, "axes.magnitudes_Nm")
        for m in self.magnitudes_Nm:
            if m is not None:
                _number(m, f, "axes.magnitudes_Nm", positive=True)
        _unique(self.magnitudes_Nm, f, "axes.magnitudes_Nm")
        if not self.hill:
            _fail("empty axis: give true, false or both", f, "axes.hill")
        for h in self.hill:
            _boolean(h, f, "axes.hill")
        _unique(self.hill, f, "axes.hill")
        if not self.loads:
            _fail("empty axis: give at least one load", f, "axes.loads")
        for load in self.loads:
            if load == "hold":
                _fail("'hold' (static fixation) has no motion; the bundled study 'eomopt sweep fixation-tension' "
                      "holds gaze. Expected one of inertial, orbital", f, "axes.loads")
            _choice(load, SWEEP_LOADS, f, "axes.loads")
        _unique(self.loads, f, "axes.loads")
        if self.task in ("solve", "simulate"):
            if not self.pairs:
                _fail("no (formulation, solver) pair left: every listed solver is unable to solve "
                      "every listed formulation", f, "axes.solvers")
            if not self.muscles:
                _fail("empty axis: give at least one muscle subset or 'all'", f, "axes.muscles")
        _integer(self.chunk_size, f, "run.chunk_size", lo=1, hi=1_000_000)
        if self.n_cases > MAX_CASES:
            _fail(f"the spec expands to {self.n_cases} cases, more than {MAX_CASES}", f, "axes")

    # --- derived ------------------------------------------------------------------------
    def target_labels(self) -> tuple[str, ...]:
        """Values of the ``motion`` column: motion names, or ``torque:TX,TY,TZ`` (N·m)."""
        if self.motions is not None:
            return tuple(self.motions)
        return tuple("torque:" + ",".join(f"{v:.9g}" for v in t) for t in self.torques)

    @property
    def samples(self) -> tuple[int, ...]:
        """Sample numbers per problem (0 = the file's anatomy)."""
        return (0,) if self.perturbation is None else self.perturbation.sample_ids()

    def _sample_range(self) -> tuple[int, int]:
        p = self.perturbation
        return (0 if p.include_nominal else 1), p.samples + 1

    @property
    def n_cases(self) -> int:
        """Number of cases the spec expands to, counted from the axes' lengths (nothing is expanded)."""
        n_samples = 1 if self.perturbation is None else len(range(*self._sample_range()))
        n_targets = len(self.motions) if self.motions is not None else len(self.torques)
        n = (len(self.problems) * n_samples * n_targets * len(self.magnitudes_Nm)
             * self.orientation.count() * len(self.hill) * len(self.loads))
        if self.task in ("solve", "simulate"):
            n *= len(self.muscles) * len(self.pairs)
        return n

    def describe(self) -> dict:
        """The spec as plain data (JSON-ready), for fingerprints and reports."""
        d = asdict(self)
        d["problems"] = [str(p) for p in self.problems]
        d.pop("file", None)
        d["orientation"].pop("file", None)
        if tuple(d["loads"]) == ("inertial",):  # the default: fingerprints of specs without the axis unchanged
            d.pop("loads")
        if d["perturbation"] is not None:
            d["perturbation"].pop("file", None)
        return d

    def fingerprint(self) -> str:
        """SHA-256 of the spec, the problem files' contents and the eomopt version.

        Checkpoints carry it: ``--resume`` refuses checkpoints written for another spec.
        """
        payload = {"spec": self.describe(), "eomopt": __version__,
                   "problems": [problem_hash(p, short=False) for p in self.problems]}
        text = json.dumps(payload, sort_keys=True, default=str)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


# --- loading ----------------------------------------------------------------------------
def _angles(value, file, key) -> tuple[float, ...]:
    if isinstance(value, dict):
        _table(value, _RANGE, f"[{key}]", file, key + ".")
        return Range(value["start"], value["stop"], value["step"], file=file, key=key).values()
    values = _list(value, file, key)
    return tuple(_number(v, file, key) + 0.0 for v in values)


def _resolve_problem(value, spec_dir: Path, file, key):
    if not isinstance(value, str) or not value.strip():
        _fail(f"expected a problem file path or bundled name, got {value!r}", file, key)
    local = spec_dir / value
    if local.is_file():
        return local.resolve()
    try:
        return resolve_problem(value).resolve()
    except EomoptError:
        bundled = ", ".join(bundled_problems())
        _fail(f"problem file {value!r} not found (looked in {spec_dir} and the bundled problems: {bundled})",
              file, key)


def _pairs(axes, task, file) -> tuple[tuple[str, str], ...]:
    from eomopt.formulations import formulation_names, get_formulation
    from eomopt.solvers.registry import available_solvers, default_solver, resolve_solver

    known = formulation_names()
    forms = axes.get("formulations", ["l2"])
    if forms == "all":
        forms = list(known)
    forms = _list(forms, file, "axes.formulations")
    for name in forms:
        _choice(name, tuple(known), file, "axes.formulations")
    _unique(forms, file, "axes.formulations")
    solvers = axes.get("solvers", "default")
    installed = available_solvers()
    pairs = []
    if solvers in ("default", "all"):
        for name in forms:
            kind = get_formulation(name).kind
            if solvers == "default":
                pairs.append((name, default_solver(get_formulation(name))))
            else:  # the solvers that take this formulation itself (the exact engine only those with a kernel)
                pairs += [(name, s) for s in installed if resolve_solver(s).supports(get_formulation(name))]
        return tuple(pairs)
    solvers = _list(solvers, file, "axes.solvers")
    for s in solvers:
        if not isinstance(s, str) or s.strip().lower() not in installed:
            _fail(f"solver {s!r} is not installed; expected 'default', 'all' or a list of: {', '.join(installed)}",
                  file, "axes.solvers")
    _unique(solvers, file, "axes.solvers")
    for name in forms:
        kind = get_formulation(name).kind
        form = get_formulation(name)
        usable = [s.strip().lower() for s in solvers if resolve_solver(s).supports(form)]
        if not usable:
            _fail(f"no listed solver can solve the {kind} formulation '{name}'; use one of: "
                  + ", ".join(s for s in installed if resolve_solver(s).supports(form)), file, "axes.solvers")
        pairs += [(name, s) for s in usable]
    return tuple(pairs)


def _muscle_sets(value, file) -> tuple[str, ...]:
    out = []
    for v in _list(value, file, "axes.muscles"):
        if v == "all":
            out.append("all")
            continue
        if not isinstance(v, str):
            _fail(f"expected 'all' or a muscle set such as 'MR+SR+IR', got {v!r}", file, "axes.muscles")
        try:
            out.append(subset_label(parse_muscles(v)))
        except EomoptError as exc:
            _fail(f"{exc} (muscles: {', '.join(MUSCLES)}; write sets as 'MR+SR+IR' or 'all')", file, "axes.muscles")
    _unique(out, file, "axes.muscles")
    return tuple(out)


def _task_options(task, data, file) -> dict:
    for other in TASKS:
        if other != task and other in data:
            _fail(f"section [{other}] does not apply to task '{task}'", file, other)
    raw = _table(data.get(task, {}), _TASK_OPTIONS[task], f"[{task}]", file, f"{task}.")
    if task == "solve":
        return {"rtol": _number(raw.get("rtol", 1e-6), file, "solve.rtol", positive=True)}
    if task == "search":
        return {
            "max_size": _integer(raw.get("max_size", 6), file, "search.max_size", lo=1, hi=6),
            "rtol": _number(raw.get("rtol", 1e-9), file, "search.rtol", positive=True),
            "rows": _choice(raw.get("rows", "subsets"), SEARCH_ROWS, file, "search.rows"),
        }
    if "angle_deg" in raw and "accel_rad_s2" in raw:
        _fail("give simulate.angle_deg or simulate.accel_rad_s2, not both", file, "simulate.accel_rad_s2")
    opts = {"duration_s": _number(raw.get("duration_s", 0.1), file, "simulate.duration_s", positive=True),
            "orbital_load": _boolean(raw.get("orbital_load", False), file, "simulate.orbital_load")}
    if "accel_rad_s2" in raw:
        opts["accel_rad_s2"] = _number(raw["accel_rad_s2"], file, "simulate.accel_rad_s2")
    else:
        opts["angle_deg"] = _number(raw.get("angle_deg", 10.0), file, "simulate.angle_deg")
    if "dt_s" in raw:
        opts["dt_s"] = _number(raw["dt_s"], file, "simulate.dt_s", positive=True)
        if opts["dt_s"] > opts["duration_s"]:
            _fail("the time step is longer than the duration", file, "simulate.dt_s")
    return opts


def bundled_specs() -> list[str]:
    """Names of the bundled sweep specs (``problems/sweeps/*.toml``)."""
    return sorted(p.stem for p in (PROBLEMS_DIR / "sweeps").glob("*.toml"))


def resolve_spec(spec: str | os.PathLike) -> Path:
    """Find a sweep spec: a path to an existing file, or a bundled spec's name (``gaze-field``).

    Raises:
        SweepSpecError: neither exists; the message lists the bundled specs.
    """
    path = Path(spec)
    if str(spec).strip() == "":
        raise SweepSpecError("no sweep spec given; give a TOML file or a bundled name: " + ", ".join(bundled_specs()))
    if path.is_file():
        return path
    if path.parent == Path(".") and not path.exists():
        bundled = PROBLEMS_DIR / "sweeps" / f"{path.name.removesuffix('.toml')}.toml"
        if bundled.is_file():
            return bundled
    from eomopt.files import input_file_problem

    what = input_file_problem(path) or "not found"  # a directory, a symbolic link loop, ... by name
    what = "sweep spec not found" if what == "not found" else f"{what}; expected a sweep spec (TOML)"
    raise SweepSpecError(f"{what}; bundled specs: {', '.join(bundled_specs())}", file=str(spec))


def load_spec(path: str | os.PathLike) -> SweepSpec:
    """Read and validate a sweep spec (TOML).

    Args:
        path: the spec file, or the name of a bundled spec (see :func:`resolve_spec`).

    Returns:
        The validated :class:`SweepSpec`; every problem file it names has been loaded once.

    Raises:
        SweepSpecError: the file is missing or invalid; the message names the key.
    """
    path = resolve_spec(path)
    file = str(path)
    from eomopt.files import InputFileError, read_toml

    try:
        data = read_toml(path)  # at most MAX_INPUT_BYTES, nested at most MAX_TOML_DEPTH deep
    except tomllib.TOMLDecodeError as exc:
        raise SweepSpecError(f"invalid TOML: {exc}", file=file) from None
    except InputFileError as exc:
        raise SweepSpecError(str(exc), file=file) from None
    except OSError as exc:
        raise SweepSpecError(f"cannot read it: {exc.strerror or exc}", file=file) from None
    return spec_from_dict(data, file=file, base=path.parent)


def spec_from_dict(data: dict, *, file=None, base=None) -> SweepSpec:
    """Validate a spec given as a dict (the parsed TOML); see :func:`load_spec`.

    Args:
        data: the parsed TOML.
        file: file name for messages.
        base: folder relative problem paths are resolved from (default: current folder).
    """
    base = Path(base or ".")
    _table(data, _TOP, "the top level", file, "")
    sweep = _table(data["sweep"], _SWEEP, "[sweep]", file, "sweep.")
    task = _choice(sweep["task"], TASKS, file, "sweep.task")
    name = sweep["name"]
    if not isinstance(name, str):
        _fail(f"expected a string, got {name!r}", file, "sweep.name")
    description = sweep.get("description", "")
    if not isinstance(description, str):
        _fail(f"expected a string, got {description!r}", file, "sweep.description")
    axes = _table(data["axes"], _AXES, "[axes]", file, "axes.")
    if task == "search":
        for key in _SOLVING_AXES:
            if key in axes:
                _fail("axis does not apply to task 'search' (it tests every muscle subset; "
                      "see search.max_size)", file, f"axes.{key}")

    problems = tuple(_resolve_problem(v, base, file, "axes.problems") for v in _list(axes["problems"], file,
                                                                                     "axes.problems"))
    names = []
    for p in problems:
        try:
            names.append(load_problem(p).name)
        except EomoptError as exc:
            _fail(f"invalid problem file: {exc}", file, "axes.problems")

    motions = torques = None
    if "motions" in axes and "torques" in axes:
        _fail("give axes.motions or axes.torques, not both", file, "axes.torques")
    if "torques" in axes:
        raw = _list(axes["torques"], file, "axes.torques", scalar_ok=False)
        for t in raw:
            if not isinstance(t, list):
                _fail(f"expected vectors [TX, TY, TZ] in N·m, got {t!r}", file, "axes.torques")
        torques = tuple(tuple(float(v) if _is_number(v) else v for v in t) for t in raw)
    else:
        raw = axes.get("motions", "all")
        raw = list(MOTIONS) if raw == "all" else _list(raw, file, "axes.motions")
        motions = tuple(raw)

    magnitudes = (None,)
    if "magnitudes_Nm" in axes and task == "simulate":
        _fail("the simulate task sets its target with simulate.angle_deg or simulate.accel_rad_s2",
              file, "axes.magnitudes_Nm")
    if "magnitudes_Nm" in axes:
        magnitudes = tuple(_number(v, file, "axes.magnitudes_Nm", positive=True)
                           for v in _list(axes["magnitudes_Nm"], file, "axes.magnitudes_Nm"))

    orientation = OrientationAxis(file=file)
    if "orientation" in axes:
        o = _table(axes["orientation"], _ORIENTATION, "[axes.orientation]", file, "axes.orientation.")
        mode = _choice(o["mode"], ORIENTATION_MODES, file, "axes.orientation.mode")
        kw = {k: _angles(o[k], file, f"axes.orientation.{k}") for k in ("yaw_deg", "pitch_deg", "roll_deg") if k in o}
        if mode == "listing" and "roll_deg" in o:
            _fail("roll follows Listing's law in mode 'listing'; use mode = 'fick' to set it",
                  file, "axes.orientation.roll_deg")
        orientation = OrientationAxis(mode=mode, file=file, **kw)

    hill = tuple(_list(axes.get("hill", [False]), file, "axes.hill"))
    loads = tuple(_list(axes.get("loads", ["inertial"]), file, "axes.loads"))
    pairs, muscles = (), ("all",)
    if task in ("solve", "simulate"):
        pairs = _pairs(axes, task, file)
        muscles = _muscle_sets(axes.get("muscles", ["all"]), file)

    perturbation = None
    if "perturbation" in data:
        p = _table(data["perturbation"], _PERTURBATION, "[perturbation]", file, "perturbation.")
        kw = {}
        for key in ("points", "muscles"):
            if key in p:
                v = p[key]
                if v == "all":
                    v = POINTS if key == "points" else MUSCLES
                elif isinstance(v, list):
                    v = tuple(v)
                else:
                    _fail(f"expected 'all' or an array of names, got {v!r}", file, f"perturbation.{key}")
                kw[key] = tuple(v)
        for key in ("seed", "include_nominal"):
            if key in p:
                kw[key] = p[key]
        perturbation = Perturbation(samples=p["samples"], sigma_mm=p["sigma_mm"], file=file, **kw)

    options = _task_options(task, data, file)
    if task == "simulate" and options.get("orbital_load"):  # the older switch: the orbital load on every case
        if "loads" in axes and loads != ("orbital",):
            _fail("simulate.orbital_load = true contradicts axes.loads; give axes.loads = [\"orbital\"] alone",
                  file, "simulate.orbital_load")
        loads = ("orbital",)
    run = _table(data.get("run", {}), _RUN, "[run]", file, "run.")
    return SweepSpec(
        name=name, task=task, problems=problems, problem_names=tuple(names), motions=motions, torques=torques,
        magnitudes_Nm=magnitudes, orientation=orientation, hill=hill, loads=loads, pairs=pairs, muscles=muscles,
        perturbation=perturbation, options=options, chunk_size=run.get("chunk_size", 50), file=file,
        description=description,
    )
