r"""Exhaustive muscle-set search with certificates (issue 3).

For a torque target T (N·m) at an eye orientation, every non-empty subset S of the six
muscles (63 of them, or those of at most ``max_size`` muscles) is tested.

Two engines compute what follows. ``exact`` (the default,
:mod:`eomopt.analysis.search_exact`) runs the exact batched engine
(:func:`eomopt.exact.search.search_batch`: all 63 subsets of many targets at once, about
microseconds per target), recomputes its residuals, bounds, costs and certificates, and
hands the rows it cannot settle to the LP path (every row of such a target says which path
settled it). ``lp``
(:mod:`eomopt.analysis.search_lp`) is the general path described below: a HiGHS balance
LP and ForceSolvers per subset, about 80 ms per target. They differ in one definition:
the exact engine's d_S is the 2-norm nnls residual over ‖T‖ instead of the ∞-norm LP
below (the two differ by at most a factor √3, which matters only for residuals within a
factor √3 of rtol), and it also counts as balanced a set whose residual is at the
rounding level of the torques its forces make (cancelling passive forces under a tiny T).
With ``subsets`` or ``max_size``, the exact engine still judges minimality against every
proper subset; the LP path against the tested ones (and says so). Both are invariant to
a positive scaling of a column of G (a muscle's strength) and to the magnitude of T
(torques of 1e160 or 1e-200 N·m give the sets of 1e-5 N·m): every test is on unit
columns and T / |T|, with norms by hypot, and the LP path's forces are solved in
column-normalised variables (:func:`eomopt.analysis.search_lp.normalised`) and checked
again in SI units. A zero torque is refused (every set balances
it with F = 0).

Balance. S *balances* T when some forces F supported on S, inside the force box B_S
(F_i >= 0, or the Hill bounds l_i <= F_i <= u_i when they are on; F_i = 0 outside S),
give G F = T. Numerically S balances T when the linear programme

.. math::

    d_S \;=\; \min_{F \in B_S} \frac{\lVert G F - T \rVert_\infty}{\lVert T \rVert_2}

has d_S <= rtol (default 1e-9). The LP (on unit columns) is built once per process with
cvxpy Parameters and solved by HiGHS (a simplex method: vertex solutions and exact duals). A balanced S
is *minimal* when no proper subset of S balances T. (Without Hill bounds a superset of a
balanced set balances too; with Hill bounds it need not, because a muscle added to S
must pull at least its passive force l_i: minimality is checked against every proper
subset, not only against the sets one muscle smaller.)

Forces and costs of balanced sets. The ``l2`` forces (min ‖F‖², cost in N²) and the
``l1`` forces (min Σ F_i, cost in N) on S, both through :class:`ForceSolver`. A set with
d_S <= rtol need not reach T exactly (T may lie outside its reachable set by up to rtol);
then no forces give G F = T, and its forces are those of its nearest point T* = G F_nnls
(the nnls forces of the set, below), which both engines use, with the residual G F − T
(within rtol, in the engine's norm of d_S) reported against T itself.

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
rounding) for the muscles of the nearest point; :func:`eomopt.checks.tilt` turns those into strict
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

Both engines return a :class:`SearchResult`: (N, 63, …) arrays over targets and subsets,
``result[i]`` the one-target view. Every row of :meth:`SearchResult.rows` and of
:func:`batch_rows` follows :data:`SEARCH_COLUMNS`. A row whose status is ``error`` (a
solver failed) is never balanced. For many targets at once, :func:`search_many` searches
stacked arrays (the exact engine, checked) and :func:`batch_rows` gives the rows of one
target with the case columns the caller supplies.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterable
from dataclasses import replace

import numpy as np

from eomopt.analysis.balance import (  # noqa: F401 - part of this module's public API
    DEFAULT_LP_SOLVER,
    BalanceLP,
    BlockBalanceLP,
    arm_margin,
    balance_margin,
    offaxis_rotation,
    verify_certificate,
)
from eomopt.analysis.search_exact import search_many  # noqa: F401 - part of this module's public API
from eomopt.analysis.search_lp import LPSearch
from eomopt.analysis.search_results import (  # noqa: F401 - part of this module's public API
    DEFAULT_ENGINE,
    DEFAULT_QP_SOLVERS,
    DEFAULT_RTOL,
    ENGINES,
    EXACT_SOLVER,
    ROW_STATUSES,
    SEARCH_COLUMNS,
    SearchResult,
    SubsetResult,
    batch_rows,
    candidates,
    check_engine,
    check_max_size,
    check_rtol,
    safe_norm,
)
from eomopt.errors import InputError
from eomopt.formulations.problem import ForceProblem, force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.mechanics.orbit import parse_load
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import N_MUSCLES
from eomopt.model.source import ProblemSource, problem_source

logger = logging.getLogger(__name__)


# --- the search ---------------------------------------------------------------------
class SubsetSearcher:
    """The engine of a search, with what it builds kept for the next target.

    Args:
        engine: ``exact`` (default: the exact batched engine, checked, with the LP path as
            fallback for the subsets it cannot settle) or ``lp`` (the balance LP and the
            ForceSolver chain for every subset).
        lp_solver: cvxpy name of the balance-LP solver of the LP path (default HiGHS).
        qp_solver: ForceSolver solver (or solvers, tried in turn until one succeeds) of the
            LP path's l2, l1 and nnls problems; default DAQP, then PIQP, then Clarabel.
    """

    def __init__(self, lp_solver: str = DEFAULT_LP_SOLVER, qp_solver: str | Iterable[str] = DEFAULT_QP_SOLVERS, *,
                 engine: str = DEFAULT_ENGINE):
        self.engine = check_engine(engine)
        self._lp_path = LPSearch(lp_solver, qp_solver)
        self.lp_solver = self._lp_path.lp_solver
        self.qp_solver = self._lp_path.qp_solver

    def search(self, model: EyeModel, *, motion=None, torque=None, orientation=None, hill=False,
               max_size=N_MUSCLES, rtol=DEFAULT_RTOL, subsets=None, magnitude=None,
               load: str = "inertial") -> SearchResult:
        """See :func:`search_subsets`."""
        rtol = check_rtol(rtol)
        load = parse_load(load)
        check_max_size(max_size)
        if torque is not None and motion is None:
            t = np.asarray(torque, dtype=float)
            if t.shape != (3,) or not np.all(np.isfinite(t)):
                raise InputError(f"torque must be 3 finite numbers (N·m), got {torque!r}")
            if not np.any(t != 0):
                raise InputError("torque is zero: every muscle set balances it with F = 0; give a non-zero torque")
        if motion is not None and not isinstance(motion, str):
            raise InputError(f"motion must be a name, one of {', '.join(MOTIONS)}, got {motion!r}")
        if load == "hold":
            if motion is not None or torque is not None or magnitude is not None:
                raise InputError("the hold load is static fixation at the orientation: give no motion, torque or "
                                 "magnitude")
            base = replace(force_problem(model, orientation=orientation, hill=hill, load="hold"), motion="hold")
        else:
            base = force_problem(model, motion=motion, torque=torque, magnitude=magnitude,
                                 orientation=orientation, hill=hill, load=load)
        if motion is not None:
            base = replace(base, motion=str(motion).strip().lower())
        return self.search_problem(base, hill=hill, inertia=model.inertia, max_size=max_size, rtol=rtol,
                                   subsets=subsets, name=model.name, source=problem_source(model))

    def search_problem(self, problem: ForceProblem, *, hill: bool = False, inertia: float | None = None,
                       max_size=N_MUSCLES, rtol=DEFAULT_RTOL, subsets=None, name: str = "",
                       source: ProblemSource | None = None) -> SearchResult:
        """Search a ForceProblem (its G, T and, with ``hill``, its bounds; its ``active`` is ignored).

        Args:
            problem: the ForceProblem (G N·m per unit F, T N·m, bounds N, orientation).
            hill: use the problem's bounds (else the cone F >= 0).
            inertia: globe inertia (kg·m²) for the off-axis rotation; None: NaN.
            max_size, rtol, subsets: as :func:`search_subsets`.
            name, source: the model's name and problem file, for the rows.
        """
        start = time.perf_counter()
        if not isinstance(problem, ForceProblem):
            raise InputError(f"problem must be a ForceProblem, got {type(problem).__name__}")
        rtol = check_rtol(rtol)
        cands = candidates(subsets, max_size)
        if not np.any(problem.torque != 0):
            raise InputError("torque is zero: every muscle set balances it with F = 0; give a non-zero torque")
        if inertia is not None and not (np.isfinite(inertia) and inertia > 0):
            raise InputError(f"inertia must be positive and finite (kg·m²), got {inertia!r}")
        bounded = bool(hill)
        if self.engine == "exact":
            kw = dict(lower=problem.lower[None], upper=problem.upper[None]) if bounded else {}
            result = search_many(problem.G[None], problem.torque[None], rtol=rtol, inertia=inertia,
                                 max_size=max_size, subsets=subsets, lp=self._lp_path, **kw)
        else:
            result = self._lp_path.search(problem, cands, bounded=bounded, rtol=rtol, inertia=inertia)
        elapsed = time.perf_counter() - start
        logger.info("searched %d subsets of %s (%s, engine %s) in %.3f s", len(cands), name or "a problem",
                    problem.motion or "torque", self.engine, elapsed)
        return replace(result, problems=(problem,), names=(name,), sources=(source or ProblemSource(),),
                       inertia=np.array([np.nan if inertia is None else float(inertia)]), elapsed_s=elapsed)


_LOCAL = threading.local()


def default_searcher(engine: str = DEFAULT_ENGINE) -> SubsetSearcher:
    """This thread's SubsetSearcher of ``engine`` with the default solvers (built on first use)."""
    engine = check_engine(engine)
    searchers = getattr(_LOCAL, "searchers", None)
    if searchers is None:
        searchers = _LOCAL.searchers = {}
    if engine not in searchers:
        searchers[engine] = SubsetSearcher(engine=engine)
    return searchers[engine]


def search_subsets(model: EyeModel, *, motion: str | None = None, torque=None, orientation=None,
                   hill: bool = False, max_size: int = N_MUSCLES, rtol: float = DEFAULT_RTOL,
                   subsets=None, magnitude: float | None = None,
                   searcher: SubsetSearcher | None = None, engine: str | None = None,
                   load: str = "inertial") -> SearchResult:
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
        engine: ``exact`` (default) or ``lp``; with ``searcher``, it must be the searcher's.
        load: ``inertial`` (default, the paper's), ``orbital`` (the motion plus the orbit's elastic torque
            at the orientation) or ``hold`` (the orbit's elastic torque alone: static fixation; no motion or
            torque), :mod:`eomopt.mechanics.orbit`. Rows record it (``load``, ``load_{x,y,z}_Nm``).

    Returns:
        A SearchResult; failed subsets appear as rows with status ``error``.

    Raises:
        InputError: unknown motion, muscle or engine, empty subset, zero or non-finite
            torque, non-finite orientation, bad max_size or rtol.
    """
    if searcher is None:
        searcher = default_searcher(DEFAULT_ENGINE if engine is None else engine)
    elif engine is not None and check_engine(engine) != searcher.engine:
        raise InputError(f"engine {engine!r} given with a searcher of engine {searcher.engine!r}")
    return searcher.search(
        model, motion=motion, torque=torque, orientation=orientation, hill=hill, max_size=max_size, rtol=rtol,
        subsets=subsets, magnitude=magnitude, load=load,
    )
