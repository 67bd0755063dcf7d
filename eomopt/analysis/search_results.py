"""The result of a muscle-set search, one type for one target or many, and the one builder of its rows.

The definitions (balance, minimality, margins, certificates, off-axis rotation) are in
:mod:`eomopt.analysis.search`. Both engines of the search (the exact batched engine,
:mod:`eomopt.analysis.search_exact`, and the LP + ForceSolver path,
:mod:`eomopt.analysis.search_lp`) return a :class:`SearchResult`: (N, 63, …) arrays over
targets and subsets, checked by :func:`eomopt.analysis.search_exact.search_many` (the
exact engine's answers) or settled one subset at a time by the LP path. ``result[i]`` is the
one-target view (``get``, ``balanced_sets``, ``minimal_sets``, ``min_size``, ``rows``,
``to_frame``), whose :class:`SubsetResult` records are built from the arrays on demand; every
row of the SEARCH table is built from the arrays by :func:`batch_rows`, whichever engine
filled them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from itertools import combinations

import numpy as np

import eomopt
from eomopt.checks import check_rtol, safe_norm  # noqa: F401 - part of this module's API
from eomopt.errors import InputError
from eomopt.exact.search import ROW_STATUSES, SUBSETS
from eomopt.formulations.problem import ForceProblem
from eomopt.model.muscles import MUSCLES, N_MUSCLES, parse_muscles, subset_label
from eomopt.model.source import ProblemSource
from eomopt.solvers.result import Solution, support_of
from eomopt.tables import SEARCH, SOURCE_COLUMNS, TARGET_COLUMNS

#: Default relative tolerance of the balance test, on d_S (see eomopt.analysis.search).
DEFAULT_RTOL = 1e-9
#: Default QP/LP solvers of l2, l1, nnls on the ``lp`` engine, tried in turn until one
#: succeeds: DAQP first (an active-set solver, about 10x faster than cvxpy + Clarabel on
#: these 6-variable problems, see reports/benchmarks.md), then PIQP and Clarabel.
DEFAULT_QP_SOLVERS = ("qpsolvers:daqp", "qpsolvers:piqp", "clarabel")
#: The engines of the search: the exact batched engine (default) and the LP + ForceSolver path.
ENGINES = ("exact", "lp")
DEFAULT_ENGINE = "exact"
#: Solver name the exact engine's rows and Solutions carry.
EXACT_SOLVER = "exact"

#: One row per (problem, motion, orientation, subset), declared in :data:`eomopt.tables.SEARCH`.
SEARCH_COLUMNS = SEARCH.names
#: The columns a row takes from its case (the rest come from the subset's verdict).
BASE_COLUMNS = ("problem", "motion", "yaw_deg", "pitch_deg", "roll_deg", "hill", *TARGET_COLUMNS, *SOURCE_COLUMNS)
#: The load columns of a case (``load``, ``load_{x,y,z}_Nm``); a base without them is an ``inertial`` case.
LOAD_BASE = {"load": "inertial", "load_x_Nm": 0.0, "load_y_Nm": 0.0, "load_z_Nm": 0.0}

#: Row statuses (:data:`eomopt.exact.search.ROW_STATUSES`): the subset was settled; unbalanced
#: but the certificate failed its check; a solver failed (the row says which). An ``error``
#: row is never balanced.
ROW_OK, ROW_UNPROVEN, ROW_ERROR = (ROW_STATUSES.index(s) for s in ("ok", "unproven", "error"))
#: Index of each subset (canonical tuple) in SUBSETS, their labels and sizes.
INDEX = {s: k for k, s in enumerate(SUBSETS)}
LABELS = tuple(subset_label(s) for s in SUBSETS)
SIZES = tuple(len(s) for s in SUBSETS)
#: (63, 6) membership of the muscles in each subset.
MEMBERS = np.array([[i in s for i in range(N_MUSCLES)] for s in SUBSETS])
#: (63, 63): PROPER[s, o], subset o is a proper subset of subset s.
PROPER = np.array([[set(o) < set(s) for o in SUBSETS] for s in SUBSETS])
#: The (N, 63, …) array fields of a SearchResult (SI units).
ARRAY_FIELDS = ("balanced", "minimal", "status_code", "distance", "forces", "forces_l1", "cost_l2", "cost_l1",
                "margin", "margin_arms", "residual", "certificate", "certificate_gap", "certificate_ok",
                "offaxis_deg")
_ROW_FIELDS = ARRAY_FIELDS + ("message", "lp_solver", "qp_solver")
_TRAILING = {"forces": (N_MUSCLES,), "forces_l1": (N_MUSCLES,), "residual": (3,), "certificate": (3,),
             "offaxis_deg": (3,)}


def load_values(base: dict) -> tuple:
    """(load, load_x_Nm, load_y_Nm, load_z_Nm) of a case's base columns (default: the inertial load)."""
    return tuple(base.get(k, v) for k, v in LOAD_BASE.items())


def check_engine(engine) -> str:
    """The engine name, validated."""
    if not isinstance(engine, str) or engine.strip().lower() not in ENGINES:
        raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    return engine.strip().lower()


# --- one subset's record -------------------------------------------------------------
@dataclass(frozen=True)
class SubsetResult:
    """The verdict on one muscle set: a row of a one-target :class:`SearchResult` (``result.get(...)``),
    and the LP path's record of the row it settles.

    Attributes:
        subset: canonical indices of S.
        status: ``ok``, ``unproven`` (unbalanced, certificate failed its check) or ``error``.
        balanced: S balances T (d_S <= rtol); never True with status ``error``.
        minimal: balanced and no proper subset balances.
        distance_rel: d_S, the balance test's distance (dimensionless): the ∞-norm LP of the
            ``lp`` engine, the 2-norm nnls residual of the ``exact`` engine.
        margin: see eomopt.analysis.search (dimensionless); NaN for unbalanced sets.
        margin_arms: the moment-arm margin (dimensionless); NaN for unbalanced sets.
        l2, l1: the Solutions on S (balanced sets), else None.
        nnls: the nnls Solution on S (unbalanced sets), else None.
        certificate: unit vector y (unbalanced sets), else None.
        certificate_gap_Nm: y·T − h_S(y) (N·m), a lower bound on |G F − T|; NaN if none.
        certificate_ok: the certificate passed its independent check.
        residual_Nm: r = G F − T (N·m), shape (3,), of the l2 forces (balanced) or of
            the nnls forces (unbalanced).
        offaxis_deg: signed off-axis rotation about x, y, z after 0.1 s (deg), shape (3,).
        message: why the status is what it is.
        balance_solver: the solver that settled the row (``exact`` or the LP's, lower case).
    """

    subset: tuple[int, ...]
    status: str
    balanced: bool
    minimal: bool = False
    distance_rel: float = float("nan")
    margin: float = float("nan")
    margin_arms: float = float("nan")
    l2: object = None
    l1: object = None
    nnls: object = None
    certificate: np.ndarray | None = None
    certificate_gap_Nm: float = float("nan")
    certificate_ok: bool = False
    residual_Nm: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    offaxis_deg: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    message: str = ""
    balance_solver: str = ""

    def __post_init__(self):
        if self.status not in ROW_STATUSES:
            raise ValueError(f"unknown row status {self.status!r}; expected one of {', '.join(ROW_STATUSES)}")
        if self.status == "error" and self.balanced:
            raise ValueError("a row with status 'error' cannot be balanced")

    @property
    def label(self) -> str:
        """``MR+SR+IR`` style label."""
        return subset_label(self.subset)

    @property
    def size(self) -> int:
        """Number of muscles in S."""
        return len(self.subset)

    @property
    def forces(self) -> np.ndarray:
        """l2 forces for balanced sets, nnls forces otherwise (N), shape (6,)."""
        sol = self.l2 if self.balanced else self.nnls
        return np.full(N_MUSCLES, np.nan) if sol is None else sol.forces

    @property
    def cost_l2(self) -> float:
        """‖F‖² of the l2 forces (N²), NaN unless balanced."""
        return float(self.l2.objective) if self.l2 is not None and self.l2.ok else float("nan")

    @property
    def cost_l1(self) -> float:
        """Σ F_i of the l1 forces (N), NaN unless balanced."""
        return float(self.l1.objective) if self.l1 is not None and self.l1.ok else float("nan")

    @property
    def offaxis_total_deg(self) -> float:
        """|θ_off| (deg)."""
        return safe_norm(self.offaxis_deg)

    @property
    def solver(self) -> str:
        """Solver of the row's forces (empty when none)."""
        sol = self.l2 if self.balanced else self.nnls
        return "" if sol is None else sol.solver


# --- the result ------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SearchResult:
    """Every subset of N targets: (N, 63, …) arrays over targets and subsets (SI units).

    Subset s is ``SUBSETS[s]`` (canonical order: by size, then lexicographic). ``len(result)``
    is N; ``result[i]`` is target i alone (a SearchResult of one target), on which
    :meth:`get`, :meth:`balanced_sets`, :meth:`minimal_sets`, :meth:`min_size` and
    :attr:`subsets` work; :meth:`rows` and :meth:`to_frame` give every target's rows.

    Attributes:
        balanced, minimal, certificate_ok: (N, 63) bool; no ``error`` row is balanced, every minimal
            row is.
        status_code: (N, 63) int, index into :data:`ROW_STATUSES` (``status``: the names).
        distance, margin, margin_arms: (N, 63) dimensionless (definitions in eomopt.analysis.search).
        forces: (N, 63, 6) N, the l2 forces of balanced sets, the nnls forces of the others.
        forces_l1: (N, 63, 6) N, the l1 forces of balanced sets (NaN otherwise).
        cost_l2 (N²), cost_l1 (N): (N, 63), NaN unless balanced.
        residual: (N, 63, 3) N·m, G F − T of the row's forces.
        certificate: (N, 63, 3) unit y of unbalanced sets (NaN otherwise); certificate_gap
            (N, 63) N·m, y·T − h_S(y).
        offaxis_deg: (N, 63, 3) deg (NaN without an inertia).
        message, lp_solver, qp_solver: (N, 63) str: why each row is what it is, the solver of its
            balance test (``exact`` or the LP's, lower case) and of its forces.
        fallback: (N,) bool, some rows of the target were settled by the LP path.
        tested: (63,) bool, the subsets asked for (``max_size``, ``subsets``): the rows reported.
        bounded: Hill bounds on (else the cone F >= 0).
        rtol: tolerance of the balance test.
        engine: ``exact`` or ``lp``, the engine asked for (rows record the solver that settled them).
        elapsed_s: wall time of the search (s).
        solutions: {(i, s): (l2, l1, nnls)} the ForceSolver Solutions of the rows the LP path
            settled (the other rows' Solutions, solver ``exact``, are built from the arrays).
        problems, names, sources: per target, the ForceProblem of the full muscle set (G, T,
            bounds, orientation, motion), the model's name and its problem file; empty for a
            search of bare arrays (:func:`~eomopt.analysis.search_exact.search_many`), whose
            rows take their case columns from :func:`batch_rows`.
        inertia: (N,) globe inertia (kg·m², NaN when none was given), or None.
    """

    balanced: np.ndarray
    minimal: np.ndarray
    status_code: np.ndarray
    distance: np.ndarray
    forces: np.ndarray
    forces_l1: np.ndarray
    cost_l2: np.ndarray
    cost_l1: np.ndarray
    margin: np.ndarray
    margin_arms: np.ndarray
    residual: np.ndarray
    certificate: np.ndarray
    certificate_gap: np.ndarray
    certificate_ok: np.ndarray
    offaxis_deg: np.ndarray
    message: np.ndarray
    lp_solver: np.ndarray
    qp_solver: np.ndarray
    fallback: np.ndarray
    tested: np.ndarray
    bounded: bool = False
    rtol: float = DEFAULT_RTOL
    engine: str = DEFAULT_ENGINE
    elapsed_s: float = 0.0
    solutions: dict = field(default_factory=dict)
    problems: tuple = ()
    names: tuple = ()
    sources: tuple = ()
    inertia: np.ndarray | None = None

    def __post_init__(self):
        n = np.shape(self.balanced)[0]
        for name in _ROW_FIELDS:
            want = (n, 63) + _TRAILING.get(name, ())
            if np.shape(getattr(self, name)) != want:
                raise ValueError(f"SearchResult.{name} must have shape {want}, got {np.shape(getattr(self, name))}")
        if np.shape(self.fallback) != (n,) or np.shape(self.tested) != (63,):
            raise ValueError(f"SearchResult.fallback must have shape ({n},) and tested (63,)")
        for name in ("problems", "names", "sources"):
            if len(getattr(self, name)) not in (0, n):
                raise ValueError(f"SearchResult.{name} must give one entry per target ({n}) or none")
        if (self.balanced & (self.status_code == ROW_ERROR)).any():
            raise ValueError("a row with status 'error' cannot be balanced")
        if (self.minimal & ~self.balanced).any():
            raise ValueError("a minimal row must be balanced")

    # --- many targets ---
    def __len__(self) -> int:
        return int(self.balanced.shape[0])

    def __getitem__(self, i) -> SearchResult:
        """Target ``i`` alone (a SearchResult of one target)."""
        n = len(self)
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise TypeError(f"a SearchResult is indexed by a target number, got {i!r}")
        if not -n <= i < n:
            raise IndexError(f"target {i} out of range for a SearchResult of {n} targets")
        i = int(i) % n
        keep = slice(i, i + 1)
        return SearchResult(
            **{k: getattr(self, k)[keep] for k in _ROW_FIELDS}, fallback=self.fallback[keep], tested=self.tested,
            bounded=self.bounded, rtol=self.rtol, engine=self.engine, elapsed_s=self.elapsed_s,
            solutions={(0, s): v for (c, s), v in self.solutions.items() if c == i},
            problems=self.problems[keep], names=self.names[keep], sources=self.sources[keep],
            inertia=None if self.inertia is None else self.inertia[keep])

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    @classmethod
    def concat(cls, results) -> SearchResult:
        """One SearchResult of the targets of ``results`` in turn (same bounds, rtol, engine and tested
        subsets; with ForceProblems in all or in none); its ``elapsed_s`` is their sum."""
        results = list(results)
        if not results:
            raise InputError("no SearchResult to concatenate")
        first = results[0]
        keys = ("bounded", "rtol", "engine")
        for r in results:
            if not isinstance(r, SearchResult):
                raise InputError(f"can only concatenate SearchResults, got {type(r).__name__}")
            if any(getattr(r, k) != getattr(first, k) for k in keys) or not np.array_equal(r.tested, first.tested):
                raise InputError("SearchResults to concatenate must share bounds, rtol, engine and tested subsets")
            if bool(r.problems) != bool(first.problems) or (r.inertia is None) != (first.inertia is None):
                raise InputError("SearchResults to concatenate must all carry their ForceProblems and inertia, or none")
        offsets = np.cumsum([0] + [len(r) for r in results])
        return cls(
            **{k: np.concatenate([getattr(r, k) for r in results]) for k in _ROW_FIELDS + ("fallback",)},
            tested=first.tested, bounded=first.bounded, rtol=first.rtol, engine=first.engine,
            elapsed_s=float(sum(r.elapsed_s for r in results)),
            solutions={(int(o) + c, s): v for o, r in zip(offsets, results) for (c, s), v in r.solutions.items()},
            problems=sum((r.problems for r in results), ()), names=sum((r.names for r in results), ()),
            sources=sum((r.sources for r in results), ()),
            inertia=None if first.inertia is None else np.concatenate([r.inertia for r in results]))

    @property
    def status(self) -> np.ndarray:
        """(N, 63) row statuses as strings (``ok``, ``unproven``, ``error``)."""
        return np.array(ROW_STATUSES, dtype=object)[self.status_code]

    # --- one target ---
    def _one(self) -> None:
        if len(self) != 1:
            raise ValueError(f"this SearchResult holds {len(self)} targets: take result[i] for one")
        if not self.problems:
            raise ValueError("this SearchResult was searched from bare arrays (no ForceProblem per target): "
                             "read its arrays, or its rows with batch_rows(result, i, base=...)")

    @property
    def problem(self) -> str:
        """The model's name."""
        self._one()
        return self.names[0] if self.names else ""

    @property
    def problem_data(self) -> ForceProblem:
        """The ForceProblem of the full muscle set (G, T, bounds, orientation)."""
        self._one()
        return self.problems[0]

    @property
    def motion(self) -> str | None:
        """Primitive motion name, or None for a torque vector."""
        return self.problem_data.motion

    @property
    def hill(self) -> bool:
        """Hill bounds on."""
        return bool(self.bounded)

    @property
    def source(self) -> ProblemSource:
        """The problem file and its SHA-256 (empty for a model changed in memory)."""
        self._one()
        return self.sources[0] if self.sources else ProblemSource()

    @property
    def torque(self) -> np.ndarray:
        """Target torque T (N·m)."""
        return self.problem_data.torque

    @property
    def G(self) -> np.ndarray:
        """Moment matrix (N·m per unit F), shape (3, 6)."""
        return self.problem_data.G

    @property
    def orientation(self):
        """The eye orientation."""
        return self.problem_data.orientation

    @cached_property
    def subsets(self) -> tuple[SubsetResult, ...]:
        """One SubsetResult per tested subset, by size then canonical order (one target)."""
        self._one()
        return tuple(self._record(int(s)) for s in np.flatnonzero(self.tested))

    def get(self, muscles) -> SubsetResult:
        """The result of one subset, given as ``"SO+IR"``, names or indices."""
        key = parse_muscles(muscles) if isinstance(muscles, str) or all(isinstance(m, str) for m in muscles) \
            else tuple(sorted(int(i) for i in muscles))
        for s in self.subsets:
            if s.subset == key:
                return s
        raise InputError(f"subset {subset_label(key)} was not tested (max_size or subsets excluded it)")

    def balanced_sets(self) -> list[SubsetResult]:
        """Balanced sets, ranked by size then l2 cost."""
        return sorted((s for s in self.subsets if s.balanced), key=lambda s: (s.size, _nan_last(s.cost_l2)))

    def minimal_sets(self) -> list[SubsetResult]:
        """Minimal balanced sets, ranked by l2 cost (cheapest first)."""
        return sorted((s for s in self.subsets if s.minimal), key=lambda s: (_nan_last(s.cost_l2), s.size))

    def min_size(self) -> int | None:
        """Fewest muscles that balance T, or None when no tested set does."""
        sizes = [s.size for s in self.subsets if s.balanced]
        return min(sizes) if sizes else None

    def base_row(self) -> dict:
        """The case's columns of every row (:data:`BASE_COLUMNS` and the load's)."""
        p = self.problem_data
        yaw, pitch, roll = p.fick_deg
        return {
            "problem": self.problem, "motion": p.motion or "torque",
            "yaw_deg": float(yaw), "pitch_deg": float(pitch), "roll_deg": float(roll), "hill": bool(self.bounded),
            "target_x_Nm": float(p.torque[0]), "target_y_Nm": float(p.torque[1]),
            "target_z_Nm": float(p.torque[2]), **self.source.row(),
            "load": p.load, **{f"load_{a}_Nm": float(v) for a, v in zip("xyz", p.load_torque)},
        }

    def rows(self) -> list[dict]:
        """One dict per (target, tested subset), keys exactly :data:`SEARCH_COLUMNS`."""
        idx = np.flatnonzero(self.tested).tolist()
        return [row for i in range(len(self)) for row in _case_rows(self, i, self[i].base_row(), idx)]

    def to_frame(self):
        """One row per (target, subset): the table ``eomopt search --output`` writes (:data:`eomopt.tables.SEARCH`)."""
        return SEARCH.frame(self.rows())

    def _record(self, s: int) -> SubsetResult:
        """The SubsetResult of subset ``s`` of the one target, with its Solutions: the LP path's, or
        (solver ``exact``) built from the arrays checked by search_many (``certified`` is the engine's
        KKT certificate, its gap not reported by the search: NaN)."""
        problem = self.problems[0]
        status = ROW_STATUSES[int(self.status_code[0, s])]
        bal = bool(self.balanced[0, s])
        y = self.certificate[0, s]
        common = dict(subset=SUBSETS[s], status=status, balanced=bal, minimal=bool(self.minimal[0, s]),
                      distance_rel=float(self.distance[0, s]), residual_Nm=self.residual[0, s].copy(),
                      offaxis_deg=self.offaxis_deg[0, s].copy(), message=str(self.message[0, s]),
                      balance_solver=str(self.lp_solver[0, s]))
        if bal:
            common.update(margin=float(self.margin[0, s]), margin_arms=float(self.margin_arms[0, s]))
        else:
            common.update(certificate=y.copy() if np.isfinite(y).all() else None,
                          certificate_gap_Nm=float(self.certificate_gap[0, s]),
                          certificate_ok=bool(self.certificate_ok[0, s]))
        if (0, s) in self.solutions:
            l2, l1, nnls = self.solutions[0, s]
            return SubsetResult(**common, l2=l2, l1=l1, nnls=nnls)
        ok = status != "error"
        F, res = self.forces[0, s], self.residual[0, s]
        if bal:
            F1 = self.forces_l1[0, s]
            sc = float(np.abs(problem.torque).max())
            with np.errstate(invalid="ignore", over="ignore", under="ignore"):
                res1 = (np.einsum("ij,j->i", problem.G, F1 / sc) - problem.torque / sc) * sc  # the l1 forces' residual
            return SubsetResult(**common, l2=_solution("l2", problem, s, F, float(self.cost_l2[0, s]), res, ok),
                                l1=_solution("l1", problem, s, F1, float(self.cost_l1[0, s]), res1, ok))
        with np.errstate(invalid="ignore", over="ignore", under="ignore"):
            rn = float(np.hypot.reduce(res))
        good = ok and bool(np.isfinite(F).all())
        cost = rn * rn if math.isfinite(rn) else math.nan
        return SubsetResult(**common, nnls=_solution("nnls", problem, s, F, cost, res, good))


def _solution(formulation, problem, s, forces, objective, residual, ok) -> Solution:
    """An eomopt Solution (solver ``exact``) from the arrays of subset ``s`` (checked by search_many)."""
    forces = forces.copy()
    T = problem.torque
    with np.errstate(invalid="ignore", over="ignore", under="ignore"):
        rn = float(np.hypot.reduce(residual))
        lower = np.where(MEMBERS[s], problem.lower, 0.0)
        upper = np.where(MEMBERS[s], problem.upper, 0.0)
        viol = float(np.maximum(np.maximum((lower - forces).max(), (forces - upper).max()), 0.0))
    return Solution(
        formulation=formulation, solver=EXACT_SOLVER, solver_version=eomopt.__version__,
        status="optimal" if ok else "error", forces=forces, torque_target=T, torque_achieved=T + residual,
        residual_Nm=rn, bound_violation_N=viol, objective=objective if ok else math.nan,
        support=support_of(forces) if ok else (), residual_rel=rn / safe_norm(T), certified=bool(ok),
        message="" if ok else "the exact engine's answer failed a check; see the row's message",
        solver_status="exact search")


# --- building results ------------------------------------------------------------------
def empty_arrays(n: int) -> dict:
    """The array fields of n targets with every row unsettled (status ``error``, NaN, False)."""
    nan = dict(distance=(n, 63), cost_l2=(n, 63), cost_l1=(n, 63), margin=(n, 63), margin_arms=(n, 63),
               certificate_gap=(n, 63), forces=(n, 63, 6), forces_l1=(n, 63, 6), residual=(n, 63, 3),
               certificate=(n, 63, 3), offaxis_deg=(n, 63, 3))
    out = {k: np.full(shape, np.nan) for k, shape in nan.items()}
    out.update(balanced=np.zeros((n, 63), bool), minimal=np.zeros((n, 63), bool),
               certificate_ok=np.zeros((n, 63), bool), status_code=np.full((n, 63), ROW_ERROR, dtype=np.int8))
    return out


def patch(arrays: dict, c: int, results: dict) -> None:
    """Write the LP path's records {subset: SubsetResult} of target c into the array fields."""
    for sub, r in results.items():
        s = INDEX[sub]
        arrays["balanced"][c, s] = r.balanced
        arrays["minimal"][c, s] = r.minimal
        arrays["status_code"][c, s] = ROW_STATUSES.index(r.status)
        arrays["distance"][c, s] = r.distance_rel
        arrays["forces"][c, s] = r.forces
        arrays["forces_l1"][c, s] = np.nan if r.l1 is None else r.l1.forces
        arrays["cost_l2"][c, s] = r.cost_l2
        arrays["cost_l1"][c, s] = r.cost_l1
        arrays["margin"][c, s] = r.margin
        arrays["margin_arms"][c, s] = r.margin_arms
        arrays["residual"][c, s] = r.residual_Nm
        arrays["certificate"][c, s] = np.nan if r.certificate is None else r.certificate
        arrays["certificate_gap"][c, s] = r.certificate_gap_Nm
        arrays["certificate_ok"][c, s] = r.certificate_ok
        arrays["offaxis_deg"][c, s] = r.offaxis_deg


def tested_mask(cands) -> np.ndarray:
    """(63,) bool: the subsets of ``cands`` (canonical tuples)."""
    mask = np.zeros(63, dtype=bool)
    mask[[INDEX[c] for c in cands]] = True
    return mask


# --- rows ------------------------------------------------------------------------------
def _check_base(base) -> None:
    if not isinstance(base, dict):
        raise InputError(f"base must be a dict of the case's columns ({', '.join(BASE_COLUMNS)}), got {base!r}")
    missing = [k for k in BASE_COLUMNS if k not in base]
    extra = [k for k in base if k not in BASE_COLUMNS and k not in LOAD_BASE]
    if missing or extra:
        raise InputError("base must give exactly the case's columns "
                         + (f"(missing: {', '.join(missing)})" if missing else "")
                         + (f"(unknown: {', '.join(map(str, extra))})" if extra else ""))


def batch_rows(batch: SearchResult, i: int, *, base: dict, max_size: int = N_MUSCLES, subsets=None) -> list[dict]:
    """The SEARCH rows of target ``i`` of a search (keys exactly :data:`SEARCH_COLUMNS`), cheaply
    (plain Python values, one dict per row).

    Args:
        batch: a SearchResult (:func:`~eomopt.analysis.search_exact.search_many`'s, say).
        i: the target's index.
        base: the case's columns: problem, motion, yaw_deg, pitch_deg, roll_deg, hill,
            target_x_Nm, target_y_Nm, target_z_Nm, problem_path, problem_sha256 (and optionally
            load, load_{x,y,z}_Nm; default the inertial load).
        max_size, subsets: the subsets reported (as :func:`~eomopt.analysis.search.search_subsets`).

    Raises:
        InputError: bad base, target index, max_size or subsets, or hill not matching the batch.
    """
    if not isinstance(batch, SearchResult):
        raise InputError(f"batch must be a SearchResult (search_many's result), got {type(batch).__name__}")
    n = len(batch)
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < n:
        raise InputError(f"case index must be an integer in 0..{n - 1}, got {i!r}")
    _check_base(base)
    if bool(base["hill"]) != bool(batch.bounded):
        raise InputError(f"base says hill={base['hill']!r} but the batch was searched "
                         f"{'with' if batch.bounded else 'without'} force bounds")
    return _case_rows(batch, int(i), base, [INDEX[c] for c in candidates(subsets, max_size)])


def _case_rows(batch: SearchResult, i: int, base: dict, idx) -> list[dict]:
    """The rows of subsets ``idx`` of target ``i`` from the arrays (the one row builder)."""
    head = (base["problem"], base["motion"], base["yaw_deg"], base["pitch_deg"], base["roll_deg"], base["hill"],
            base["target_x_Nm"], base["target_y_Nm"], base["target_z_Nm"], *load_values(base))
    tail = (base["problem_path"], base["problem_sha256"])
    status = [ROW_STATUSES[k] for k in batch.status_code[i].tolist()]
    bal, mini = batch.balanced[i].tolist(), batch.minimal[i].tolist()
    cost2, cost1 = batch.cost_l2[i].tolist(), batch.cost_l1[i].tolist()
    margin, marms, dist = batch.margin[i].tolist(), batch.margin_arms[i].tolist(), batch.distance[i].tolist()
    res, offa = batch.residual[i], batch.offaxis_deg[i]
    res_n, res_l = np.hypot.reduce(res, axis=1).tolist(), res.tolist()
    off_n, off_l = np.hypot.reduce(offa, axis=1).tolist(), offa.tolist()
    forces, forces1 = batch.forces[i].tolist(), batch.forces_l1[i].tolist()
    cert, gap, cok = batch.certificate[i].tolist(), batch.certificate_gap[i].tolist(), batch.certificate_ok[i].tolist()
    msg, lps, qp = batch.message[i].tolist(), batch.lp_solver[i].tolist(), batch.qp_solver[i].tolist()
    out = []
    for s in idx:
        values = (*head, LABELS[s], SIZES[s], status[s], bal[s], mini[s], cost2[s], cost1[s], margin[s], marms[s],
                  dist[s], res_n[s], *res_l[s], off_n[s], *off_l[s], *forces[s], *forces1[s], *cert[s], gap[s],
                  cok[s], lps[s], qp[s], *tail, msg[s])
        out.append(dict(zip(SEARCH_COLUMNS, values, strict=True)))
    return out


def _nan_last(v: float) -> float:
    return math.inf if not math.isfinite(v) else v


# --- arguments -------------------------------------------------------------------------
def check_max_size(max_size) -> int:
    """The largest subset size, validated (1..6)."""
    if isinstance(max_size, bool) or not isinstance(max_size, (int, np.integer)) or not 1 <= max_size <= 6:
        raise InputError(f"max_size must be an integer from 1 to 6, got {max_size!r}")
    return int(max_size)


def proper_subsets(sub) -> list[tuple[int, ...]]:
    """Every non-empty proper subset of ``sub``."""
    return [c for k in range(1, len(sub)) for c in combinations(sub, k)]


def candidates(subsets, max_size) -> list[tuple[int, ...]]:
    """The subsets to test: all of size <= max_size, or the given ones (validated)."""
    max_size = check_max_size(max_size)
    if subsets is None:
        return [c for k in range(1, max_size + 1) for c in combinations(range(N_MUSCLES), k)]
    if isinstance(subsets, str):
        subsets = [subsets]
    out = []
    for s in subsets:
        if isinstance(s, str) or (isinstance(s, Iterable) and all(isinstance(m, str) for m in s)):
            idx = parse_muscles(s)
        else:
            try:
                idx = tuple(sorted(int(i) for i in s))
            except (TypeError, ValueError):
                raise InputError(f"a subset must be muscle names or indices, got {s!r}") from None
            if not idx:
                raise InputError("empty muscle set; name at least one of " + ", ".join(MUSCLES))
            if len(set(idx)) != len(idx) or not all(0 <= i < N_MUSCLES for i in idx):
                raise InputError(f"muscle indices must be distinct and in 0..5, got {s!r}")
        if idx not in out:
            out.append(idx)
    if not out:
        raise InputError("no subset to test")
    return sorted(out, key=lambda t: (len(t), t))
