"""The records of a muscle-set search and the one builder of its table rows.

The definitions (balance, minimality, margins, certificates, off-axis rotation) are in
:mod:`eomopt.analysis.search`. Both engines of the search (the exact batched engine,
:mod:`eomopt.analysis.search_exact`, and the LP + ForceSolver path,
:mod:`eomopt.analysis.search_lp`) fill these records, and every row of the SEARCH table
is built by :func:`search_row`, so the two give rows of the same form.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from eomopt.analysis.balance import DEFAULT_LP_SOLVER
from eomopt.checks import check_rtol, safe_norm  # noqa: F401 - part of this module's API
from eomopt.errors import InputError
from eomopt.formulations.problem import ForceProblem
from eomopt.model.muscles import MUSCLES, N_MUSCLES, parse_muscles, subset_label
from eomopt.model.source import ProblemSource
from eomopt.tables import SEARCH, SOURCE_COLUMNS, TARGET_COLUMNS

#: Default relative tolerance of the balance test, on d_S (see eomopt.analysis.search).
DEFAULT_RTOL = 1e-9
#: Default QP/LP solvers of l2, l1, nnls on the ``lp`` engine, tried in turn until one
#: succeeds: DAQP first (an active-set solver, about 10x faster than cvxpy + Clarabel on
#: these 6-variable problems, see reports/benchmarks.md), then PIQP and Clarabel.
DEFAULT_QP_SOLVERS = ("qpsolvers:daqp", "qpsolvers:piqp", "clarabel")
DEFAULT_QP_SOLVER = DEFAULT_QP_SOLVERS[0]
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


def load_values(base: dict) -> tuple:
    """(load, load_x_Nm, load_y_Nm, load_z_Nm) of a case's base columns (default: the inertial load)."""
    return tuple(base.get(k, v) for k, v in LOAD_BASE.items())

#: Row statuses: the subset was settled; unbalanced but the certificate failed its
#: check; a solver failed (the row says which). An ``error`` row is never balanced.
ROW_STATUSES = ("ok", "unproven", "error")

_NAN3 = (math.nan,) * 3
_NAN6 = (math.nan,) * N_MUSCLES


def check_engine(engine) -> str:
    """The engine name, validated."""
    if not isinstance(engine, str) or engine.strip().lower() not in ENGINES:
        raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    return engine.strip().lower()


# --- results ------------------------------------------------------------------------
@dataclass(frozen=True)
class SubsetResult:
    """The verdict on one muscle set.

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
        balance_solver: the solver that settled the row (``exact`` or the LP's, lower
            case); empty: the SearchResult's ``lp_solver``.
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


@dataclass(frozen=True)
class SearchResult:
    """Every tested subset for one (problem, target, orientation, bounds).

    Attributes:
        problem: the model's name.
        motion: primitive motion name, or None for a torque vector.
        problem_data: the ForceProblem of the full muscle set (G, T, bounds, orientation).
        hill: Hill bounds on.
        inertia: globe inertia (kg·m²).
        rtol: tolerance of the balance test.
        subsets: one SubsetResult per tested subset, by size then canonical order.
        elapsed_s: wall time of the search (s).
        lp_solver: balance-test solver (``exact`` for the exact engine); qp_solver: first
            solver of the l2/l1/nnls chain (``exact`` for the exact engine).
        source: the problem file and its SHA-256 (empty for a model changed in memory).
        engine: ``exact`` or ``lp``: the engine asked for (rows record the solver that
            settled them: the rows the exact engine left unsettled are settled again by the
            LP path, and the rows of such a target say which path settled them).
    """

    problem: str
    motion: str | None
    problem_data: ForceProblem
    hill: bool
    inertia: float
    rtol: float
    subsets: tuple[SubsetResult, ...]
    elapsed_s: float = 0.0
    lp_solver: str = DEFAULT_LP_SOLVER
    qp_solver: str = DEFAULT_QP_SOLVER
    source: ProblemSource = field(default_factory=ProblemSource)
    engine: str = DEFAULT_ENGINE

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
        """The case's columns of every row (:data:`BASE_COLUMNS`)."""
        yaw, pitch, roll = self.problem_data.fick_deg
        return {
            "problem": self.problem, "motion": self.motion or "torque",
            "yaw_deg": float(yaw), "pitch_deg": float(pitch), "roll_deg": float(roll), "hill": bool(self.hill),
            "target_x_Nm": float(self.torque[0]), "target_y_Nm": float(self.torque[1]),
            "target_z_Nm": float(self.torque[2]), **self.source.row(),
            "load": self.problem_data.load, **{f"load_{a}_Nm": float(v) for a, v in zip("xyz",
                                                                                    self.problem_data.load_torque)},
        }

    def to_frame(self):
        """One row per subset: the table ``eomopt search --output`` writes (:data:`eomopt.tables.SEARCH`)."""
        return SEARCH.frame(self.rows())

    def rows(self) -> list[dict]:
        """One dict per subset, keys exactly :data:`SEARCH_COLUMNS`."""
        base = self.base_row()
        lp_solver = self.lp_solver.lower()
        out = []
        for s in self.subsets:
            l1 = _NAN6 if s.l1 is None else tuple(map(float, s.l1.forces))
            cert = _NAN3 if s.certificate is None else tuple(map(float, s.certificate))
            out.append(search_row(
                base, s.label, s.size, s.status, s.balanced, s.minimal, s.cost_l2, s.cost_l1, s.margin,
                s.margin_arms, s.distance_rel, tuple(map(float, s.residual_Nm)), tuple(map(float, s.offaxis_deg)),
                tuple(map(float, s.forces)), l1, cert, s.certificate_gap_Nm, s.certificate_ok,
                s.balance_solver or lp_solver, s.solver, s.message))
        return out


def search_row(base: dict, label, size, status, balanced, minimal, cost_l2, cost_l1, margin, margin_arms,
               distance, residual, offaxis, forces, forces_l1, certificate, gap, certificate_ok, lp_solver,
               qp_solver, message) -> dict:
    """One SEARCH row (keys exactly :data:`SEARCH_COLUMNS`) from plain Python values.

    ``residual``, ``offaxis``, ``certificate`` are 3-tuples, ``forces``, ``forces_l1``
    6-tuples of floats; the norms are taken with hypot (no overflow or underflow).
    """
    values = (
        base["problem"], base["motion"], base["yaw_deg"], base["pitch_deg"], base["roll_deg"], base["hill"],
        base["target_x_Nm"], base["target_y_Nm"], base["target_z_Nm"], *load_values(base),
        label, size, status, bool(balanced), bool(minimal), float(cost_l2), float(cost_l1), float(margin),
        float(margin_arms), float(distance), _hypot3(residual), *residual, _hypot3(offaxis), *offaxis,
        *forces, *forces_l1, *certificate, float(gap), bool(certificate_ok), lp_solver, qp_solver,
        base["problem_path"], base["problem_sha256"], message,
    )
    return dict(zip(SEARCH_COLUMNS, values, strict=True))


def _hypot3(v) -> float:
    return float(np.hypot.reduce(np.asarray(v, dtype=float)))


def _nan_last(v: float) -> float:
    return math.inf if not math.isfinite(v) else v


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
