"""ForceSolver: the pipeline, the statuses it settles and the honesty of its checks (eomopt.solvers.engine)."""

import dataclasses
import warnings

import numpy as np
import pytest
from conftest import QP_SOLVERS
from hypothesis import given, settings
from hypothesis import strategies as st

from eomopt.errors import FormulationError, InputError
from eomopt.formulations import formulation_names, get_formulation
from eomopt.formulations.problem import ForceProblem, force_problem
from eomopt.mechanics.orientation import Orientation
from eomopt.solvers.backends.base import Backend, ProgramClass
from eomopt.solvers.engine import ForceSolver, solve
from eomopt.solvers.raw import RawResult
from eomopt.solvers.registry import DEFAULT_SOLVER, resolve_solver

ALL = formulation_names()


class FakeBackend(Backend):
    """A backend whose answer the test chooses: ``answer(program) -> RawResult``."""

    family = "fake"
    capabilities = (ProgramClass({"qp", "lp", "closed-form", "miqp", "milp"}),)

    def __init__(self, answer):
        super().__init__("fake", "fake", "0")
        self.answer = answer

    def solve(self, program, settings):
        return self.answer(program)


def _faked(formulation, answer, solver=None):
    """A ForceSolver of the kind's general solver (no fallback) whose backend answers ``answer``."""
    form = get_formulation(formulation)
    fs = ForceSolver(form, solver or DEFAULT_SOLVER[form.kind], fallback=None)
    fs.backend = FakeBackend(answer)
    return fs


@pytest.mark.parametrize("answer,status", [
    (lambda p: RawResult(np.full(p.n, np.nan), "optimal", "found"), "error"),
    (lambda p: RawResult(np.full(p.n, np.inf), "optimal", "found"), "error"),
    (lambda p: RawResult(None, "optimal", "found"), "not_converged"),
    (lambda p: RawResult(None, "not_converged", "not found"), "not_converged"),
    (lambda p: RawResult(np.ones(p.n + 1), "optimal", "found"), "error"),
    (lambda p: RawResult(None, "infeasible", "infeasible"), "not_converged"),
])
def test_nan_inf_none_or_not_found_is_error_or_not_converged_never_infeasible(kim, answer, status):
    """A backend returning NaN, inf, None, 'not found' or an unproven 'infeasible' on a feasible problem
    is error / not_converged: infeasible needs a proof, and this problem has none."""
    sol = _faked("l2", answer).solve(force_problem(kim, motion="adduction"))
    assert sol.status == status and np.isnan(sol.forces).all() and not sol.certified


def test_feasible_but_non_optimal_answer_is_inaccurate(kim):
    """Forces that meet the torque and bounds with 8x the optimal objective are 'inaccurate', with the gap."""
    prob = force_problem(kim, motion="adduction")
    good = ForceSolver("l2", "qpsolvers:daqp").solve(prob)
    import scipy.optimize as so
    m = so.linprog(np.zeros(6), A_eq=prob.G, b_eq=np.zeros(3), bounds=[(1, None)] * 6).x  # co-contraction, G m = 0
    a, b, c = m @ m, 2 * good.forces @ m, -7 * (good.forces @ good.forces)
    s = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    bad = good.forces + s * m  # feasible, ‖bad‖² = 8 ‖F*‖²
    assert np.sum(bad**2) == pytest.approx(8 * good.objective, rel=1e-9)
    scale = np.abs(prob.torque).max() / np.abs(prob.G).max()
    sol = _faked("l2", lambda p: RawResult(bad / scale, "optimal", "found")).solve(prob)
    assert sol.status == "inaccurate" and not sol.certified
    assert sol.optimality_gap >= 0.5 and "dual bound" in sol.message
    assert sol.residual_rel < 1e-9 and sol.bound_violation_N == 0


@pytest.mark.parametrize("solver", ["clarabel", "qpsolvers:daqp", "qpsolvers:piqp"])
def test_infeasible_rows_record_the_proof_gap(kim, solver):
    """MR alone cannot elevate: 'infeasible' carries a Farkas certificate whose gap is checked here."""
    prob = force_problem(kim, motion="elevation", muscles="MR")
    sol = ForceSolver("l2", solver).solve(prob)
    assert sol.status == "infeasible" and sol.certificate_gap_Nm > 0
    y = sol.certificate
    c = y @ prob.G
    assert c[1] <= 0 and y @ prob.torque == pytest.approx(sol.certificate_gap_Nm, rel=1e-9)  # h(y) = 0 here
    assert "Farkas" in sol.message


def test_infeasible_needs_a_proof_even_when_the_solver_returns_forces(kim):
    """Forces that miss the torque on an unbalanceable set become 'infeasible' only through the proof."""
    prob = force_problem(kim, motion="elevation", muscles="MR")
    sol = _faked("l2", lambda p: RawResult(np.ones(p.n), "optimal", "found")).solve(prob)
    assert sol.status == "infeasible" and sol.certificate_gap_Nm > 0


def test_cardinality_infeasible_needs_every_small_set_refuted(kim):
    """With k = 1 no single muscle elevates: 'infeasible' is proven over all six one-muscle boxes."""
    prob = force_problem(kim, motion="elevation")
    sol = _faked(get_formulation("cardinality", k=1), lambda p: RawResult(None, "infeasible", "infeasible")).solve(prob)
    assert sol.status == "infeasible" and sol.certificate_gap_Nm > 0
    feasible = _faked(get_formulation("cardinality", k=3), lambda p: RawResult(None, "infeasible", "x")).solve(prob)
    assert feasible.status == "not_converged" and "no Farkas certificate" in feasible.message


def test_solver_exception_becomes_an_error_status(kim):
    """A backend that raises gives status 'error' with the message, not an exception."""
    def boom(program):
        raise RuntimeError("solver exploded")

    sol = _faked("l2", boom).solve(force_problem(kim, motion="elevation"))
    assert sol.status == "error" and "exploded" in sol.message and np.isnan(sol.forces).all()


#: (formulation, solver) pairs of the certification test: l1 only with the solvers that take LPs.
_CONVEX_PAIRS = [(f, s) for s in QP_SOLVERS for f in ("l2", "activation", "elastic", "nnls", "l1")
                 if f != "l1" or resolve_solver(s).supports("lp")]


@pytest.mark.parametrize(("formulation", "solver"), _CONVEX_PAIRS)
def test_convex_answers_are_certified(kim, solver, formulation):
    """Every installed QP solver's optimal answer carries eomopt's own certificate (gap <= rtol)."""
    sol = ForceSolver(formulation, solver).solve(force_problem(kim, motion="depression", orientation=(10, -5, 0)))
    assert sol.status == "optimal" and sol.certified and sol.optimality_gap <= 1e-6, sol.message


def test_lp_is_refused_by_a_qp_only_solver():
    """A solver that takes no LP (quadprog, a dependency, needs a positive-definite P) refuses l1 by name."""
    with pytest.raises(FormulationError, match="cannot solve the lp formulation 'l1'"):
        ForceSolver("l1", "qpsolvers:quadprog")


@pytest.mark.parametrize("formulation,solver", [("cardinality", "scip"), ("fewest-muscles", "highs")])
def test_mixed_integer_optimality_is_the_solvers_word_and_says_so(kim, formulation, solver):
    """Mixed-integer answers of a MIP solver are checked for feasibility and integrality, and flagged not certified."""
    sol = ForceSolver(formulation, solver).solve(force_problem(kim, motion="abduction"))
    assert sol.status == "optimal" and not sol.certified and "word" in sol.message


def test_non_integral_mixed_integer_answer_is_inaccurate(kim):
    """A binary returned at 0.5 fails the integrality check."""
    prob = force_problem(kim, motion="abduction")
    real = ForceSolver("cardinality", "scip")

    def half(program):
        raw = real.backend.solve(program, real.settings)
        x = raw.x.copy()
        x[program.integrality] = np.where(x[program.integrality] > 0.5, 0.75, 0.0)
        return dataclasses.replace(raw, x=x)

    sol = _faked("cardinality", half).solve(prob)
    assert sol.status == "inaccurate" and "integer" in sol.message


def test_huge_torque_pinv_is_not_optimal_nonsense(kim):
    """T = (1e160, 0, 0) with pinv: the forces are G⁺T (1e162 N scale), negative ones reported, never 'optimal'."""
    prob = force_problem(kim, torque=[1e160, 0, 0])
    sol = ForceSolver("pinv").solve(prob)
    assert sol.status == "bounds_violated" and sol.residual_rel < 1e-12
    assert np.allclose(sol.forces, np.linalg.pinv(prob.G) @ prob.torque, rtol=1e-10)


@pytest.mark.parametrize("formulation", ["l2", "l1", "activation", "nnls", "fewest-muscles"])
@pytest.mark.parametrize("exp", [-200, 160])
def test_extreme_torques_give_forces_of_the_same_scale(kim, formulation, exp):
    """T·10^exp gives the forces of T times 10^exp (torque 1e-200 → forces ~1e-198 N), still optimal."""
    base = force_problem(kim, motion="adduction")
    ref = ForceSolver(formulation).solve(base)
    sol = ForceSolver(formulation).solve(force_problem(kim, torque=base.torque * 10.0**exp))
    assert sol.status == "optimal", sol.message
    assert np.allclose(sol.forces, ref.forces * 10.0**exp, rtol=1e-5, atol=1e-6 * ref.forces.max() * 10.0**exp)


def test_tiny_torque_gives_tiny_l2_forces(kim):
    """--torque 1e-200,0,0: the l2 forces are ~1e-198 N (the optimum), not 1e-9 N."""
    sol = ForceSolver("l2").solve(force_problem(kim, torque=[1e-200, 0, 0]))
    assert sol.status == "optimal" and sol.certified and 1e-200 < sol.forces.max() < 1e-196


@pytest.mark.parametrize("muscles", [None, "MR,SR,IR", "SO"])
@pytest.mark.parametrize("formulation", [f for f in ALL if f != "physiological-tonic"])  # tonic: co-contracts at T = 0
def test_zero_torque_gives_zero_forces_for_every_formulation(kim, formulation, muscles):
    """T = 0 without passive forces: F = 0 exactly, empty support, residual_rel 0, certified."""
    form = get_formulation(formulation)
    if formulation == "pinv-augmented" and muscles is None:
        muscles = "MR,SR,IR"
    prob = force_problem(kim, torque=[0.0, 0.0, 0.0], muscles=muscles)
    sol = ForceSolver(form).solve(prob)
    assert sol.status == "optimal" and np.all(sol.forces == 0.0)
    assert sol.support == () and sol.residual_rel == 0.0 and sol.objective == 0.0


def test_zero_torque_with_hill_bounds_is_solved_not_shortcut(kim):
    """With passive forces, zero torque needs a real solve: forces within the Hill bounds, G F = 0."""
    prob = force_problem(kim, torque=[0.0, 0.0, 0.0], hill=True, orientation=(25, 0, 0))
    sol = ForceSolver("l2").solve(prob)
    assert prob.lower.max() > 0 and sol.status == "optimal" and sol.certified
    assert np.all(sol.forces >= prob.lower - 1e-12) and sol.residual_rel < 1e-9


@pytest.mark.parametrize("strength", [1e9, 1e-12])
def test_strength_extremes_neither_overflow_nor_mislabel(kim, strength):
    """SR's column of G scaled by a strength of 1e9 or 1e-12 (problem files refuse such strengths; the
    solver must not rely on that): answers are optimal and certified, or honestly something else."""
    base = force_problem(kim, motion="elevation")
    G = base.G.copy()
    G[:, 2] *= strength
    prob = ForceProblem(G=G, torque=base.torque, f0=base.f0)
    for formulation in ("l2", "l1", "activation", "nnls"):
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            sol = ForceSolver(formulation, "qpsolvers:daqp" if formulation != "l1" else "clarabel").solve(prob)
        assert sol.status in ("optimal", "inaccurate", "not_converged"), sol.status
        if sol.ok:
            assert sol.residual_rel <= 1e-6 or not get_formulation(formulation).exact_torque
            assert sol.certified and np.isfinite(sol.forces).all()


def test_magnitudes_beyond_double_precision_are_refused(kim):
    """A torque whose force scale is not a normal double (1e-310 N·m) is refused with a clear InputError."""
    with pytest.raises(InputError, match="double precision"):
        ForceSolver("l2").solve(force_problem(kim, torque=[1e-310, 0, 0]))


def test_formulation_that_cannot_apply_raises(kim):
    """pinv-augmented on a bare torque is the user's error, raised before any solve."""
    with pytest.raises(FormulationError, match="needs a primitive motion"):
        ForceSolver("pinv-augmented").solve(force_problem(kim, torque=[1e-5, 0, 0]))


def test_build_time_is_reported_once(kim):
    """The first solve reports the build time, later ones zero."""
    solver = ForceSolver("l1", "clarabel")
    first = solver.solve(force_problem(kim, motion="elevation"))
    second = solver.solve(force_problem(kim, motion="depression"))
    assert first.build_time_s > 0 and second.build_time_s == 0


def test_fewest_muscles_polishes_with_l2_and_says_whose_word(kim):
    """fewest-muscles by HiGHS: the support is the MILP's word, the forces the certified l2 forces on it."""
    sol = solve(kim, motion="depression", formulation="fewest-muscles", solver="highs")
    on = solve(kim, motion="depression", formulation="l2", muscles=[["LR", "MR", "SR", "IR", "SO", "IO"][i]
                                                                      for i in sol.support])
    assert np.allclose(sol.forces, on.forces, rtol=1e-6, atol=1e-12) and not sol.certified
    assert "highs's word" in sol.message


def test_solve_routes_formulation_parameters(kim):
    """eomopt.solve passes weights / rho / k / null_vector to the formulation, the rest to the problem."""
    w = np.ones(6)
    w[1] = 1e3
    heavy = solve(kim, motion="adduction", formulation="l1", weights=w)
    assert heavy.forces[1] < solve(kim, motion="adduction", formulation="l1").forces[1]
    assert len(solve(kim, motion="extorsion", formulation="cardinality", k=2).support) <= 3


def test_force_solver_takes_parameters_with_a_name():
    """ForceSolver("elastic", rho=0.5) makes Elastic(rho=0.5); a bad one is refused."""
    assert ForceSolver("elastic", rho=0.5).formulation == get_formulation("elastic", rho=0.5)
    with pytest.raises(FormulationError, match="rho must be"):
        ForceSolver("elastic", rho=-1)
    with pytest.raises(InputError, match="rtol"):
        ForceSolver("l2", rtol=2.0)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-3),
       st.integers(-150, 150), st.floats(-20, 20), st.floats(-20, 20))
def test_status_is_invariant_to_the_torque_magnitude(kim, direction, exp, yaw, pitch):
    """Property: the status and support of l2 (DAQP) at T·10^exp are those at T, and F scales with it."""
    o = Orientation.listing(yaw, pitch)
    base = force_problem(kim, torque=direction, magnitude=1.5e-5, orientation=o, muscles="LR,MR,SR,SO")
    scaled = ForceProblem(G=base.G, torque=base.torque * 10.0**exp, active=base.active, orientation=o)
    fs = ForceSolver("l2", "qpsolvers:daqp")
    a, b = fs.solve(base), fs.solve(scaled)
    assert a.status == b.status
    if a.ok:
        assert a.support == b.support
        assert np.allclose(b.forces, a.forces * 10.0**exp, rtol=1e-8, atol=1e-12 * a.forces.max() * 10.0**exp)


def test_default_falls_back_to_the_kinds_solver_and_says_so(kim):
    """A program the default exact engine refuses is solved by the kind's solver (Clarabel), which is named."""
    fs = ForceSolver("l2")
    fs.backend = FakeBackend(lambda p: RawResult(None, "error", "refused", message="cannot take it"))
    sol = fs.solve(force_problem(kim, motion="adduction"))
    assert sol.ok and sol.certified and sol.solver == "clarabel"
    assert sol.solver_status.startswith("fallback:clarabel:") and "cannot take it" in sol.message
    named = ForceSolver("l2", "exact")
    named.backend = fs.backend
    assert named.solve(force_problem(kim, motion="adduction")).status == "error"
