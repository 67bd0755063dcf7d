"""Tests of eomopt.analysis.search_results: the one search result type (N targets, ``[i]`` one target),
its rows, and its error paths, on both engines."""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from itertools import combinations

import numpy as np
import pytest

import eomopt
from eomopt.analysis.search import SearchResult, SubsetSearcher, search_many, search_subsets
from eomopt.analysis.search_results import ARRAY_FIELDS
from eomopt.errors import InputError
from eomopt.formulations.problem import force_problem
from eomopt.model import load_problem
from eomopt.model.muscles import MUSCLES
from eomopt.tables import SEARCH

ENGINES = ("exact", "lp")
ROW_FIELDS = (*ARRAY_FIELDS, "message", "lp_solver", "qp_solver")
#: Three targets: two motions at primary position, one at an eccentric gaze.
TARGETS = (("adduction", (0.0, 0.0, 0.0)), ("elevation", (0.0, 0.0, 0.0)), ("depression", (15.0, -10.0, 0.0)))


@functools.cache
def _kim():
    return load_problem("kim2020")


@functools.cache
def _problems(hill):
    return tuple(force_problem(_kim(), motion=m, orientation=o, hill=hill) for m, o in TARGETS)


@functools.cache
def _batch(hill):
    """search_many of the three TARGETS stacked (exact engine)."""
    ps = _problems(hill)
    kw = dict(lower=np.stack([p.lower for p in ps]), upper=np.stack([p.upper for p in ps])) if hill else {}
    return search_many(np.stack([p.G for p in ps]), np.stack([p.torque for p in ps]), inertia=_kim().inertia, **kw)


def _equal(a, b) -> bool:
    """Arrays equal element for element, NaN equal to NaN."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == "f":
        return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))
    return a.shape == b.shape and bool(np.all(a == b))


def _rows_equal(got, want, rtol=0.0) -> bool:
    """Rows with the same keys and values (floats to ``rtol`` relative, NaN equal to NaN)."""
    def same(x, y):
        if isinstance(x, float) and isinstance(y, float):
            return (math.isnan(x) and math.isnan(y)) or x == y or abs(x - y) <= rtol * max(abs(x), abs(y))
        return x == y
    return len(got) == len(want) and all(list(g) == list(w) and all(same(g[k], w[k]) for k in w)
                                         for g, w in zip(got, want))


# --- [i] of a batch is the one-target search -------------------------------------------------
@pytest.mark.parametrize("hill", [False, True])
def test_target_i_of_a_search_many_batch_is_its_one_target_search(hill):
    """search_many(...)[i] has, array for array, the one-target exact search of target i (SubsetSearcher)."""
    batch = _batch(hill)
    searcher = SubsetSearcher(engine="exact")
    assert len(batch) == len(TARGETS)
    for i, problem in enumerate(_problems(hill)):
        one = searcher.search_problem(problem, hill=hill, inertia=_kim().inertia)
        view = batch[i]
        assert len(view) == len(one) == 1
        bad = [k for k in ROW_FIELDS if not _equal(getattr(view, k), getattr(one, k))]
        assert not bad, (i, bad)


@pytest.mark.parametrize("engine", ENGINES)
def test_target_i_of_an_api_search_is_the_one_target_search(engine):
    """eomopt.search over three motions: result[i] gives the rows and sets of search_subsets of motion i alone
    (exact engine: every value; LP path: floats to 1e-12, as HiGHS's warm starts leave the last bits to the
    order of the targets)."""
    motions = [m for m, _ in TARGETS]
    result = eomopt.search(motion=motions, method=engine)
    assert len(result) == 3 and [r.motion for r in result] == motions
    for i, motion in enumerate(motions):
        alone = search_subsets(_kim(), motion=motion, engine=engine)
        assert _rows_equal(result[i].rows(), alone.rows(), rtol=0.0 if engine == "exact" else 1e-12), motion
        assert [s.label for s in result[i].minimal_sets()] == [s.label for s in alone.minimal_sets()]
        assert result[i].min_size() == alone.min_size()
    assert _rows_equal(result.rows(), [r for i in range(3) for r in result[i].rows()])


# --- the one-target view -----------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_rows_cover_the_tested_subsets_with_the_declared_columns(engine):
    """max_size=2: 21 rows labelled by the one- and two-muscle sets (enumerated here), columns exactly SEARCH's."""
    result = search_subsets(_kim(), motion="adduction", max_size=2, engine=engine)
    want = ["+".join(MUSCLES[i] for i in c) for k in (1, 2) for c in combinations(range(6), k)]
    frame = result.to_frame()
    assert list(frame.columns) == SEARCH.names
    assert frame["muscles"].tolist() == want == [s.label for s in result.subsets]
    assert (frame["size"] == [len(m.split("+")) for m in want]).all()


@pytest.mark.parametrize("engine", ENGINES)
def test_view_records_agree_with_the_arrays_and_reach_the_torque(engine):
    """Each balanced record's l2 forces are the arrays' row, are zero off the set and give G F = T (numpy here)."""
    result = search_subsets(_kim(), motion="elevation", engine=engine)
    G, T = result.G, result.torque
    for k, rec in enumerate(result.subsets):
        assert rec.balanced == bool(result.balanced[0, k]) and rec.status == result.status[0, k]
        if rec.balanced:
            F = rec.l2.forces
            assert _equal(F, result.forces[0, k])
            assert np.all(F[[i for i in range(6) if i not in rec.subset]] == 0)
            assert np.linalg.norm(G @ F - T) <= 1e-9 * np.linalg.norm(T)
            assert rec.cost_l2 == pytest.approx(float(F @ F), rel=1e-12)


def test_min_size_is_none_when_no_tested_set_balances():
    """Single muscles cannot balance adduction (a 3-d torque): min_size() is None, no minimal set."""
    result = search_subsets(_kim(), motion="adduction", max_size=1)
    assert result.min_size() is None and result.minimal_sets() == [] and not result.balanced[0, :6].any()


# --- error paths ---------------------------------------------------------------------------------
def test_index_out_of_range_or_not_an_integer_is_refused():
    """batch[3] of three targets raises IndexError; batch['a'] and batch[True] raise TypeError."""
    batch = _batch(False)
    assert _equal(batch[-1].balanced, batch[2].balanced)
    with pytest.raises(IndexError, match="out of range"):
        batch[3]
    for key in ("a", True, 0.5):
        with pytest.raises(TypeError, match="target number"):
            batch[key]


def test_one_target_methods_refuse_a_batch_and_bare_arrays():
    """get / minimal_sets / rows on three targets ask for result[i]; on search_many's bare arrays, for batch_rows."""
    batch = _batch(False)
    with pytest.raises(ValueError, match=r"holds 3 targets: take result\[i\]"):
        batch.get("LR")
    with pytest.raises(ValueError, match="batch_rows"):
        batch[0].minimal_sets()
    with pytest.raises(ValueError, match="batch_rows"):
        batch.rows()


def test_an_untested_subset_is_refused_by_get():
    """get('MR+SR+IR') after max_size=2 raises InputError saying it was not tested."""
    with pytest.raises(InputError, match="MR\\+SR\\+IR was not tested"):
        search_subsets(_kim(), motion="adduction", max_size=2).get("MR+SR+IR")


def test_constructor_refuses_bad_shapes_and_balanced_error_rows():
    """A SearchResult with a (N, 62) field, a balanced row of status error, a minimal row not balanced, or
    ForceProblems for some targets only raises ValueError."""
    batch = _batch(False)
    with pytest.raises(ValueError, match="cost_l2 must have shape"):
        replace(batch, cost_l2=batch.cost_l2[:, :62])
    k = int(np.flatnonzero(batch.balanced[0])[0])
    codes = batch.status_code.copy()
    codes[0, k] = 2
    with pytest.raises(ValueError, match="cannot be balanced"):
        replace(batch, status_code=codes)
    unbalanced = int(np.flatnonzero(~batch.balanced[0])[0])
    minimal = batch.minimal.copy()
    minimal[0, unbalanced] = True
    with pytest.raises(ValueError, match="minimal row must be balanced"):
        replace(batch, minimal=minimal)
    with pytest.raises(ValueError, match="one entry per target"):
        replace(batch, problems=_problems(False)[:1])


def test_concat_refuses_nothing_and_mismatched_results():
    """concat([]) and concat of searches at different rtol or engine raise InputError."""
    a = search_subsets(_kim(), motion="adduction")
    with pytest.raises(InputError, match="no SearchResult"):
        SearchResult.concat([])
    for other in (search_subsets(_kim(), motion="adduction", rtol=1e-8),
                  search_subsets(_kim(), motion="adduction", engine="lp")):
        with pytest.raises(InputError, match="must share"):
            SearchResult.concat([a, other])
    with pytest.raises(InputError, match="carry their ForceProblems"):
        SearchResult.concat([a, _batch(False)[0]])
