"""solvers/stacked.py: l2 on the exact engine as array passes gives the per-case pipeline's records, bit for bit."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest

from eomopt.errors import InputError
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


# --- stacked arrays in --------------------------------------------------------------------
def _arrays(problems):
    return dict(G=np.array([p.G for p in problems]), torque=np.array([p.torque for p in problems]),
                lower=np.array([p.lower for p in problems]), upper=np.array([p.upper for p in problems]),
                active=np.array([p.active for p in problems]), f0=np.array([p.f0 for p in problems]))


@pytest.mark.parametrize("name", ["l2", "activation", "nnls"])
def test_stacked_arrays_give_the_problems_records(mixed, name):
    """solve_many(G=, torque=, lower=, upper=, active=) gives the records of the same ForceProblems."""
    problems = [replace(p, motion=None, orientation=None) for p in mixed[:30]]
    fs = ForceSolver(name, "exact")
    assert [_bits(s) for s in fs.solve_many(**_arrays(problems))] == [_bits(s) for s in fs.solve_many(problems)]


def test_arrays_make_the_problems_the_constructor_makes(mixed):
    """Each problem made from stacked arrays has the constructor's fields and cached figures."""
    problems = [replace(p, motion=None, orientation=None) for p in mixed]
    made, _ = stacked.problems_from_arrays(**_arrays(problems))
    for a, b in zip(made, problems):
        for key in ("G", "torque", "lower", "upper", "active", "f0", "load_torque", "effective_lower",
                    "effective_upper"):
            x, y = getattr(a, key), getattr(b, key)
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), key
        assert a.force_scale == b.force_scale and a.load == b.load and a.fick_deg == b.fick_deg


def test_one_row_bounds_apply_to_every_case(kim):
    """lower, upper and active of shape (6,) are every case's."""
    p = force_problem(kim, motion="adduction", hill=True)
    G, T = np.stack([p.G, p.G]), np.stack([p.torque, p.torque])
    fs = ForceSolver("l2", "exact")
    got = fs.solve_many(G=G, torque=T, lower=p.lower, upper=p.upper, active=p.active)
    assert [_bits(s) for s in got] == [_bits(fs.solve(replace(p, motion=None)))] * 2


G_OK = np.ones((2, 3, 6))
T_OK = np.ones((2, 3))
BAD = [
    (dict(G=np.ones((2, 2, 6)), torque=T_OK), r"G must have shape \(N, 3, 6\).*got \(2, 2, 6\)"),
    (dict(G=np.ones((3, 6)), torque=T_OK), r"G must have shape \(N, 3, 6\)"),
    (dict(G=G_OK, torque=np.ones((3, 3))), r"torque must have shape \(N, 3\) with N = 2.*got \(3, 3\)"),
    (dict(G=G_OK, torque=T_OK, lower=np.ones(5)), r"lower must have shape \(N, 6\) with N = 2.*\(6,\).*got \(5,\)"),
    (dict(G=G_OK, torque=T_OK, active=np.ones((3, 6), dtype=bool)), r"active must have shape \(N, 6\)"),
    (dict(G=np.where(np.arange(2)[:, None, None] == 1, np.nan, G_OK), torque=T_OK), r"G\[1\] must be finite"),
    (dict(G=G_OK, torque=np.array([[1.0, 0, 0], [np.inf, 0, 0]])), r"torque\[1\] must be finite"),
    (dict(G=G_OK, torque=T_OK, lower=-np.ones(6)), r"lower\[0\] must be finite and >= 0"),
    (dict(G=G_OK, torque=T_OK, upper=np.array([[1.0] * 6, [np.nan] * 6])), r"upper\[1\] must be >= lower"),
    (dict(G=G_OK, torque=T_OK, lower=np.ones(6), upper=np.zeros(6)), r"upper\[0\] must be >= lower"),
    (dict(G=G_OK, torque=T_OK, active=np.zeros(6, dtype=bool)), r"active\[0\] must have at least one active"),
    (dict(G=G_OK, torque=T_OK, f0=np.zeros(6)), r"f0\[0\] must be positive"),
    (dict(G=G_OK, torque=T_OK.astype(complex)), r"torque must be real"),
    (dict(G=G_OK), r"give ForceProblems, or the stacked arrays G .* and torque .*got G"),
    (dict(), r"give ForceProblems, or the stacked arrays"),
]


@pytest.mark.parametrize("kwargs,match", BAD, ids=[m.split(" ")[0] for _, m in BAD])
def test_bad_stacked_arrays_name_the_argument(kwargs, match):
    """A bad stacked array raises an InputError naming it, its expected shape or range, and the case."""
    with pytest.raises(InputError, match=match):
        ForceSolver("l2", "exact").solve_many(**kwargs)


def test_problems_and_arrays_together_are_refused(kim):
    """Problems and stacked arrays in one call are refused (which would be solved is ambiguous)."""
    with pytest.raises(InputError, match="not both"):
        ForceSolver("l2", "exact").solve_many([force_problem(kim, motion="adduction")], G=G_OK, torque=T_OK)
