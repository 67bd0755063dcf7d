r"""Balance of a muscle set: the balance LP, certificates of imbalance and margins.

The mathematics (balance LP d_S, Farkas / LP-dual certificates, the torque margin and
the moment-arm margin, the off-axis rotation of a residual torque) is documented in
:mod:`eomopt.analysis.search`, which uses these pieces to test every muscle subset.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from eomopt.checks import column_norms, farkas_gap, safe_norm, support_from_c
from eomopt.mechanics.motions import DEFAULT_DURATION_S
from eomopt.model.muscles import N_MUSCLES
from eomopt.solvers.quiet import quiet_fd1

#: Solver of the balance LP (cvxpy name): a simplex method gives vertex solutions and exact duals.
DEFAULT_LP_SOLVER = "HIGHS"
#: Options of the balance-LP solvers (quiet; tight feasibility).
LP_OPTIONS = {
    "HIGHS": {"output_flag": False, "log_to_console": False, "primal_feasibility_tolerance": 1e-10,
              "dual_feasibility_tolerance": 1e-10},
    "CLARABEL": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12},
}
#: The cvxpy statuses accepted as solved (cvxpy.OPTIMAL, cvxpy.OPTIMAL_INACCURATE; spelt out so that
#: this module does not import cvxpy until an LP is built).
_SOLVED = ("optimal", "optimal_inaccurate")
#: Relative tolerance of the rank test on G_S (singular values below it count as zero).
RANK_RTOL = 1e-10


# --- certificates -------------------------------------------------------------------
def _members(G, subset) -> np.ndarray:
    mask = np.zeros(np.shape(G)[1], dtype=bool)
    mask[list(subset)] = True
    return mask


def verify_certificate(G, torque, y, subset, lower=None, upper=None) -> tuple[bool, float]:
    """Check a certificate that no F in the box B_S reaches ``torque``.

    Without bounds (``upper`` None or infinite where it matters) this is Farkas' lemma:
    y·T > 0 and y·g_i <= 0 for i in S. With bounds, y·T > h_S(y) (the LP dual).

    Returns:
        (valid, gap) with gap = (y·T − h_S(y)) / |y| (N·m), a lower bound on |G F − T|
        over B_S when valid.
    """
    y = np.asarray(y, dtype=float)
    if not (safe_norm(y) > 0 and np.all(np.isfinite(y))):
        return False, float("nan")
    gap = farkas_gap(G, torque, y, lower, upper, _members(G, subset))
    return bool(gap > 0), gap


# --- margin -------------------------------------------------------------------------
def balance_margin(G: np.ndarray, torque: np.ndarray, subset, lower=None, upper=None) -> float:
    """Relative distance of T from the complement of Z_S (see module docstring).

    Args:
        G: moment matrix (N·m per unit F), shape (3, 6).
        torque: T (N·m), shape (3,).
        subset: canonical indices of S.
        lower, upper: force bounds (N); default 0 and +inf.

    Returns:
        min over facet normals ν of (h_S(ν) − ν·T) / |T|: >= 0 when S balances T,
        negative when it does not, 0 when G_S has rank < 3, +inf when Z_S = R³.
    """
    idx = list(subset)
    G_S = np.asarray(G, dtype=float)[:, idx]
    lo = np.zeros(len(idx)) if lower is None else np.asarray(lower, dtype=float)[idx]
    hi = np.full(len(idx), np.inf) if upper is None else np.asarray(upper, dtype=float)[idx]
    # Unit columns (zero columns left out: they reach nothing): the margin is invariant to a
    # positive scaling of a column (a muscle's strength), and the rank test is too.
    n = column_norms(G_S)
    keep = n > 0
    U = G_S[:, keep] / n[keep]
    lo, hi = lo[keep] * n[keep], hi[keep] * n[keep]
    tn = safe_norm(torque)
    t = np.asarray(torque, dtype=float) / tn
    s = np.linalg.svd(U, compute_uv=False) if U.size else np.zeros(1)
    if len(s) < 3 or s[-1] <= RANK_RTOL * s[0]:
        return 0.0
    best = math.inf
    for a, b in combinations(range(U.shape[1]), 2):
        nv = np.cross(U[:, a], U[:, b])
        nn = np.linalg.norm(nv)
        if nn <= RANK_RTOL:
            continue
        nv = nv / nn
        # Generators in the facet's plane (its own two, to rounding) have ν·g = 0 exactly.
        c = nv @ U
        c[np.abs(c) <= 1e-12] = 0.0
        for sign in (1.0, -1.0):
            h = support_from_c(sign * c, lo, hi)
            if math.isfinite(h):
                best = min(best, h / tn - sign * float(nv @ t))
    return float(best)



def arm_margin(G: np.ndarray, torque: np.ndarray, subset) -> float:
    """The moment-arm margin min_{|y|=1, y·T>=0} max_{i∈S} y·ĝ_i (see module docstring).

    The minimiser on the sphere is a critical point with one, two or three active
    columns, with or without the constraint y·T = 0; all such points are enumerated:
    −ĝ_i; −(ĝ_i + ĝ_j)/|·|; ±(ĝ_i − ĝ_j) × (ĝ_i − ĝ_k)/|·|; and on the great circle
    y·T = 0: −(ĝ_i − (ĝ_i·T̂)T̂)/|·| and ±T̂ × (ĝ_i − ĝ_j)/|·|.

    Args:
        G: moment matrix (N·m per unit F), shape (3, 6).
        torque: T (N·m), shape (3,).
        subset: canonical indices of S.

    Returns:
        The margin (dimensionless, <= 1): > 0 when S balances T robustly, <= 0 when it
        does not balance T (then it is minus how far T is from being balanced).
    """
    U = np.asarray(G, dtype=float)[:, list(subset)]
    n = column_norms(U)
    U = U[:, n > 0] / n[n > 0]  # zero columns reach nothing (as the exact engine)
    if not U.shape[1]:
        return float("nan")
    t = np.asarray(torque, dtype=float) / safe_norm(torque)
    k = U.shape[1]
    cands = []
    for i in range(k):
        u = U[:, i]
        cands += [-u, -(u - (u @ t) * t)]
    for i, j in combinations(range(k), 2):
        d = U[:, i] - U[:, j]
        cands += [-(U[:, i] + U[:, j]), np.cross(t, d), -np.cross(t, d)]
    for i, j, m in combinations(range(k), 3):
        n = np.cross(U[:, i] - U[:, j], U[:, i] - U[:, m])
        cands += [n, -n]
    Y = np.array(cands)
    norms = np.linalg.norm(Y, axis=1)
    Y = Y[norms > 1e-12] / norms[norms > 1e-12, None]
    Y = Y[Y @ t >= -1e-12]
    if not len(Y):  # cannot happen: −(ĝ_i − (ĝ_i·T̂)T̂) is on the circle unless ĝ_i = ±T̂
        return float(np.max(-t @ U))
    return float(np.min(np.max(Y @ U, axis=1)))


def offaxis_rotation(residual: np.ndarray, torque: np.ndarray, inertia: float,
                     duration_s: float = DEFAULT_DURATION_S) -> np.ndarray:
    """Signed off-axis rotation (deg) about x, y, z after ``duration_s`` of constant residual.

    θ = r_⊥ t² / (2 I) with r_⊥ the part of r = G F − T perpendicular to T (N·m),
    I in kg·m², t in s.
    """
    r = np.asarray(residual, dtype=float)
    that = np.asarray(torque, dtype=float) / safe_norm(torque)
    r_perp = r - (r @ that) * that
    return np.degrees(r_perp * duration_s**2 / (2.0 * inertia))


# --- the balance LP -----------------------------------------------------------------
def _unit_scaling(G, torque) -> tuple[np.ndarray, float]:
    """Column norms g_s (1 for a zero column) and |T|: the LP's units (Ĝ = G / g_s, t = T / |T|).

    Column by column, so that a positive scaling of a column (a muscle's strength of 1e9 or
    1e-12) cannot change which sets balance; norms by hypot, so that |T| of 1e160 or 1e-200
    N·m neither overflows nor underflows.
    """
    gs = column_norms(G)
    gs = np.where(gs > 0, gs, 1.0)
    return gs, safe_norm(torque)


class BalanceLP:
    """min r s.t. −r <= Ĝx − t <= r, x in the scaled box (Parameters; built once).

    Scaled units: Ĝ = G / g_s (g_s,i = ‖g_i‖, each column to unit length, so that the
    test does not depend on a muscle's strength), t = T / |T|, x_i = F_i g_s,i / |T|,
    so r is d_S of the module docstring. ``bounded=False``: x >= 0 and off∘x = 0;
    ``bounded=True``: lb <= x <= ub.
    """

    def __init__(self, bounded: bool, solver: str = DEFAULT_LP_SOLVER):
        import cvxpy as cp  # here, not at module level: a search the exact engine settles never pays its import

        self.bounded = bounded
        self.solver = solver.upper()
        x = cp.Variable(N_MUSCLES, name="x")
        r = cp.Variable(name="r")
        self.Gh = cp.Parameter((3, N_MUSCLES), name="Gh")
        self.t = cp.Parameter(3, name="t")
        self.lb = cp.Parameter(N_MUSCLES, nonneg=True, name="lb")
        self.ub = cp.Parameter(N_MUSCLES, nonneg=True, name="ub")
        self.off = cp.Parameter(N_MUSCLES, nonneg=True, name="off")
        self.upper_con = self.Gh @ x - self.t <= r
        self.lower_con = self.t - self.Gh @ x <= r
        cons = [self.upper_con, self.lower_con]
        if bounded:
            cons += [x >= self.lb, x <= self.ub]
        else:
            cons += [x >= 0, cp.multiply(self.off, x) == 0]
        self.problem = cp.Problem(cp.Minimize(r), cons)
        if not self.problem.is_dpp():  # programming error
            raise RuntimeError("balance LP is not DPP")
        self.x, self.r = x, r

    def solve(self, G, torque, lower, upper, active):
        """Returns (d_S, x forces N, y dual direction) or raises on solver failure."""
        gs, tn = _unit_scaling(G, torque)
        self.Gh.value = G / gs
        self.t.value = torque / tn
        scale = gs / tn
        if self.bounded:
            self.lb.value = np.where(active, lower, 0.0) * scale
            ub = np.where(active, upper, 0.0) * scale
            self.ub.value = np.where(np.isfinite(ub), ub, 1e12)
        else:
            self.off.value = (~active).astype(float)
        with quiet_fd1():
            self.problem.solve(solver=self.solver, **LP_OPTIONS.get(self.solver, {}))
        if self.problem.status not in _SOLVED or self.r.value is None:
            raise RuntimeError(f"balance LP {self.solver} returned {self.problem.status}")
        y = np.asarray(self.lower_con.dual_value, dtype=float) - np.asarray(self.upper_con.dual_value, dtype=float)
        return float(self.r.value), np.asarray(self.x.value, dtype=float) / scale, y


class BlockBalanceLP:
    """The balance LPs of all 63 subsets as one separable LP (Parameters; built once).

    Block S has its own x_S (the forces of S's muscles only) and r_S; the objective is
    Σ_S r_S. The blocks share no variable, so an optimum of the sum is an optimum of
    every block, and the duals of a block's residual rows are that block's own dual
    (its stationarity in r_S reads Σ (λ⁺ + λ⁻) = 1). One solve per target instead of
    63, which is what makes a full search fast; :class:`BalanceLP` is the fallback.
    """

    def __init__(self, bounded: bool, solver: str = DEFAULT_LP_SOLVER):
        import cvxpy as cp  # here, not at module level: a search the exact engine settles never pays its import

        self.bounded = bounded
        self.solver = solver.upper()
        self.subsets = [c for k in range(1, N_MUSCLES + 1) for c in combinations(range(N_MUSCLES), k)]
        self.Gh = cp.Parameter((3, N_MUSCLES), name="Gh")
        self.t = cp.Parameter(3, name="t")
        self.lb = cp.Parameter(N_MUSCLES, nonneg=True, name="lb")
        self.ub = cp.Parameter(N_MUSCLES, nonneg=True, name="ub")
        self.r = cp.Variable(len(self.subsets), name="r")
        self.xs, self.upper_cons, self.lower_cons = [], [], []
        cons = []
        for k, sub in enumerate(self.subsets):
            idx = list(sub)
            x = cp.Variable(len(idx))
            torque = self.Gh[:, idx] @ x
            up, lo = torque - self.t <= self.r[k], self.t - torque <= self.r[k]
            cons += [up, lo]
            cons += [x >= self.lb[idx], x <= self.ub[idx]] if bounded else [x >= 0]
            self.xs.append(x)
            self.upper_cons.append(up)
            self.lower_cons.append(lo)
        self.problem = cp.Problem(cp.Minimize(cp.sum(self.r)), cons)
        if not self.problem.is_dpp():  # programming error
            raise RuntimeError("block balance LP is not DPP")

    def solve(self, G, torque, lower, upper) -> dict:
        """{subset: (d_S, y)} for all 63 subsets; raises on solver failure."""
        gs, tn = _unit_scaling(G, torque)
        self.Gh.value = G / gs
        self.t.value = torque / tn
        scale = gs / tn
        self.lb.value = np.asarray(lower, dtype=float) * scale
        ub = np.asarray(upper, dtype=float) * scale
        self.ub.value = np.where(np.isfinite(ub), ub, 1e12)
        with quiet_fd1():
            self.problem.solve(solver=self.solver, **LP_OPTIONS.get(self.solver, {}))
        if self.problem.status not in _SOLVED or self.r.value is None:
            raise RuntimeError(f"block balance LP {self.solver} returned {self.problem.status}")
        out = {}
        for k, sub in enumerate(self.subsets):
            y = np.asarray(self.lower_cons[k].dual_value, dtype=float) - np.asarray(
                self.upper_cons[k].dual_value, dtype=float)
            out[sub] = (float(self.r.value[k]), y)
        return out
