"""eomopt against OpenSim itself (the ``opensim`` package of the test extra): lengths, moment arms, frames, .sto.

The same .osim file is loaded in OpenSim and in eomopt; lengths and moment arms of all six
muscles are compared on a grid of yaw and pitch −30…30° and roll −10…10°. Targets: 1e-9 m
with a WrapSphere (the published files, their WrapEllipsoids made spheres, and perturbed
versions), 1e-5 m with the published WrapEllipsoid (OpenSim's ellipsoid algorithm is only
about that close to a sphere's exact path).
"""

from __future__ import annotations

import numpy as np
import opensim
import pandas as pd
import pytest
from conftest import SLOW

from eomopt.analysis.simulate import simulate
from eomopt.cli.main import main
from eomopt.mechanics.paths import batch_geometry, path_lengths
from eomopt.model import MUSCLES, load_problem
from eomopt.model.osim import read_osim
from eomopt.model.osim_edit import edit_osim
from eomopt.report.opensim_agreement import (
    MODELS,
    eomopt_geometry,
    opensim_geometry,
    prepare,
    read_reference,
)
from eomopt.report.sto import simulation_sto, solve_sto

opensim.Logger.setLevelString("error")

_FINE = np.arange(-30.0, 30.1, 5.0)
#: 13 × 13 × 5 = 845 orientations (5° steps; roll −10…10° in 5° steps).
FINE = np.array([(y, p, r) for y in _FINE for p in _FINE for r in (-10.0, -5.0, 0.0, 5.0, 10.0)])
_COARSE = np.arange(-30.0, 30.1, 10.0)
#: 7 × 7 × 3 = 147 orientations, for OpenSim's slower ellipsoid.
COARSE = np.array([(y, p, r) for y in _COARSE for p in _COARSE for r in (-10.0, 0.0, 10.0)])


def _worst(path_for_opensim, path_for_eomopt, grid):
    """Largest |Δ length| and |Δ moment arm| (m) between OpenSim and eomopt, and the wrap states seen."""
    imported = read_osim(path_for_eomopt)
    l_os, a_os = opensim_geometry(path_for_opensim, imported, grid)
    l_eo, a_eo = eomopt_geometry(imported, grid)
    return np.abs(l_os - l_eo).max(), np.abs(a_os - a_eo).max()


@pytest.mark.parametrize("model", MODELS)
def test_sphere_lengths_and_moment_arms_equal_opensim(tmp_path, model):
    """With a WrapSphere, lengths and moment arms equal OpenSim's to 1e-9 m on the 845-orientation grid."""
    path = prepare(model, "sphere", tmp_path)
    dl, da = _worst(path, path, FINE)
    assert dl <= 1e-9 and da <= 1e-9, (dl, da)


@pytest.mark.parametrize("model", MODELS)
def test_published_ellipsoid_agrees_with_opensim_to_1e_5(tmp_path, model):
    """With the published WrapEllipsoid (equal axes), eomopt's sphere path is within 1e-5 m of OpenSim."""
    path = prepare(model, "ellipsoid", tmp_path)
    dl, da = _worst(path, path, COARSE)
    assert dl <= 1e-5 and da <= 1e-5, (dl, da)


def _perturbation(kind: str, seed: int = 7) -> dict:
    """edit_osim arguments of a perturbed geometry (OpenSim frame, m)."""
    rng = np.random.default_rng(seed)
    muscles = ("r_Lateral_Rectus", "r_Medial_Rectus", "r_Superior_Rectus", "r_Inferior_Rectus",
               "r_Superior_Oblique", "r_Inferior_Oblique")
    pulleys = ("RRL-Pulley-P2", "RML-Pulley-P2", "RSL-Pulley-P2", "RIL-Pulley-P2", "RSO-Pulley-P2", "RIO-Pulley-P2")
    inserts = ("RLR-Insertion-P3", "RMR-Insertion-P3", "RSR-Insertion-P3", "RIR-Insertion-P3", "RSO-Insertion-P3",
               "RIO-Insertion-P3")
    names = dict(zip(muscles, pulleys))
    inserts = dict(zip(muscles, inserts))
    if kind == "radius":
        return {"radius": 0.0113}
    if kind == "pulleys":
        return {"move": {f"{m}/{p}": rng.normal(scale=1e-3, size=3) for m, p in names.items()}}
    if kind == "insertions":  # keep every insertion outside the 11 mm sphere (|insertion| >= 12.01 mm)
        return {"radius": 0.011, "move": {f"{m}/{p}": rng.normal(scale=4e-4, size=3) for m, p in inserts.items()}}
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["radius", "pulleys", "insertions"])
@pytest.mark.parametrize("model", MODELS)
def test_perturbed_sphere_geometry_equals_opensim(tmp_path, model, kind):
    """Another radius, moved pulleys or moved insertions: still 1e-9 m from OpenSim (the test fits no one geometry),
    on the 147-orientation grid (the 845 of the unperturbed test with EOMOPT_SLOW=1)."""
    grid = FINE if SLOW else COARSE
    path = prepare(model, "sphere", tmp_path, **_perturbation(kind))
    imported = read_osim(path)
    wraps = batch_geometry(imported.model, grid).wrapping
    assert wraps.any() and not wraps.all()  # the grid crosses wrap / no-wrap transitions
    dl, da = _worst(path, path, grid)
    assert dl <= 1e-9 and da <= 1e-9, (dl, da)


def test_opensim_eye_rotation_is_the_fick_rotation_in_the_mapped_frame(tmp_path):
    """OpenSim's r_eye orientation in ground at coordinates q equals M^T R_Fick(q) M (frame mapping proof)."""
    from scipy.spatial.transform import Rotation

    imported = read_osim(load_problem("upat-v1").source)
    M = imported.frame
    model = opensim.Model(str(prepare("upat-v1", "sphere", tmp_path)))
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(name) for name, _ in imported.coordinates]
    body = model.getBodySet().get("r_eye")
    for fick in COARSE[::7]:
        for c, v in zip(coords, np.radians(fick)):
            c.setValue(state, float(v), False)
        model.realizePosition(state)
        R = body.getTransformInGround(state).R()
        R_os = np.array([[R.get(i, j) for j in range(3)] for i in range(3)])
        R_eo = Rotation.from_euler("ZXY", fick, degrees=True).as_matrix()
        np.testing.assert_allclose(R_os, M.T @ R_eo @ M, rtol=0, atol=1e-14)


def test_left_eye_mirror_equals_opensim(tmp_path):
    """A left eye, mirrored into eomopt's frame with yaw and roll signs flipped, equals OpenSim's left eye."""
    from test_osim import left_eye_file

    left = edit_osim(left_eye_file(tmp_path), tmp_path / "left-sphere.osim", sphere=True)
    imported = read_osim(left)
    assert imported.model.mirrored
    dl, da = _worst(left, left, COARSE)
    assert dl <= 1e-9 and da <= 1e-9, (dl, da)


def test_stored_reference_is_opensims_current_answer(tmp_path):
    """The committed reference table equals what OpenSim computes now (sphere rows 1e-9 m, ellipsoid 1e-7 m)."""
    ref, version = read_reference()
    assert version.startswith("4.")
    for model in MODELS:
        imported = read_osim(load_problem(model).source)
        for wrap, tol in (("sphere", 1e-9), ("ellipsoid", 1e-7)):
            sub = ref[(ref["model"] == model) & (ref["wrap"] == wrap)]
            fick = sub[["yaw_deg", "pitch_deg", "roll_deg"]].to_numpy()[::6]
            lengths, arms = opensim_geometry(prepare(model, wrap, tmp_path), imported, fick)
            np.testing.assert_allclose(sub["length_m"].to_numpy(), lengths.ravel(), rtol=0, atol=tol)
            np.testing.assert_allclose(sub["moment_arm_pitch_m"].to_numpy(), arms[:, 1, :].ravel(), rtol=0, atol=tol)


# --- .sto files read back by OpenSim --------------------------------------------------------------
def _table(path):
    table = opensim.TimeSeriesTable(str(path))
    labels = list(table.getColumnLabels())
    times = np.array(table.getIndependentColumn())
    data = np.array([[table.getDependentColumn(c)[i] for c in labels] for i in range(table.getNumRows())])
    return pd.DataFrame(data, columns=labels, index=times), table


def test_simulation_sto_reads_back_in_opensim(tmp_path):
    """eomopt simulate --sto writes a file OpenSim reads; tensions, activations F/F0 and lengths are the history's."""
    sto = tmp_path / "sim.sto"
    assert main(["simulate", "--problem", "kim2020", "--motion", "adduction", "--muscles", "SR,MR,IR",
                 "--sto", str(sto)]) == 0
    frame, table = _table(sto)
    model = load_problem("kim2020")
    result = simulate(model, motion="adduction", muscles="SR,MR,IR")
    h = result.history
    np.testing.assert_allclose(frame.index, h["t_s"], rtol=0, atol=1e-15)
    for i, m in enumerate(MUSCLES):
        tension = h[f"force_{m}_N"].to_numpy() * model.strengths[i]  # moment mode: tension = λ F
        np.testing.assert_allclose(frame[f"force_{m}_N"], tension, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(frame[f"activation_{m}"], tension / model.f0[i], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(frame[f"length_{m}_m"], h[f"length_{m}_m"], rtol=0, atol=1e-15)
    assert table.getTableMetaDataAsString("problem") == "kim2020"
    assert table.getTableMetaDataAsString("inDegrees") == "yes"


def test_solve_sto_reads_back_in_opensim(tmp_path):
    """eomopt solve --sto on an imported model writes one row per case; OpenSim reads the forces and lengths."""
    sto, csv = tmp_path / "cases.sto", tmp_path / "cases.csv"
    assert main(["solve", "--problem", "upat-v1", "--motion", "all", "--formulation", "activation",
                 "--orientation", "10,-5,0", "--output", str(csv), "--sto", str(sto)]) == 0
    frame, table = _table(sto)
    rows = pd.read_csv(csv)
    model = load_problem("upat-v1")
    lengths = path_lengths(model, (10, -5, 0))
    np.testing.assert_array_equal(frame.index, np.arange(len(rows)))
    for i, m in enumerate(MUSCLES):
        np.testing.assert_allclose(frame[f"force_{m}_N"], rows[f"force_{m}_N"], rtol=1e-15, atol=0)
        np.testing.assert_allclose(frame[f"activation_{m}"], rows[f"force_{m}_N"] / model.f0[i], rtol=1e-15)
        np.testing.assert_allclose(frame[f"length_{m}_m"], lengths[i], rtol=0, atol=1e-15)
    assert "motion elevation" in table.getTableMetaDataAsString("case0")


def test_write_sto_and_solve_sto_module_functions(tmp_path):
    """solve_sto and simulation_sto return paths OpenSim opens."""
    model = load_problem("upat-v4")
    result = simulate(model, motion="elevation", n_steps=5)
    _, table = _table(simulation_sto(result, model, tmp_path / "a.sto"))
    assert table.getNumRows() == 6
    frame = pd.DataFrame([{"motion": "x", "muscles": "all", "formulation": "l2", "solver": "s", "status": "optimal",
                           "hill": False, "yaw_deg": 0.0, "pitch_deg": 0.0, "roll_deg": 0.0,
                           **{f"force_{m}_N": 0.001 for m in MUSCLES}}])
    _, table = _table(solve_sto(frame, model, tmp_path / "b.sto"))
    assert table.getNumRows() == 1 and table.getNumColumns() == 21


# --- OpenSim's StaticOptimization against eomopt's activation formulation --------------------------
def _static_optimization(tmp_path, alpha):
    """OpenSim's StaticOptimization (ideal force generators, Σ a²) on a yaw motion q = ½ α t², 0.1 s."""
    src = prepare("upat-v1", "sphere", tmp_path)
    t = np.linspace(0.0, 0.1, 101)
    q = 0.5 * alpha * t**2
    mot = tmp_path / "adduction.mot"
    mot.write_text("adduction\nversion=1\nnRows=101\nnColumns=4\ninDegrees=no\nendheader\n"
                   "time\tr_eye_add_abd\tr_eye_sup_inf\tr_eye_inc_exc\n"
                   + "".join(f"{a:.17g}\t{b:.17g}\t0\t0\n" for a, b in zip(t, q)))
    model = opensim.Model(str(src))
    state = model.initSystem()
    tool = opensim.AnalyzeTool(model)
    tool.setName("so")
    tool.setStatesFromMotion(state, opensim.Storage(str(mot)), False)
    tool.setLowpassCutoffFrequency(-1)
    tool.setInitialTime(0.0)
    tool.setFinalTime(0.1)
    tool.setResultsDir(str(tmp_path / "so"))
    so = opensim.StaticOptimization()
    so.setUseMusclePhysiology(False)
    so.setActivationExponent(2)
    so.setConvergenceCriterion(1e-12)
    so.setMaxIterations(1000)
    tool.getAnalysisSet().cloneAndAppend(so)
    tool.addAnalysisSetToModel()
    tool.run()
    forces = pd.read_csv(tmp_path / "so" / "so_StaticOptimization_force.sto", sep=r"\s+", skiprows=14)
    return forces, model.getMuscles().get(0).getMinControl()


def test_activation_equals_opensim_static_optimisation(tmp_path):
    """eomopt's activation formulation with OpenSim's activation bounds equals StaticOptimization's forces (1e-7 N).

    The muscles must deliver I q̈ + k_p q about yaw (the file's orbital springs act in OpenSim too).
    OpenSim bounds the Millard muscles' activation below by their minimum control (0.01), so
    its forces co-contract; eomopt is given the same bounds [a_min F0, F0].
    """
    from dataclasses import replace

    from eomopt.formulations.problem import force_problem
    from eomopt.solvers.engine import ForceSolver

    alpha = 2 * np.radians(10.0) / 0.1**2
    forces, a_min = _static_optimization(tmp_path, alpha)
    model = load_problem("upat-v1")
    solver = ForceSolver("activation", "clarabel")
    for _, row in forces.iloc[::10].iterrows():
        q = 0.5 * alpha * row["time"] ** 2
        torque = np.array([0.0, 0.0, model.inertia * alpha + model.orbital_stiffness * q])
        problem = replace(force_problem(model, torque=torque, orientation=(np.degrees(q), 0.0, 0.0)),
                          lower=a_min * model.f0, upper=model.f0)
        ours = solver.solve(problem).forces
        theirs = row[[read_osim(model.source).muscle_names[m] for m in MUSCLES]].to_numpy(dtype=float)
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-7)


def test_via_points_equal_opensim(tmp_path):
    """An extra ground PathPoint between origin and pulley (LR and SO) is a via point: still 1e-9 m from OpenSim."""
    import xml.etree.ElementTree as ET

    src = prepare("upat-v4", "sphere", tmp_path)
    tree = ET.parse(src)
    for muscle in ("r_Lateral_Rectus", "r_Superior_Oblique"):
        el = next(e for e in tree.getroot().iter("Millard2012EquilibriumMuscle") if e.get("name") == muscle)
        objects = next(el.iter("PathPointSet")).find("objects")
        origin, pulley = list(objects)[:2]
        a, b = (np.array([float(v) for v in p.find("location").text.split()]) for p in (origin, pulley))
        via = ET.fromstring(ET.tostring(origin))
        via.set("name", f"{muscle}-via")
        via.find("location").text = " ".join(repr(float(v)) for v in 0.5 * (a + b) + [0.0, 0.002, 0.0])
        objects.insert(1, via)
    path = tmp_path / "via.osim"
    tree.write(path)
    imported = read_osim(path)
    assert len(imported.model.muscles[0].via_points) == 1 and len(imported.model.muscles[4].via_points) == 1
    dl, da = _worst(path, path, COARSE)
    assert dl <= 1e-9 and da <= 1e-9, (dl, da)
