"""solvers/stacked.py: l2 on the exact engine as array passes gives the per-case pipeline's records, bit for bit."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest

from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.solvers import stacked
from eomopt.solvers.engine import ForceSolver

SUBSETS = (None, "LR", "LR+MR", "MR+SR+IR", "LR+MR+SR+IR", "SO+IO", "MR+SR+IR+SO+IO")


def _mixed(model, n=60, seed=3):
    """A random batch: gazes, motions, random torques, Hill bounds, subsets, zero torque, upper and fixed bounds."""
    rng = np.random.default_rng(seed)
    motions = list(MOTIONS)
    out = []
    for i in range(n):
        kw = dict(orientation=(*rng.uniform(-30, 30, 2).round(2), 0.0), hill=bool(rng.integers(2)))
        subset = SUBSETS[rng.integers(len(SUBSETS))]
        if subset:
            kw["muscles"] = subset
        if i % 20 == 7:
            kw["torque"] = [0.0, 0.0, 0.0]
        elif i % 3 == 0:
            kw["torque"] = (rng.normal(size=3) * 10 ** rng.uniform(-6, -4)).tolist()
        else:
            kw["motion"] = motions[rng.integers(len(motions))]
        p = force_problem(model, **kw)
        if i % 10 == 4:  # an upper bound on SR, at its lower bound (fixed) every other time
            upper = p.upper.copy()
            upper[2] = p.lower[2] + (0.0 if i % 20 == 4 else 1e-3)
            p = replace(p, upper=upper)
        out.append(p)
    return out


def _bits(sol) -> dict:
    """Every field of a Solution but the timings, arrays as bytes (NaN == NaN, -0.0 != 0.0)."""
    out = {}
    for f in fields(sol):
        v = getattr(sol, f.name)
        if f.name.endswith("time_s"):
            continue
        if isinstance(v, np.ndarray):
            v = v.tobytes()
        elif isinstance(v, float):
            v = np.float64(v).tobytes()
        out[f.name] = v
    return out


@pytest.fixture(scope="module")
def mixed(kim):
    return _mixed(kim)


def test_stacked_records_equal_the_per_case_pipeline(mixed, monkeypatch):
    """The array path's Solutions equal the per-case pipeline's, every field bit for bit."""
    fs = ForceSolver("l2", "exact")
    fast = fs.solve_many(mixed)
    monkeypatch.setattr(stacked, "applies", lambda solver: False)
    slow = fs.solve_many(mixed)
    assert [_bits(a) for a in fast] == [_bits(b) for b in slow]
    assert {s.status for s in fast} >= {"optimal", "infeasible"}


def test_stacked_batch_is_solve_one_by_one(mixed):
    """solve_many on the mixed batch returns the records of solve one by one, bit for bit."""
    fs = ForceSolver("l2", "exact")
    assert [_bits(s) for s in fs.solve_many(mixed)] == [_bits(fs.solve(p)) for p in mixed]


def test_most_cases_take_the_array_path(mixed, monkeypatch):
    """The array path answers the ordinary cases itself (the comparisons above are not vacuous)."""
    seen = []
    real = stacked.solve_l2

    def spy(*args):
        out = real(*args)
        seen.append(out["slow"].copy())
        return out

    monkeypatch.setattr(stacked, "solve_l2", spy)
    ForceSolver("l2", "exact").solve_many(mixed)
    (slow,) = seen
    zero = np.array([not p.torque.any() and not p.effective_lower.any() for p in mixed])  # x = 0: homogeneous
    assert slow[zero].all() and (~slow).sum() >= 0.8 * len(mixed)


def test_only_l2_on_the_exact_engine_takes_it():
    """Other formulations, solvers and options keep the per-case pipeline."""
    assert stacked.applies(ForceSolver("l2", "exact"))
    assert not stacked.applies(ForceSolver("elastic", "exact"))
    assert not stacked.applies(ForceSolver("l2", "clarabel"))
