r"""The paper's simulated cases (Section IV, Figs. 7–12), each simulated once per anatomy.

The cases are listed in :data:`eomopt.model.paper_data.PAPER_CASES`: adduction by SR+MR+IR,
depression by SO+IR and by SO+IR+MR. Each is simulated from rest at primary position
with the paper's trajectory, a constant angular acceleration for 0.1 s, to the angle
eomopt *assumes* (10°; the paper gives none), with the geometry following the eye
(:func:`eomopt.analysis.simulate.simulate`). Two force rules:

* ``nnls``: F ≥ 0 minimising |G F − T|. A set that cannot balance T leaves the residual
  r = G F − T, which turns the eye off the motion axis;
* ``pinv-augmented``: the paper's Eq. 9 with [A] switching off the muscles outside the
  set, read as the reduced system (:func:`eomopt.formulations.closed_form.augmented_solution`);
  its forces may be negative and are used as they are.

:func:`static_offaxis` is the prediction from one static solve at primary position,
θ_off = r_⊥ t² / (2 I) (r_⊥ the part of r perpendicular to T), which the simulation must
approach when the geometry is frozen.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.analysis.balance import offaxis_rotation
from eomopt.analysis.simulate import SimulationResult, simulate
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import DEFAULT_ANGLE_DEG, constant_acceleration
from eomopt.model.eye import EyeModel
from eomopt.model.paper_data import PAPER_CASES, TRAJECTORY_DURATION_S, PaperCase, paper_case
from eomopt.solvers.engine import ForceSolver

#: The formulations each case is simulated with.
FORMULATIONS = ("nnls", "pinv-augmented")
#: History rows per simulated case (every 2 ms): enough for every figure and check.
OUTPUT_POINTS = 51
#: Off-axis rotation counted as none (deg): far above what the integrator (~1e-7°) and
#: nnls's tie-break (~1e-7° here) leave, far below the paper's smallest figure (0.01°).
ZERO_DEG = 1e-4


def as_case(case: PaperCase | str) -> PaperCase:
    """A PaperCase from itself or its key."""
    return case if isinstance(case, PaperCase) else paper_case(case)


def simulate_case(model: EyeModel, case: PaperCase | str, formulation: str = "nnls", *,
                  angle_deg: float = DEFAULT_ANGLE_DEG, duration_s: float = TRAJECTORY_DURATION_S,
                  output_points: int = OUTPUT_POINTS, **kwargs) -> SimulationResult:
    """Simulate one of the paper's cases (see the module docstring); ``kwargs`` go to ``simulate``."""
    case = as_case(case)
    return simulate(model, motion=case.motion, muscles=case.muscles, formulation=formulation,
                    angle_deg=angle_deg, duration_s=duration_s, fallback=None, output_points=output_points,
                    **kwargs)


def static_offaxis(model: EyeModel, case: PaperCase | str, *, angle_deg: float = DEFAULT_ANGLE_DEG,
                   duration_s: float = TRAJECTORY_DURATION_S) -> np.ndarray:
    """Off-axis rotation (deg, about x, y, z) predicted from an nnls solve at primary position."""
    case = as_case(case)
    magnitude = model.inertia * constant_acceleration(angle_deg, duration_s)
    problem = force_problem(model, motion=case.motion, muscles=case.muscles, magnitude=magnitude)
    sol = ForceSolver("nnls").solve(problem)
    return offaxis_rotation(sol.torque_achieved - sol.torque_target, problem.torque, model.inertia, duration_s)


def offaxis(result: SimulationResult) -> np.ndarray:
    """Signed off-axis rotation at the end of a simulation (deg, about x, y, z)."""
    s = result.summary
    return np.array([s["off_axis_x_deg"], s["off_axis_y_deg"], s["off_axis_z_deg"]])


def tensions_history(result: SimulationResult) -> np.ndarray:
    """Tensions (N) of the history, shape (rows, 6)."""
    from eomopt.tables import TENSION_COLUMNS

    return result.history[TENSION_COLUMNS].to_numpy()


def muscle_work(result: SimulationResult) -> np.ndarray:
    """Work W_i = −∫ t_i dl_i of each muscle over the history (J), shape (6,) (trapezoid rule).

    Positive for a muscle that shortens while it pulls (it drives the motion), negative
    for one that pulls while it is stretched (it brakes: antagonistic loading).
    """
    from eomopt.model.muscles import MUSCLES

    t = tensions_history(result)
    lengths = result.history[[f"length_{m}_m" for m in MUSCLES]].to_numpy()
    dl = np.diff(lengths, axis=0)
    return -np.sum(0.5 * (t[1:] + t[:-1]) * dl, axis=0)


def kinetic_energy(result: SimulationResult, inertia: float) -> float:
    """½ I |ω|² at the end of a simulation (J)."""
    last = result.history.iloc[-1]
    omega = np.array([last[f"omega_{a}_rad_s"] for a in "xyz"])
    return 0.5 * inertia * float(omega @ omega)


def trajectory_angle_deg(torque_Nm: float, inertia: float, duration_s: float = TRAJECTORY_DURATION_S) -> float:
    """Angle (deg) a constant torque turns the globe from rest in ``duration_s``: T t² / (2 I)."""
    return math.degrees(torque_Nm * duration_s**2 / (2.0 * inertia))


__all__ = ["FORMULATIONS", "OUTPUT_POINTS", "PAPER_CASES", "ZERO_DEG", "as_case", "kinetic_energy", "muscle_work",
           "offaxis", "simulate_case", "static_offaxis", "tensions_history", "trajectory_angle_deg"]
