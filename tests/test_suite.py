"""The test suite itself: collecting it runs no solver (work happens in tests, not at import)."""

from __future__ import annotations

from conftest import COLLECTION_SOLVES, solver_calls

import eomopt


def test_collection_ran_no_solver(request):
    """No solve entry point (cvxpy, ForceSolver, the search, simulate, qpsolvers) ran while this session's tests
    were collected."""
    assert request.config.stash[COLLECTION_SOLVES] == []


def test_the_collection_record_sees_a_solve(kim):
    """The recorder used during collection records a ForceSolver solve and the cvxpy solve under it."""
    problem = eomopt.force_problem(kim, motion="adduction")
    with solver_calls() as calls:
        sol = eomopt.ForceSolver("l2", "clarabel").solve(problem)
    assert sol.status == "optimal"
    assert calls[0] == "eomopt.solvers.engine.ForceSolver.solve" and "cvxpy.Problem.solve" in calls


def test_the_collection_record_restores_the_entry_points():
    """After the recorder's block the solve entry points are the originals again."""
    before = eomopt.ForceSolver.solve
    with solver_calls():
        assert eomopt.ForceSolver.solve is not before
    assert eomopt.ForceSolver.solve is before
