"""The test suite itself: collecting it runs no solver (work happens in tests, not at import); the tests that
share a module fixture run on one pytest-xdist worker."""

from __future__ import annotations

import pytest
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



@pytest.fixture(scope="module")
def shared():
    """A module-scoped fixture of this module."""
    return object()


def test_a_test_using_a_module_fixture_is_in_its_modules_xdist_group(request, shared):
    """A test that uses a module-scoped fixture of its module carries the module's xdist_group (under
    --dist loadgroup one worker runs them all and sets the fixture up once)."""
    mark = request.node.get_closest_marker("xdist_group")
    assert mark is not None and mark.args == (request.node.nodeid.split("::")[0],)


def test_a_test_without_a_module_fixture_has_no_xdist_group(request, kim):
    """A test that uses none (a session fixture does not count) carries no group: it is shared out alone."""
    assert request.node.get_closest_marker("xdist_group") is None


def test_quiet_solvers_drops_warnings_and_restores_logging(quiet_solvers, caplog):
    """Under the shared quiet_solvers fixture a solver's warning is not recorded; errors still are."""
    import logging

    logging.getLogger("eomopt.solvers").warning("dropped")
    logging.getLogger("eomopt.solvers").error("kept")
    assert [r.getMessage() for r in caplog.records] == ["kept"]
