"""Tests of the search's LP path (eomopt.analysis.search_lp): its normalised solves, unscaled and checked
again in SI units by the solvers' one checker."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

from eomopt.analysis.search_lp import normalised, unscaled
from eomopt.formulations.problem import force_problem
from eomopt.model import load_problem
from eomopt.solvers.engine import ForceSolver


@functools.cache
def _model(name):
    return load_problem(name)


def _normalised_l2():
    """(problem, its l2 Solution from activation on the normalised problem by Clarabel, the column norms)."""
    problem = force_problem(_model("kim2020"), motion="elevation", orientation=(15.0, -10.0, 0.0))
    scaled, norms = normalised(problem)
    return problem, ForceSolver("activation", "clarabel").solve(scaled), norms


def test_unscaled_l2_forces_are_the_direct_l2_forces():
    """Forces solved as activation in normalised variables and unscaled equal the direct l2 solve's (1e-6)."""
    problem, sol, norms = _normalised_l2()
    got = unscaled(sol, problem, norms, "l2", 1e-6)
    want = ForceSolver("l2", "clarabel").solve(problem)
    assert got.ok and got.formulation == "l2" and want.ok
    np.testing.assert_allclose(got.forces, want.forces, rtol=1e-6, atol=1e-6 * want.forces.max())
    assert got.objective == pytest.approx(float(want.forces @ want.forces), rel=1e-6)
    assert np.linalg.norm(problem.G @ got.forces - problem.torque) == pytest.approx(got.residual_Nm, rel=1e-12)


def test_unscaled_forces_that_miss_the_torque_are_inaccurate():
    """Normalised forces 1e-3 off (so G F misses T by 1e-3 |T|) come back inaccurate, rechecked in SI units."""
    problem, sol, norms = _normalised_l2()
    bad = unscaled(replace(sol, forces=sol.forces * (1 + 1e-3)), problem, norms, "l2", 1e-6)
    assert bad.status == "inaccurate" and not bad.certified and "original units" in bad.message
    assert bad.residual_rel == pytest.approx(1e-3, rel=1e-6)


def test_unscaled_forces_outside_the_box_are_inaccurate():
    """Normalised forces moved along the null space of G until one is -1e-3 of the largest: inaccurate (bounds)."""
    problem, sol, norms = _normalised_l2()
    G = problem.G / norms
    v = np.linalg.svd(G)[2][-1]  # a null direction of the normalised G
    x = sol.forces
    k = int(np.argmax(np.abs(v)))
    t = -(x[k] + 1e-3 * x.max()) / v[k]
    moved = x + t * v
    assert np.linalg.norm(G @ moved - G @ x) <= 1e-12 * np.linalg.norm(G @ x)
    bad = unscaled(replace(sol, forces=moved), problem, norms, "l2", 1e-6)
    assert bad.status == "inaccurate" and "bound violation" in bad.message


def test_unscaled_keeps_a_not_optimal_status_and_recomputes_its_figures():
    """An inaccurate answer of the normalised problem stays inaccurate (message kept, not certified), with its
    forces unscaled and its residual recomputed from them in SI units."""
    problem, sol, norms = _normalised_l2()
    bad = unscaled(replace(sol, status="inaccurate", message="stopped early", certified=False), problem, norms,
                   "l2", 1e-6)
    F = sol.forces / norms
    assert bad.status == "inaccurate" and bad.message == "stopped early" and not bad.certified
    np.testing.assert_array_equal(bad.forces, F)
    assert bad.residual_Nm == pytest.approx(np.linalg.norm(problem.G @ F - problem.torque), rel=1e-12, abs=1e-30)


def test_unscaled_without_forces_only_renames_the_formulation():
    """A normalised answer without forces (NaN) comes back as it was, named by the asked formulation (l2)."""
    problem, sol, norms = _normalised_l2()
    none = unscaled(replace(sol, status="error", forces=np.full(6, np.nan)), problem, norms, "l2", 1e-6)
    assert none.status == "error" and none.formulation == "l2" and np.isnan(none.forces).all()
