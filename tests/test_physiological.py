"""The physiological formulations (eomopt.formulations.physiological) against independent oracles."""

import dataclasses

import numpy as np
import pytest

from eomopt.errors import FormulationError
from eomopt.formulations import get_formulation
from eomopt.formulations.physiology_defaults import TONIC_ACTIVATION, TONIC_TARGET_N
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.orientation import Orientation
from eomopt.mechanics.paths import muscle_geometry
from eomopt.model import load_problem
from eomopt.solvers.engine import ForceSolver

GRAM = 9.80665e-3


@pytest.fixture(scope="module")
def upat():
    """The physiological model."""
    return load_problem("upat-physiological")


def thelen(model, orientation):
    """Passive force p and capacity c (N) by hand: Thelen curves of the fibre length l_M − l_s over l_opt."""
    lengths = muscle_geometry(model, orientation).lengths
    p, c = [], []
    for m, length in zip(model.muscles, lengths):
        ln = (length - m.tendon_slack_length) / m.optimal_length
        p.append(m.f0 * (np.exp(5 * max(ln - 1, 0) / 0.6) - 1) / (np.exp(5) - 1))
        c.append(m.f0 * np.exp(-((ln - 1) ** 2) / 0.45))
    return np.array(p), np.array(c)


def test_without_hill_bounds_it_is_activation_below_f0(kim):
    """Without Hill bounds each muscle is at optimal length: min Σ a² is the activation formulation (F <= F0)."""
    fp = force_problem(kim, motion="depression", orientation=(10, -5, 0))
    phys = ForceSolver("physiological", "exact").solve(fp)
    act = ForceSolver("activation", "clarabel").solve(fp)
    assert phys.status == "optimal" and phys.certified
    assert np.allclose(phys.forces, act.forces, rtol=1e-6, atol=1e-12)
    assert phys.objective == pytest.approx(act.objective, rel=1e-6)


@pytest.mark.parametrize("solver", ["exact", "clarabel"])
def test_plain_at_primary_recruits_nothing(upat, solver):
    """At primary gaze the hold torque is 0, so min Σ a² gives a = 0: tensions are the passive forces (0 here)."""
    fp = force_problem(upat, load="hold", hill=True)
    p, _ = thelen(upat, Orientation.primary())
    sol = ForceSolver("physiological", solver).solve(fp)
    assert sol.status == "optimal" and sol.certified
    assert np.allclose(sol.forces, p, atol=1e-12)


@pytest.mark.parametrize("solver", ["exact", "clarabel"])
def test_passive_only_limit(upat, solver):
    """A torque equal to the passive forces' own, G p, needs no activation: t = p exactly."""
    orient = Orientation.listing(-40, 0)
    base = force_problem(upat, load="hold", orientation=orient, hill=True)
    p, _ = thelen(upat, orient)
    assert p.max() > 5e-3  # MR is stretched: a real passive force
    fp = base.with_torque(base.G @ p)
    sol = ForceSolver("physiological", solver).solve(fp)
    assert sol.status == "optimal" and sol.certified
    assert np.allclose(sol.forces, p, rtol=1e-9, atol=1e-12)


def test_tonic_returns_a0_when_it_balances(upat):
    """When a = a_0 everywhere delivers T, min Σ (a − a_0)² returns a = a_0: t = p + a_0 c."""
    orient = Orientation.listing(15, 5)
    base = force_problem(upat, load="hold", orientation=orient, hill=True)
    p, c = thelen(upat, orient)
    fp = base.with_torque(base.G @ (p + 0.2 * c))
    form = get_formulation("physiological-tonic", a0=0.2)
    sol = ForceSolver(form, "clarabel").solve(fp)
    assert sol.status == "optimal" and sol.certified
    assert np.allclose(sol.forces, p + 0.2 * c, rtol=1e-7)
    assert np.allclose(form.activations(fp, sol.forces), 0.2, atol=1e-7)


def test_tonic_interior_optimum_matches_the_projection(upat):
    """With no activation bound active, a = a_0 1 + Mᵀ(MMᵀ)⁻¹(b − M a_0 1), M = G diag(c), b = T − G p."""
    orient = Orientation.listing(-10, 0)
    fp = force_problem(upat, load="hold", orientation=orient, hill=True)
    p, c = thelen(upat, orient)
    M, b, a0 = fp.G * c, fp.torque - fp.G @ p, TONIC_ACTIVATION
    a = a0 + M.T @ np.linalg.solve(M @ M.T, b - M @ np.full(6, a0))
    assert (a > 0).all() and (a < 1).all()
    sol = ForceSolver("physiological-tonic", "clarabel").solve(fp)
    assert np.allclose(sol.forces, p + c * a, rtol=1e-6)


@pytest.mark.parametrize("yaw", [-35, 20, 45])
def test_plain_kkt_conditions(upat, yaw):
    """min Σ a² on the exact engine meets its KKT conditions, checked here: 2a = Mᵀλ + μ with μ_i >= 0 at a_i = 0,
    μ_i <= 0 at a_i = 1 and μ_i = 0 inside."""
    orient = Orientation.listing(yaw, 0)
    fp = force_problem(upat, load="hold", orientation=orient, hill=True)
    p, c = thelen(upat, orient)
    sol = ForceSolver("physiological", "exact").solve(fp)
    assert sol.status == "optimal" and sol.certified
    a = (sol.forces - p) / c
    M = fp.G * c
    assert np.allclose(M @ a, fp.torque - fp.G @ p, atol=1e-9 * np.abs(fp.torque).max())
    inside = (a > 1e-9) & (a < 1 - 1e-9)
    lam = np.linalg.lstsq(M[:, inside].T, 2 * a[inside], rcond=None)[0]
    mu = 2 * a - M.T @ lam
    assert np.allclose(mu[inside], 0, atol=1e-7)
    assert (mu[a <= 1e-9] >= -1e-7).all()


def test_exact_and_clarabel_agree_along_the_meridian(upat):
    """The exact engine and Clarabel give the same tensions for min Σ a² from 50° abduction to 50° adduction."""
    ex, cl = ForceSolver("physiological", "exact"), ForceSolver("physiological", "clarabel")
    for yaw in range(-50, 51, 10):
        fp = force_problem(upat, load="hold", orientation=Orientation.listing(yaw, 0), hill=True)
        assert np.allclose(ex.solve(fp).forces, cl.solve(fp).forces, rtol=1e-6, atol=1e-8)


def test_exact_engine_refuses_the_tonic_variant(upat):
    """min Σ (a − a_0)² is no objective of the exact kernel: asking for it is refused up front, naming the reason."""
    from eomopt.errors import FormulationError

    with pytest.raises(FormulationError, match="has no exact kernel"):
        ForceSolver("physiological-tonic", "exact")


def mirrored(muscle):
    """A muscle reflected x → −x."""
    flip = np.array([-1.0, 1.0, 1.0])
    return dataclasses.replace(muscle, origin=muscle.origin * flip, insertion=muscle.insertion * flip,
                               pulley=muscle.pulley * flip)


@pytest.mark.parametrize("name", ["physiological", "physiological-tonic"])
def test_mirrored_problem_gives_mirrored_lr_mr_curves(upat, name):
    """On a model whose MR is LR's mirror image, reflecting the whole model swaps LR(yaw) with MR(−yaw)."""
    lr = upat.muscles[0]
    mr = dataclasses.replace(mirrored(lr), name="MR")
    a = upat.replace(muscles=(lr, mr, *upat.muscles[2:]))
    b = upat.replace(muscles=(dataclasses.replace(mirrored(mr), name="LR"), dataclasses.replace(mirrored(lr), name="MR"),
                              *(mirrored(m) for m in upat.muscles[2:])))
    fs = ForceSolver(name, "clarabel")
    for yaw in (-30, -10, 15, 40):
        fa = fs.solve(force_problem(a, load="hold", orientation=Orientation.listing(yaw, 0), hill=True)).forces
        fb = fs.solve(force_problem(b, load="hold", orientation=Orientation.listing(-yaw, 0), hill=True)).forces
        assert fa[0] == pytest.approx(fb[1], rel=1e-6, abs=1e-9)
        assert fa[1] == pytest.approx(fb[0], rel=1e-6, abs=1e-9)


def test_infeasible_hold_is_proven(upat):
    """Holding a gaze with only LR against an adducting torque is infeasible, with a Farkas certificate."""
    fp = force_problem(upat, load="hold", orientation=Orientation.listing(20, 0), hill=True, muscles="LR")
    sol = ForceSolver("physiological", "exact").solve(fp)
    assert sol.status == "infeasible" and sol.certificate_gap_Nm > 0


def test_tonic_parameters_are_validated():
    """a_0 below a_min, or outside [0, 1], is refused naming the parameter."""
    with pytest.raises(FormulationError, match="a0"):
        get_formulation("physiological-tonic", a0=0.05, a_min=0.1)
    with pytest.raises(FormulationError, match="a0"):
        get_formulation("physiological-tonic", a0=1.5)


def test_a_min_is_a_floor(upat):
    """With a_min = 0.05 every activation is at least 0.05."""
    fp = force_problem(upat, load="hold", orientation=Orientation.listing(30, 0), hill=True)
    form = get_formulation("physiological", a_min=0.05)
    sol = ForceSolver(form, "exact").solve(fp)
    assert sol.status == "optimal" and form.activations(fp, sol.forces).min() >= 0.05 - 1e-9


def test_calibrated_tonic_level_reproduces_its_target():
    """Re-fitting a_0 to LR's tension at primary gives the stored value, and that value gives the 12 g target."""
    from eomopt.analysis.physiology import calibrate_tonic

    assert calibrate_tonic() == pytest.approx(TONIC_ACTIVATION, abs=5e-5)
    fp = force_problem(load_problem("upat-physiological"), load="hold", hill=True)
    lr = ForceSolver("physiological-tonic", "clarabel").solve(fp).forces[0]
    assert lr == pytest.approx(TONIC_TARGET_N, rel=1e-3)


def test_tonic_co_contracts_at_zero_torque(kim):
    """At T = 0 the tonic level keeps every muscle pulling (a = a_0 − the projection), with zero net torque."""
    fp = force_problem(kim, torque=[0.0, 0.0, 0.0])
    sol = ForceSolver("physiological-tonic", "clarabel").solve(fp)
    assert sol.status == "optimal" and sol.certified and (sol.forces > 0).all()
    M = fp.G * fp.f0
    a = TONIC_ACTIVATION * (1 - M.T @ np.linalg.solve(M @ M.T, M @ np.ones(6)))
    assert np.allclose(sol.forces, fp.f0 * a, rtol=1e-6)


@pytest.mark.parametrize("muscles", ["SO", "MR,SR,IR"])
def test_tonic_without_a_balancing_co_contraction_gives_zero(kim, muscles):
    """When no positive activation of the set has zero net torque, T = 0 gives exact zeros (not round-off)."""
    sol = ForceSolver("physiological-tonic", "clarabel").solve(force_problem(kim, torque=[0.0, 0.0, 0.0],
                                                                             muscles=muscles))
    assert sol.status == "optimal" and np.array_equal(sol.forces, np.zeros(6))
