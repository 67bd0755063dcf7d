"""Tests of the dynamic simulation (issue 4): eomopt.analysis.simulate, its CLI and figures."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from eomopt.analysis.simulate import HISTORY_COLUMNS, simulate
from eomopt.cli.main import main
from eomopt.errors import InputError
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.orientation import Orientation
from eomopt.model.problem_file import load_problem
from eomopt.solvers.engine import ForceSolver

ALPHA = 2 * math.radians(10.0) / 0.1**2  # rad/s², 10° in 0.1 s
HALF_ALPHA_T2 = 0.5 * ALPHA * 0.1**2  # rad


@pytest.fixture(scope="module")
def model():
    return load_problem("kim2020")


def _off_axis_rad(result) -> np.ndarray:
    s = result.summary
    return np.radians([s["off_axis_x_deg"], s["off_axis_y_deg"], s["off_axis_z_deg"]])


def _final_rotvec(result) -> np.ndarray:
    last = result.history.iloc[-1]
    return np.array([last["rotvec_x_rad"], last["rotvec_y_rad"], last["rotvec_z_rad"]])


def _residual_prediction(model, motion, muscles) -> np.ndarray:
    """θ_off = r t² / (2 I), r the off-axis part of an nnls residual at primary position (rad)."""
    problem = force_problem(model, motion=motion, muscles=muscles, magnitude=model.inertia * ALPHA)
    sol = ForceSolver("nnls").solve(problem)
    r = sol.torque_achieved - sol.torque_target
    axis = problem.torque / np.linalg.norm(problem.torque)
    return (r - (r @ axis) * axis) * 0.1**2 / (2 * model.inertia)


@pytest.fixture(scope="module")
def so_ir(model):
    return simulate(model, motion="depression", muscles="SO,IR", formulation="nnls", output_points=21)


# --- exact solutions -------------------------------------------------------------------
def test_frozen_balanced_set_turns_half_alpha_t_squared(model):
    """Frozen G, balanced set SR+MR+IR: final angle ½αt², off-axis below 1e-9 rad."""
    res = simulate(model, motion="adduction", muscles="SR,MR,IR", freeze_geometry=True, output_points=2)
    assert abs(math.radians(res.summary["final_angle_deg"]) - HALF_ALPHA_T2) < 1e-9
    assert np.linalg.norm(_off_axis_rad(res)) < 1e-9


def test_balanced_set_with_moving_geometry_stays_on_axis(model):
    """Geometry following the eye, balanced set: still ½αt² and no off-axis rotation."""
    res = simulate(model, motion="depression", muscles="SO,IR,MR", output_points=2)
    assert abs(math.radians(res.summary["final_angle_deg"]) - HALF_ALPHA_T2) < 1e-9
    assert np.linalg.norm(_off_axis_rad(res)) < 1e-9


def test_history_has_declared_columns(so_ir):
    """The history has exactly HISTORY_COLUMNS, in order."""
    assert list(so_ir.history.columns) == HISTORY_COLUMNS


def test_torque_components_sum_to_delivered(so_ir):
    """Per-muscle components G_i F_i (Eq. 11–13) sum to the delivered torque G F."""
    h = so_ir.history
    for a in "xyz":
        total = sum(h[f"torque_{m}_{a}_Nm"] for m in ("LR", "MR", "SR", "IR", "SO", "IO"))
        np.testing.assert_allclose(total, h[f"delivered_{a}_Nm"], rtol=1e-12, atol=1e-20)


# --- convergence -----------------------------------------------------------------------
def test_rk4_converges_with_order_four(model):
    """Halving the fixed RK4 step divides the error of the final rotation by ~16 (order 4)."""
    kw = dict(motion="depression", muscles="SO,IR", formulation="pinv")
    ref = _final_rotvec(simulate(model, n_steps=80, **kw))
    errors = [np.linalg.norm(_final_rotvec(simulate(model, n_steps=n, **kw)) - ref) for n in (5, 10, 20)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.7), orders


def test_tighter_tolerance_changes_final_angle_below_documented_accuracy(model):
    """solve_ivp at rtol 1e-11 moves the final rotation by less than the documented 1e-9 rad."""
    kw = dict(motion="depression", muscles="SO,IR", formulation="nnls", output_points=2)
    default = _final_rotvec(simulate(model, **kw))
    tight = _final_rotvec(simulate(model, rtol=1e-11, atol=1e-14, **kw))
    assert np.linalg.norm(default - tight) < 1e-9


# --- unbalanced set --------------------------------------------------------------------
def test_frozen_unbalanced_set_leaves_predicted_off_axis_rotation(model):
    """Frozen G, SO+IR depression: off-axis rotation equals r t² / (2 I) of the nnls residual."""
    res = simulate(model, motion="depression", muscles="SO,IR", formulation="nnls", freeze_geometry=True,
                   output_points=2)
    np.testing.assert_allclose(_off_axis_rad(res), _residual_prediction(model, "depression", "SO,IR"),
                               rtol=1e-6, atol=1e-10)


def test_unbalanced_set_rotates_clockwise_about_z_as_predicted(model, so_ir):
    """Moving geometry, SO+IR depression: off-axis rotation has the residual's signs and size (±10%)."""
    pred = _residual_prediction(model, "depression", "SO,IR")
    got = _off_axis_rad(so_ir)
    assert got[2] < 0 and pred[2] < 0  # clockwise about z, as the paper says
    assert np.all(np.sign(got[1:]) == np.sign(pred[1:]))
    np.testing.assert_allclose(got[1:], pred[1:], rtol=0.10)


def test_exact_formulation_falls_back_to_nnls_on_unbalanced_set(model, so_ir):
    """l2 on SO+IR is infeasible: the steps take nnls forces and say so."""
    res = simulate(model, motion="depression", muscles="SO,IR", formulation="l2", output_points=21)
    assert set(res.history["status"]) == {"infeasible"}
    assert set(res.history["forces_from"]) == {"nnls"}
    assert res.summary["off_axis_z_deg"] == pytest.approx(so_ir.summary["off_axis_z_deg"], rel=1e-6)


def test_no_fallback_raises_on_unbalanced_set(model):
    """fallback=None turns an infeasible step into an InputError that names nnls."""
    with pytest.raises(InputError, match="nnls"):
        simulate(model, motion="depression", muscles="SO,IR", formulation="l2", fallback=None)


# --- orbital load ----------------------------------------------------------------------
def test_orbital_load_end_forces_match_static_solve(model):
    """With the orbital load, final forces = static l2 solve for T = k_p θ + k_c |θ|² θ + I α + k_v ω."""
    from eomopt.mechanics.orbit import (
        DEFAULT_CUBIC_NM_PER_RAD3,
        DEFAULT_STIFFNESS_NM_PER_RAD,
        DEFAULT_VISCOSITY_NMS_PER_RAD,
    )

    res = simulate(model, motion="adduction", orbital_load=True, output_points=2)
    last = res.history.iloc[-1]
    theta = np.array([last[f"rotvec_{a}_rad"] for a in "xyz"])
    omega = np.array([last[f"omega_{a}_rad_s"] for a in "xyz"])
    torque = ((DEFAULT_STIFFNESS_NM_PER_RAD + DEFAULT_CUBIC_NM_PER_RAD3 * theta @ theta) * theta
              + model.inertia * ALPHA * np.array([0.0, 0.0, 1.0]) + DEFAULT_VISCOSITY_NMS_PER_RAD * omega)
    static = ForceSolver("l2").solve(force_problem(model, torque=torque, orientation=Orientation.from_rotvec(theta)))
    forces = np.array([last[f"force_{m}_N"] for m in ("LR", "MR", "SR", "IR", "SO", "IO")])
    np.testing.assert_allclose(forces, static.forces, rtol=1e-6, atol=1e-9 * np.max(static.forces))


def test_orbital_load_does_not_change_balanced_trajectory(model):
    """The muscles overcome the load: the eye still turns ½αt² about the axis."""
    res = simulate(model, motion="adduction", orbital_load=True, output_points=2)
    assert abs(math.radians(res.summary["final_angle_deg"]) - HALF_ALPHA_T2) < 1e-9


# --- built once ------------------------------------------------------------------------
def test_force_problem_is_built_once(model, monkeypatch):
    """One simulation with a cvxpy solver builds its cvxpy problem once and re-solves it at every step."""
    from eomopt.solvers.backends import cvxpy_

    builds = []
    original = cvxpy_._Build.__init__

    def counting(self, *args, **kwargs):
        builds.append(1)
        original(self, *args, **kwargs)

    monkeypatch.setattr(cvxpy_._Build, "__init__", counting)
    res = simulate(model, motion="adduction", muscles="SR,MR,IR", n_steps=3, solver="clarabel")
    assert len(builds) == 1 and res.summary["solves"] == 13


# --- default solver -------------------------------------------------------------------
def test_default_step_solver_is_the_exact_engine(model):
    """Without --solver, convex formulations step with 'exact'; the others with their kind's default."""
    assert simulate(model, motion="adduction", n_steps=1).summary["solver"] == "exact"
    assert simulate(model, motion="adduction", n_steps=1, formulation="pinv").summary["solver"] == "numpy"
    assert simulate(model, motion="adduction", n_steps=1, solver="clarabel").summary["solver"] == "clarabel"


@pytest.mark.parametrize("kwargs", [dict(motion="depression", hill=True), dict(motion="adduction")],
                         ids=["depression-hill", "adduction"])
def test_exact_history_equals_the_clarabel_and_daqp_histories(model, kwargs):
    """One motion stepped with exact, Clarabel and DAQP: the same trajectory to 1e-9 and the same forces to
    DAQP's 1e-12 and Clarabel's ~1e-6 accuracy (both relative to the largest force)."""
    exact = simulate(model, **kwargs).history
    forces = [f"force_{m}_N" for m in ("LR", "MR", "SR", "IR", "SO", "IO")]
    rot = ["rotvec_x_rad", "rotvec_y_rad", "rotvec_z_rad"]
    for solver, force_tol in (("qpsolvers:daqp", 1e-12), ("clarabel", 1e-6)):
        other = simulate(model, solver=solver, **kwargs).history
        assert list(exact["status"]) == list(other["status"]) and len(exact) == len(other)
        scale = float(np.abs(other[forces].to_numpy()).max())
        assert np.abs(exact[forces].to_numpy() - other[forces].to_numpy()).max() <= force_tol * scale, solver
        angle = float(np.abs(other[rot].to_numpy()).max())
        assert np.abs(exact[rot].to_numpy() - other[rot].to_numpy()).max() <= 1e-9 * angle, solver


# --- bad input -------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(motion="adduction", duration_s=-0.1), "duration must be a positive"),
        (dict(motion="adduction", max_step=-1e-3), "time step must be a positive"),
        (dict(motion="adduction", n_steps=0), "number of steps must be a positive"),
        (dict(motion="adduction", torque_axis=(0, 0, 1)), "not both"),
        (dict(), "give a motion"),
        (dict(motion="adduction", angle_deg=5.0, accel=10.0), "not both"),
        (dict(motion="depression", muscles="SR,IO"), "cannot move the eye at all"),
        (dict(torque_axis=(0, 0, 0)), "not all zero"),
    ],
    ids=["negative-duration", "negative-step", "zero-steps", "motion-and-torque", "no-target",
         "angle-and-accel", "set-cannot-move", "zero-axis"],
)
def test_bad_input_raises_clear_error(model, kwargs, message):
    """Bad input raises InputError with a message saying what is wrong."""
    with pytest.raises(InputError, match=message):
        simulate(model, **kwargs)


# --- command line and figures -----------------------------------------------------------
def test_cli_bad_input_exits_2(capsys):
    """`eomopt simulate` with a negative duration exits 2 with a one-line error naming --duration."""
    assert main(["simulate", "--motion", "adduction", "--duration", "-1"]) == 2
    assert "--duration expects a number from 1e-06 to 10 (s), got -1.0" in capsys.readouterr().err


def test_cli_set_that_cannot_move_exits_2(capsys):
    """`eomopt simulate` with a set that cannot move the eye exits 2."""
    assert main(["simulate", "--motion", "depression", "--muscles", "SR,IO"]) == 2
    assert "cannot move the eye" in capsys.readouterr().err


def test_cli_writes_csv_figure_and_prints_summary(tmp_path, capsys):
    """`eomopt simulate --output DIR` writes the history CSV and the PNG and prints the summary."""
    code = main(["simulate", "--motion", "depression", "--muscles", "SO,IR", "--formulation", "pinv",
                 "--steps", "4", "--output", str(tmp_path)])
    assert code == 0
    out = capsys.readouterr().out
    assert "off-axis" in out and "clockwise about z" in out
    csv = next(tmp_path.glob("*.csv"))
    assert list(pd.read_csv(csv).columns) == HISTORY_COLUMNS
    png = next(tmp_path.glob("*.png"))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figure_is_written(so_ir, tmp_path):
    """simulation_figure writes a non-trivial PNG."""
    from eomopt.report.figures import simulation_figure

    path = simulation_figure(so_ir, tmp_path / "case.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


@pytest.mark.parametrize("frozen, rtol", [(True, 1e-6), (False, 0.05)], ids=["frozen", "moving"])
def test_off_axis_rotation_scales_with_the_amplitude(model, frozen, rtol):
    """SO+IR depression: doubling the amplitude doubles the off-axis rotation, exactly with frozen geometry."""
    kw = dict(motion="depression", muscles="SO,IR", formulation="nnls", output_points=2, freeze_geometry=frozen)
    small, large = (_off_axis_rad(simulate(model, angle_deg=a, **kw)) for a in (5.0, 10.0))
    np.testing.assert_allclose(large[1:] / small[1:], 2.0, rtol=rtol)


def test_history_carries_tensions_and_the_net_force(model, so_ir):
    """tension = λ F, net_force_N = |net force|, and the problem file with its SHA-256 on every row."""
    from eomopt.model.source import file_source

    h = so_ir.history
    for m, lam in zip(("LR", "MR", "SR", "IR", "SO", "IO"), model.strengths):
        np.testing.assert_allclose(h[f"tension_{m}_N"], lam * h[f"force_{m}_N"], rtol=1e-15, atol=1e-30)
    vec = h[["net_force_x_N", "net_force_y_N", "net_force_z_N"]].to_numpy()
    np.testing.assert_allclose(h["net_force_N"], np.linalg.norm(vec, axis=1), rtol=1e-14)
    assert not h["exceeds_f0"].any()
    assert (h["problem_sha256"] == file_source("kim2020").sha256).all()


def test_history_of_a_model_changed_in_memory_has_no_source(model):
    """A model changed after loading is not reported as its file."""
    heavier = model.replace(mass=model.mass * 1.01)
    res = simulate(heavier, motion="adduction", muscles="SR,MR,IR", output_points=2)
    assert set(res.history["problem_path"]) == {""}


# --- warm start (issue 18) ----------------------------------------------------------------
@pytest.mark.parametrize("formulation, motion, muscles", [
    ("nnls", "depression", "SO,IR"), ("nnls", "adduction", "SR,MR,IR"), ("l2", "adduction", None)])
def test_warm_stages_follow_the_trajectory_of_a_solve_at_every_stage(model, monkeypatch, formulation, motion, muscles):
    """Stages that re-use the previous step give the trajectory of a ForceSolver solve at every stage and the
    same history statuses; most stages are warm. Tolerance 1e-12 of the angle (measured: 5e-16; nnls stages
    without the formulation's tie-break were 4e-8 off)."""
    from eomopt.analysis import simulate as sim

    warm = simulate(model, motion=motion, muscles=muscles, formulation=formulation, output_points=11)
    monkeypatch.setattr(sim._Dynamics, "_warm", lambda self, G, target: None)
    cold = simulate(model, motion=motion, muscles=muscles, formulation=formulation, output_points=11)
    assert cold.summary["warm_solves"] == 0 and warm.summary["warm_solves"] > warm.summary["rhs_evaluations"] / 2
    assert list(warm.history["status"]) == list(cold.history["status"])
    assert np.abs(_final_rotvec(warm) - _final_rotvec(cold)).max() <= 1e-12 * HALF_ALPHA_T2


def _dynamics(model, formulation, motion="depression"):
    from eomopt.analysis import simulate as sim
    from eomopt.mechanics.motions import motion_axis
    from eomopt.mechanics.orientation import as_orientation
    from eomopt.mechanics.saccade import constant_profile

    return sim._Dynamics(model, axis=motion_axis(motion), profile=constant_profile(ALPHA, 0.1),
                         active=np.ones(6, dtype=bool), motion=motion, formulation=formulation, solver=None,
                         hill=False, tissue=None, start=as_orientation(None), freeze_geometry=False, fallback="nnls")


@pytest.mark.parametrize("formulation", ["nnls", "l2"])
def test_warm_start_refuses_a_support_that_is_not_optimal(model, formulation):
    """The KKT check accepts the solver's own support (same delivered torque) and refuses a smaller one."""
    dyn = _dynamics(model, formulation)
    problem = force_problem(model, motion="depression")
    sol = ForceSolver(formulation).solve(problem)
    dyn.support = sol.forces > 0
    forces = dyn._warm(problem.G, problem.torque)
    assert forces is not None
    assert np.linalg.norm(problem.G @ forces - problem.G @ sol.forces) <= 1e-7 * np.linalg.norm(problem.torque)
    smaller = dyn.support.copy()
    smaller[np.argmax(np.where(smaller, sol.forces, -np.inf))] = False  # drop the strongest muscle
    dyn.support = smaller
    assert dyn._warm(problem.G, problem.torque) is None


def test_warm_nnls_on_more_than_three_muscles_is_the_tie_broken_minimiser(model):
    """On a support of more than three muscles (the residual's minimiser is not unique there) the warm nnls stage
    gives the formulation's own, tie-broken forces: the engine's to 1e-7 of the largest force."""
    dyn = _dynamics(model, "nnls", motion="adduction")
    problem = force_problem(model, motion="adduction", orientation=(20.0, -10.0, 0.0))
    expected = ForceSolver("nnls", "exact").solve(problem).forces
    dyn.support = expected > 0
    assert dyn.support.sum() > 3
    got = dyn._warm(problem.G, problem.torque)
    assert got is not None and np.abs(got - expected).max() <= 1e-7 * np.abs(expected).max()


def test_closed_forms_have_no_warm_stages(model):
    """pinv-augmented: every stage is a ForceSolver (numpy) solve, none re-uses the previous step."""
    res = simulate(model, motion="depression", muscles="SO,IR", formulation="pinv-augmented", output_points=3)
    assert res.summary["warm_solves"] == 0 and res.summary["solves"] >= res.summary["rhs_evaluations"]


def test_no_warm_start_with_hill_bounds(model):
    """With Hill bounds every stage is a ForceSolver solve (the warm start knows no bounds)."""
    res = simulate(model, motion="adduction", muscles="SR,MR,IR", formulation="nnls", hill=True, output_points=3)
    assert res.summary["warm_solves"] == 0


# --- a trajectory taken from a model that differs only outside the set (issue 18) ----------
def _moved_pulley(model, name, dz):
    muscles = tuple(m.moved(pulley=m.pulley + np.array([0.0, 0.0, dz])) if m.name == name else m
                    for m in model.muscles)
    return model.replace(muscles=muscles)


def test_trajectory_of_a_model_changed_outside_the_set_gives_its_own_history(model):
    """SO+IR depression on a model whose LR pulley moved: the taken trajectory's history is the integrated one."""
    other = _moved_pulley(model, "LR", 3e-4)
    source = simulate(model, motion="depression", muscles="SO,IR", formulation="nnls", output_points=6)
    taken = simulate(other, motion="depression", muscles="SO,IR", formulation="nnls", output_points=6,
                     trajectory_of=source)
    fresh = simulate(other, motion="depression", muscles="SO,IR", formulation="nnls", output_points=6)
    assert taken.summary["trajectory"].startswith("taken from") and fresh.summary["trajectory"] == "integrated"
    pd.testing.assert_frame_equal(taken.history, fresh.history, check_exact=True)
    assert not np.array_equal(taken.history["length_LR_m"], source.history["length_LR_m"])


def test_trajectory_of_a_model_changed_inside_the_set_is_integrated_anew(model):
    """A moved IR pulley changes the forces of the rows: the motion is integrated on the model itself."""
    other = _moved_pulley(model, "IR", 3e-4)
    source = simulate(model, motion="depression", muscles="SO,IR", formulation="nnls", output_points=4)
    taken = simulate(other, motion="depression", muscles="SO,IR", formulation="nnls", output_points=4,
                     trajectory_of=source)
    fresh = simulate(other, motion="depression", muscles="SO,IR", formulation="nnls", output_points=4)
    assert taken.summary["trajectory"] == "integrated"
    pd.testing.assert_frame_equal(taken.history, fresh.history, check_exact=True)


def test_trajectory_of_other_settings_is_not_taken(model):
    """A source simulated to another angle is not taken (the settings differ)."""
    source = simulate(model, motion="depression", muscles="SO,IR", formulation="nnls", output_points=3,
                      angle_deg=5.0)
    res = simulate(model, motion="depression", muscles="SO,IR", formulation="nnls", output_points=3,
                   trajectory_of=source)
    assert res.summary["trajectory"] == "integrated" and res.summary["final_angle_deg"] > 9.9
