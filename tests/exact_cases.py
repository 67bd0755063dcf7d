"""Shared cases and references for the tests of eomopt.exact (not a test module).

Geometry comes from the bundled anatomies (``eomopt.moment_matrix`` / ``muscle_geometry``
at an orientation) with random positive column perturbations; torques are random
directions at the size of the paper's motions; bounds are none or the Hill bounds there.
"""

from __future__ import annotations

import functools
from fractions import Fraction

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st

import eomopt
from eomopt.mechanics.hill import hill_bounds
from eomopt.mechanics.paths import muscle_geometry

ANATOMIES = ("kim2020", "seekid", "volkmann")
#: The paper's motion torques are ~1.5e-5 N·m.
TORQUE_NM = 1.5e-5
#: A fixed, derandomised hypothesis profile: deterministic and quick in CI.
DERANDOMISED = settings(derandomize=True, max_examples=40, deadline=None, database=None)


@functools.cache
def model(name: str):
    """A bundled anatomy, loaded once."""
    return eomopt.load_problem(name)


def geometry(name: str, orientation):
    """(G, lengths) of an anatomy at Fick angles (deg)."""
    geom = muscle_geometry(model(name), tuple(orientation))
    return geom.G, geom.lengths


@st.composite
def cases(draw, *, hill=None, perturb=True):
    """One problem: (G (3,6), T (3,), lower (6,), upper (6,)); hill None draws both kinds."""
    name = draw(st.sampled_from(ANATOMIES))
    yaw = draw(st.floats(-30, 30))
    pitch = draw(st.floats(-30, 30))
    roll = draw(st.floats(-5, 5))
    G, lengths = geometry(name, (yaw, pitch, roll))
    if perturb:
        scale = np.array(draw(st.lists(st.floats(0.6, 1.6), min_size=6, max_size=6)))
        G = G * scale
    direction = np.array(draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3)))
    if np.linalg.norm(direction) < 1e-3:
        direction = np.array([0.0, 0.0, 1.0])
    T = direction / np.linalg.norm(direction) * TORQUE_NM * draw(st.floats(0.3, 3.0))
    use_hill = draw(st.booleans()) if hill is None else hill
    if use_hill:
        hb = hill_bounds(model(name), lengths=lengths)
        lower, upper = hb.lower, hb.upper
    else:
        lower, upper = np.zeros(6), np.full(6, np.inf)
    return G, T, lower, upper


def rational_qp(G, T, lower, upper, active, p, q, F):
    """The exact (rational) solution of min Σ ½ p F² + q F, G F = T on the active set of F.

    The free set is {i active : lower_i < F_i < upper_i}; the others are fixed at the
    nearer bound (0 when inactive); the KKT system is solved in fractions. Used to decide
    which of two solvers is right when they disagree.
    """
    free = [i for i in range(6) if active[i] and lower[i] < F[i] < upper[i]]
    fixed = {}
    for i in range(6):
        if i in free:
            continue
        if not active[i]:
            fixed[i] = 0.0
        else:
            fixed[i] = lower[i] if abs(F[i] - lower[i]) <= abs(F[i] - upper[i]) else upper[i]
    k = len(free)
    n = k + 3
    K = [[Fraction(0)] * n for _ in range(n)]
    r = [Fraction(0)] * n
    for a, i in enumerate(free):
        K[a][a] = Fraction(float(p[i]))
        r[a] = -Fraction(float(q[i]))
        for j in range(3):
            K[a][k + j] = -Fraction(float(G[j, i]))
            K[k + j][a] = Fraction(float(G[j, i]))
    for j in range(3):
        r[k + j] = Fraction(float(T[j])) - sum(Fraction(float(G[j, i])) * Fraction(float(v)) for i, v in fixed.items())
    for c in range(n):
        piv = next(i for i in range(c, n) if K[i][c] != 0)
        K[c], K[piv] = K[piv], K[c]
        r[c], r[piv] = r[piv], r[c]
        for i in range(c + 1, n):
            f = K[i][c] / K[c][c]
            if f:
                for j in range(c, n):
                    K[i][j] -= f * K[c][j]
                r[i] -= f * r[c]
    s = [Fraction(0)] * n
    for c in range(n - 1, -1, -1):
        s[c] = (r[c] - sum(K[c][j] * s[j] for j in range(c + 1, n))) / K[c][c]
    x = np.array([float(fixed.get(i, 0.0)) for i in range(6)])
    for a, i in enumerate(free):
        x[i] = float(s[a])
    return x


def support_h(G, y, lower, upper, active):
    """h(y) = max over the force box of y·(G F), by an LP (scipy's HiGHS), +inf when unbounded.

    An oracle independent of the code it checks: no formula of h, only the definition
    (inactive muscles have F = 0).
    """
    from scipy.optimize import linprog

    c = np.asarray(y, dtype=float) @ np.asarray(G, dtype=float)
    act = np.asarray(active, dtype=bool)
    bounds = [(float(lo), None if not np.isfinite(up) else float(up)) if a else (0.0, 0.0)
              for lo, up, a in zip(lower, upper, act)]
    if any(ci > 0 and a and not np.isfinite(up) for ci, up, a in zip(c, upper, act)):
        return float("inf")  # a direction of ascent without a bound (HiGHS might drop a tiny cost)
    scale = float(np.max(np.abs(c))) if c.size else 0.0
    if not scale > 0:
        return 0.0
    # the argmax does not depend on the scale of c: HiGHS gets c / max |c_i| (it drops costs below its
    # tolerance, e.g. c of 1e-177 for y of 1e-174, and would then return any feasible point)
    res = linprog(-c / scale, bounds=bounds, method="highs")
    assert res.status == 0, res.message
    return float(c @ res.x)  # at the LP's vertex: every force at one of its bounds


def farkas_holds(G, T, y, lower, upper, active) -> bool:
    """Independent check of a Farkas certificate: y·T > h(y), h by an LP (:func:`support_h`)."""
    return bool(float(np.asarray(y) @ np.asarray(T)) > support_h(G, y, lower, upper, active))


def packed(G, T, lower=None, upper=None, active=None, formulation="l2", f0=None, weights=None, rho=1e-3,
           tie_break=1e-9):
    """One case scaled into the packed arrays: (D, W, IW, am, k, e_tau, E) (see eomopt.exact.layout)."""
    from eomopt.exact.layout import IW_K, new_work
    from eomopt.exact.scaling import FORMULATION_CODES, load_case, objective_coefficients, scale_case

    one = lambda v, d: np.full((1, 6), d) if v is None else np.asarray(v, dtype=float).reshape(1, 6)  # noqa: E731
    D, W, IW = new_work()
    act = np.ones((1, 6), bool) if active is None else np.asarray(active, bool).reshape(1, 6)
    am = load_case(0, np.asarray(G, float)[None], np.asarray(T, float)[None], one(lower, 0.0), one(upper, np.inf),
                   act, one(f0, 1.0), one(weights, 1.0), D)
    etau, gs = scale_case(D, IW, am)
    _, E = objective_coefficients(FORMULATION_CODES[formulation], D, IW, am, rho, tie_break, gs)
    return D, W, IW, am, IW[IW_K, :6].copy(), int(etau), int(E)
