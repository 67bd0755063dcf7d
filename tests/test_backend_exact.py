"""The exact engine as a backend (eomopt.solvers.backends.exact_): mapping, refusals, agreement, degeneracy, duals."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import eomopt
from eomopt.errors import FormulationError
from eomopt.formulations import get_formulation
from eomopt.formulations.problem import ForceProblem, force_problem
from eomopt.formulations.program import Program
from eomopt.model.muscles import MUSCLES
from eomopt.solvers.backends.exact_ import ExactBackend, Refused, map_program
from eomopt.solvers.certificates import dual_bound
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.reductions import Chain, DropFixed, Scale
from eomopt.solvers.registry import DEFAULT_SOLVER, default_solver, resolve_solver
from eomopt.solvers.settings import Settings

CONVEX = ("l2", "activation", "elastic", "l1", "nnls")
PROFILE = settings(derandomize=True, database=None, deadline=None, max_examples=60,
                   suppress_health_check=[HealthCheck.too_slow])
_SOLVERS: dict = {}


def _solver(formulation, solver):
    """One ForceSolver per (formulation, solver), built on first use."""
    key = (formulation, solver)
    if key not in _SOLVERS:
        _SOLVERS[key] = ForceSolver(formulation, solver)
    return _SOLVERS[key]


def _scaled(formulation, problem):
    return Chain([DropFixed(), Scale()]).apply(get_formulation(formulation).program(problem))[0]


def _rel(a, b):
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def _backend(formulation):
    return ExactBackend.from_name("exact").for_formulation(get_formulation(formulation))


def _solve_raw(program, formulation):
    return _backend(formulation).solve(program, Settings.for_solver("exact"))


# --- mapping ----------------------------------------------------------------------------
@pytest.mark.parametrize("formulation", ["l2", "activation", "elastic", "l1", "nnls"])
def test_each_formulation_maps_to_its_own_kernel_code(kim, formulation):
    """Each formulation is solved by the kernel code it declares (formulation.kernel), never a guessed one."""
    form = get_formulation(formulation)
    prog = _scaled(formulation, force_problem(kim, motion="adduction", orientation=(10, 5, 0), hill=True))
    assert form.kernel == formulation and map_program(prog, form.kernel, form.kernel_params()).formulation == formulation


def test_an_unbound_backend_refuses_to_guess(kim):
    """Without a formulation's kernel code the backend refuses the program instead of recognising it."""
    prog = _scaled("l2", force_problem(kim, motion="adduction"))
    raw = ExactBackend.from_name("exact").solve(prog, Settings.for_solver("exact"))
    assert raw.status == "error" and "kernel code" in raw.message


def test_a_formulation_without_kernel_is_refused_by_the_exact_solver():
    """A formulation whose kernel is None is refused by the exact solver whatever its program's shape."""
    from eomopt.formulations.convex import L2

    class Other(L2):
        name, kernel = "other", None

    assert "no exact kernel" in resolve_solver("exact").refuses(Other())


def test_activation_mapping_reproduces_the_quadratic_term(kim):
    """f0 = √(2/p): Σ (x/f0)² equals the program's ½ Σ p x² at any x."""
    prog = _scaled("activation", force_problem(kim, motion="elevation"))
    f0 = map_program(prog, "activation").kwargs["f0"][:prog.n]
    x = np.linspace(0.1, 1.3, prog.n)
    assert np.sum((x / f0) ** 2) == pytest.approx(0.5 * np.sum(prog.p_diagonal * x * x), rel=1e-14)


def test_elastic_mapping_gives_rho_as_twice_c_over_p(kim):
    """ρ = 2c/p, so that (p/2)(Σ x² + ρ Σ x) is the program's objective."""
    prog = _scaled("elastic", force_problem(kim, motion="elevation"))
    m = map_program(prog, "elastic")
    p, c = prog.p_diagonal[0], prog.q_total[0]
    assert m.kwargs["rho"] == pytest.approx(2 * c / p, rel=1e-15) and m.kappa == pytest.approx(2 / p)


def test_l1_mapping_takes_the_linear_term_as_weights(kim):
    """The LP's q is the engine's l1 weights (padded with ones for absent columns)."""
    form = get_formulation("l1", weights=[1, 3, 1, 2, 1, 1])
    prob = force_problem(kim, motion="elevation", muscles="SR,IO,MR,LR")
    prog = Chain([DropFixed(), Scale()]).apply(form.program(prob))[0]
    w = map_program(prog, "l1").kwargs["weights"]
    np.testing.assert_array_equal(w[:prog.n], prog.q)
    assert prog.n == 4 and (w[4:] == 1).all()


def test_nnls_mapping_takes_the_formulations_tie_break(kim):
    """The nnls tie-break is the formulation's own ε, and the program's s² = ε g_s² agrees with it."""
    form = get_formulation("nnls")
    prog = _scaled("nnls", force_problem(kim, motion="depression", muscles="SO,IR"))
    m = map_program(prog, "nnls", form.kernel_params())
    G = m.kwargs["G"]
    s = prog.R[-1, -1] / math.sqrt(2)
    assert m.kwargs["tie_break"] == form.tie_break
    assert (s / np.abs(G).max()) ** 2 == pytest.approx(form.tie_break, rel=1e-12)


def test_subsets_are_padded_with_inactive_columns(kim):
    """A 3-muscle program is solved as six columns of which three are inactive and zero."""
    prog = _scaled("l2", force_problem(kim, motion="adduction", muscles="SR,MR,IR"))
    m = map_program(prog, "l2")
    assert prog.n == 3 and m.kwargs["active"].tolist() == [True] * 3 + [False] * 3
    assert not m.kwargs["G"][:, 3:].any()


# --- refusals ---------------------------------------------------------------------------
_A = np.array([[1.0, 0.5, -0.3], [0.2, -1.0, 0.4], [0.0, 0.3, 1.0]])


@pytest.mark.parametrize("kernel,program,message", [
    ("l2", Program(q=np.zeros(3), A=_A, b=np.ones(3), lower=[-1, 0, 0], R=np.eye(3)), "lower bounds"),
    ("elastic", Program(q=np.array([0.1, 0.2, 0.1]), A=_A, b=np.ones(3), lower=np.zeros(3), R=np.eye(3)),
     "linear term"),
    ("elastic", Program(q=np.full(3, 0.1), A=_A, b=np.ones(3), lower=np.zeros(3), R=np.diag([1.0, 2.0, 1.0])),
     "linear term"),
    ("l2", Program(q=np.full(3, 0.1), A=_A, b=np.ones(3), lower=np.zeros(3), R=np.eye(3)), "linear term"),
    ("l1", Program(q=np.array([1.0, 0.0, 1.0]), A=_A, b=np.ones(3), lower=np.zeros(3), kind="lp"), "weights"),
    ("elastic", Program(q=np.full(3, -0.1), A=_A, b=np.ones(3), lower=np.zeros(3), R=np.eye(3)), "linear term"),
    ("nnls", Program(q=np.zeros(3), lower=np.zeros(3), R=np.vstack([_A, np.diag([1e-4, 2e-4, 1e-4])]),
                     r=np.r_[np.ones(3), np.zeros(3)]), "not eomopt's nnls"),
    ("nnls", Program(q=np.zeros(3), lower=np.zeros(3), R=np.ones((2, 3))), "not eomopt's nnls"),
    ("nnls", Program(q=np.zeros(3), A=_A, b=np.ones(3), lower=np.zeros(3), R=np.ones((3, 3))), "equality rows"),
])
def test_programs_outside_their_kernels_layout_are_refused_with_the_reason(kernel, program, message):
    """A program not in the layout of its formulation's kernel code is an 'error' claim saying what it cannot take."""
    raw = _solve_raw(program, kernel)
    assert raw.status == "error" and raw.x is None and message in raw.message
    assert "cannot take" in raw.message
    with pytest.raises(Refused, match=message):
        map_program(program, kernel, get_formulation(kernel).kernel_params())


@pytest.mark.parametrize("formulation", ["pinv", "pinv-augmented"])
def test_formulations_the_engine_cannot_take_name_the_usable_solvers(formulation):
    """ForceSolver(f, 'exact') for a closed-form f raises FormulationError naming usable ones."""
    with pytest.raises(FormulationError, match="use one of") as info:
        ForceSolver(formulation, "exact")
    assert "exact" not in str(info.value).split("use one of")[1].split(", ")


def test_solver_options_are_refused_by_name(kim):
    """The engine has no options: given some, the solve is an 'error' naming them."""
    sol = ForceSolver("l2", "exact", options={"max_iter": 5}).solve(force_problem(kim, motion="elevation"))
    assert sol.status == "error" and "max_iter" in sol.message


# --- registry ---------------------------------------------------------------------------
def test_exact_is_registered_with_its_capabilities():
    """'exact' resolves to the exact family, eomopt's version, and supports QP and LP but not MIQP."""
    spec = resolve_solver("exact")
    assert spec.backend == "exact" and spec.version == eomopt.__version__ and "exact" in eomopt.available_solvers()
    assert spec.supports("qp") and spec.supports("lp") and not spec.supports("miqp")
    assert not spec.supports("closed-form") and ExactBackend.gives_duals


@pytest.mark.parametrize("formulation", ["l2", "activation", "elastic", "l1", "nnls", "cardinality",
                                         "fewest-muscles", "pinv", "pinv-augmented"])
def test_default_solver_is_exact_where_the_engine_applies(formulation):
    """default_solver gives 'exact' for the convex and the enumerated formulations, the kind's default else."""
    form = get_formulation(formulation)
    exact = formulation in CONVEX or formulation in ("cardinality", "fewest-muscles")
    expected = "exact" if exact else DEFAULT_SOLVER[form.kind]
    assert default_solver(formulation) == expected and default_solver(form) == expected
    assert eomopt.ForceSolver(formulation).solver_name == expected


def test_top_level_solve_batch_agrees_with_clarabel(kim):
    """eomopt.solve_batch (l2, three gazes, Hill bounds) gives Clarabel's certified forces, each certified."""
    problems = [force_problem(kim, motion="depression", orientation=(yaw, 5, 0), hill=True) for yaw in (-15, 0, 15)]
    batch = eomopt.solve_batch(np.stack([p.G for p in problems]), np.stack([p.torque for p in problems]),
                               lower=np.stack([p.lower for p in problems]), upper=np.stack([p.upper for p in problems]),
                               formulation="l2", fallback=None)
    assert batch.certified.all() and "solve_batch" in dir(eomopt)
    for p, forces in zip(problems, batch.forces):
        ref = ForceSolver("l2", "clarabel").solve(p)
        assert ref.certified
        np.testing.assert_allclose(forces, ref.forces, rtol=1e-6, atol=1e-9 * ref.forces.max())


# --- agreement --------------------------------------------------------------------------
@pytest.mark.parametrize("formulation", CONVEX)
def test_exact_answers_are_certified_by_eomopts_dual_bound(kim, formulation):
    """Through ForceSolver every convex formulation is optimal, certified, with a gap near rounding."""
    for kw in (dict(motion="depression", orientation=(10, -5, 0)), dict(motion="adduction", hill=True),
               dict(motion="elevation", muscles="SR,IO,MR,LR", orientation=(-15, 10, 0))):
        sol = _solver(formulation, "exact").solve(force_problem(kim, **kw))
        assert sol.status == "optimal" and sol.certified and sol.optimality_gap <= 1e-10, (kw, sol.message)
        assert sol.solver == "exact" and sol.solver_status.startswith("optimal")


@st.composite
def cases(draw):
    """Random orientation, torque direction and magnitude, Hill bounds and muscle subset."""
    yaw, pitch, roll = (draw(st.floats(-30, 30)) for _ in range(3))
    direction = np.array([draw(st.floats(-1, 1)) for _ in range(3)]) + [0.0, 0.0, 1e-3]  # never zero
    torque = direction / np.linalg.norm(direction) * draw(st.floats(1e-7, 1e-4))
    hill = draw(st.booleans())
    subset = draw(st.lists(st.sampled_from(MUSCLES), min_size=2, max_size=6, unique=True))
    return dict(torque=torque, orientation=(yaw, 0.5 * pitch, 0.2 * roll), hill=hill, muscles=subset)


def _compare(formulation, reference, problem, force_rtol):
    """exact against a reference solver: same status; objective to 1e-9; forces to force_rtol.

    Both are relative to the problem's own scales (force |T| / max|G|, objective that force's
    objective), so that an optimum near zero (an nnls set that balances T) is compared to rounding.
    """
    ex = _solver(formulation, "exact").solve(problem)
    ref = _solver(formulation, reference).solve(problem)
    if ref.status != "optimal" and ex.status == "infeasible":
        assert ref.status in ("infeasible", "not_converged")
        return
    assert ex.status == ref.status == "optimal", (ex.status, ex.message, ref.status, ref.message)
    assert ex.certified and ex.optimality_gap <= 1e-9  # eomopt's own dual bound, not the engine's figures
    force = max(float(np.linalg.norm(ref.forces)), float(np.linalg.norm(problem.torque) / np.abs(problem.G).max()))
    scale = {"nnls": float(problem.torque @ problem.torque), "l1": force}.get(formulation, force * force)
    assert abs(ex.objective - ref.objective) <= 1e-9 * max(abs(ref.objective), scale), (ex.objective, ref.objective)
    if formulation == "nnls":  # curvature ε = 1e-9 along G's null space: x is determined to ~1e-16 / ε only
        force_rtol = max(force_rtol, 1e-6)
    if force_rtol is not None:
        assert np.linalg.norm(ex.forces - ref.forces) <= force_rtol * force, (ex.forces, ref.forces)


@PROFILE
@given(cases(), st.sampled_from(["l2", "activation", "elastic", "nnls"]))
def test_exact_agrees_with_daqp(kim, case, formulation):
    """exact and DAQP (both active-set, exact) give the same forces to 1e-9 relative over random cases (nnls: 1e-6)."""
    _compare(formulation, "qpsolvers:daqp", force_problem(kim, **case), 1e-9)


@PROFILE
@given(cases(), st.sampled_from(["l2", "activation", "elastic", "l1"]))
def test_exact_agrees_with_clarabel(kim, case, formulation):
    """exact and Clarabel give the same objective to 1e-9 and forces to Clarabel's accuracy (1e-7)."""
    # l1 optima are vertices, unique for generic data; Clarabel's interior point stops ~1e-9 short of them
    _compare(formulation, "clarabel", force_problem(kim, **case), 1e-7)


def test_nnls_forces_are_the_accurate_ones(kim):
    """On nnls (curvature ε = 1e-9 along G's null space) exact matches DAQP to 1e-9, where Clarabel is 1e-2 off."""
    prob = force_problem(kim, motion="adduction", orientation=(10, 5, 0))
    ex, daqp, clar = (_solver("nnls", s).solve(prob) for s in ("exact", "qpsolvers:daqp", "clarabel"))
    assert _rel(ex.forces, daqp.forces) <= 1e-9
    program = get_formulation("nnls").program(prob)
    assert program.objective(ex.forces) <= program.objective(clar.forces) * (1 + 1e-12)


# --- degenerate cases -------------------------------------------------------------------
@pytest.mark.parametrize("formulation", CONVEX)
def test_zero_torque_gives_exact_zero_forces(kim, formulation):
    """T = 0 without passive forces: F = 0 exactly, empty support, certified."""
    sol = _solver(formulation, "exact").solve(force_problem(kim, torque=[0.0, 0.0, 0.0]))
    assert sol.status == "optimal" and sol.certified and not sol.support and (sol.forces == 0).all()


@pytest.mark.parametrize("formulation", ["l2", "activation", "l1"])
def test_zero_torque_with_passive_forces_goes_to_the_engine(kim, formulation):
    """T = 0 under Hill bounds (lower > 0) is a real program; exact agrees with DAQP or HiGHS on it."""
    prob = force_problem(kim, torque=[0.0, 0.0, 0.0], hill=True, orientation=(20, 0, 0))
    ex = _solver(formulation, "exact").solve(prob)
    ref = _solver(formulation, "qpsolvers:daqp" if formulation != "l1" else "highs").solve(prob)
    assert ex.status == ref.status == "optimal" and ex.certified and ex.solver_status.startswith("optimal")
    assert abs(ex.objective - ref.objective) <= 1e-9 * ref.objective


def test_parallel_columns_are_solved_and_certified(kim):
    """Two identical columns (l2 splits their force equally) give the DAQP answer, certified."""
    G = eomopt.moment_matrix(kim, (0, 0, 0)).copy()
    G[:, 5] = G[:, 4]
    prob = ForceProblem(G=G, torque=np.array([-2e-5, 1e-5, 0.0]))
    ex, ref = _solver("l2", "exact").solve(prob), _solver("l2", "qpsolvers:daqp").solve(prob)
    assert ex.status == "optimal" and ex.certified and _rel(ex.forces, ref.forces) <= 1e-9
    assert ex.forces[4] == pytest.approx(ex.forces[5], rel=1e-12)


def test_rank_deficient_rows_are_taken(kim):
    """A program whose A has a zero row (and zero b there) is solved as the 2-row problem it is."""
    A = np.array([[1.0, 0.5, -0.3, 0.2], [0.2, -1.0, 0.4, 0.7], [0.0, 0.0, 0.0, 0.0]])
    prog = Program(q=np.zeros(4), A=A, b=np.array([0.5, 0.2, 0.0]), lower=np.zeros(4), R=math.sqrt(2) * np.eye(4))
    raw = _solve_raw(prog, "l2")
    ref = resolve_solver("qpsolvers:daqp").make().solve(prog, Settings.for_solver("daqp"))
    assert raw.status == "optimal" and _rel(raw.x, ref.x) <= 1e-12
    assert dual_bound(prog, raw.x, raw.duals).gap <= 1e-12


def test_infeasible_subset_is_infeasible_with_a_certificate(kim):
    """MR alone cannot elevate: the engine claims infeasible and the ForceSolver proves it (Farkas)."""
    prob = force_problem(kim, motion="elevation", muscles="MR")
    raw = _solve_raw(_scaled("l2", prob), "l2")
    assert raw.status == "infeasible" and raw.x is None and "Farkas" in raw.message
    for formulation in ("l2", "l1", "elastic"):
        sol = _solver(formulation, "exact").solve(prob)
        assert sol.status == "infeasible" and sol.certificate is not None and sol.certificate_gap_Nm > 0


# --- duals ------------------------------------------------------------------------------
@pytest.mark.parametrize("formulation", CONVEX)
def test_duals_follow_the_documented_convention(kim, formulation):
    """∇f + Aᵀ eq + bound = 0, bound <= 0 at lower bounds, and they certify x through the dual bound alone."""
    prog = _scaled(formulation, force_problem(kim, motion="depression", orientation=(10, 5, 0), hill=True))
    raw = _solve_raw(prog, formulation)
    d = raw.duals
    eq_term = prog.A.T @ d.eq if d.eq is not None else 0.0
    terms = [prog.gradient(raw.x), eq_term, d.bound]
    size = max(float(np.abs(t).max()) for t in terms if np.size(t))
    assert np.abs(sum(terms)).max() <= 1e-12 * size
    at_lower = raw.x <= prog.lower
    assert (d.bound[at_lower] <= 1e-12 * size).all() and at_lower.any()
    if d.eq is not None:  # the engine's ν alone closes the duality gap (no computed multiplier needed)
        from eomopt.solvers.certificates import _box_min_separable

        c = prog.q_total + prog.A.T @ d.eq
        if prog.separable:
            bound = -float(d.eq @ prog.b) + _box_min_separable(prog.p_diagonal, c, prog.lower, prog.upper)
            value = dual_bound(prog, raw.x).value
            assert (value - bound) <= 1e-12 * max(1.0, abs(value))


def test_duals_of_elastic_are_rescaled_by_kappa(kim):
    """The engine's multipliers of its objective Σx² + ρΣx become the program's by the factor p/2."""
    prog = _scaled("elastic", force_problem(kim, motion="adduction"))
    raw = _solve_raw(prog, "elastic")
    from eomopt.exact import solve_one

    m = map_program(prog, "elastic")
    res = solve_one(formulation="elastic", **m.kwargs)
    np.testing.assert_allclose(raw.duals.eq, -res.multipliers[0] * prog.p_diagonal[0] / 2, rtol=1e-14)


def test_one_muscle_nnls_is_solved_not_refused(kim):
    """nnls on MR alone (a one-column program, which looks separable) is solved by its own kernel code:
    the recognising backend refused it; the forces agree with Clarabel's."""
    prob = force_problem(kim, motion="elevation", muscles="MR")
    ex, ref = _solver("nnls", "exact").solve(prob), _solver("nnls", "clarabel").solve(prob)
    assert ex.status == "optimal" and ex.certified
    assert ex.forces[1] == pytest.approx(ref.forces[1], rel=1e-6) and ex.residual_Nm == pytest.approx(ref.residual_Nm)
