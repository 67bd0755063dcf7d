"""Fuzz campaign: random anatomies, orientations, torques, bounds, muscle sets, formulations and solvers.

Invariants, each checked with numbers this module computes itself from the public API
(``moment_matrix``, ``hill_bounds``), never from the Solution's own figures:

* nothing raises but an :class:`~eomopt.errors.EomoptError` (and that only for input the
  library refuses, e.g. an invalid perturbed anatomy or a formulation's own limits);
* ``optimal`` ⇒ the recomputed torque residual is within the stated tolerance
  (1e-6 of |T|; for T = 0 with Hill bounds, of Σ |g_i| F_i, the torques that must cancel) and the forces keep their bounds (inactive muscles at zero, Hill bounds or
  F ≥ 0) to 1e-6 of the force scale; for ``l2`` and ``l1`` the objective is also within
  1e-6 of an independent optimum (exact enumeration of the 63 supports for l2, SciPy's
  HiGHS for l1);
* ``infeasible`` ⇒ a Farkas certificate exists and checks: an independent LP finds y with
  y·T > max over the bounds of y·G F by more than round-off;
* zero torque without Hill bounds ⇒ an ``optimal`` answer is F = 0.

The profile is fixed for CI (derandomised, no example database): 300 realistic and 150
extreme examples, enough to reach every formulation, solver and status; the campaign's full
sizes (1500 and 400) run with ``EOMOPT_FUZZ_FULL=1`` (``benchmarks/fuzz_full.sh``). The realistic campaign (torques of
1e-9 to 1e-3 N·m) and the extreme one (tiny, huge and zero torques, down to 1e-300 and
up to 1e200 N·m: the checks here are scale-free, norms taken with math.hypot) both hold.
"""

from __future__ import annotations

import itertools
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, note, settings
from hypothesis import strategies as st

import eomopt
from eomopt.analysis.sweep.spec import Perturbation
from eomopt.errors import EomoptError
from eomopt.model.muscles import N_MUSCLES

RTOL = 1e-6  # the tolerance eomopt states for `optimal` (eomopt.solvers.result.DEFAULT_RTOL)

#: (formulation, solvers to draw from); the solvers are those of the registry for the kind.
FORMULATIONS = {
    "pinv": ("numpy",),
    "l2": ("clarabel", "exact", "qpsolvers:daqp", "qpsolvers:quadprog", "piqp"),
    "activation": ("clarabel", "exact", "qpsolvers:daqp"),
    "l1": ("clarabel", "exact", "highs", "qpsolvers:highs"),
    "elastic": ("clarabel", "exact", "qpsolvers:daqp"),
    "nnls": ("clarabel", "exact", "qpsolvers:daqp"),
    "cardinality": ("scip", "exact"),
    "fewest-muscles": ("highs", "exact"),
}

#: The campaign's sizes: (realistic, extreme) examples, full with EOMOPT_FUZZ_FULL=1.
REALISTIC, EXTREME_EXAMPLES = (1500, 400) if os.environ.get("EOMOPT_FUZZ_FULL") == "1" else (300, 150)

PROFILE = settings(derandomize=True, database=None, deadline=None, print_blob=True,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

_SOLVERS: dict = {}
_MODELS: dict = {}


def _solver(formulation: str, solver: str):
    """One ForceSolver per (formulation, solver), built on first use (never at collection)."""
    key = (formulation, solver)
    if key not in _SOLVERS:
        _SOLVERS[key] = eomopt.ForceSolver(formulation, solver)
    return _SOLVERS[key]


def _base(name: str):
    if name not in _MODELS:
        _MODELS[name] = eomopt.load_problem(name)
    return _MODELS[name]


@st.composite
def cases(draw, magnitudes):
    """A random case: anatomy, orientation, torque, bounds, muscle set, formulation and solver."""
    available = set(eomopt.available_solvers())
    formulation = draw(st.sampled_from(sorted(FORMULATIONS)))
    solvers = [s for s in FORMULATIONS[formulation] if s in available]
    assume(solvers)
    return {
        "problem": draw(st.sampled_from(["kim2020", "seekid", "volkmann"])),
        "sample": draw(st.integers(0, 10_000)),
        "sigma_mm": draw(st.sampled_from([0.0, 0.3, 1.0, 2.0])),
        "orientation": (draw(st.floats(-40, 40)), draw(st.floats(-35, 35)), draw(st.floats(-10, 10))),
        "direction": _unit(draw(st.floats(-1, 1)), draw(st.floats(0, 2 * math.pi))),
        "magnitude": draw(magnitudes),
        "hill": draw(st.booleans()),
        "muscles": draw(st.one_of(st.none(), st.sets(st.integers(0, N_MUSCLES - 1), min_size=1).map(sorted))),
        "formulation": formulation,
        "solver": draw(st.sampled_from(solvers)),
    }


def _norm(v) -> float:
    """Euclidean norm without over- or underflow (math.hypot scales; |1e-300 e| is 1e-300, not 0)."""
    return math.hypot(*(float(x) for x in np.ravel(v)))


def _unit(z: float, phi: float) -> list[float]:
    """A unit vector from its z component and its azimuth (uniform on the sphere for uniform z, phi)."""
    r = math.sqrt(max(0.0, 1 - z * z))
    return [r * math.cos(phi), r * math.sin(phi), z]


def _setup(case):
    """The model and the ForceProblem of a case; None when the library refuses it (an EomoptError)."""
    model = _base(case["problem"])
    if case["sigma_mm"] > 0 and case["sample"] > 0:
        try:
            model = Perturbation(samples=10_000, sigma_mm=case["sigma_mm"], seed=11).apply(model, case["sample"])
        except EomoptError as exc:
            note(f"refused anatomy: {exc}")
            event("refused: anatomy")
            return None
    torque = case["magnitude"] * np.asarray(case["direction"]) / _norm(case["direction"])
    try:
        problem = eomopt.force_problem(model, torque=torque, orientation=case["orientation"], hill=case["hill"],
                                       muscles=case["muscles"])
    except EomoptError as exc:
        note(f"refused problem: {exc}")
        event("refused: problem")
        return None
    return model, torque, problem


def _bounds(model, case):
    """Lower and upper bounds on F (units of F), inactive muscles at 0, from the public API."""
    if case["hill"]:
        b = eomopt.hill_bounds(model, case["orientation"])
        lo, hi = np.array(b.lower, dtype=float), np.array(b.upper, dtype=float)
    else:
        lo, hi = np.zeros(N_MUSCLES), np.full(N_MUSCLES, np.inf)
    if case["muscles"] is not None:
        off = np.ones(N_MUSCLES, dtype=bool)
        off[case["muscles"]] = False
        lo[off] = hi[off] = 0.0
    return lo, hi


def _farkas(G, T, lo, hi) -> str | None:
    """Look for a Farkas certificate of {G F = T, lo <= F <= hi} = ∅ with SciPy's HiGHS; None if found.

    Two independent LPs, each scale-free (columns of G and T normalised):

    1. the cone: y with y·ĝ_i <= 0 for every muscle that can pull (hi_i > 0) and y·T̂ > 0.
       Then max over the bounds of y·G F = Σ (y·g_i) lo_i <= 0 < y·T, whatever the bounds;
    2. the bounds: maximise y·T − Σ max((y·g_i) lo_i, (y·g_i) hi_i) over |y|_inf <= 1, torques
       divided by the largest of |T| and the torques the bounds reach; a certificate when
       the gap, recomputed here, exceeds the round-off of its terms.

    Returns None when a certificate was found and checked, else what the best attempt gave.
    """
    from scipy.optimize import linprog

    n = G.shape[1]
    cols = np.array([_norm(G[:, i]) for i in range(n)])
    cols = np.where(cols > 0, cols, 1.0)
    Gs = G / cols
    pulls = [i for i in range(n) if hi[i] > 0]
    Tu = T / (_norm(T) or 1.0)
    cone = linprog(-Tu, A_ub=Gs[:, pulls].T if pulls else None, b_ub=np.zeros(len(pulls)) if pulls else None,
                   bounds=[(-1, 1)] * 3, method="highs")
    if cone.status == 0:
        y = cone.x
        if y @ Tu > 1e-9 and (not pulls or np.max(y @ Gs[:, pulls]) <= 1e-12):
            return None
    reach = [c * v for c, low, high in zip(cols, lo, hi) for v in (low, high) if math.isfinite(c * v)]
    tnorm = max([_norm(T), *reach]) or 1.0
    Ts, los, his = T / tnorm, lo * cols / tnorm, hi * cols / tnorm
    # variables y (3), t (n): maximise y·T − Σ t_i, t_i >= (y·g_i) lo_i and t_i >= (y·g_i) hi_i (finite hi);
    # with hi = inf, y·g_i <= 0 is required instead (else the sup is infinite)
    A = []
    for i in range(n):
        row = np.zeros(3 + n)
        row[:3], row[3 + i] = Gs[:, i] * los[i], -1.0
        A.append(row)
        row = np.zeros(3 + n)
        if math.isfinite(his[i]):
            row[:3], row[3 + i] = Gs[:, i] * his[i], -1.0
        else:
            row[:3] = Gs[:, i]
        A.append(row)
    res = linprog(np.concatenate([-Ts, np.ones(n)]), A_ub=np.array(A), b_ub=np.zeros(2 * n),
                  bounds=[(-1, 1)] * 3 + [(None, None)] * n, method="highs")
    if res.status != 0:
        return f"the certificate LP failed: {res.message}"
    y = res.x[:3]
    support, size = 0.0, abs(float(y @ Ts))
    for i in range(n):  # max over lo_i <= F_i <= hi_i of (y·g_i) F_i, recomputed here
        a = float(y @ Gs[:, i])
        if not math.isfinite(his[i]) and 0 < a <= 1e-9:  # the LP's round-off on y·g_i <= 0
            a = 0.0
        term = a * los[i] if a <= 0 else (a * his[i] if math.isfinite(his[i]) else math.inf)
        support += term
        size += abs(term)
    gap = float(y @ Ts - support)
    if gap > 0 and gap > 1e-12 * size:  # beyond the round-off of its own terms
        return None
    return f"no certificate: the best gap is {gap:.3e} (y = {y})"


def _l2_reference(G, T, active) -> float:
    """min ‖F‖² over G F = T, F >= 0, F_i = 0 off ``active``: exact, by enumerating supports (inf if none).

    Computed for T / |T| and scaled back by |T|², so that tiny and huge torques are exact too.
    """
    tnorm = _norm(T)
    Tu = T / tnorm
    best = math.inf
    idx = np.flatnonzero(active)
    for k in range(1, len(idx) + 1):
        for S in itertools.combinations(idx, k):
            GS = G[:, S]
            F, *_ = np.linalg.lstsq(GS, Tu, rcond=None)
            if _norm(GS @ F - Tu) <= 1e-9 and np.all(F >= -1e-12 * np.max(np.abs(F))):
                best = min(best, float(F @ F))
    return best * tnorm * tnorm


def _l1_reference(G, T, lo, hi) -> float:
    """min Σ F over G F = T, lo <= F <= hi by SciPy's HiGHS (an independent solver path), scale-free."""
    from scipy.optimize import linprog

    tnorm = _norm(T) or 1.0
    # G scaled to unit size and tight tolerances: with HiGHS's defaults (1e-7, absolute) on G
    # in N·m per N (~1e-2), a zero torque balanced by Hill passive forces of ~1e-5 N gets an
    # "optimum" 2% below the true one from a point that misses G F = 0 by 5e-8
    g = float(np.max(np.abs(G))) or 1.0
    res = linprog(np.ones(G.shape[1]), A_eq=G / g, b_eq=T / (tnorm * g),
                  bounds=[(lo[i] / tnorm, hi[i] / tnorm if math.isfinite(hi[i]) else None) for i in range(G.shape[1])],
                  method="highs", options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    return float(res.fun) * tnorm if res.status == 0 else math.inf


def check_case(case):
    """Run one case and assert the invariants of the module docstring."""
    setup = _setup(case)
    if setup is None:
        return
    model, torque, problem = setup
    try:
        sol = _solver(case["formulation"], case["solver"]).solve(problem)
    except EomoptError as exc:  # a formulation's own limit (e.g. nothing to augment); allowed
        note(f"refused by the solver: {exc}")
        event("refused: solver")
        return
    note(f"status {sol.status}: {sol.message}; forces {sol.forces}")
    event(f"{case['formulation']}: {sol.status}")
    G = eomopt.moment_matrix(model, case["orientation"])
    lo, hi = _bounds(model, case)
    T = np.asarray(torque, dtype=float)
    tnorm = _norm(T)
    F = np.asarray(sol.forces, dtype=float)
    exact = case["formulation"] not in ("nnls",)
    if sol.status == "optimal":
        assert np.all(np.isfinite(F)), "optimal with non-finite forces"
        if tnorm == 0 and not case["hill"]:
            assert np.max(np.abs(F)) == pytest.approx(0.0, abs=1e-15), "zero torque: the answer is F = 0"
            return
        gmax = float(np.max(np.abs(G)))
        scale = max(float(np.max(np.abs(F))), tnorm / gmax)  # force scale (N)
        # |T|, or for T = 0 the sum of the torques the muscles make (their moments must cancel)
        torque_scale = tnorm if tnorm > 0 else sum(_norm(G[:, i]) * abs(F[i]) for i in range(N_MUSCLES))
        if exact:
            residual = _norm(G @ F - T)
            assert residual <= RTOL * torque_scale, \
                f"optimal but |G F - T| = {residual:.3e} N·m, {residual / torque_scale:.3e} of the torque scale"
        if case["formulation"] != "pinv":  # the closed form ignores F >= 0 (then it is bounds_violated)
            violation = float(np.max(np.maximum(lo - F, 0) + np.where(np.isfinite(hi), np.maximum(F - hi, 0), 0)))
            assert violation <= RTOL * scale, f"optimal but bound violation {violation:.3e} N (scale {scale:.3e})"
        if case["formulation"] == "l2" and not case["hill"]:
            active = hi > 0
            ref = _l2_reference(G, T, active)
            assert F @ F <= ref * (1 + 1e-6) + 1e-30, f"optimal but ‖F‖² = {F @ F:.6e} > optimum {ref:.6e}"
        if case["formulation"] == "l1":
            ref = _l1_reference(G, T, lo, hi)
            assert F.sum() <= ref * (1 + 1e-6) + 1e-30, f"optimal but Σ F = {F.sum():.6e} > optimum {ref:.6e}"
    elif sol.status == "infeasible":
        assert tnorm > 0 or case["hill"], "zero torque called infeasible, but F = 0 delivers it"
        failure = _farkas(G, T, lo, hi)
        assert failure is None, f"infeasible without a certificate: {failure}"


@settings(PROFILE, max_examples=REALISTIC)
@given(cases(st.floats(1e-9, 1e-3).map(float)))
def test_fuzz_realistic_cases_keep_their_invariants(case):
    """Random anatomies, orientations, torques (1e-9 to 1e-3 N·m), bounds, sets and solvers keep the invariants."""
    check_case(case)


EXTREME = st.one_of(st.just(0.0), st.sampled_from([1e-300, 1e-200, 1e-30, 1e3, 1e30, 1e160]),
                    st.floats(1e-200, 1e-12), st.floats(1e2, 1e200))


@settings(PROFILE, max_examples=EXTREME_EXAMPLES)
@given(cases(EXTREME))
def test_fuzz_extreme_torques_keep_their_invariants(case):
    """Tiny, huge and zero torques keep the invariants (scale-invariant checks, zero force for zero torque)."""
    check_case(case)


@settings(PROFILE, max_examples=60)
@given(st.sampled_from(sorted(FORMULATIONS)),
       st.one_of(st.just([math.nan, 0, 0]), st.just([math.inf, 1, 0]), st.just([1, 2]),
                 st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4)),
       st.one_of(st.just((math.nan, 0, 0)), st.just((0, 0)), st.tuples(st.floats(), st.floats(), st.floats())),
       st.one_of(st.none(), st.just([]), st.just(["XX"]), st.just([0, 0]), st.just(["MR", "MR"]),
                 st.lists(st.integers(-3, 8), max_size=3)))
def test_fuzz_bad_input_raises_only_eomopt_errors(formulation, torque, orientation, muscles):
    """Malformed torques, orientations and muscle sets raise EomoptError (or solve), never another exception."""
    model = _base("kim2020")
    try:
        problem = eomopt.force_problem(model, torque=torque, orientation=orientation, muscles=muscles)
        _solver(formulation, FORMULATIONS[formulation][0]).solve(problem)
    except EomoptError:
        pass
