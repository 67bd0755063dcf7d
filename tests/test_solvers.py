"""Solver registry, the result record and eomopt's own checks."""

import numpy as np
import pytest

from eomopt.errors import FormulationError, SolverNotFoundError
from eomopt.formulations.base import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.solvers import cvxpy_backend
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.registry import available_solvers, resolve_solver, solver_versions
from eomopt.solvers.result import check_solution


def test_available_solvers_lists_the_design_card():
    """numpy, Clarabel, SCIP, HiGHS and the qpsolvers backends are installed by default."""
    names = available_solvers()
    for needed in ("numpy", "clarabel", "scip", "highs", "qpsolvers:daqp", "qpsolvers:quadprog",
                   "qpsolvers:osqp", "qpsolvers:proxqp", "qpsolvers:piqp", "qpsolvers:highs"):
        assert needed in names


def test_unknown_solver_error_lists_installed_ones():
    """An unknown solver raises SolverNotFoundError whose message lists the installed solvers."""
    with pytest.raises(SolverNotFoundError, match="qpsolvers:daqp") as info:
        resolve_solver("gurobi-9000")
    assert "clarabel" in info.value.available


def test_solver_names_are_case_insensitive():
    """CLARABEL and clarabel are the same solver."""
    assert resolve_solver("CLARABEL").name == "clarabel"


def test_default_solvers_per_kind():
    """Clarabel for QPs (not cvxpy's OSQP), SCIP for the MIQP, HiGHS for the MILP, numpy for closed forms."""
    assert ForceSolver("l2").solver_name == "clarabel"
    assert ForceSolver("cardinality").solver_name == "scip"
    assert ForceSolver("fewest-muscles").solver_name == "highs"
    assert ForceSolver("pinv").solver_name == "numpy"


@pytest.mark.parametrize("formulation,solver", [("cardinality", "qpsolvers:daqp"), ("cardinality", "clarabel"),
                                                ("pinv", "clarabel"), ("l2", "numpy"), ("l2", "scipy"),
                                                ("l1", "qpsolvers:quadprog"), ("l1", "qpsolvers:ecos")])
def test_incompatible_solver_is_refused(formulation, solver):
    """A solver that cannot handle the formulation's kind raises FormulationError naming usable ones."""
    with pytest.raises(FormulationError, match="use one of"):
        ForceSolver(formulation, solver)


def test_versions_are_reported(kim):
    """Every Solution names its solver and version; solver_versions covers cvxpy and qpsolvers."""
    sol = ForceSolver("l2").solve(force_problem(kim, motion="elevation"))
    assert sol.solver == "clarabel" and sol.solver_version not in ("", "unknown")
    assert {"cvxpy", "qpsolvers", "clarabel"} <= set(solver_versions())


def test_problem_is_built_once_and_reused(kim, monkeypatch):
    """Re-solving other torques and orientations never rebuilds the cvxpy problem."""
    built = []
    original = cvxpy_backend.CvxpyBuild.__init__

    def counting(self, *args, **kwargs):
        built.append(1)
        original(self, *args, **kwargs)

    monkeypatch.setattr(cvxpy_backend.CvxpyBuild, "__init__", counting)
    solver = ForceSolver("l2")
    for motion in ("elevation", "adduction", "intorsion"):
        for fick in ((0, 0, 0), (10, -5, 0)):
            assert solver.solve(force_problem(kim, motion=motion, orientation=fick)).ok
    assert len(built) == 1


def test_build_time_is_reported_once(kim):
    """The first solve reports the build time, later ones zero."""
    solver = ForceSolver("l1")
    first = solver.solve(force_problem(kim, motion="elevation"))
    second = solver.solve(force_problem(kim, motion="depression"))
    assert first.build_time_s > 0 and second.build_time_s == 0


def test_solver_exception_becomes_an_error_status(kim, monkeypatch):
    """A solver that raises gives status 'error' with the message, not an exception."""
    def boom(*args, **kwargs):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(cvxpy_backend.CvxpyBuild, "solve", boom)
    sol = ForceSolver("l2").solve(force_problem(kim, motion="elevation"))
    assert sol.status == "error" and "exploded" in sol.message and np.isnan(sol.forces).all()


def test_checks_catch_a_solver_that_lies(kim):
    """Forces claimed optimal but off the torque are downgraded to 'inaccurate'."""
    problem = force_problem(kim, motion="elevation")
    good = ForceSolver("l2").solve(problem).forces
    sol = check_solution(problem, good * 1.01, formulation=get_formulation("l2"), solver="fake",
                         solver_version="0", claimed="optimal")
    assert sol.status == "inaccurate" and "G F - T" in sol.message


def test_checks_catch_negative_forces(kim):
    """Forces with a negative entry that meet the torque are 'inaccurate' for an optimiser."""
    problem = force_problem(kim, motion="elevation")
    pinv = np.linalg.pinv(problem.G) @ problem.torque
    sol = check_solution(problem, pinv, formulation=get_formulation("l2"), solver="fake",
                         solver_version="0", claimed="optimal")
    assert sol.status == "inaccurate" and sol.bound_violation_N > 0


def test_objective_is_recomputed_not_taken_from_the_solver(kim):
    """The objective of an l2 solution is ‖F‖² of the returned forces (N²)."""
    sol = ForceSolver("l2").solve(force_problem(kim, motion="abduction"))
    assert sol.objective == pytest.approx(float(sol.forces @ sol.forces))


def test_row_has_unit_carrying_columns(kim):
    """Solution.row() carries units in the column names."""
    row = ForceSolver("l2").solve(force_problem(kim, motion="abduction")).row()
    assert {"force_LR_N", "torque_z_Nm", "residual_Nm", "solve_time_s"} <= set(row)
