"""The balance tolerance of the subset search: a set whose distance from T is a few rtol is unbalanced, one
within a fraction of rtol balances, on both engines. The oracle is geometric: one muscle reaches only the ray
along its moment arm g, so T = g + δ n (n ⊥ g, |n| = 1) lies δ / |T| from its reach (2-norm; the engines'
∞-norm figure differs by at most √3 either way)."""

from __future__ import annotations

import numpy as np
import pytest

from eomopt.analysis.search import SubsetSearcher
from eomopt.exact.search import SUBSETS
from eomopt.formulations.problem import force_problem

ENGINES = ("exact", "lp")
RTOL = 1e-6


@pytest.fixture(scope="module")
def searchers():
    """One SubsetSearcher per engine, built once for the module."""
    return {engine: SubsetSearcher(engine=engine) for engine in ENGINES}


def _one_muscle_result(kim, searcher, distance_rel):
    """The search's record of the set {LR} for T = g_LR + δ n with δ / |T| = ``distance_rel``."""
    g = force_problem(kim, motion="adduction").G[:, 0]
    n = np.cross(g, [0.0, 0.0, 1.0])
    n /= np.linalg.norm(n)
    delta = distance_rel * np.linalg.norm(g) / np.sqrt(1 - distance_rel**2)  # δ / |g + δ n| = distance_rel
    T = g + delta * n
    assert np.linalg.norm(T - (T @ g / (g @ g)) * g) / np.linalg.norm(T) == pytest.approx(distance_rel, rel=1e-6)
    problem = force_problem(kim, torque=T)
    res = searcher.search_problem(problem, rtol=RTOL, subsets=[(0,)])
    (row,) = [s for s in res.subsets if s.subset == (0,)]
    return row


@pytest.mark.parametrize("engine", ENGINES)
def test_a_set_three_rtol_from_the_torque_is_unbalanced(kim, engine, searchers):
    """{LR} at a distance of 3 rtol (2-norm; at least √3 rtol in any norm the engines use) does not balance T."""
    row = _one_muscle_result(kim, searchers[engine], 3 * RTOL)
    assert not row.balanced and row.status in ("ok", "unproven")
    assert row.distance_rel > RTOL


@pytest.mark.parametrize("engine", ENGINES)
def test_a_set_a_third_of_rtol_from_the_torque_balances(kim, engine, searchers):
    """{LR} at a distance of 0.3 rtol balances T (within the tolerance)."""
    row = _one_muscle_result(kim, searchers[engine], 0.3 * RTOL)
    assert row.balanced and row.distance_rel <= RTOL


def test_the_exact_engine_itself_finds_a_set_three_rtol_away_unbalanced(kim, searchers):
    """The exact kernel's own balance test (not the LP path it falls back to) settles {LR} at 3 rtol as unbalanced."""
    row = _one_muscle_result(kim, searchers["exact"], 3 * RTOL)
    assert not row.balanced and row.balance_solver == "exact" and "LP path" not in row.message


def test_the_recheck_overrules_a_kernel_that_balances_a_set_five_rtol_away(kim, searchers, monkeypatch):
    """A kernel run at 10 × rtol calls {LR} balanced at 5 rtol; the recheck at rtol refuses it: the row ends unbalanced."""
    from eomopt.analysis import search_exact

    real = search_exact.search_batch

    def lenient(G, torque, *, rtol, **kw):
        out = real(G, torque, rtol=10 * rtol, **kw)
        assert out.balanced[0, SUBSETS.index((0,))]  # the lie the recheck has to catch
        return out

    monkeypatch.setattr(search_exact, "search_batch", lenient)
    row = _one_muscle_result(kim, searchers["exact"], 5 * RTOL)
    assert not row.balanced


def test_the_recheck_refuses_a_kernels_certificate_that_does_not_separate(kim, searchers, monkeypatch):
    """A kernel whose {LR} certificate is y = −n − 10⁻⁶ ĝ (y·g < 0, but y·T < 0 too) is overruled: the final y separates."""
    from eomopt.analysis import search_exact

    real = search_exact.search_batch

    def wrong(G, torque, **kw):
        out = real(G, torque, **kw)
        g, T = G[0][:, 0], torque[0]
        gh = g / np.linalg.norm(g)
        n = T - (T @ gh) * gh
        y = -n / np.linalg.norm(n) - 1e-6 * gh
        assert y @ g < 0 and y @ T < 0  # h(y) = 0 > y·T: it proves nothing
        out.certificate[0, SUBSETS.index((0,))] = y / np.linalg.norm(y)
        return out

    monkeypatch.setattr(search_exact, "search_batch", wrong)
    row = _one_muscle_result(kim, searchers["exact"], 3 * RTOL)
    g = force_problem(kim, motion="adduction").G[:, 0]
    T = row.nnls.torque_target
    assert not row.balanced and row.certificate is not None
    assert row.certificate @ T > 0 and row.certificate @ g <= 0  # h(y) = 0 on the ray: a real Farkas proof
