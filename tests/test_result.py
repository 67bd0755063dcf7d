"""eomopt.solvers.result.Solution: one class for one case or N cases, its indexing, tables and validation."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from eomopt.formulations.problem import force_problem
from eomopt.solvers import result
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.registry import available_solvers
from eomopt.solvers.result import Solution, support_of
from eomopt.tables import SOLVE

PROFILE = settings(derandomize=True, database=None, deadline=None, max_examples=25)
#: (formulation, solver) pairs whose batch must equal their one-by-one solves: the exact engine, Clarabel,
#: one qpsolvers backend, a closed form and an enumerated formulation.
PAIRS = [("l2", "exact"), ("nnls", "exact"), ("l2", "clarabel"), ("l1", "clarabel"), ("l2", "qpsolvers:daqp"),
         ("pinv", "numpy"), ("cardinality", "exact")]


def _problems(model):
    """Four motions at two gazes, one with Hill bounds, and a muscle set that cannot elevate (infeasible)."""
    out = [force_problem(model, motion=m, orientation=(yaw, -5, 0), hill=yaw > 0)
           for m in ("adduction", "abduction", "elevation", "extorsion") for yaw in (-15, 20)]
    return out + [force_problem(model, motion="elevation", muscles=["MR"])]


def _fields(sol) -> dict:
    """Every field but the timings, with its type; arrays and floats as bytes (NaN == NaN, -0.0 != 0.0)."""
    out = {}
    for f in fields(sol):
        if f.name.endswith("time_s"):
            continue
        v = getattr(sol, f.name)
        out[f.name] = (type(v), v.tobytes() if isinstance(v, np.ndarray) else
                       np.float64(v).tobytes() if isinstance(v, float) else v)
    return out


def _one(status="optimal", forces=(1.0, 0, 0, 0, 0, 2.0), **kw) -> Solution:
    """A one-case Solution from the scalar keyword constructor."""
    f = np.asarray(forces, dtype=float)
    return Solution(formulation="l2", solver="test", solver_version="0", status=status, forces=f,
                    torque_target=np.zeros(3), torque_achieved=np.zeros(3), residual_Nm=0.0, bound_violation_N=0.0,
                    objective=float(f @ f), **{"support": support_of(f), **kw})


@pytest.mark.parametrize("formulation,solver", PAIRS)
def test_each_case_of_solve_many_is_what_solve_gives(kim, formulation, solver):
    """solve_many(problems)[i] equals solve(problems[i]) field for field, types included."""
    if solver not in available_solvers():
        pytest.skip(f"{solver} is not installed")
    fs = ForceSolver(formulation, solver)
    problems = _problems(kim)[::3] if formulation == "cardinality" else _problems(kim)  # 63 boxes a case: fewer
    many = fs.solve_many(problems)
    assert isinstance(many, Solution) and many.shape == (len(problems),) and len(many) == len(problems)
    for i, p in enumerate(problems):
        assert _fields(many[i]) == _fields(fs.solve(p)), i


def test_a_batch_is_built_once_without_per_case_records(kim, monkeypatch):
    """solve_many of N optimal l2 cases constructs one Solution (the batch), not one per case."""
    problems = _problems(kim)[:8]
    fs = ForceSolver("l2", "exact")
    fs.solve_many(problems)  # compiled and warm
    made = []
    init = Solution.__post_init__
    monkeypatch.setattr(Solution, "__post_init__", lambda self: (made.append(self.forces.shape), init(self))[1])
    many = fs.solve_many(problems)
    assert many.ok.all() and made == [(8, 6)]


def test_to_frame_has_the_solve_tables_columns_and_dtypes(kim):
    """to_frame's columns and dtypes are SOLVE's, its values those of rows() (Table.frame of the same rows)."""
    many = ForceSolver("l2", "exact").solve_many(_problems(kim))
    frame = many.to_frame()
    pd_types = {"str": "object", "float": "float64", "int": "int64", "bool": "bool"}
    assert list(frame.columns) == SOLVE.names
    assert {c: str(t) for c, t in frame.dtypes.items()} == {c: pd_types[t] for c, t in SOLVE.dtypes.items()}
    expected = SOLVE.frame([{**SOLVE.blank(), **row} for row in many.rows()], check_keys=False)
    pd.testing.assert_frame_equal(frame, expected)
    assert np.array_equal(frame["force_MR_N"].to_numpy(), many.forces[:, 1], equal_nan=True)
    assert len(many[0].to_frame()) == 1


def test_rows_are_the_rows_of_the_cases(kim):
    """rows() of a batch are row() of each case; row() of a batch is refused."""
    many = ForceSolver("l2", "exact").solve_many(_problems(kim))
    for got, case in zip(many.rows(), many):
        want = case.row()
        assert got.keys() == want.keys()
        assert all(got[k] == want[k] or (got[k] != got[k] and want[k] != want[k]) for k in got)
    with pytest.raises(TypeError, match="rows"):
        many.row()


def test_ok_is_a_bool_for_one_case_and_an_array_for_many():
    """sol.ok: True/False for one case, the (N,) mask of optimal cases for a batch."""
    batch = Solution.stack([_one(), _one("inaccurate"), _one()])
    assert _one().ok is True and _one("error").ok is False
    assert batch.ok.dtype == bool and batch.ok.tolist() == [True, False, True]


def test_indexing_slices_and_masks():
    """Negative indices, slices and boolean masks select cases; an index out of range raises IndexError."""
    batch = Solution.stack([_one(forces=[k, 0, 0, 0, 0, 1.0]) for k in range(4)])
    assert batch[-1].forces[0] == 3.0 and batch[1:3].forces[:, 0].tolist() == [1.0, 2.0]
    assert batch[np.array([True, False, False, True])].forces[:, 0].tolist() == [0.0, 3.0]
    with pytest.raises(IndexError):
        batch[4]


def test_a_one_case_solution_has_no_length():
    """len() and indexing of a one-case Solution raise TypeError."""
    with pytest.raises(TypeError):
        len(_one())
    with pytest.raises(TypeError):
        _one()[0]


def test_updated_replaces_the_given_cases():
    """updated(index, other) puts other's cases at index and leaves the rest."""
    batch = Solution.stack([_one() for _ in range(3)])
    new = batch.updated([2, 0], Solution.stack([_one("error", message="a"), _one("inaccurate", message="b")]))
    assert new.status.tolist() == ["inaccurate", "optimal", "error"] and new.message.tolist() == ["b", "", "a"]
    assert batch.status.tolist() == ["optimal"] * 3


def test_support_as_mask_or_tuples():
    """A support given as a boolean mask is stored as the tuple of its muscles; support_mask gives it back."""
    mask = np.array([True, False, True, False, False, True])
    assert _one(support=mask).support == (0, 2, 5)
    batch = Solution.stack([_one(), _one(support=mask)])
    assert batch.support.tolist() == [(0, 5), (0, 2, 5)] and batch.support_mask[1].tolist() == mask.tolist()
    assert batch.support_label.tolist() == ["LR+IO", "LR+SR+IO"]


def test_no_certificate_is_nan():
    """A Solution without a Farkas certificate has a NaN direction (None is accepted for none)."""
    assert np.isnan(_one().certificate).all() and _one().certificate.shape == (3,)


def test_an_unknown_status_is_refused_in_a_batch_too():
    """An unknown status raises ValueError naming it, for one case and in a batch."""
    with pytest.raises(ValueError, match="unknown status 'unbounded'"):
        _one("unbounded")
    batch = Solution.stack([_one(), _one()])
    with pytest.raises(ValueError, match="unknown status 'unbounded'"):
        replace(batch, status=np.array(["optimal", "unbounded"], dtype=object))


@pytest.mark.parametrize("change,what", [
    (dict(forces=np.zeros(5)), "forces must have shape"),
    (dict(torque_target=np.zeros(2)), "torque_target must have shape"),
    (dict(residual_Nm=np.zeros(2)), "residual_Nm of one case must be a scalar"),
    (dict(support=(0, 6)), "support holds muscle indices"),
    (dict(message=3), "message must be a str"),
])
def test_malformed_one_case_fields_are_refused(change, what):
    """A field of the wrong shape or type raises ValueError saying which field and what was expected."""
    with pytest.raises(ValueError, match=what):
        replace(_one(), **change)


def test_a_batch_field_of_the_wrong_length_is_refused():
    """A per-case field whose length is not the batch's raises ValueError."""
    batch = Solution.stack([_one(), _one(), _one()])
    with pytest.raises(ValueError, match=r"residual_Nm must have shape \(3,\)"):
        replace(batch, residual_Nm=np.zeros(2))
    with pytest.raises(ValueError, match="support must have one entry per case"):
        replace(batch, support=[(), ()])
    with pytest.raises(ValueError, match="message must be a str for every case, got None in case 1"):
        replace(batch, message=np.array(["", None, ""], dtype=object))


def test_a_scalar_is_repeated_for_every_case():
    """A scalar given for a batch field (formulation) is that of every case."""
    batch = replace(Solution.stack([_one(), _one()]), formulation="nnls")
    assert batch.formulation.tolist() == ["nnls", "nnls"]


@PROFILE
@given(hnp.arrays(float, st.tuples(st.integers(1, 6), st.just(6)),
                  elements=st.one_of(st.just(0.0), st.floats(1e-12, 1e3), st.just(np.nan))))
def test_stacking_the_cases_gives_back_the_batch(forces):
    """For any forces, the batch's supports are support_of each row, and stacking its cases gives it back."""
    n = len(forces)
    batch = Solution(formulation="l2", solver="t", solver_version="0", status="optimal", forces=forces,
                     torque_target=np.zeros((n, 3)), torque_achieved=np.zeros((n, 3)), residual_Nm=np.zeros(n),
                     bound_violation_N=0.0, objective=np.arange(n, dtype=float), support=result.support_mask(forces))
    assert batch.support.tolist() == [support_of(f) for f in forces]
    again = Solution.stack(list(batch))
    assert all(_fields(again[i]) == _fields(batch[i]) for i in range(n))
