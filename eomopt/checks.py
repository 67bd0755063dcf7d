r"""The arithmetic of eomopt's checks, written once, in plain numpy.

Every checker of the package uses these functions: the solvers' Farkas proofs
(:mod:`eomopt.solvers.certificates`), the balance certificates of the muscle-set search
(:mod:`eomopt.analysis.balance`), the re-checks of the exact engine's answers, and the
tolerance checks of every entry point. This module sits at the bottom of the layers
(it imports numpy and :mod:`eomopt.errors` only), so that the exact kernel
(:mod:`eomopt.exact`) may use it too. The compiled kernels keep their own copies where
they must (inside numba code: :func:`eomopt.exact.certify.farkas_check` and
:func:`eomopt.exact.certify.tilt`); ``tests/test_checks.py`` compares them with these on
random cases.

Support function. For a force box B = {l <= F <= u} (u may be +inf) and the columns g_i
of G (N·m per unit force), the support function of the torques G·B is

.. math::  h(y) = \max_{F \in B} y \cdot (G F) = \sum_i \max(l_i\, c_i,\ u_i\, c_i),
           \qquad c = G^\top y,

+inf when some c_i > 0 has u_i = +inf; inactive muscles (F_i = 0) contribute nothing.

Farkas certificate. G F = T has no solution in B when some y has y·T > h(y) (Farkas'
lemma with bounds: the LP dual). Then (y·T − h(y)) / ‖y‖ (N·m) is a proven lower bound
on ‖G F − T‖ over B (:func:`farkas_gap`).

Tilt. A direction y taken from a nearest point (a residual, an LP dual vertex) has
y·g_i = 0 up to rounding for the columns the nearest point uses; for a column without an
upper bound that makes h(y) = +inf or 0 by the sign of a rounding error.
:func:`tilt` adds η w with ĝ_kᵀ w = −1 on those columns K (ĝ = g / ‖g‖, least-norm w)
and η = 10⁻³ × room / ‖w‖, where room is the smallest of ‖y‖, y·T / ‖T‖ and the other
columns' −ĝ_iᵀ y: the columns of K become strictly negative and no other column or y·T
changes sign. The numba kernel's :func:`eomopt.exact.certify.tilt` is the same rule.

Norms are taken with hypot (:func:`safe_norm`), so torques of 1e160 or 1e-200 N·m
neither overflow nor underflow.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.errors import InputError

#: Unit-column products y·ĝ_i above −TILT_ZERO ‖y‖ count as touching (and are tilted).
TILT_ZERO = 1e-9
#: Fraction of the room the tilt uses.
TILT_STEP = 1e-3
#: Largest |ĝ_kᵀ w + 1| accepted for the tilt's direction w.
TILT_ATOL = 1e-9


def safe_norm(v) -> float:
    """Euclidean norm without overflow or underflow of the squares (|(1e160, 0, 0)| = 1e160); 0 when empty."""
    return float(np.hypot.reduce(np.ravel(np.asarray(v, dtype=float)))) if np.size(v) else 0.0


def column_norms(G) -> np.ndarray:
    """‖g_i‖ of each column of G (3, n), or of stacked (..., 3, n), by hypot."""
    return np.hypot.reduce(np.asarray(G, dtype=float), axis=-2)


def _box(n, lower, upper, active):
    lo = np.zeros(n) if lower is None else np.asarray(lower, dtype=float)
    hi = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
    act = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
    return lo, hi, act


def support_from_c(c, lower, upper) -> float:
    """Σ_i max(l_i c_i, u_i c_i) over the entries of c (+inf when some c_i > 0 has u_i = inf)."""
    total = 0.0
    for ci, li, ui in zip(np.asarray(c, dtype=float).tolist(), np.asarray(lower, dtype=float).tolist(),
                          np.asarray(upper, dtype=float).tolist()):
        if ci > 0:
            if not math.isfinite(ui):
                return math.inf
            total += ci * ui
        elif ci < 0:
            total += ci * li
    return float(total)


def support_function(G, y, lower=None, upper=None, active=None) -> float:
    """h(y) = max over the force box of y·(G F) (module docstring), in the units of y·T.

    Args:
        G: (3, n) moment matrix (N·m per unit force).
        y: (3,) direction.
        lower, upper: (n,) force bounds (N); default 0 and +inf.
        active: (n,) bool, the muscles that may pull (default all); the others have F = 0.
    """
    G = np.asarray(G, dtype=float)
    c = np.asarray(y, dtype=float) @ G
    lo, hi, act = _box(G.shape[1], lower, upper, active)
    return support_from_c(c[act], lo[act], hi[act])


def farkas_gap(G, torque, y, lower=None, upper=None, active=None) -> float:
    """(y·T − h(y)) / ‖y‖ (N·m): positive iff y proves that no F in the box reaches T.

    Returns −inf for a direction that is zero or not finite (it proves nothing).
    """
    y = np.asarray(y, dtype=float)
    ny = safe_norm(y)
    if not (ny > 0 and np.all(np.isfinite(y))):
        return -math.inf
    h = support_function(G, y, lower, upper, active)
    return (float(y @ np.asarray(torque, dtype=float)) - h) / ny


def tilt(G, y, torque, lower=None, upper=None, active=None, *, bounded_too: bool = False) -> np.ndarray:
    """y made strictly negative on the touching columns without an upper bound (module docstring).

    Args:
        G: (3, n) columns; y: (3,) direction; torque: (3,) T (only its direction is used).
        lower, upper, active: the box (upper decides which columns are unbounded).
        bounded_too: tilt the touching columns with an upper bound as well (their
            rounding-level y·g_i times a large u_i can exceed a tiny gap).

    Returns:
        y + η w, or y itself when no column touches, the torque or y is zero, or the
        equations ĝ_kᵀ w = −1 have no solution.
    """
    G = np.asarray(G, dtype=float)
    y = np.asarray(y, dtype=float)
    T = np.asarray(torque, dtype=float)
    lo, hi, act = _box(G.shape[1], lower, upper, active)
    ny, nt = safe_norm(y), safe_norm(T)
    if not (ny > 0) or not (nt > 0):
        return y
    norms = column_norms(G)
    room = min(ny, float(y @ T) / nt)
    touch = []
    for i in range(G.shape[1]):
        if not act[i] or (hi[i] < math.inf and not bounded_too) or norms[i] == 0.0:
            continue
        c = float(G[:, i] @ y) / norms[i]
        if c > -TILT_ZERO * ny and (hi[i] == math.inf or abs(c) <= TILT_ZERO * ny):
            touch.append(i)
        else:
            room = min(room, -c)
    if not touch or not (room > 0):
        return y
    N = (G[:, touch] / norms[touch]).T
    w = np.linalg.lstsq(N, -np.ones(len(touch)), rcond=None)[0]
    if not np.all(np.abs(N @ w + 1.0) <= TILT_ATOL):
        return y
    nw = safe_norm(w)
    if not (nw > 0):
        return y
    return y + (TILT_STEP * room / nw) * w


def certify_direction(G, torque, y, lower=None, upper=None, active=None):
    """A Farkas certificate from a candidate y: (unit y, gap N·m), or None.

    Tries y tilted (:func:`tilt`) by η, η/16 and η/256 against the touching columns without
    an upper bound, then against every touching column, then y itself, and keeps the first
    that :func:`farkas_gap` accepts (gap > 0). The exact kernel's
    :func:`eomopt.exact.certify.certify_infeasible` tries the same directions, y first: its
    check has a rounding guard that refuses a column touched to rounding, which this plain
    check has not, so here a touching column is always tilted first.
    """
    y = np.asarray(y, dtype=float)
    for bounded_too in (False, True):
        t = tilt(G, y, torque, lower, upper, active, bounded_too=bounded_too)
        if t is y:
            continue
        for shrink in range(3):
            z = y + 16.0**-shrink * (t - y)
            gap = farkas_gap(G, torque, z, lower, upper, active)
            if gap > 0:
                return z / safe_norm(z), float(gap)
    gap = farkas_gap(G, torque, y, lower, upper, active)
    if gap > 0:
        return y / safe_norm(y), float(gap)
    return None


def check_rtol(rtol, name: str = "rtol") -> float:
    """A relative tolerance, validated: a number strictly between 0 and 1.

    Raises:
        InputError: anything else (the message names ``name`` and the value).
    """
    try:
        value = float(rtol)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number between 0 and 1 (exclusive), got {rtol!r}") from None
    if isinstance(rtol, bool) or not (math.isfinite(value) and 0 < value < 1):
        raise InputError(f"{name} must be a number between 0 and 1 (exclusive), got {rtol!r}")
    return value


def within_rtol(value: float, rtol: float) -> bool:
    """The one comparison of a relative figure against its tolerance (NaN fails)."""
    return bool(value <= rtol)
