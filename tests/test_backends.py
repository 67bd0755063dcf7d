"""Backend adapters: one signature, capability declarations, builds and duals (eomopt.solvers.backends)."""

import numpy as np
import pytest
from conftest import QP_SOLVERS

from eomopt.formulations import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.solvers.backends import cvxpy_
from eomopt.solvers.backends.base import ProgramClass
from eomopt.solvers.backends.numpy_ import NumpyBackend
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.reductions import Chain, DropFixed, Scale
from eomopt.solvers.registry import resolve_solver
from eomopt.solvers.settings import Settings

#: The capability declaration documented for the exact engine's adapter (eomopt.solvers.backends).
EXACT = (ProgramClass({"qp", "lp"}, max_vars=6, max_eq=3, inequalities=False, separable_only=True),
         ProgramClass({"qp"}, max_vars=6, max_eq=0, inequalities=False))


def _scaled(formulation, problem):
    return Chain([DropFixed(), Scale()]).apply(get_formulation(formulation).program(problem))[0]


@pytest.mark.parametrize("formulation,accepted", [("l2", True), ("activation", True), ("elastic", True),
                                                  ("l1", True), ("nnls", True), ("cardinality", False),
                                                  ("fewest-muscles", False), ("pinv", False)])
def test_exact_capability_declaration_covers_what_the_engine_solves(formulation, accepted):
    """The documented exact-engine declaration accepts separable QPs, LPs and bounded least squares only."""
    shape = get_formulation(formulation).shape()
    assert any(c.refuses(shape) is None for c in EXACT) is accepted


def test_program_class_names_the_first_restriction_it_breaks():
    """A refusal says why: too many variables, equality rows, a non-diagonal P, inequality rows."""
    c = EXACT[0]
    assert c.refuses(get_formulation("cardinality").shape()) == "a miqp program"
    assert c.refuses(get_formulation("nnls").shape()) == "a non-diagonal quadratic term"


def test_numpy_backend_is_the_pseudo_inverse_formula(kim):
    """The closed form returns x = A⁺b + (I − A⁺A) e, computed here on the scaled data."""
    prob = force_problem(kim, motion="adduction")
    prog = _scaled("pinv", prob)
    raw = NumpyBackend.from_name("numpy").solve(prog, Settings.for_solver("numpy"))
    assert np.allclose(raw.x, np.linalg.pinv(prog.A) @ prog.b, rtol=1e-12)
    c = prog.R[0, 0]
    assert np.allclose(c * c * (raw.x - prog.r / c) + prog.A.T @ raw.duals.eq, 0, atol=1e-12)


def test_cvxpy_problem_is_built_once_per_structure(kim, monkeypatch):
    """Re-solving other torques and orientations never rebuilds; another muscle count builds once more."""
    built = []
    original = cvxpy_._Build.__init__

    def counting(self, *args, **kwargs):
        built.append(1)
        original(self, *args, **kwargs)

    monkeypatch.setattr(cvxpy_._Build, "__init__", counting)
    solver = ForceSolver("l2", "clarabel")  # named: the default solver is the exact engine
    for motion in ("elevation", "adduction", "intorsion"):
        for fick in ((0, 0, 0), (10, -5, 0)):
            assert solver.solve(force_problem(kim, motion=motion, orientation=fick)).ok
    assert len(built) == 1
    for _ in range(3):
        solver.solve(force_problem(kim, motion="adduction", muscles="MR,SR,IR,SO"))
    assert len(built) == 2 and len(solver.backend.builds) == 2


def test_cvxpy_builds_are_dpp_for_every_formulation(kim):
    """Every formulation's program becomes a DPP cvxpy problem (else _Build raises)."""
    prob = force_problem(kim, motion="adduction", hill=True, orientation=(-20, 0, 0))
    for name in ("l2", "activation", "l1", "elastic", "nnls", "cardinality", "fewest-muscles"):
        build = cvxpy_._Build(_scaled(name, prob))
        assert build.problem.is_dpp()


def _stationarity(prog, raw):
    """|∇f + Aᵀ eq + Cᵀ ineq + bound|∞ relative to the size of the terms."""
    d = raw.duals
    terms = [prog.gradient(raw.x), prog.A.T @ d.eq, d.bound]
    return np.abs(sum(terms)).max() / max(np.abs(t).max() for t in terms)


@pytest.mark.parametrize("solver", [s for s in QP_SOLVERS if s != "osqp"])
def test_duals_follow_the_documented_convention(kim, solver):
    """Where a backend gives duals they satisfy ∇f + Aᵀ eq + bound = 0 (sign convention of eomopt.solvers.raw)."""
    prob = force_problem(kim, motion="depression", orientation=(10, 5, 0))
    prog = _scaled("l2", prob)
    backend = resolve_solver(solver).make().for_formulation(get_formulation("l2"))
    raw = backend.solve(prog, Settings.for_solver(resolve_solver(solver).native))
    if raw.duals is None or raw.duals.eq is None or raw.duals.bound is None:
        pytest.skip(f"{solver} gives no duals")
    assert _stationarity(prog, raw) < 1e-5


def test_qpsolvers_claims_never_say_infeasible(kim):
    """qpsolvers cannot tell 'infeasible' from 'failed': its adapter claims not_converged."""
    prog = _scaled("l2", force_problem(kim, motion="elevation", muscles="MR"))
    raw = resolve_solver("qpsolvers:daqp").make().solve(prog, Settings.for_solver("daqp"))
    assert raw.status == "not_converged" and raw.x is None
