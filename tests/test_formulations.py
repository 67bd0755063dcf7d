"""Formulations: the paper's closed forms, the convex problems and muscle selection."""

import numpy as np
import pytest
from conftest import QP_SOLVERS

from eomopt.errors import FormulationError, InputError
from eomopt.formulations import formulation_names, get_formulation
from eomopt.formulations.closed_form import TABLE4_PAPER, table4_active, table4_matrix
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.mechanics.orientation import Orientation
from eomopt.model.muscles import MUSCLES, PAPER_ORDER, parse_muscles
from eomopt.solvers.engine import ForceSolver, solve

TABLE4_SETS = {  # docs/conventions.md: Table 4 read in the paper's order
    "elevation": {"SR", "LR", "IO"}, "depression": {"SO", "MR", "IR"}, "adduction": {"SR", "MR", "IR"},
    "abduction": {"SO", "LR", "IO"}, "extorsion": {"MR", "IR", "IO"}, "intorsion": {"SR", "SO", "LR"},
}
ORIENTATIONS = [(0, 0, 0), (15, -10, 0), (-20, 15, 2)]


@pytest.mark.parametrize("motion", list(MOTIONS))
def test_table4_maps_paper_order_to_canonical(motion):
    """Table 4's [A] (paper order SR, SO, LR, MR, IR, IO) keeps the sets of the data sheet."""
    assert {MUSCLES[i] for i in table4_active(motion)} == TABLE4_SETS[motion]
    a = table4_matrix(motion)
    for row_paper, row in zip(TABLE4_PAPER[motion], a):
        assert PAPER_ORDER[int(np.argmax(row_paper))] == MUSCLES[int(np.argmax(row))]


@pytest.mark.parametrize("motion", list(MOTIONS))
def test_pinv_augmented_zeroes_the_excluded_muscles(kim, motion):
    """pinv-augmented with a Table 4 set gives exactly zero force in the three others and G F = T."""
    sol = solve(kim, motion=motion, formulation="pinv-augmented")
    off = [i for i in range(6) if i not in table4_active(motion)]
    assert np.all(sol.forces[off] == 0.0)
    assert sol.residual_rel < 1e-12


def test_pinv_augmented_with_explicit_muscles(kim):
    """--muscles replaces Table 4: SO+IR+MR for depression."""
    sol = solve(kim, motion="depression", formulation="pinv-augmented", muscles="SO,IR,MR")
    assert sol.support_label == "MR+IR+SO" and sol.status == "optimal"


def test_augmented_general_matrix_matches_the_selection_shortcut(kim):
    """Eq. 9 with a generic [A] equals the reduced computation used for selection matrices."""
    from eomopt.formulations.closed_form import augmented_solution

    p = force_problem(kim, motion="adduction")
    A = table4_matrix("adduction")
    exact = augmented_solution(p.G, p.torque, A, np.zeros(3), np.zeros(6))
    B = np.vstack([p.G, A])
    generic = np.linalg.pinv(B) @ np.concatenate([p.torque, np.zeros(3)])
    assert np.allclose(exact, generic, rtol=1e-12, atol=1e-18)


def test_pinv_augmented_needs_motion_or_muscles(kim):
    """A bare torque without a muscle set is an error for pinv-augmented."""
    with pytest.raises(FormulationError, match="muscle subset"):
        get_formulation("pinv-augmented").program(force_problem(kim, torque=[1e-5, 0, 0]))


def test_pinv_is_the_minimum_norm_solution(kim):
    """pinv gives G⁺T: exact torque, and orthogonal to the null space of G."""
    p = force_problem(kim, motion="elevation")
    sol = solve(kim, motion="elevation", formulation="pinv")
    assert np.allclose(sol.forces, np.linalg.pinv(p.G) @ p.torque)
    assert sol.residual_rel < 1e-12


def test_pinv_negative_forces_are_reported_not_clipped(kim):
    """The paper's particular solution has negative forces: status bounds_violated, forces unchanged."""
    sol = solve(kim, motion="elevation", formulation="pinv")
    assert sol.status == "bounds_violated" and sol.forces.min() < 0


def test_pinv_null_space_term_keeps_the_torque(kim):
    """Adding (I − G⁺G) e changes the forces, not the torque."""
    e = np.full(6, 1e-3)
    a = solve(kim, motion="adduction", formulation="pinv")
    b = solve(kim, motion="adduction", formulation="pinv", null_vector=e)
    assert not np.allclose(a.forces, b.forces) and b.residual_rel < 1e-10


def _kkt_l2(G, torque, forces, tol):
    """Stationarity, dual feasibility and complementarity of min ‖F‖², G F = T, F >= 0."""
    scale = np.max(forces)
    on = forces > 1e-7 * scale
    nu, *_ = np.linalg.lstsq(G[:, on].T, 2 * forces[on], rcond=None)
    mu = 2 * forces - G.T @ nu
    assert np.all(np.abs(mu[on]) <= tol * scale)           # stationarity on the support
    assert np.all(mu[~on] >= -tol * scale)                  # dual feasibility
    assert np.all(np.abs(mu * forces) <= tol * scale**2)    # complementarity
    assert np.linalg.norm(G @ forces - torque) <= 1e-9 * np.linalg.norm(torque)


@pytest.mark.parametrize("fick", ORIENTATIONS)
@pytest.mark.parametrize("motion", list(MOTIONS))
def test_l2_agrees_across_solvers_and_satisfies_kkt(anatomy, motion, fick):
    """l2 forces from every installed QP solver agree to 1e-7 relative; KKT holds."""
    problem = force_problem(anatomy, motion=motion, orientation=Orientation.from_fick(*fick))
    ref = ForceSolver("l2", "clarabel").solve(problem)
    assert ref.status == "optimal"
    _kkt_l2(problem.G, problem.torque, ref.forces, 1e-6)
    for name in QP_SOLVERS:
        sol = ForceSolver("l2", name).solve(problem)
        assert sol.status == "optimal", name
        assert np.linalg.norm(sol.forces - ref.forces) <= 1e-7 * np.linalg.norm(ref.forces), name


@pytest.mark.parametrize("name", ["l2", "activation", "l1", "elastic", "nnls", "cardinality", "fewest-muscles"])
def test_every_optimiser_meets_the_torque_with_nonnegative_forces(kim, name):
    """Every optimising formulation returns F >= 0 with G F = T (to 1e-6) at an eccentric gaze."""
    sol = solve(kim, motion="adduction", formulation=name, orientation=(10, 10, 0))
    assert sol.status == "optimal", sol.message
    assert sol.forces.min() >= -1e-9 * sol.forces.max()
    assert sol.residual_rel < 1e-6


def test_l1_solution_is_a_vertex(kim):
    """l1 (an LP) uses at most three muscles."""
    for motion in MOTIONS:
        assert len(solve(kim, motion=motion, formulation="l1").support) <= 3


def test_l1_weights_steer_the_choice(kim):
    """A heavy weight on MR makes l1 avoid it for adduction."""
    w = np.ones(6)
    w[1] = 1e3
    plain = solve(kim, motion="adduction", formulation="l1")
    heavy = solve(kim, motion="adduction", formulation="l1", weights=w)
    assert 1 in plain.support and heavy.forces[1] < plain.forces[1]


def test_activation_objective_is_sum_of_squared_activations(kim):
    """The recomputed activation objective is Σ (F/F0)²."""
    sol = solve(kim, motion="elevation", formulation="activation")
    f0 = kim.f0 / kim.tension_scale
    assert sol.objective == pytest.approx(np.sum((sol.forces / f0) ** 2))


def test_elastic_tends_to_l1_for_large_rho(kim):
    """With a large ρ the elastic net picks the l1 support."""
    l1 = solve(kim, motion="adduction", formulation="l1")
    el = solve(kim, motion="adduction", formulation="elastic", rho=1.0)
    assert el.support == l1.support


def test_nnls_residual_is_what_the_set_cannot_deliver(kim):
    """nnls with SO+IR for depression leaves a torque residual, zero with MR added."""
    two = solve(kim, motion="depression", formulation="nnls", muscles="SO,IR")
    three = solve(kim, motion="depression", formulation="nnls", muscles="SO,IR,MR")
    assert two.residual_rel > 1e-3 and two.status == "optimal"
    assert three.residual_rel < 1e-6


def test_nnls_forces_stay_bounded(kim):
    """The nnls tie-break gives forces of the size of the l2 ones, not a drifting null-space solution."""
    a = solve(kim, motion="elevation", formulation="nnls")
    b = solve(kim, motion="elevation", formulation="l2")
    assert np.max(a.forces) < 10 * np.max(b.forces)


def test_cardinality_respects_k(kim):
    """The MIQP with k = 3 uses at most three muscles, and is no better than l2."""
    sol = solve(kim, motion="extorsion", formulation="cardinality", k=3)
    l2 = solve(kim, motion="extorsion", formulation="l2")
    assert len(sol.support) <= 3 and sol.objective >= l2.objective * (1 - 1e-9)


def test_fewest_muscles_polishes_with_l2(kim):
    """fewest-muscles returns the l2 forces on its support and its size as objective."""
    sol = solve(kim, motion="depression", formulation="fewest-muscles")
    on_support = solve(kim, motion="depression", formulation="l2", muscles=[MUSCLES[i] for i in sol.support])
    assert np.allclose(sol.forces, on_support.forces, rtol=1e-6, atol=1e-12)
    assert sol.objective == len(sol.support) == 3


@pytest.mark.parametrize("name", ["l2", "l1", "activation", "elastic", "cardinality", "fewest-muscles"])
def test_hill_bounds_are_respected(kim, name):
    """With Hill bounds at an eccentric gaze every force lies within them."""
    problem = force_problem(kim, motion="abduction", orientation=(-20, 0, 0), hill=True)
    sol = ForceSolver(name).solve(problem)
    assert sol.status == "optimal", sol.message
    assert np.all(sol.forces >= problem.lower - 1e-9) and np.all(sol.forces <= problem.upper + 1e-9)


def test_mixed_integer_keeps_passive_force_of_unrecruited_muscles(kim):
    """With Hill bounds a muscle the MIQP does not recruit still carries its passive force."""
    problem = force_problem(kim, motion="abduction", orientation=(-20, 0, 0), hill=True)
    sol = ForceSolver("cardinality").solve(problem)
    passive = problem.lower > 0
    assert passive.any() and np.all(sol.forces[passive] >= problem.lower[passive] - 1e-12)


def test_subset_forces_others_to_zero(kim):
    """A muscle subset leaves every other muscle at exactly zero."""
    sol = solve(kim, motion="adduction", formulation="l2", muscles="MR,SR,IR")
    assert sol.support_label == "MR+SR+IR"
    assert np.all(sol.forces[[0, 4, 5]] == 0) or np.all(np.abs(sol.forces[[0, 4, 5]]) < 1e-15)


@pytest.mark.parametrize("solver", ["clarabel", "qpsolvers:daqp"])
def test_unbalanceable_subset_is_infeasible_not_a_crash(kim, solver):
    """MR alone cannot elevate: status infeasible, NaN forces."""
    sol = solve(kim, motion="elevation", formulation="l2", solver=solver, muscles="MR")
    assert sol.status == "infeasible" and np.isnan(sol.forces).all()


def test_closed_form_outside_the_range_reports_torque_not_met(kim):
    """pinv-augmented on a 2-muscle set that cannot balance says torque_not_met."""
    sol = solve(kim, motion="depression", formulation="pinv-augmented", muscles="SO,IR")
    assert sol.status == "torque_not_met" and sol.residual_rel > 1e-3


def test_unknown_formulation_lists_the_known_ones():
    """An unknown formulation name raises FormulationError naming the others."""
    with pytest.raises(FormulationError, match="l2"):
        get_formulation("l3")


def test_registry_has_every_formulation_of_the_design():
    """All eleven formulations are registered."""
    assert set(formulation_names()) == {"pinv", "pinv-augmented", "l2", "activation", "l1", "elastic", "nnls",
                                        "cardinality", "fewest-muscles", "physiological", "physiological-tonic"}


@pytest.mark.parametrize("bad", [dict(), dict(motion="elevation", torque=[1, 0, 0])])
def test_force_problem_needs_exactly_one_target(kim, bad):
    """A motion and a torque together, or neither, raise InputError."""
    with pytest.raises(InputError):
        force_problem(kim, **bad)


def test_unknown_muscle_is_rejected(kim):
    """An unknown muscle name raises InputError."""
    with pytest.raises(InputError, match="unknown muscle"):
        parse_muscles("MR,XX")


def test_torque_magnitude_rescales_a_vector(kim):
    """--magnitude rescales a torque vector to that norm."""
    p = force_problem(kim, torque=[1.0, 1.0, 0.0], magnitude=2e-5)
    assert np.linalg.norm(p.torque) == pytest.approx(2e-5)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-3),
       st.floats(-20, 20), st.floats(-20, 20))
def test_six_muscles_balance_any_torque_direction(kim, direction, yaw, pitch):
    """Property: with all six muscles, l2 meets any torque direction in the ±20° field with F >= 0."""
    problem = force_problem(kim, torque=direction, magnitude=1.5e-5, orientation=Orientation.listing(yaw, pitch))
    sol = ForceSolver("l2").solve(problem)
    assert sol.status == "optimal" and sol.forces.min() >= -1e-12


# --- formulation objects ------------------------------------------------------------------
def test_formulations_carry_their_parameters():
    """L1(weights), Elastic(rho), Cardinality(k), Pinv(null_vector) hold validated parameters with defaults."""
    from eomopt.formulations.catalog import FORMULATIONS

    assert FORMULATIONS["elastic"]().rho == 1e-3 and FORMULATIONS["cardinality"]().k == 3
    assert FORMULATIONS["l1"]().weights is None and FORMULATIONS["pinv"]().null_vector is None
    assert get_formulation("cardinality", k=2).k == 2


def test_formulations_compare_and_hash_by_parameters():
    """Two formulations are equal when their class and parameters are; the repr shows them."""
    a, b = get_formulation("l1", weights=[1, 2, 1, 1, 1, 1]), get_formulation("l1", weights=[1.0, 2, 1, 1, 1, 1])
    assert a == b and hash(a) == hash(b) and a != get_formulation("l1")
    assert {a, b} == {a}
    assert repr(a) == "L1(weights=[1.0, 2.0, 1.0, 1.0, 1.0, 1.0])" and repr(get_formulation("l2")) == "L2()"
    assert repr(get_formulation("elastic")) == "Elastic(rho=0.001)"
    assert (get_formulation("l2").name, get_formulation("l2").kind) == ("l2", "qp")


def test_formulations_are_immutable():
    """A parameter cannot be changed in place; with_params makes a new formulation."""
    e = get_formulation("elastic")
    with pytest.raises(AttributeError, match="immutable"):
        e.rho = 2.0
    assert e.with_params(rho=2.0).rho == 2.0 and e.rho == 1e-3
    assert get_formulation(e, rho=3.0) == get_formulation("elastic", rho=3.0)


@pytest.mark.parametrize("name,params,needle", [
    ("elastic", dict(rho=-1), "Elastic: rho must be a finite number >= 0 (N)"),
    ("cardinality", dict(k=0), "Cardinality: k must be an integer >= 1 and <= 6"),
    ("l1", dict(weights=[1, 1, 1, 1, 1, -1]), "L1: weights must be positive"),
    ("pinv", dict(null_vector=[0, 0, np.nan, 0, 0, 0]), "Pinv: null_vector must be finite numbers"),
    ("l2", dict(rho=1), "L2: unknown parameter 'rho'"),
])
def test_bad_parameters_are_refused_with_the_formulation_and_parameter(name, params, needle):
    """A bad parameter raises FormulationError naming the formulation, the parameter and the rule."""
    with pytest.raises(FormulationError) as info:
        get_formulation(name, **params)
    assert needle in str(info.value)


@pytest.mark.parametrize("name", formulation_names())
def test_every_program_passes_the_public_validation(kim, name):
    """Each formulation's program, rebuilt through Program(...) (which validates), is the same program."""
    from dataclasses import fields

    from eomopt.formulations.program import Program

    prob = force_problem(kim, motion="adduction", hill=True, orientation=(-20, 5, 0), muscles="MR,SR,IR,SO")
    prog = get_formulation(name).program(prob)
    again = Program(**{f.name: getattr(prog, f.name) for f in fields(prog)})
    assert again.kind == get_formulation(name).kind and again.n == get_formulation(name).shape().n


def test_programs_have_the_documented_math(kim):
    """l2: ½‖√2 F‖² = ‖F‖²; activation: Σ (F/F0)²; l1: wᵀF; nnls: ‖GF − T‖² + tie-break (checked at a point)."""
    prob = force_problem(kim, motion="adduction")
    F = np.linspace(1e-4, 6e-4, 6)
    assert get_formulation("l2").program(prob).objective(F) == pytest.approx(F @ F)
    assert get_formulation("activation").program(prob).objective(F) == pytest.approx(np.sum((F / prob.f0) ** 2))
    w = np.arange(1.0, 7.0)
    assert get_formulation("l1", weights=w).program(prob).objective(F) == pytest.approx(w @ F)
    r = prob.G @ F - prob.torque
    g = np.abs(prob.G).max()
    assert get_formulation("nnls").program(prob).objective(F) == pytest.approx(r @ r + 1e-9 * g**2 * F @ F)
    assert get_formulation("elastic", rho=0.1).program(prob).objective(F) == pytest.approx(F @ F + 0.1 * F.sum())


def test_no_registration_side_effects():
    """The catalogue is a plain mapping: importing eomopt.formulations.base alone registers nothing."""
    import eomopt.formulations.base as base

    assert not hasattr(base, "_REGISTRY") and not hasattr(base, "_ensure_loaded")


@pytest.mark.parametrize("name", ["l2", "l1", "nnls"])
def test_objectives_of_a_batch_are_each_cases_objective_bit_for_bit(kim, name):
    """Formulation.objectives (L2's stacked matmul, the others' default) equals objective case by case, bit for
    bit, huge and tiny forces included (‖F‖² beyond double precision is inf, below it 0)."""
    form = get_formulation(name)
    problems = [force_problem(kim, motion=m) for m in ("adduction", "elevation", "extorsion", "abduction")]
    F = np.random.default_rng(5).random((4, 6)) * np.array([[1e-3], [1e160], [1e-200], [1.0]])
    want = np.array([form.objective(p, f) for p, f in zip(problems, F)])
    assert form.objectives(problems, F).tobytes() == want.tobytes()
    if name == "l2":
        assert np.isinf(want[1]) and want[2] == 0.0
