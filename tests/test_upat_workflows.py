"""The UPAT OpenSim models run through solve, search, simulate and a sweep like the bundled anatomies."""

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import minimize

from eomopt.analysis.search import search_subsets
from eomopt.analysis.simulate import simulate
from eomopt.analysis.sweep import load_spec, run_sweep
from eomopt.cli.main import main
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.orientation import Orientation
from eomopt.mechanics.paths import fick_axes, moment_arms
from eomopt.model import load_problem
from eomopt.solvers.engine import ForceSolver


@pytest.mark.parametrize("name", ["upat-v1", "upat-v4"])
def test_solve_every_motion_on_upat(tmp_path, name):
    """eomopt solve balances all six motions on the UPAT model with l2 and activation."""
    out = tmp_path / "f.csv"
    assert main(["solve", "--problem", name, "--motion", "all", "--formulation", "l2,activation",
                 "--orientation", "15,-10,0", "--hill", "--output", str(out)]) == 0
    frame = pd.read_csv(out)
    assert len(frame) == 12 and set(frame["status"]) == {"optimal"}
    assert (frame["residual_rel"] < 1e-8).all() and (frame["problem"] == name).all()


def test_activation_is_static_optimisation_with_ideal_force_generators():
    """With the file's F0 (capacity mode), activation = min Σ a² s.t. Σ a_i F0_i r_ij = τ_j, a ≥ 0 (OpenSim SO)."""
    model = load_problem("upat-v1")
    orientation = (12.0, 8.0, -3.0)
    problem = force_problem(model, motion="adduction", orientation=orientation)
    sol = ForceSolver("activation", "clarabel").solve(problem)
    # OpenSim's static optimisation works on generalised forces τ = Jᵀ T about the coordinates
    R = moment_arms(model, orientation)  # (3, 6): −∂l/∂q
    tau = fick_axes(Orientation.from_fick(*orientation).rotation)[0].T @ problem.torque
    cons = {"type": "eq", "fun": lambda a: R @ (a * model.f0) - tau}
    best = minimize(lambda a: a @ a, np.full(6, 0.01), constraints=[cons], bounds=[(0, 1)] * 6, method="SLSQP",
                    options={"ftol": 1e-16, "maxiter": 500})
    np.testing.assert_allclose(sol.forces, best.x * model.f0, rtol=0, atol=1e-8 * np.max(model.f0))


def test_search_on_upat_finds_minimal_sets():
    """The muscle-set search runs on the UPAT model and finds three-muscle minimal sets for adduction."""
    result = search_subsets(load_problem("upat-v1"), motion="adduction")
    assert all(s.status == "ok" for s in result.subsets)
    assert result.min_size() == 3 and all(len(s.label.split("+")) == 3 for s in result.minimal_sets())


def test_simulate_on_upat_uses_the_models_orbital_gains():
    """simulate with the orbital load takes k_p and k_v from the OpenSim file (v4: 0.002225, 0.002)."""
    result = simulate(load_problem("upat-v4"), motion="elevation", orbital_load=True, n_steps=20)
    s = result.summary
    assert (s["stiffness_Nm_per_rad"], s["viscosity_Nms_per_rad"]) == (0.002225, 0.002)
    assert abs(s["final_angle_deg"] - 10.0) < 1e-3 and s["off_axis_deg"] < 1e-6


def test_sweep_over_upat_with_perturbed_anatomies(tmp_path):
    """A sweep over both UPAT models with perturbed anatomies writes one ok row per case."""
    spec = tmp_path / "upat.toml"
    spec.write_text("""
[sweep]
name = "upat"
task = "solve"
description = "UPAT models, two motions, two perturbed anatomies."
[axes]
problems = ["upat-v1", "upat-v4"]
motions = ["adduction", "depression"]
formulations = ["activation"]
solvers = "default"
hill = [false]
muscles = ["all"]
[axes.orientation]
mode = "fick"
yaw_deg = [0, 10]
pitch_deg = [0]
roll_deg = [0]
[perturbation]
samples = 2
sigma_mm = 0.2
points = ["origin", "pulley"]
seed = 1
include_nominal = true
[solve]
rtol = 1e-6
[run]
chunk_size = 8
""")
    out = tmp_path / "upat.csv"
    run = run_sweep(load_spec(spec), out, workers=1, progress=False)
    frame = pd.read_csv(out)
    assert run.n_rows == len(frame) == 2 * 2 * 2 * 3
    assert set(frame["status"]) == {"optimal"} and set(frame["problem"]) == {"upat-v1", "upat-v4"}
