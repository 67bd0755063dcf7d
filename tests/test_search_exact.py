"""Tests of the search's exact engine (eomopt.analysis.search_exact): agreement with the LP path,
the issue-11 items, search_many / batch_rows, the recomputed checks and the LP fallback."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from conftest import SLOW
from scipy.optimize import linprog

from eomopt.analysis import search_exact
from eomopt.analysis.search import (
    SEARCH_COLUMNS,
    SubsetResult,
    SubsetSearcher,
    batch_rows,
    default_searcher,
    search_many,
    search_subsets,
    verify_certificate,
)
from eomopt.analysis.search_lp import LPSearch
from eomopt.cli.main import main
from eomopt.errors import InputError
from eomopt.exact.search import SUBSETS
from eomopt.formulations.problem import ForceProblem, force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.model import load_problem
from eomopt.model.muscles import subset_label

BUNDLED = ("kim2020", "seekid", "volkmann")
ENGINES = ("exact", "lp")
GAZES = ((0.0, 0.0, 0.0), (-20.0, -15.0, 0.0), (20.0, 15.0, 0.0), (-20.0, 15.0, 0.0), (20.0, -15.0, 0.0))
#: Every anatomy × motion × bounds, each at one of the five gazes in turn (36 cases; all 180 with EOMOPT_SLOW=1).
AGREE = ([(p, m, g, h) for p in BUNDLED for m in MOTIONS for g in GAZES for h in (False, True)] if SLOW else
         [(p, m, GAZES[(i + 2 * j + k) % len(GAZES)], h) for i, p in enumerate(BUNDLED)
          for j, m in enumerate(MOTIONS) for k, h in enumerate((False, True))])
TORQUE = (1.5e-5, 0.0, 0.0)  # N·m, of the size of the primitive motions'


pytestmark = pytest.mark.usefixtures("quiet_solvers")


@functools.cache
def _model(name):
    return load_problem(name)


@functools.cache
def _result(name, motion, gaze, hill, engine):
    return search_subsets(_model(name), motion=motion, orientation=gaze, hill=hill, engine=engine)


def _close(a, b, rtol=1e-9) -> bool:
    return (math.isinf(a) and a == b) or abs(a - b) <= rtol * max(abs(a), abs(b), 1e-12)


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def _rows_equal(got, want):
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert list(g) == SEARCH_COLUMNS == list(w)
        bad = {k: (g[k], w[k]) for k in SEARCH_COLUMNS if not _same(g[k], w[k])}
        assert not bad, (w["muscles"], bad)


def _box(problem, hill):
    return (problem.lower, problem.upper) if hill else (np.zeros(6), np.full(6, np.inf))


# --- agreement with the LP path -----------------------------------------------------------------
@pytest.mark.parametrize("problem,motion,gaze,hill", AGREE)
def test_engines_agree_on_sets_costs_margins_and_certificates(problem, motion, gaze, hill):
    """Exact and LP engines: same balanced and minimal sets, l2 costs and both margins to 1e-9, every
    row settled, every certificate of either engine passing verify_certificate."""
    ex, lp = _result(problem, motion, gaze, hill, "exact"), _result(problem, motion, gaze, hill, "lp")
    lower, upper = (ex.problem_data.lower, ex.problem_data.upper) if hill else (None, None)
    for a, b in zip(ex.subsets, lp.subsets):
        assert a.subset == b.subset
        assert a.status == b.status == "ok", (a.label, a.message, b.message)
        assert (a.balanced, a.minimal) == (b.balanced, b.minimal), (a.label, a.distance_rel, b.distance_rel)
        if a.balanced:
            assert _close(a.cost_l2, b.cost_l2), (a.label, a.cost_l2, b.cost_l2)
            assert _close(a.margin, b.margin) and _close(a.margin_arms, b.margin_arms), a.label
        else:
            for s in (a, b):
                ok, gap = verify_certificate(ex.G, ex.torque, s.certificate, s.subset, lower, upper)
                assert ok and s.certificate_ok and gap > 0, (s.label, gap)


def _l1_reference(G, T, subset, lower, upper) -> float:
    """min Σ F on S by scipy's HiGHS on unit columns and T / |T| (tight tolerances), its vertex then
    re-solved exactly on its basis: an independent reference for the l1 cost (N)."""
    idx = list(subset)
    n = np.linalg.norm(G[:, idx], axis=0)
    tn = np.linalg.norm(T)
    A, b = G[:, idx] / n, T / tn
    lo, hi = lower[idx] * n / tn, upper[idx] * n / tn
    res = linprog(1.0 / n, A_eq=A, b_eq=b, bounds=list(zip(lo, np.where(np.isfinite(hi), hi, None))),
                  method="highs", options=dict(primal_feasibility_tolerance=1e-10, dual_feasibility_tolerance=1e-10))
    assert res.status == 0, res.message
    x = res.x.copy()
    free = (x > lo + 1e-9 * np.maximum(1.0, lo)) & (x < hi - 1e-9 * np.maximum(1.0, np.where(np.isfinite(hi), hi, 1)))
    if 0 < free.sum() <= 3:
        fixed = np.where(np.abs(x - lo) <= np.abs(x - hi), lo, hi)
        rhs = b - A[:, ~free] @ fixed[~free]
        xb, *_ = np.linalg.lstsq(A[:, free], rhs, rcond=None)
        y = fixed.copy()
        y[free] = xb
        if np.linalg.norm(A @ y - b) <= 1e-14 and np.all(y >= lo - 1e-15) and np.all(y <= hi + 1e-15):
            x = y
    return float(tn * np.sum(x / n))


@pytest.mark.parametrize("hill", [False, True])
@pytest.mark.parametrize("problem", BUNDLED)
def test_l1_costs_match_a_tight_independent_reference(problem, hill):
    """The exact engine's l1 cost of every balanced set equals a tight independent reference (scipy HiGHS on
    unit columns, its vertex re-solved on its basis) to 1e-9, and is never farther from it than the LP path's.
    Every motion at the gazes of :data:`AGREE` (one per motion; all five with EOMOPT_SLOW=1), whose searches
    the agreement tests share.

    The LP path's l1 (ForceSolver, optimality certified to a gap of 1e-6 in its scaled units) was off by up
    to 2.6e-6 relative (volkmann abduction): the exact engine is the right one there; 1e-5 bounds the LP."""
    worst_exact = worst_lp = 0.0
    for motion, gaze in [(m, g) for p, m, g, h in AGREE if p == problem and h == hill]:
        ex, lp = _result(problem, motion, gaze, hill, "exact"), _result(problem, motion, gaze, hill, "lp")
        lower, upper = _box(ex.problem_data, hill)
        for a, b in zip(ex.subsets, lp.subsets):
            if not a.balanced:
                continue
            ref = _l1_reference(ex.G, ex.torque, a.subset, lower, upper)
            err_exact, err_lp = abs(a.cost_l1 - ref) / ref, abs(b.cost_l1 - ref) / ref
            assert err_exact <= max(err_lp, 1e-12), (motion, gaze, a.label, err_exact, err_lp)
            worst_exact, worst_lp = max(worst_exact, err_exact), max(worst_lp, err_lp)
    assert worst_exact <= 1e-9, worst_exact
    assert worst_lp <= 1e-5, worst_lp


# --- issue 11 -----------------------------------------------------------------------------------
def _scaled(strength, hill):
    """kim2020 elevation at (15, -10, 0), and the same with SR's column of G times ``strength`` (bounds divided)."""
    base = force_problem(_model("kim2020"), motion="elevation", orientation=(15.0, -10.0, 0.0), hill=hill)
    G = base.G.copy()
    G[:, 2] *= strength
    lower, upper = base.lower.copy(), base.upper.copy()
    lower[2] /= strength
    upper[2] /= strength
    return base, ForceProblem(G, base.torque, lower=lower, upper=upper)


@pytest.mark.parametrize("hill", [False, True])
@pytest.mark.parametrize("strength", [1e9, 1e-12])
@pytest.mark.parametrize("engine", ENGINES)
def test_balance_is_invariant_to_positive_column_scaling(engine, strength, hill):
    """Scaling one muscle's column of G by 1e9 or 1e-12 (its bounds by the inverse) leaves the balance test's
    verdicts unchanged (issue 11): the exact engine's balanced sets, the LP's d_S <= rtol."""
    base, scaled = _scaled(strength, hill)
    searcher = SubsetSearcher(engine=engine)
    a, b = searcher.search_problem(base, hill=hill), searcher.search_problem(scaled, hill=hill)

    def verdict(res):
        return {s.subset for s in res.subsets if (s.balanced if engine == "exact" else s.distance_rel <= res.rtol)}
    assert verdict(a) == verdict(b) and verdict(a)


@pytest.mark.parametrize("hill", [False, True])
@pytest.mark.parametrize("strength", [1e9, 1e-12])
@pytest.mark.parametrize("engine", ENGINES)
def test_scaled_columns_give_the_same_settled_sets(engine, strength, hill):
    """With one column scaled by 1e9 or 1e-12 every row is settled and the balanced and minimal sets are unchanged."""
    base, scaled = _scaled(strength, hill)
    searcher = SubsetSearcher(engine=engine)
    a, b = searcher.search_problem(base, hill=hill), searcher.search_problem(scaled, hill=hill)
    assert all(s.status == "ok" for s in b.subsets), [(s.label, s.message) for s in b.subsets if s.status != "ok"]
    assert _sets(a) == _sets(b)


def test_lp_path_costs_match_the_exact_engine_on_a_scaled_column():
    """SR's column × 1e9 (Hill bounds): the LP path's l2 and l1 costs of balanced sets equal the exact engine's (1e-6)."""
    # 1e-6 is the LP's certified gap: the normalised solve finds the minimiser, not just some forces
    _, scaled = _scaled(1e9, True)
    ex = default_searcher("exact").search_problem(scaled, hill=True)
    sets = [a.subset for a in ex.subsets if a.balanced]
    lp = default_searcher("lp").search_problem(scaled, hill=True, subsets=sets)
    balanced = [(ex.get(b.subset), b) for b in lp.subsets]
    assert len(balanced) == len(sets) > 0 and all(b.balanced for _, b in balanced)
    for a, b in balanced:
        assert abs(a.cost_l2 - b.cost_l2) <= 1e-6 * a.cost_l2, (a.label, a.cost_l2, b.cost_l2)
        assert abs(a.cost_l1 - b.cost_l1) <= 1e-6 * a.cost_l1, (a.label, a.cost_l1, b.cost_l1)


def _failing(solve):
    """An LPSearch._force whose l2 fails (status error), as a solver fault would."""
    def force(self, formulation, problem):
        sol = solve(self, formulation, problem)
        return replace(sol, status="error", message="injected fault") if formulation == "l2" else sol
    return force


@pytest.mark.parametrize("engine", ENGINES)
def test_error_row_is_never_balanced(engine, monkeypatch):
    """When the l2 forces of balanced sets fail (lp engine, and the exact engine's LP fallback after an
    engine error), those rows say 'error' and balanced=False, minimal=False (issue 11)."""
    monkeypatch.setattr(LPSearch, "_force", _failing(LPSearch._force))
    if engine == "exact":
        real = search_exact.search_batch

        def broken(*args, **kwargs):
            out = real(*args, **kwargs)
            out.status_code[out.balanced] = 2
            return out
        monkeypatch.setattr(search_exact, "search_batch", broken)
    res = search_subsets(_model("kim2020"), motion="elevation", searcher=SubsetSearcher(engine=engine))
    errors = [s for s in res.subsets if s.status == "error"]
    assert errors and all(not s.balanced and not s.minimal for s in errors)
    assert all(not r["balanced"] for r in res.rows() if r["status"] == "error")
    with pytest.raises(ValueError, match="cannot be balanced"):
        SubsetResult((0,), "error", True)


@pytest.mark.parametrize("hill", [False, True])
def test_search_many_never_reports_an_error_row_balanced(hill):
    """In search_many's arrays no row with status error is balanced or minimal (fuzzed hard targets)."""
    from test_exact_batch import _fuzz_batch

    G, T, lo, up, _ = _fuzz_batch(seed=7, n=120)
    keep = np.abs(T).max(axis=1) > 0
    res = search_many(G[keep], T[keep], **(dict(lower=lo[keep], upper=up[keep]) if hill else {}))
    err = res.status_code == 2
    assert not (res.balanced & err).any() and not (res.minimal & err).any()


def _sets(result):
    return ({s.subset for s in result.balanced_sets()}, {s.subset for s in result.minimal_sets()})


@pytest.mark.parametrize("size", [1e160, 1e-200])
@pytest.mark.parametrize("engine", ENGINES)
def test_huge_and_tiny_torques_give_the_same_sets(engine, size):
    """A torque of 1e160 or 1e-200 N·m balances the same sets (and minimal sets) as 1.5e-5 N·m along the same
    axis, every row settled, l2 forces scaled by the ratio (API; issue 11)."""
    model = _model("kim2020")
    ref = search_subsets(model, torque=TORQUE, engine=engine)
    got = search_subsets(model, torque=(size, 0.0, 0.0), engine=engine)
    assert _sets(got) == _sets(ref)
    assert all(s.status == "ok" for s in got.subsets), [(s.label, s.message) for s in got.subsets if s.status != "ok"]
    ratio = size / TORQUE[0]
    for a, b in zip(ref.subsets, got.subsets):
        if a.balanced:
            np.testing.assert_allclose(b.forces / ratio, a.forces, rtol=1e-6, atol=1e-9 * a.forces.max())


@pytest.mark.parametrize("size", ["1e160", "1e-200"])
@pytest.mark.parametrize("engine", ENGINES)
def test_cli_huge_and_tiny_torques_give_the_same_sets(engine, size, tmp_path, capsys):
    """'eomopt search --torque 1e160,0,0' (and 1e-200) writes the balanced and minimal sets of 1.5e-5 (issue 11)."""
    frames = []
    for torque in (f"{TORQUE[0]:g},0,0", f"{size},0,0"):
        out = tmp_path / f"{torque}.csv"
        assert main(["search", "--torque", torque, "--method", engine, "--output", str(out)]) == 0
        frames.append(pd.read_csv(out))
    capsys.readouterr()
    ref, got = frames
    assert (got["status"] == "ok").all()
    for col in ("balanced", "minimal"):
        assert set(got.loc[got[col], "muscles"]) == set(ref.loc[ref[col], "muscles"])


@pytest.mark.parametrize("engine", ENGINES)
def test_zero_torque_is_refused_clearly(engine, capsys):
    """A zero torque is refused by the API, search_many and the CLI with a message saying why (issue 11)."""
    with pytest.raises(InputError, match="torque is zero: every muscle set balances it with F = 0"):
        search_subsets(_model("kim2020"), torque=(0.0, 0.0, 0.0), engine=engine)
    with pytest.raises(InputError, match="torque is zero in case 1"):
        search_many(np.zeros((2, 3, 6)) + 1e-3, np.array([TORQUE, (0.0, 0.0, 0.0)]))
    assert main(["search", "--torque", "0,0,0", "--method", engine]) == 2
    assert "--torque is zero" in capsys.readouterr().err


# --- search_many / batch_rows -------------------------------------------------------------------
def _cases(hill):
    model = _model("kim2020")
    problems = [force_problem(model, motion=m, orientation=o, hill=hill)
                for m in MOTIONS for o in ((0.0, 0.0, 0.0), (15.0, -10.0, 0.0))]
    G = np.stack([p.G for p in problems])
    T = np.stack([p.torque for p in problems])
    kw = dict(lower=np.stack([p.lower for p in problems]), upper=np.stack([p.upper for p in problems])) if hill else {}
    return problems, G, T, kw


def test_batch_rows_filter_by_max_size_and_subsets():
    """max_size=2 gives the 21 rows of 1-2 muscles; subsets gives those rows in canonical order; minimal is
    judged against every proper subset (the rows equal the full search's)."""
    problems, G, T, _ = _cases(False)
    res = search_subsets(_model("kim2020"), motion=problems[0].motion)
    base = res.base_row()
    batch = search_many(G, T, max_size=2)
    full = {r["muscles"]: r for r in batch_rows(batch, 0, base=base)}
    rows = batch_rows(batch, 0, base=base, max_size=2)
    assert [r["muscles"] for r in rows] == [subset_label(s) for s in SUBSETS[:21]]
    picked = batch_rows(batch, 0, base=base, subsets=["MR+SR+IR+IO", "SO+IR", (0, 1, 2)])
    assert [r["muscles"] for r in picked] == ["IR+SO", "LR+MR+SR", "MR+SR+IR+IO"]
    _rows_equal(picked, [full[r["muscles"]] for r in picked])


@pytest.mark.parametrize("args,kwargs,match", [
    ((np.ones((2, 3, 5)), np.ones((2, 3))), {}, "G must be"),
    ((np.ones((2, 3, 6)), np.ones((3, 3))), {}, "G must be"),
    ((np.ones((1, 3, 6)), np.ones((1, 3))), dict(rtol=0.0), "rtol"),
    ((np.ones((1, 3, 6)), np.ones((1, 3))), dict(max_size=7), "max_size"),
    ((np.ones((1, 3, 6)), np.ones((1, 3))), dict(subsets=["SR+XX"]), "unknown muscle"),
    ((np.ones((1, 3, 6)), np.ones((1, 3))), dict(inertia=-1.0), "inertia"),
    ((np.ones((1, 3, 6)), np.ones((1, 3))), dict(lower=np.ones(6), upper=np.zeros(6)), "lower"),
    ((np.full((1, 3, 6), np.nan), np.ones((1, 3))), {}, "finite"),
])
def test_search_many_refuses_bad_input(args, kwargs, match):
    """Bad shapes, rtol, max_size, subsets, inertia, bounds or non-finite G raise InputError."""
    with pytest.raises(InputError, match=match):
        search_many(*args, **kwargs)


def test_batch_rows_refuses_bad_input():
    """A base with a missing or unknown column, a bad case index, hill not matching the batch, or no batch raise."""
    problems, G, T, _ = _cases(False)
    batch = search_many(G[:2], T[:2])
    base = search_subsets(_model("kim2020"), motion=problems[0].motion).base_row()
    for bad, match in [({k: v for k, v in base.items() if k != "hill"}, "missing: hill"),
                       ({**base, "sigma_mm": 1.0}, "unknown: sigma_mm"), ({**base, "hill": True}, "hill=True")]:
        with pytest.raises(InputError, match=match):
            batch_rows(batch, 0, base=bad)
    for i in (2, -1, True, 0.5):
        with pytest.raises(InputError, match="case index"):
            batch_rows(batch, i, base=base)
    with pytest.raises(InputError, match="SearchResult"):
        batch_rows({"balanced": None}, 0, base=base)


# --- recomputed checks and the LP fallback --------------------------------------------------------
def _tampered(monkeypatch, change):
    """Make search_exact's engine call return its result changed by ``change(result)`` (in place)."""
    real = search_exact.search_batch

    def call(G, torque, **kwargs):
        out = real(G, torque, **kwargs)
        change(out, G)
        return out
    monkeypatch.setattr(search_exact, "search_batch", call)


def _first_balanced(G, T, c):
    return int(np.flatnonzero(search_many(G[c:c + 1], T[c:c + 1]).balanced[0])[0])


def test_unsettled_case_falls_back_to_the_lp_path(monkeypatch):
    """A case with an engine error row has that row settled again by the LP path: every row's message says which
    path settled it, the case has the LP engine's sets, rows equal to the searcher's; the other cases are untouched."""
    problems, G, T, _ = _cases(False)
    G, T = G[:3], T[:3]
    s = _first_balanced(G, T, 1)
    untouched = search_many(G, T)

    def err(out, g):
        out.status_code[(g == G[1]).all(axis=(1, 2)), s] = 2  # case 1, wherever it is in the call
    _tampered(monkeypatch, err)
    batch = search_many(G, T, inertia=_model("kim2020").inertia)
    assert batch.fallback.tolist() == [False, True, False]
    label = subset_label(SUBSETS[s])
    assert "settled by the LP path" in batch.message[1, s] and f"error: {label}" in batch.message[1, s]
    assert all(m == f"settled by the exact engine (the LP path settled {label})"
               for k, m in enumerate(batch.message[1]) if k != s)
    assert list(batch.lp_solver[:, s]) == ["exact", "highs", "exact"]
    assert (np.delete(batch.lp_solver, s, axis=1) == "exact").all()
    np.testing.assert_array_equal(batch.balanced[[0, 2]], untouched.balanced[[0, 2]])
    lp = search_subsets(_model("kim2020"), motion=problems[1].motion, orientation=problems[1].orientation, engine="lp")
    assert {SUBSETS[k] for k in np.flatnonzero(batch.balanced[1])} == {r.subset for r in lp.balanced_sets()}
    res = search_subsets(_model("kim2020"), motion=problems[1].motion, orientation=problems[1].orientation)  # same fallback
    assert all("LP path" in r.message for r in res.subsets)
    # the two LP searches get their G by different calls (the stacked batch, the searcher's own geometry),
    # equal to rounding: a float may differ in its last bits (seen: distance_rel 1 ulp apart in a full run)
    got, want = batch_rows(batch, 1, base=res.base_row()), res.rows()
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert list(g) == SEARCH_COLUMNS == list(w)
        bad = {k: (g[k], w[k]) for k in SEARCH_COLUMNS if not _same(g[k], w[k])
               and not (isinstance(g[k], float) and isinstance(w[k], float) and _close(g[k], w[k], rtol=1e-12))}
        assert not bad, (w["muscles"], bad)


def test_fallback_settles_only_the_failed_subsets(monkeypatch):
    """Of a case with one engine error row, only that subset goes to the LP path (its row the LP engine's);
    every other row keeps the engine's answer, and minimality is judged again over all 63 subsets."""
    problems, G, T, _ = _cases(False)
    G, T = G[:1], T[:1]
    untouched = search_many(G, T)
    s = _first_balanced(G, T, 0)
    asked = []
    real_settle = LPSearch.settle

    def spy(self, base, cands, **kw):
        asked.append(tuple(cands))
        return real_settle(self, base, cands, **kw)
    monkeypatch.setattr(LPSearch, "settle", spy)
    _tampered(monkeypatch, lambda out, g: out.status_code.__setitem__((0, s), 2))
    batch = search_many(G, T)
    assert asked == [(SUBSETS[s],)] and batch.fallback.tolist() == [True]
    assert (batch.status_code[0] == 0).all()
    others = np.arange(63) != s
    for name in ("forces", "forces_l1", "distance", "certificate", "balanced", "minimal"):
        np.testing.assert_array_equal(getattr(batch, name)[0, others], getattr(untouched, name)[0, others], name)
    lp = search_subsets(_model("kim2020"), motion=problems[0].motion, orientation=problems[0].orientation, engine="lp")
    want = lp.get(SUBSETS[s])
    assert batch.balanced[0, s] == want.balanced and batch.minimal[0, s] == want.minimal
    np.testing.assert_allclose(batch.forces[0, s], want.forces, rtol=1e-6, atol=1e-9 * np.abs(want.forces).max())
    assert batch.qp_solver[0, s] == want.solver and batch.lp_solver[0, s] == "highs"


def test_fallback_row_left_unsettled_qualifies_its_supersets_minimality(monkeypatch):
    """When the LP path cannot settle a failed row either, it is neither balanced nor minimal, and a balanced
    superset with no other balanced proper subset is minimal 'unless' that row balances, as the LP engine says."""
    problems, G, T, _ = _cases(False)
    G, T = G[:1], T[:1]
    s = _first_balanced(G, T, 0)
    sub = SUBSETS[s]

    def unsettled(self, base, cands, **kw):
        return {c: SubsetResult(c, "error", False, message="injected") for c in cands}
    monkeypatch.setattr(LPSearch, "settle", unsettled)
    _tampered(monkeypatch, lambda out, g: out.status_code.__setitem__((0, s), 2))
    batch = search_many(G, T)
    assert not batch.balanced[0, s] and not batch.minimal[0, s] and batch.status_code[0, s] == 2
    assert "injected" in batch.message[0, s]
    bal, qualified = batch.balanced[0], 0
    for k, other in enumerate(SUBSETS):
        if set(sub) < set(other) and bal[k]:
            alone = not any(bal[search_exact.INDEX[o]] for o in SUBSETS if set(o) < set(other))
            assert batch.minimal[0, k] == alone
            assert (f"minimal unless {subset_label(sub)} (not settled) balances" in batch.message[0, k]) == alone
            qualified += alone
    assert qualified  # the case has such a superset (else the test shows nothing)


def test_engine_failure_sends_every_case_to_the_lp_path(monkeypatch):
    """When the engine raises (not an input error), every case is searched by the LP path and says so."""
    problems, G, T, _ = _cases(False)

    def boom(*args, **kwargs):
        raise RuntimeError("kernel exploded")
    monkeypatch.setattr(search_exact, "search_batch", boom)
    batch = search_many(G[:2], T[:2])
    assert batch.fallback.all() and all("exact engine failed (RuntimeError: kernel exploded)" in m
                                        for m in batch.message.ravel())
    assert (batch.status_code == 0).all() and batch.balanced.any()


@pytest.mark.parametrize("fault,status", [("forces", "error"), ("cost", "error"), ("certificate", "unproven")])
def test_recomputed_checks_catch_a_wrong_engine_answer(monkeypatch, fault, status):
    """Forces off by 1 %, an l2 cost off by 1e-9, or a certificate pointing the wrong way are caught by the
    recomputed checks: the row is flagged (error / unproven) and the case goes to the LP path."""
    problems, G, T, _ = _cases(False)
    G, T = G[:1], T[:1]
    s_bal = _first_balanced(G, T, 0)
    s_unb = int(np.flatnonzero(~search_many(G, T).balanced[0])[0])

    def change(out, g):
        if fault == "forces":
            out.forces[0, s_bal] *= 1.01
        elif fault == "cost":
            out.cost_l2[0, s_bal] *= 1 + 1e-9
        else:
            out.certificate[0, s_unb] *= -1.0
    _tampered(monkeypatch, change)
    batch = search_many(G, T)
    s = s_unb if fault == "certificate" else s_bal
    assert batch.fallback[0] and f"{status}: {subset_label(SUBSETS[s])}" in batch.message[0, s]
    assert (batch.status_code[0] == 0).all()  # the LP path settled every row


def _special_values(rng, shape):
    """Random values with zeros, ±inf and NaN mixed in."""
    v = rng.normal(size=shape)
    pick = rng.random(shape)
    v[pick < 0.15] = 0.0
    v[(pick >= 0.15) & (pick < 0.2)] = np.inf
    v[(pick >= 0.2) & (pick < 0.25)] = -np.inf
    v[(pick >= 0.25) & (pick < 0.3)] = np.nan
    return v


def _support_by_loops(c, lo, up):
    """h_S per (case, subset) by Python loops: Σ_{j∈S} (c_j u_j if c_j > 0) + (c_j l_j if c_j < 0)."""
    h = np.zeros(c.shape[:-1])
    with np.errstate(invalid="ignore"):  # −inf × 0 is NaN, as it must be
        for n in range(c.shape[0]):
            for k, sub in enumerate(SUBSETS):
                total = 0.0
                for j in sub:
                    cj = c[n, k, j]
                    total += (cj * up[n, j] if cj > 0 else 0.0) + (cj * lo[n, j] if cj < 0 else 0.0)
                h[n, k] = total
    return h


@pytest.mark.parametrize("cone", [True, False])
def test_recheck_support_function_matches_a_loop_over_members(cone):
    """The re-check's h_S (the cone's short form and the bounded sum) equals a per-member loop, inf and NaN included."""
    rng = np.random.default_rng(11)
    c = _special_values(rng, (5, 63, 6))
    lo = np.zeros((5, 6)) if cone else np.abs(rng.normal(size=(5, 6)))
    up = np.full((5, 6), np.inf) if cone else lo + np.abs(rng.normal(size=(5, 6)))
    got = search_exact._support(c, lo[:, None, :], up[:, None, :], cone)
    np.testing.assert_array_equal(got, _support_by_loops(c, lo, up))


def test_recheck_force_box_matches_a_loop_over_muscles():
    """The re-check's force box (finite, zero off S, within bounds ± tol on S) equals a per-muscle loop."""
    rng = np.random.default_rng(12)
    F = _special_values(rng, (4, 63, 6))
    lo, up, tol = rng.normal(size=(4, 6)) - 0.5, rng.normal(size=(4, 6)) + 0.5, np.full((4, 63), 0.1)
    want = np.ones((4, 63), dtype=bool)
    for n in range(4):
        for k, sub in enumerate(SUBSETS):
            for j in range(6):
                f = F[n, k, j]
                inside = math.isfinite(f) and lo[n, j] - tol[n, k] <= f <= up[n, j] + tol[n, k]
                want[n, k] &= inside if j in sub else f == 0
    members = np.array([[j in sub for j in range(6)] for sub in SUBSETS])
    got = search_exact._in_box(F, lo[:, None, :], up[:, None, :], tol, members[None])
    np.testing.assert_array_equal(got, want)
