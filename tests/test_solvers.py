"""Solver registry, the settings table and the result record (eomopt.solvers.registry, .settings, .result)."""

import numpy as np
import pytest

from eomopt.errors import FormulationError, SolverNotFoundError
from eomopt.formulations.problem import force_problem
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.registry import DEFAULT_SOLVER, available_solvers, resolve_solver, solver_versions
from eomopt.solvers.result import STATUSES, Solution, feasibility, safe_norm, support_of
from eomopt.solvers.settings import SOLVER_SETTINGS, Settings, settings_table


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
    """The exact engine wherever it applies (mixed-integer by enumeration), numpy for closed forms; the kinds'
    solvers (Clarabel for QPs, not cvxpy's OSQP) are the fallbacks."""
    for name in ("l2", "nnls", "l1", "cardinality", "fewest-muscles"):
        assert ForceSolver(name).solver_name == "exact"
    assert ForceSolver("l2").fallback == "clarabel" and ForceSolver("cardinality").fallback == "scip"
    assert ForceSolver("l2", "exact").fallback is None and ForceSolver("l2", "clarabel").fallback is None
    assert ForceSolver("pinv").solver_name == "numpy"
    assert DEFAULT_SOLVER == {"closed-form": "numpy", "qp": "clarabel", "lp": "clarabel", "miqp": "scip",
                              "milp": "highs"}


@pytest.mark.parametrize("formulation,solver", [("cardinality", "qpsolvers:daqp"), ("cardinality", "clarabel"),
                                                ("pinv", "clarabel"), ("l2", "numpy"), ("l2", "scipy"),
                                                ("l1", "qpsolvers:quadprog"), ("l1", "qpsolvers:ecos"),
                                                ("cardinality", "highs")])
def test_incompatible_solver_is_refused(formulation, solver):
    """A solver that cannot handle the formulation's program raises FormulationError naming usable ones."""
    with pytest.raises(FormulationError, match="use one of"):
        ForceSolver(formulation, solver)


@pytest.mark.parametrize("kind,solver,ok", [("qp", "clarabel", True), ("lp", "qpsolvers:quadprog", False),
                                            ("milp", "highs", True), ("miqp", "highs", False),
                                            ("closed-form", "numpy", True), ("qp", "numpy", False)])
def test_supports_answers_per_kind(kind, solver, ok):
    """SolverSpec.supports(kind) follows each backend's capability declaration."""
    assert resolve_solver(solver).supports(kind) is ok


def test_versions_are_reported(kim):
    """Every Solution names its solver and version; solver_versions covers cvxpy and qpsolvers."""
    sol = ForceSolver("l2", "clarabel").solve(force_problem(kim, motion="elevation"))
    assert sol.solver == "clarabel" and sol.solver_version not in ("", "unknown")
    assert {"cvxpy", "qpsolvers", "clarabel"} <= set(solver_versions())


def test_one_settings_row_serves_cvxpy_and_qpsolvers():
    """The PIQP row (with its duality-gap tolerances) is the options of PIQP through either backend."""
    row = SOLVER_SETTINGS["piqp"].options
    assert row["eps_duality_gap_abs"] == 1e-12 and row["eps_duality_gap_rel"] == 1e-12
    assert ForceSolver("l2", "piqp").settings.options == ForceSolver("l2", "qpsolvers:piqp").settings.options
    assert dict(ForceSolver("l2", "piqp", options={"eps_abs": 1e-9}).settings.options)["eps_abs"] == 1e-9


def test_only_silent_solvers_skip_the_fd1_redirection():
    """DAQP is called without silencing fd 1; HiGHS and unknown solvers are silenced."""
    assert not Settings.for_solver("daqp").quiet
    assert Settings.for_solver("highs").quiet and Settings.for_solver("nosuch").quiet
    assert not Settings.for_solver("highs", {"verbose": True}).quiet
    assert ("clarabel", "tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10, tol_ktratio=1e-08") in settings_table()


def test_statuses_are_the_documented_vocabulary():
    """The status vocabulary: each status has a meaning, and 'unbounded' is gone."""
    assert set(STATUSES) == {"optimal", "inaccurate", "infeasible", "not_converged", "error", "torque_not_met",
                             "bounds_violated"}
    with pytest.raises(ValueError, match="unknown status"):
        Solution("l2", "s", "0", "unbounded", np.zeros(6), np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0, ())


def test_safe_norm_neither_overflows_nor_underflows():
    """|(1e160, 1e160, 0)| = √2·1e160 and |(1e-200, 0, 0)| = 1e-200, where np.linalg.norm gives inf and 0."""
    assert safe_norm([1e160, 1e160, 0.0]) == pytest.approx(np.sqrt(2) * 1e160)
    assert safe_norm([1e-200, 0.0, 0.0]) == pytest.approx(1e-200)


def test_zero_torque_residual_is_relative_to_the_torque_the_forces_make(kim):
    """For T = 0 the relative residual is |G F| / Σ |g_i| |F_i|, and 0 for F = 0."""
    prob = force_problem(kim, torque=[0.0, 0.0, 0.0])
    F = np.array([1e-3, 0, 0, 0, 0, 0])
    feas = feasibility(prob, F)
    assert feas.residual_rel == pytest.approx(1.0)
    assert feasibility(prob, np.zeros(6)).residual_rel == 0.0


def test_support_is_empty_for_zero_and_non_finite_forces():
    """No force, no support; NaN forces, no support."""
    assert support_of(np.zeros(6)) == () and support_of(np.full(6, np.nan)) == ()
    assert support_of(np.array([1.0, 0, 1e-7, 2e-6, 0, 0])) == (0, 3)


def test_row_has_unit_carrying_columns(kim):
    """Solution.row() carries units in the column names and the certification fields."""
    row = ForceSolver("l2").solve(force_problem(kim, motion="abduction")).row()
    assert {"force_LR_N", "torque_z_Nm", "residual_Nm", "solve_time_s", "certified", "optimality_gap",
            "certificate_gap_Nm"} <= set(row)
