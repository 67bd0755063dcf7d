r"""eomopt's ``physiological`` formulation against OpenSim's ``StaticOptimization`` on UPAT v4.

OpenSim's static optimisation with ``use_muscle_physiology`` and activation exponent 2
minimises Σ a_i² subject to the muscles' generalized forces balancing the model's own
forces (here: UPAT v4's orbital ``ExpressionBasedCoordinateForce``,
−0.002225 q − 34.5297e-4 q³ − 0.002 q̇ per eye coordinate) at each frame of a motion. A
motion holding the eye still at a gaze is the ``hold`` load of
:mod:`eomopt.mechanics.orbit`, so the two solve the same problem but for the muscle
curves: OpenSim uses the file's ``Millard2012EquilibriumMuscle`` (rigid tendon,
``ignore_tendon_compliance = true``), eomopt the Thelen 2003 curves
(:mod:`eomopt.mechanics.hill`), and OpenSim keeps every activation at or above 0.01
(the Millard muscle's smallest activation), which eomopt is given as ``a_min = 0.01``.

OpenSim (``pip install opensim``, in the test extra) is optional at run time.
:func:`write_reference` (``tools/opensim_static_optimization.py``) runs OpenSim and stores
its tensions and activations in ``problems/opensim/reference/upat-static-optimization.csv``
(its OpenSim version in the first line); :func:`agreement` compares eomopt with that
file. Angles are the model's coordinates (= Fick yaw and pitch, deg), tensions in N.
"""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path

import pandas as pd

from eomopt.model.muscles import MUSCLES
from eomopt.model.problem_file import PROBLEMS_DIR

log = logging.getLogger(__name__)

#: The stored reference.
REFERENCE = PROBLEMS_DIR / "opensim" / "reference" / "upat-static-optimization.csv"
#: The model compared (the only UPAT version with a cubic and viscous orbital term).
MODEL = "upat-v4"
#: Gazes held (Fick yaw, pitch in deg = the model's r_eye_add_abd, r_eye_sup_inf).
GAZES_DEG = ((-30.0, 0.0), (-20.0, 0.0), (-10.0, 0.0), (0.0, 0.0), (10.0, 0.0), (20.0, 0.0), (30.0, 0.0),
             (0.0, -20.0), (0.0, 20.0))
#: OpenSim's smallest activation of a Millard2012EquilibriumMuscle, given to eomopt as a_min.
A_MIN = 0.01
#: OpenSim's muscle names in eomopt's order.
OSIM_MUSCLES = ("r_Lateral_Rectus", "r_Medial_Rectus", "r_Superior_Rectus", "r_Inferior_Rectus",
                "r_Superior_Oblique", "r_Inferior_Oblique")


def _read_sto(path: Path) -> pd.DataFrame:
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == "endheader") + 1
    names = lines[start].split("\t")
    rows = [[float(v) for v in line.split()] for line in lines[start + 1:] if line.strip()]
    return pd.DataFrame(rows, columns=[n.strip() for n in names])


def opensim_static_optimization(gazes=GAZES_DEG, workdir=None) -> list[dict]:
    """Run OpenSim's StaticOptimization (use_muscle_physiology, exponent 2) holding each gaze for 0.05 s.

    Returns one dict per (gaze, muscle): yaw_deg, pitch_deg, muscle, activation, tension_N. Needs ``opensim``.
    """
    import opensim as osim

    from eomopt.model.osim_edit import edit_osim
    from eomopt.model.problem_file import resolve_problem

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(workdir or tmp)
        model_file = edit_osim(resolve_problem(MODEL), work / "model.osim")
        model = osim.Model(str(model_file))
        model.initSystem()
        coords = [model.getCoordinateSet().get(i).getName() for i in range(model.getCoordinateSet().getSize())]
        for yaw, pitch in gazes:
            value = {"r_eye_add_abd": yaw, "l_eye_add_abd": yaw, "r_eye_sup_inf": pitch, "l_eye_sup_inf": pitch}
            mot = work / "hold.mot"
            n = 6
            text = [f"hold\nversion=1\nnRows={n}\nnColumns={len(coords) + 1}\ninDegrees=yes\nendheader",
                    "time\t" + "\t".join(coords)]
            text += [f"{0.01 * k:.2f}\t" + "\t".join(str(value.get(c, 0.0)) for c in coords) for k in range(n)]
            mot.write_text("\n".join(text) + "\n")
            tool = osim.AnalyzeTool()
            tool.setModel(model)
            tool.setModelFilename(str(model_file))
            tool.setCoordinatesFileName(str(mot))
            tool.setLowpassCutoffFrequency(-1)
            tool.setInitialTime(0.0)
            tool.setFinalTime(0.05)
            out = work / "out"
            tool.setResultsDir(str(out))
            tool.setName("hold")
            so = osim.StaticOptimization()
            so.setUseModelForceSet(True)
            so.setActivationExponent(2)
            so.setUseMusclePhysiology(True)
            so.setStartTime(0.0)
            so.setEndTime(0.05)
            tool.getAnalysisSet().cloneAndAppend(so)
            setup = work / "setup.xml"
            tool.printToXML(str(setup))
            osim.AnalyzeTool(str(setup)).run()
            forces = _read_sto(out / "hold_StaticOptimization_force.sto").iloc[-1]
            acts = _read_sto(out / "hold_StaticOptimization_activation.sto").iloc[-1]
            for code, name in zip(MUSCLES, OSIM_MUSCLES):
                rows.append({"yaw_deg": float(yaw), "pitch_deg": float(pitch), "muscle": code,
                             "activation": float(acts[name]), "tension_N": float(forces[name])})
    return rows


def write_reference(path=REFERENCE) -> Path:
    """Run OpenSim (:func:`opensim_static_optimization`) and store its numbers, the version in the first line."""
    import platform

    import opensim as osim

    frame = pd.DataFrame(opensim_static_optimization())
    path = Path(path)
    header = (f"# OpenSim {osim.__version__} (pip package opensim), Python {platform.python_version()}: "
              f"StaticOptimization (use_muscle_physiology = true, activation_exponent = 2, use_model_force_set = "
              f"true) of {MODEL} (UPAT_Eye_Model_Passive_Pulleys_v4.osim, edited by eomopt.model.osim_edit for "
              "OpenSim 4.6) holding each gaze for 0.05 s; the last frame. Written by "
              "tools/opensim_static_optimization.py. Angles: the model's coordinates r_eye_add_abd, r_eye_sup_inf "
              "(deg, = Fick yaw, pitch); tensions in N.\n")
    path.write_text(header + frame.to_csv(index=False, float_format="%.17g"))
    return path


def read_reference(path=REFERENCE) -> tuple[pd.DataFrame, str]:
    """The stored OpenSim numbers and their header line (provenance)."""
    path = Path(path)
    first = path.read_text().splitlines()[0].lstrip("# ")
    return pd.read_csv(path, comment="#"), first


def eomopt_rows(gazes=GAZES_DEG) -> list[dict]:
    """eomopt's ``physiological`` (min Σ a², a_min = 0.01, exact engine) holding the same gazes on the same model."""
    from eomopt.formulations import get_formulation
    from eomopt.formulations.problem import force_problem
    from eomopt.mechanics.loading import tensions
    from eomopt.model.problem_file import load_problem
    from eomopt.solvers.engine import ForceSolver

    model = load_problem(MODEL)
    form = get_formulation("physiological", a_min=A_MIN)
    solver = ForceSolver(form, "exact")
    rows = []
    for yaw, pitch in gazes:
        fp = force_problem(model, load="hold", orientation=(yaw, pitch, 0.0), hill=True)
        sol = solver.solve(fp)
        t = tensions(model, sol.forces)
        a = form.activations(fp, sol.forces)
        for i, code in enumerate(MUSCLES):
            rows.append({"yaw_deg": float(yaw), "pitch_deg": float(pitch), "muscle": code, "activation": float(a[i]),
                         "tension_N": float(t[i]), "status": sol.status, "certified": bool(sol.certified)})
    return rows


def agreement(reference: pd.DataFrame | None = None) -> pd.DataFrame:
    """eomopt against OpenSim per gaze and muscle: both tensions (N), their difference and relative difference,
    both activations."""
    ref = read_reference()[0] if reference is None else reference
    ours = pd.DataFrame(eomopt_rows(sorted({(r.yaw_deg, r.pitch_deg) for r in ref.itertuples()})))
    merged = ours.merge(ref, on=["yaw_deg", "pitch_deg", "muscle"], suffixes=("_eomopt", "_opensim"))
    merged["tension_diff_N"] = merged["tension_N_eomopt"] - merged["tension_N_opensim"]
    merged["tension_rel_diff"] = merged["tension_diff_N"] / merged["tension_N_opensim"]
    return merged
