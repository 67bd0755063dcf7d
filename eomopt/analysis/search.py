r"""Exhaustive muscle-set search with certificates (issue 3).

For a torque target T (N·m) at an eye orientation, every non-empty subset S of the six
muscles (63 of them, or those of at most ``max_size`` muscles) is tested.

Balance. S *balances* T when some forces F supported on S, inside the force box B_S
(F_i >= 0, or the Hill bounds l_i <= F_i <= u_i when they are on; F_i = 0 outside S),
give G F = T. Numerically S balances T when the linear programme

.. math::

    d_S \;=\; \min_{F \in B_S} \frac{\lVert G F - T \rVert_\infty}{\lVert T \rVert_2}

has d_S <= rtol (default 1e-9). The LP is built once per process with cvxpy Parameters
and solved by HiGHS (a simplex method: vertex solutions and exact duals). A balanced S
is *minimal* when no proper subset of S balances T. (Without Hill bounds a superset of a
balanced set balances too; with Hill bounds it need not, because a muscle added to S
must pull at least its passive force l_i: minimality is checked against every proper
subset, not only against the sets one muscle smaller.)

Forces and costs of balanced sets. The ``l2`` forces (min ‖F‖², cost in N²) and the
``l1`` forces (min Σ F_i, cost in N) on S, both through :class:`ForceSolver`.

Margin. For a balanced S, with Z_S = {G F : F ∈ B_S} (a cone without Hill bounds, a
zonotope with them),

.. math::

    \mathrm{margin}_S \;=\; \frac{\operatorname{dist}(T,\ \mathbb{R}^3 \setminus Z_S)}{\lVert T \rVert}
    \;=\; \min_{\nu} \frac{h_S(\nu) - \nu \cdot T}{\lVert T \rVert},
    \qquad h_S(\nu) = \sum_{i \in S} \max(l_i\, \nu\cdot g_i,\; u_i\, \nu\cdot g_i),

the minimum taken over the unit facet normals ν = ±(g_i × g_j)/|g_i × g_j|, i, j ∈ S:
the radius, relative to |T|, of the largest ball around T that S still balances, i.e.
the largest relative error of the target torque that the set tolerates. It is 0 when
the g_i (i ∈ S) span less than R³ (Z_S is flat), at most 1 for a cone other than R³
(0 is on its boundary) and +inf when the cone is all of R³. For a 3-muscle set without
Hill bounds it is min_i F_i / ‖(G_S^{-1})_{i,:}‖ / |T|, a force share weighted by how
well the muscles are conditioned.

The torque margin does not say how robust the balance is to errors of the *moment
arms* (the geometry, the eye orientation): a set whose forces largely cancel (large F,
small T) breaks under a small change of G although T sits deep inside its cone, and a
set whose cone is all of R³ has margin +inf yet may stop spanning R³ when G changes. So
a second margin is reported, the largest relative error of the moment columns that S
tolerates:

.. math::

    \mathrm{margin\_arms}_S \;=\; \min_{\lVert y\rVert = 1,\ y\cdot T \ge 0}\ \max_{i\in S}\ y\cdot\hat g_i,
    \qquad \hat g_i = g_i / \lVert g_i \rVert .

Every G' with ‖g'_i − g_i‖ < margin_arms ‖g_i‖ for all i ∈ S still balances T with
F >= 0 on S, and some G' at that distance does not (by Farkas' lemma, G' fails exactly
when some unit y with y·T > 0 has y·g'_i <= 0 for all i, and the worst perturbation is
g'_i = g_i − ε ‖g_i‖ y). It lies in [0, 1], is 0 on the boundary, and is computed
exactly by :func:`arm_margin` from the finitely many critical points of the min-max on the
sphere. It concerns the cone (Hill bounds ignored).

Certificates of unbalanced sets. The dual of the LP gives a direction y with

* without Hill bounds (a Farkas certificate): y·T > 0 and y·g_i <= 0 for every i in S,
  so y·(G F) <= 0 < y·T for every F >= 0 on S;
* with Hill bounds (the LP dual): y·T > h_S(y), so y·(G F) <= h_S(y) < y·T for every
  F ∈ B_S.

Either way, with |y| = 1 the gap y·T − h_S(y) (N·m; h_S = 0 for a Farkas certificate)
is a proven lower bound on |G F − T| over B_S. The dual vertex has y·g_i = 0 (to
rounding) for the muscles of the nearest point; :func:`_tilt` turns those into strict
inequalities (y·g_i <= −1e-6 |g_i| or so) so that the check needs no tolerance.
:func:`verify_certificate` re-checks each one with plain numpy.

Residual and off-axis rotation of unbalanced sets. The ``nnls`` forces (min ‖G F − T‖²
over B_S) leave the residual torque r = G F − T; along the paper's trajectory (constant
torque for t = 0.1 s from rest, globe inertia I = (2/5) M R²) its part perpendicular to
the target axis turns the eye off-axis by

.. math::

    \theta_{\mathrm{off}} = \frac{\lVert r_\perp \rVert\, t^2}{2 I},
    \qquad r_\perp = r - (r\cdot\hat T)\hat T,

reported in degrees, with the signed components about x, y and z (counter-clockwise
about +x/+y/+z positive; −z is clockwise, the abduction direction).

Every row of :meth:`SearchResult.rows` follows :data:`SEARCH_COLUMNS`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from eomopt.analysis.balance import (  # noqa: F401 - part of this module's public API
    DEFAULT_LP_SOLVER,
    LP_OPTIONS,
    RANK_RTOL,
    BalanceLP,
    BlockBalanceLP,
    _tilt,
    arm_margin,
    balance_margin,
    offaxis_rotation,
    support_value,
    verify_certificate,
)
from eomopt.errors import InputError
from eomopt.formulations import get_formulation
from eomopt.formulations.problem import ForceProblem, force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import MUSCLES, N_MUSCLES, parse_muscles, subset_label, subset_mask
from eomopt.model.source import ProblemSource, problem_source
from eomopt.solvers.engine import ForceSolver
from eomopt.tables import FORCE_COLUMNS, SEARCH

logger = logging.getLogger(__name__)

#: Default relative tolerance of the balance test, on d_S (see module docstring).
DEFAULT_RTOL = 1e-9
#: Default QP/LP solvers of l2, l1, nnls, tried in turn until one succeeds: DAQP first (an
#: active-set solver, about 10x faster than cvxpy + Clarabel on these 6-variable problems,
#: see reports/benchmarks.md), then PIQP and Clarabel as fallbacks.
DEFAULT_QP_SOLVERS = ("qpsolvers:daqp", "qpsolvers:piqp", "clarabel")
DEFAULT_QP_SOLVER = DEFAULT_QP_SOLVERS[0]

L1_FORCE_COLUMNS = [f"force_l1_{m}_N" for m in MUSCLES]
RESIDUAL_COLUMNS = [f"residual_{a}_Nm" for a in "xyz"]
OFFAXIS_COLUMNS = [f"offaxis_{a}_deg" for a in "xyz"]
CERTIFICATE_COLUMNS = [f"certificate_{a}" for a in "xyz"]

#: One row per (problem, motion, orientation, subset), declared in :data:`eomopt.tables.SEARCH`.
#: ``force_*_N`` are the l2 forces of a balanced set and the nnls forces of an
#: unbalanced one; ``force_l1_*_N``, ``cost_*``, ``margin*`` are set for balanced sets
#: only, ``certificate_*`` for unbalanced ones only (NaN otherwise). ``residual_*_Nm`` is
#: r = G F − T of those forces and ``offaxis_*_deg`` the rotation its off-axis part
#: causes over the paper's 0.1 s trajectory. ``distance_rel`` is the balance LP's d_S.
SEARCH_COLUMNS = SEARCH.names

#: Row statuses: the subset was settled; unbalanced but the certificate failed its
#: check; a solver failed (the row says which).
ROW_STATUSES = ("ok", "unproven", "error")


# --- results ------------------------------------------------------------------------
@dataclass(frozen=True)
class SubsetResult:
    """The verdict on one muscle set.

    Attributes:
        subset: canonical indices of S.
        status: ``ok``, ``unproven`` (unbalanced, certificate failed its check) or ``error``.
        balanced: S balances T (d_S <= rtol).
        minimal: balanced and no proper subset balances.
        distance_rel: d_S, the balance LP's value (dimensionless).
        margin: see module docstring (dimensionless); NaN for unbalanced sets.
        margin_arms: the moment-arm margin (dimensionless); NaN for unbalanced sets.
        l2, l1: the ForceSolver Solutions on S (balanced sets), else None.
        nnls: the ForceSolver nnls Solution on S (unbalanced sets), else None.
        certificate: unit vector y (unbalanced sets), else None.
        certificate_gap_Nm: y·T − h_S(y) (N·m), a lower bound on |G F − T|; NaN if none.
        certificate_ok: the certificate passed :func:`verify_certificate`.
        residual_Nm: r = G F − T (N·m), shape (3,), of the l2 forces (balanced) or of
            the nnls forces (unbalanced).
        offaxis_deg: signed off-axis rotation about x, y, z after 0.1 s (deg), shape (3,).
        message: why the status is what it is.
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
        return float(np.linalg.norm(self.offaxis_deg))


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
        lp_solver: balance-LP solver; qp_solver: first solver of the l2/l1/nnls chain.
        source: the problem file and its SHA-256 (empty for a model changed in memory).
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

    def rows(self) -> list[dict]:
        """One dict per subset, keys exactly :data:`SEARCH_COLUMNS`."""
        yaw, pitch, roll = self.orientation.fick()
        base = {
            "problem": self.problem, "motion": self.motion or "torque",
            "yaw_deg": float(yaw), "pitch_deg": float(pitch), "roll_deg": float(roll), "hill": bool(self.hill),
            "target_x_Nm": float(self.torque[0]), "target_y_Nm": float(self.torque[1]),
            "target_z_Nm": float(self.torque[2]), **self.source.row(),
        }
        out = []
        for s in self.subsets:
            row = dict(base)
            row.update(muscles=s.label, size=s.size, status=s.status, balanced=bool(s.balanced),
                       minimal=bool(s.minimal), cost_l2=s.cost_l2, cost_l1=s.cost_l1, margin=float(s.margin),
                       margin_arms=float(s.margin_arms),
                       distance_rel=float(s.distance_rel), residual_Nm=float(np.linalg.norm(s.residual_Nm)))
            row.update(zip(RESIDUAL_COLUMNS, map(float, s.residual_Nm)))
            row["offaxis_deg"] = s.offaxis_total_deg
            row.update(zip(OFFAXIS_COLUMNS, map(float, s.offaxis_deg)))
            row.update(zip(FORCE_COLUMNS, map(float, s.forces)))
            l1 = s.l1.forces if s.l1 is not None else np.full(N_MUSCLES, np.nan)
            row.update(zip(L1_FORCE_COLUMNS, map(float, l1)))
            cert = s.certificate if s.certificate is not None else np.full(3, np.nan)
            row.update(zip(CERTIFICATE_COLUMNS, map(float, cert)))
            row.update(certificate_gap_Nm=float(s.certificate_gap_Nm), certificate_ok=bool(s.certificate_ok),
                       lp_solver=self.lp_solver.lower(), qp_solver=_solver_of(s), message=s.message)
            out.append({k: row[k] for k in SEARCH_COLUMNS})
        return out


def _solver_of(s: SubsetResult) -> str:
    sol = s.l2 if s.balanced else s.nnls
    return "" if sol is None else sol.solver


def _nan_last(v: float) -> float:
    return math.inf if not math.isfinite(v) else v


# --- the search ---------------------------------------------------------------------
class SubsetSearcher:
    """The LPs and ForceSolvers of a search, built once and re-used for every target.

    Args:
        lp_solver: cvxpy name of the balance-LP solver (default HiGHS).
        qp_solver: ForceSolver solver (or solvers, tried in turn until one succeeds) of the
            l2, l1 and nnls problems; default DAQP, then PIQP, then Clarabel.
    """

    def __init__(self, lp_solver: str = DEFAULT_LP_SOLVER, qp_solver: str | Iterable[str] = DEFAULT_QP_SOLVERS):
        self.lp_solver = lp_solver.upper()
        chain = [qp_solver] if isinstance(qp_solver, str) else list(qp_solver)
        if not chain:
            raise InputError("give at least one QP solver")
        self.qp_solver = chain[0]
        self._lps: dict[bool, BalanceLP] = {}
        self._blocks: dict[bool, BlockBalanceLP] = {}
        self._chains = {f: [ForceSolver(f, s) for s in chain] for f in ("l2", "l1", "nnls")}

    def _force(self, formulation: str, problem):
        """Solve with the first solver of the chain that succeeds (the last failure otherwise)."""
        sol = None
        for fs in self._chains[formulation]:
            sol = fs.solve(problem)
            if sol.ok:
                return sol
            logger.info("%s/%s on %s: %s %s; trying the next solver", formulation, fs.solver_name,
                        subset_label(np.flatnonzero(problem.active)), sol.status, sol.message)
        return sol

    def _block(self, bounded: bool) -> BlockBalanceLP:
        if bounded not in self._blocks:
            self._blocks[bounded] = BlockBalanceLP(bounded, self.lp_solver)
        return self._blocks[bounded]

    def _lp(self, bounded: bool) -> BalanceLP:
        if bounded not in self._lps:
            self._lps[bounded] = BalanceLP(bounded, self.lp_solver)
        return self._lps[bounded]

    def search(self, model: EyeModel, *, motion=None, torque=None, orientation=None, hill=False,
               max_size=N_MUSCLES, rtol=DEFAULT_RTOL, subsets=None, magnitude=None) -> SearchResult:
        """See :func:`search_subsets`."""
        start = time.perf_counter()
        rtol = _check_rtol(rtol)
        if isinstance(max_size, bool) or not isinstance(max_size, (int, np.integer)) or not 1 <= max_size <= 6:
            raise InputError(f"max_size must be an integer from 1 to 6, got {max_size!r}")
        if torque is not None and motion is None:
            t = np.asarray(torque, dtype=float)
            if t.shape != (3,) or not np.all(np.isfinite(t)):
                raise InputError(f"torque must be 3 finite numbers (N·m), got {torque!r}")
            if not np.linalg.norm(t) > 0:
                raise InputError("torque is zero: every muscle set balances it with F = 0; give a non-zero torque")
        if motion is not None and not isinstance(motion, str):
            raise InputError(f"motion must be a name, one of {', '.join(MOTIONS)}, got {motion!r}")
        base = force_problem(model, motion=motion, torque=torque, magnitude=magnitude,
                             orientation=orientation, hill=hill)
        if motion is not None:
            base = dataclasses.replace(base, motion=str(motion).strip().lower())
        candidates = _candidates(subsets, max_size)
        bounded = bool(hill)
        lower = base.lower if bounded else None
        upper = base.upper if bounded else None
        try:
            lp = self._block(bounded).solve(base.G, base.torque, base.lower, base.upper)
        except Exception as exc:  # fall back to one LP per subset
            logger.warning("block balance LP failed (%s); solving one LP per subset", exc)
            lp = {}
        results: dict[tuple[int, ...], SubsetResult] = {}
        for sub in candidates:
            results[sub] = self._one(base, sub, bounded, lower, upper, rtol, model.inertia, lp.get(sub))
        balanced = {s for s, r in results.items() if r.balanced}
        final = []
        for sub in candidates:
            r = results[sub]
            if r.balanced:
                proper = [o for o in balanced if o != sub and set(o) < set(sub)]
                untested = [o for o in _proper_subsets(sub) if o not in results]
                minimal = not proper
                msg = r.message
                if minimal and untested:
                    msg = (msg + "; " if msg else "") + "minimality judged among tested subsets only"
                r = dataclasses.replace(r, minimal=minimal, message=msg)
            final.append(r)
        elapsed = time.perf_counter() - start
        logger.info("searched %d subsets of %s (%s) in %.3f s", len(final), model.name, motion or "torque", elapsed)
        return SearchResult(problem=model.name, motion=base.motion, problem_data=base, hill=bool(hill),
                            inertia=model.inertia, rtol=rtol, subsets=tuple(final), elapsed_s=elapsed,
                            lp_solver=self.lp_solver, qp_solver=self.qp_solver, source=problem_source(model))

    def _one(self, base, sub, bounded, lower, upper, rtol, inertia, lp=None) -> SubsetResult:
        """Settle one subset (``lp`` = its (d_S, y) from the block LP, if solved there).

        Any failure becomes a row with status ``error``.
        """
        mask = subset_mask(sub)
        try:
            if lp is not None:
                dist, y = lp
            else:
                dist, _, y = self._lp(bounded).solve(base.G, base.torque, base.lower, base.upper, mask)
        except Exception as exc:  # a solver failure is a result, never a crash
            logger.warning("balance LP failed for %s: %s", subset_label(sub), exc)
            return SubsetResult(sub, "error", False, message=f"balance LP: {type(exc).__name__}: {exc}"[:300])
        problem = dataclasses.replace(base, active=mask)
        if dist <= rtol:
            return self._balanced(problem, sub, dist, lower, upper, inertia)
        return self._unbalanced(problem, sub, dist, y, bounded, lower, upper, inertia)

    def _balanced(self, problem, sub, dist, lower, upper, inertia) -> SubsetResult:
        l2 = self._force("l2", problem)
        l1 = self._force("l1", problem)
        margin = balance_margin(problem.G, problem.torque, sub, lower, upper)
        status, msgs = "ok", []
        for sol in (l2, l1):
            if not sol.ok:
                msgs.append(f"{sol.formulation}: {sol.status} {sol.message}".strip())
        if msgs:
            status = "error"
        if margin < -1e-6:
            msgs.append(f"balance LP and facet margin disagree (margin {margin:.2e})")
        margin_arms = arm_margin(problem.G, problem.torque, sub)
        residual = (problem.G @ l2.forces - problem.torque) if l2.ok else np.full(3, np.nan)
        off = offaxis_rotation(residual, problem.torque, inertia) if l2.ok else np.full(3, np.nan)
        return SubsetResult(sub, status, True, distance_rel=dist, margin=margin, margin_arms=margin_arms, l2=l2, l1=l1,
                            residual_Nm=residual, offaxis_deg=off, message="; ".join(msgs))

    def _unbalanced(self, problem, sub, dist, y, bounded, lower, upper, inertia) -> SubsetResult:
        msgs = []
        if not bounded:
            y = _tilt(problem.G[:, list(sub)], y, problem.torque)
        ny = float(np.linalg.norm(y))
        y = y / ny if ny > 0 else y
        ok, gap = verify_certificate(problem.G, problem.torque, y, sub, lower, upper)
        status = "ok" if ok else "unproven"
        if not ok:
            msgs.append(f"certificate failed its check (gap {gap:.3e} N·m)")
        nnls = self._force("nnls", problem)
        if nnls.ok:
            residual = problem.G @ nnls.forces - problem.torque
            off = offaxis_rotation(residual, problem.torque, inertia)
        else:
            residual, off = np.full(3, np.nan), np.full(3, np.nan)
            msgs.append(f"nnls: {nnls.status} {nnls.message}".strip())
            status = "error"
        return SubsetResult(sub, status, False, distance_rel=dist, nnls=nnls, certificate=y,
                            certificate_gap_Nm=gap, certificate_ok=ok, residual_Nm=residual, offaxis_deg=off,
                            message="; ".join(msgs))


def _check_rtol(rtol) -> float:
    try:
        value = float(rtol)
    except (TypeError, ValueError):
        raise InputError(f"rtol must be a number, got {rtol!r}") from None
    if not (math.isfinite(value) and 0 < value < 1):
        raise InputError(f"rtol must be a number between 0 and 1 (exclusive), got {rtol!r}")
    return value


def _proper_subsets(sub) -> list[tuple[int, ...]]:
    return [c for k in range(1, len(sub)) for c in combinations(sub, k)]


def _candidates(subsets, max_size) -> list[tuple[int, ...]]:
    """The subsets to test: all of size <= max_size, or the given ones (validated)."""
    if subsets is None:
        return [c for k in range(1, max_size + 1) for c in combinations(range(N_MUSCLES), k)]
    if isinstance(subsets, str):
        subsets = [subsets]
    out = []
    for s in subsets:
        if isinstance(s, str) or (isinstance(s, Iterable) and all(isinstance(m, str) for m in s)):
            idx = parse_muscles(s)
        else:
            idx = tuple(sorted(int(i) for i in s))
            if not idx:
                raise InputError("empty muscle set; name at least one of " + ", ".join(MUSCLES))
            if len(set(idx)) != len(idx) or not all(0 <= i < N_MUSCLES for i in idx):
                raise InputError(f"muscle indices must be distinct and in 0..5, got {s!r}")
        if idx not in out:
            out.append(idx)
    if not out:
        raise InputError("no subset to test")
    return sorted(out, key=lambda t: (len(t), t))


_LOCAL = threading.local()


def default_searcher() -> SubsetSearcher:
    """This thread's SubsetSearcher with the default solvers (built on first use)."""
    searcher = getattr(_LOCAL, "searcher", None)
    if searcher is None:
        searcher = _LOCAL.searcher = SubsetSearcher()
    return searcher


def search_subsets(model: EyeModel, *, motion: str | None = None, torque=None, orientation=None,
                   hill: bool = False, max_size: int = N_MUSCLES, rtol: float = DEFAULT_RTOL,
                   subsets=None, magnitude: float | None = None,
                   searcher: SubsetSearcher | None = None) -> SearchResult:
    """Test every muscle subset (up to ``max_size`` muscles) against one torque target.

    Args:
        model: the eye model.
        motion: primitive motion name (exclusive with ``torque``); the torque is I α
            along its axis (10° in 0.1 s from rest) unless ``magnitude`` is given.
        torque: torque vector T (N·m), non-zero.
        orientation: Orientation or Fick angles (yaw, pitch, roll) in degrees.
        hill: apply the Hill force bounds at the orientation.
        max_size: largest subset size tested (1..6).
        rtol: tolerance of the balance test on d_S (see module docstring).
        subsets: test only these subsets (``"SO+IR"``, name lists or index tuples).
        magnitude: torque magnitude (N·m).
        searcher: a SubsetSearcher (other solvers); default this thread's shared one.

    Returns:
        A SearchResult; failed subsets appear as rows with status ``error``.

    Raises:
        InputError: unknown motion or muscle, empty subset, zero or non-finite torque,
            non-finite orientation, bad max_size or rtol.
    """
    return (searcher or default_searcher()).search(
        model, motion=motion, torque=torque, orientation=orientation, hill=hill, max_size=max_size, rtol=rtol,
        subsets=subsets, magnitude=magnitude,
    )


# --- mixed-integer cross-check ------------------------------------------------------
def _cached_solver(formulation, solver: str | None) -> ForceSolver:
    """This thread's ForceSolver for (formulation name or object, solver), built once."""
    cache = getattr(_LOCAL, "mip", None)
    if cache is None:
        cache = _LOCAL.mip = {}
    key = (formulation, solver)
    if key not in cache:
        cache[key] = ForceSolver(formulation, solver)
    return cache[key]


@dataclass(frozen=True)
class CrossCheck:
    """Enumeration against the ``cardinality`` MIQP and the ``fewest-muscles`` MILP.

    Attributes:
        min_size: fewest muscles by enumeration (None when nothing balances).
        miqp_support, milp_support: the sets the solvers chose (empty when infeasible).
        miqp_k: the smallest k for which the MIQP (Σ z <= k) was feasible, or None.
        miqp_cost_N2: the MIQP's ‖F‖² (N²); enum_cost_N2: the cheapest l2 cost among
            balanced sets of at most miqp_k muscles, by enumeration.
        agree: sizes agree and both chosen sets are minimal sets of the enumeration.
        message: what disagrees, if anything.
    """

    min_size: int | None
    miqp_support: tuple[int, ...]
    miqp_k: int | None
    miqp_cost_N2: float
    enum_cost_N2: float
    milp_support: tuple[int, ...]
    agree: bool
    message: str = ""


def cross_check(result: SearchResult, *, miqp_solver: str | None = None, milp_solver: str | None = None,
                tol: float = 1e-6) -> CrossCheck:
    """Check a full enumeration against the MIQP (SCIP) and MILP (HiGHS) formulations.

    The MIQP is solved with k = 1, 2, ... until it is feasible: that k must be the
    enumeration's minimal size, its set a minimal set of that size, and its cost the
    cheapest l2 cost of those sets (to ``tol`` relative). The MILP's set must be a
    minimal set of the minimal size.
    """
    base = result.problem_data
    minimal = {s.subset for s in result.minimal_sets()}
    min_size = result.min_size()
    msgs = []
    miqp_support, miqp_k, miqp_cost = (), None, float("nan")
    for k in range(1, N_MUSCLES + 1):
        sol = _cached_solver(get_formulation("cardinality", k=k), miqp_solver).solve(base)
        if sol.ok:
            miqp_support, miqp_k, miqp_cost = tuple(sol.support), k, float(sol.objective)
            break
    milp = _cached_solver("fewest-muscles", milp_solver).solve(base)
    milp_support = tuple(milp.support) if milp.ok else ()
    enum_cost = float("nan")
    if miqp_k is not None:
        costs = [s.cost_l2 for s in result.subsets if s.balanced and s.size <= miqp_k]
        enum_cost = min(costs) if costs else float("nan")
    if miqp_k != min_size:
        msgs.append(f"MIQP first feasible at k={miqp_k}, enumeration min size {min_size}")
    if min_size is not None:
        if len(miqp_support) != min_size or miqp_support not in minimal:
            msgs.append(f"MIQP set {subset_label(miqp_support)} is not a minimal set of size {min_size}")
        if len(milp_support) != min_size or milp_support not in minimal:
            msgs.append(f"MILP set {subset_label(milp_support)} is not a minimal set of size {min_size}")
        if not (abs(miqp_cost - enum_cost) <= tol * max(abs(enum_cost), 1e-300)):
            msgs.append(f"MIQP cost {miqp_cost:.6e} N² != enumeration {enum_cost:.6e} N²")
    elif miqp_support or milp_support:
        msgs.append("mixed-integer solvers found a set but enumeration found none")
    return CrossCheck(min_size, miqp_support, miqp_k, miqp_cost, enum_cost, milp_support, not msgs,
                      "; ".join(msgs))
