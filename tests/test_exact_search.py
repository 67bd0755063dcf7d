"""Tests of eomopt.exact.search against eomopt.analysis.search (LP + QP chain) and plain numpy checks."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import SLOW
from exact_cases import ANATOMIES, TORQUE_NM, farkas_holds, geometry, model

import eomopt
from eomopt.analysis.search import default_searcher, search_many, search_subsets
from eomopt.errors import InputError
from eomopt.exact import solve_batch
from eomopt.exact.search import SUBSETS, search_batch
from eomopt.formulations.problem import force_problem

ORIENTATIONS = ((0.0, 0.0, 0.0), (20.0, 10.0, 0.0), (-25.0, -15.0, 2.0))


pytestmark = pytest.mark.usefixtures("quiet_solvers")


@functools.cache
def _batch(name, hill):
    """The engine's search over the six motions × ORIENTATIONS of one anatomy (one call)."""
    problems = [force_problem(model(name), motion=m, orientation=o, hill=hill)
                for m in eomopt.MOTIONS for o in ORIENTATIONS]
    G = np.stack([p.G for p in problems])
    T = np.stack([p.torque for p in problems])
    kw = dict(lower=np.stack([p.lower for p in problems]), upper=np.stack([p.upper for p in problems])) if hill else {}
    return problems, search_batch(G, T, inertia=model(name).inertia, **kw)


#: Cases c = motion × len(ORIENTATIONS) + orientation: every anatomy, bounds and motion, each motion at one of the
#: orientations in turn (36 cases; every orientation of every motion, 108, with EOMOPT_SLOW=1).
CASES = [(name, hill, c) for name in ANATOMIES for hill in (False, True) for c in range(6 * len(ORIENTATIONS))
         if SLOW or c % len(ORIENTATIONS) == (c // len(ORIENTATIONS) + ANATOMIES.index(name) + hill) % len(ORIENTATIONS)]


@pytest.mark.parametrize("name,hill,c", CASES)
def test_agrees_with_eomopts_search(name, hill, c):
    """Same balanced and minimal sets as the LP search; l2 costs, margins to 1e-9; nnls residuals to 1e-6."""
    problems, res = _batch(name, hill)
    motion, orientation = list(eomopt.MOTIONS)[c // len(ORIENTATIONS)], ORIENTATIONS[c % len(ORIENTATIONS)]
    ref = search_subsets(model(name), motion=motion, orientation=orientation, hill=hill, engine="lp")
    for s, sub in enumerate(SUBSETS):
        row = ref.get(sub)
        assert row.balanced == res.balanced[c, s], (sub, row.distance_rel, res.distance[c, s])
        assert row.minimal == res.minimal[c, s], sub
        assert res.status_code[c, s] == 0, sub
        if row.balanced:
            assert abs(row.cost_l2 - res.cost_l2[c, s]) <= 1e-9 * row.cost_l2, sub
            for a, b in ((row.margin, res.margin[c, s]), (row.margin_arms, res.margin_arms[c, s])):
                assert (np.isinf(a) and a == b) or abs(a - b) <= 1e-9 * max(abs(a), 1e-12), (sub, a, b)
        else:
            ra, rb = np.linalg.norm(row.residual_Nm), np.linalg.norm(res.residual[c, s])
            # eomopt's nnls carries a 1e-9 tie-break: agreement to its size, not to rounding
            assert abs(ra - rb) <= 1e-6 * ra, (sub, ra, rb)


@pytest.mark.parametrize("name", ANATOMIES)
def test_l1_costs_are_the_exact_lp_optimum(name):
    """The search's l1 cost of every balanced set equals solve_batch('l1') on that set (itself checked vs HiGHS)."""
    problems, res = _batch(name, False)
    for c in range(0, len(problems), 5):
        p = problems[c]
        bal = np.flatnonzero(res.balanced[c])
        active = np.zeros((len(bal), 6), bool)
        for j, s in enumerate(bal):
            active[j, list(SUBSETS[s])] = True
        lp = solve_batch(np.repeat(p.G[None], len(bal), 0), p.torque, formulation="l1", active=active, fallback=None)
        np.testing.assert_allclose(res.cost_l1[c, bal], lp.objective, rtol=1e-12)


@pytest.mark.parametrize("hill", [False, True])
def test_every_certificate_checks_with_plain_numpy(hill):
    """Each unbalanced set's certificate satisfies y·T > h_S(y), recomputed from G and the bounds here (by an LP),
    on the cases of :data:`CASES` (all with EOMOPT_SLOW=1)."""
    for name in ANATOMIES:
        problems, res = _batch(name, hill)
        for c in [c for n, h, c in CASES if n == name and h == hill]:
            p = problems[c]
            lower = p.lower if hill else np.zeros(6)
            upper = p.upper if hill else np.full(6, np.inf)
            for s in np.flatnonzero(~res.balanced[c]):
                active = np.zeros(6, bool)
                active[list(SUBSETS[s])] = True
                assert res.certificate_ok[c, s], (name, c, SUBSETS[s])
                assert farkas_holds(p.G, p.torque, res.certificate[c, s], lower, upper, active), (name, c, SUBSETS[s])
                # the gap is a lower bound on the residual the nnls forces leave
                assert 0 < res.certificate_gap[c, s] <= np.linalg.norm(res.residual[c, s]) * (1 + 1e-9)


def test_l2_forces_balance_and_respect_the_set():
    """Balanced sets' forces are zero off the set, >= 0 and give G F = T to 1e-12 (relative to Σ|g_i| F_i or |T|)."""
    problems, res = _batch("kim2020", False)
    for c, p in enumerate(problems):
        for s in np.flatnonzero(res.balanced[c]):
            F = res.forces[c, s]
            off = np.ones(6, bool)
            off[list(SUBSETS[s])] = False
            assert np.all(F[off] == 0) and np.all(F >= 0)
            scale = max(np.linalg.norm(p.torque), np.linalg.norm(p.G, axis=0) @ F)
            assert np.linalg.norm(p.G @ F - p.torque) <= 1e-12 * scale


def test_offaxis_rotation_matches_balance_offaxis_rotation():
    """offaxis_deg equals eomopt.analysis.balance.offaxis_rotation of the residual."""
    from eomopt.analysis.balance import offaxis_rotation

    problems, res = _batch("seekid", False)
    c, s = 3, 10
    ref = offaxis_rotation(res.residual[c, s], problems[c].torque, model("seekid").inertia)
    np.testing.assert_allclose(res.offaxis_deg[c, s], ref, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("strength", [1e9, 1e-12])
def test_balanced_sets_do_not_depend_on_a_muscles_strength(strength):
    """Scaling one column (a muscle's strength) by 1e9 or 1e-12 leaves the balanced sets unchanged (issue 11)."""
    G = geometry("kim2020", (15, -10, 0))[0]
    T = eomopt.motion_torque(model("kim2020"), "elevation")
    G2 = G.copy()
    G2[:, 2] *= strength
    a, b = search_batch(G[None], T[None]), search_batch(G2[None], T[None])
    np.testing.assert_array_equal(a.balanced, b.balanced)
    np.testing.assert_array_equal(a.minimal, b.minimal)
    np.testing.assert_allclose(a.margin_arms, b.margin_arms, rtol=1e-12)


@pytest.mark.parametrize("scale", [1e160, 1e-200])
def test_huge_and_tiny_torques_give_the_same_sets(scale):
    """T of 1e160 or 1e-200 N·m balances the same sets as T itself, with forces scaled (issue 11)."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = np.array([0.0, 0.0, TORQUE_NM])
    a = search_batch(G[None], T[None])
    b = search_batch(G[None], (T * scale)[None])
    np.testing.assert_array_equal(a.balanced, b.balanced)
    bal = a.balanced[0]
    np.testing.assert_allclose(b.forces[0, bal] / scale, a.forces[0, bal], rtol=1e-13, atol=1e-30)


def test_minimal_sets_have_no_balanced_proper_subset():
    """Every minimal set is balanced and no proper subset of it is (checked here by enumeration)."""
    problems, res = _batch("volkmann", True)
    for c in range(len(problems)):
        bal = {SUBSETS[s] for s in np.flatnonzero(res.balanced[c])}
        for s in np.flatnonzero(res.minimal[c]):
            sub = set(SUBSETS[s])
            assert SUBSETS[s] in bal and not any(set(o) < sub for o in bal)


def test_a_muscle_switched_off_removes_its_sets():
    """active=False for a muscle marks every set containing it as error, NaN; the others are unchanged."""
    G = geometry("kim2020", (0, 0, 0))[0]
    T = eomopt.motion_torque(model("kim2020"), "adduction")
    active = np.ones(6, bool)
    active[2] = False
    a = search_batch(G[None], T[None])
    b = search_batch(G[None], T[None], active=active)
    for s, sub in enumerate(SUBSETS):
        if 2 in sub:
            assert b.status_code[0, s] == 2 and not b.balanced[0, s] and np.isnan(b.forces[0, s]).all()
        else:
            assert b.balanced[0, s] == a.balanced[0, s]


def test_zero_torque_is_refused():
    """A zero target torque raises InputError (as search_subsets does)."""
    G = geometry("kim2020", (0, 0, 0))[0]
    with pytest.raises(InputError, match="torque is zero in case 0"):
        search_batch(G[None], np.zeros((1, 3)))


@pytest.mark.parametrize("rtol", [0.0, 1.0, np.nan, "x"])
def test_bad_rtol_is_refused(rtol):
    """rtol outside (0, 1) raises InputError."""
    G = geometry("kim2020", (0, 0, 0))[0]
    with pytest.raises(InputError, match="rtol"):
        search_batch(G[None], np.ones((1, 3)), rtol=rtol)


@pytest.mark.parametrize("hill", [False, True])
def test_fuzz_every_row_is_settled(hill):
    """On 400 hard random targets (strengths, torques at 10^±150, zero columns) every row is ok: balanced
    with certified forces, or unbalanced with a certificate that an independent LP confirms (three of each
    target's unbalanced sets, drawn at random: the LP oracle costs milliseconds a row)."""
    from test_exact_batch import _fuzz_batch

    G, T, lo, up, act = _fuzz_batch(seed=5, n=440)
    keep = np.abs(T).max(axis=1) > 0
    G, T, lo, up = G[keep], T[keep], lo[keep], up[keep]
    res = search_batch(G, T, **(dict(lower=lo, upper=up) if hill else {}))
    assert np.all(res.status_code == 0)
    rng = np.random.default_rng(3)
    for c in range(len(G)):
        lower, upper = (lo[c], up[c]) if hill else (np.zeros(6), np.full(6, np.inf))
        unbalanced = np.flatnonzero(~res.balanced[c])
        for s in rng.permutation(unbalanced)[:3]:
            active = np.zeros(6, bool)
            active[list(SUBSETS[s])] = True
            assert farkas_holds(G[c], T[c], res.certificate[c, s], lower, upper, active), (c, SUBSETS[s])


def _within(factor, rtol):
    """(G, T): T = g_LR + δ n with n ⊥ g_LR, so that LR alone leaves |δ| = factor × rtol |T| (nnls residual)."""
    G = geometry("kim2020", (0, 0, 0))[0]
    n = np.cross(G[:, 0], G[:, 2])
    n /= np.linalg.norm(n)
    T = G[:, 0] * 1e-2
    return G, T + factor * rtol * np.linalg.norm(T) * n


@pytest.mark.parametrize("factor,balanced", [(0.3, True), (3.0, False)])
def test_engine_balance_threshold_is_rtol(factor, balanced):
    """The kernel calls LR balanced at 0.3 rtol and not at 3 rtol (rtol = 1e-6): the threshold is rtol, no multiple."""
    rtol = 1e-6
    G, T = _within(factor, rtol)
    raw = search_batch(G[None], T[None], rtol=rtol)
    lr = SUBSETS.index((0,))
    assert raw.distance[0, lr] == pytest.approx(factor * rtol, rel=0.2)
    assert bool(raw.balanced[0, lr]) is balanced and raw.status[0, lr] == "ok"


def test_a_set_three_rtol_away_is_unbalanced_on_every_path():
    """LR 3 × rtol from T is not balanced by search_batch, search_many, or the search by either method."""
    rtol = 1e-6
    G, T = _within(3.0, rtol)
    lr = SUBSETS.index((0,))
    assert not search_batch(G[None], T[None], rtol=rtol).balanced[0, lr]
    assert not search_many(G[None], T[None], rtol=rtol).balanced[0, lr]
    for engine in ("exact", "lp"):
        result = search_subsets(model("kim2020"), torque=T, rtol=rtol, max_size=1, engine=engine)
        assert not result.get("LR").balanced and result.get("LR").status == "ok", engine


def _reaches_within(G, T, forces, rtol) -> bool:
    """Finite forces whose 2-norm residual |G F - T| is at most rtol |T| (numpy, here)."""
    return bool(np.isfinite(forces).all()) and np.linalg.norm(G @ forces - T) <= rtol * np.linalg.norm(T)


@pytest.mark.parametrize("hill", [False, True])
def test_a_set_within_rtol_is_balanced_by_search_many(hill):
    """Every set containing LR (0.3 × rtol from T) is balanced by search_many, ok, forces within rtol (cone or box)."""
    # hill: bounds 0 <= F <= 1 N around the 0.01 N the set needs, so that the kernel's bounded l2 and l1 are used
    rtol = 1e-6
    G, T = _within(0.3, rtol)
    bounds = dict(lower=np.zeros(6), upper=np.ones(6)) if hill else {}
    many = search_many(G[None], T[None], rtol=rtol, **bounds)
    assert not many.fallback[0]
    for s, sub in enumerate(SUBSETS):
        if 0 in sub:
            assert many.balanced[0, s] and many.status[0, s] == "ok", (sub, many.message[0, s])
            assert _reaches_within(G, T, many.forces[0, s], rtol) and _reaches_within(G, T, many.forces_l1[0, s], rtol)


#: Sets containing LR whose l2 forces cannot reach T exactly (its part off the plane of LR and SR).
NEAR_SETS = ["LR", "LR+MR", "LR+SR", "LR+MR+SR"]


@pytest.mark.parametrize("engine", ["exact", "lp"])
def test_a_set_within_rtol_is_balanced_by_the_search(engine):
    """LR 0.3 × rtol from T: LR, LR+MR, LR+SR, LR+MR+SR are balanced and ok, l2 and l1 forces within rtol of T."""
    rtol = 1e-6
    G, T = _within(0.3, rtol)
    result = search_subsets(model("kim2020"), torque=T, rtol=rtol, subsets=NEAR_SETS, engine=engine)
    assert [r.label for r in result.subsets] == NEAR_SETS
    for r in result.subsets:
        assert r.balanced and r.status == "ok", (engine, r.label, r.message)
        assert _reaches_within(G, T, r.l2.forces, rtol) and _reaches_within(G, T, r.l1.forces, rtol), r.label
    assert result.get("LR").minimal and not result.get("LR+MR").minimal


def test_a_set_within_rtol_is_balanced_by_the_lp_fallback(monkeypatch):
    """When the exact engine fails, search_many's LP fallback balances the sets containing LR (0.3 × rtol away)."""
    from eomopt.analysis import search_exact

    def broken(*args, **kwargs):
        raise RuntimeError("injected engine fault")
    monkeypatch.setattr(search_exact, "search_batch", broken)
    rtol = 1e-6
    G, T = _within(0.3, rtol)
    lp = default_searcher("lp")._lp_path  # the LP path the engine-lp tests build (built once)
    many = search_many(G[None], T[None], rtol=rtol, subsets=NEAR_SETS, lp=lp)
    assert many.fallback[0]
    for label in NEAR_SETS:
        s = SUBSETS.index(tuple(["LR", "MR", "SR"].index(m) for m in label.split("+")))
        assert many.balanced[0, s] and many.status[0, s] == "ok", (label, many.message[0, s])
        assert _reaches_within(G, T, many.forces[0, s], rtol) and _reaches_within(G, T, many.forces_l1[0, s], rtol)


def test_l1_ties_between_faces_go_to_the_first_face():
    """Two equal columns with equal weights balance T at the same l1 cost: every set holding both puts the force
    on the first (canonical order), as a scan of its faces does."""
    G = np.array([[1.0, 1.0, 0.0, 0.0, -1.0, 0.0],
                  [0.0, 0.0, 1.0, 0.0, 0.0, -1.0],
                  [0.0, 0.0, 0.0, 1.0, 0.0, -1.0]]) * 1e-3
    T = np.array([1e-5, 0.0, 0.0])
    res = search_batch(G[None], T[None])
    for sub in ((0, 1), (0, 1, 2), (0, 1, 2, 3, 4, 5)):
        s = SUBSETS.index(sub)
        assert res.balanced[0, s], sub
        np.testing.assert_allclose(res.forces_l1[0, s, 0], 1e-2, rtol=1e-12)
        assert (res.forces_l1[0, s, 1:] == 0.0).all(), sub
        np.testing.assert_allclose(res.cost_l1[0, s], 1e-2, rtol=1e-12)
