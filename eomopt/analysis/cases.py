"""Solve a batch of cases (motions × formulations) and return tidy rows.

Shared by ``eomopt solve`` and the ``solve`` task of sweeps: every row follows
:data:`eomopt.tables.SOLVE`.
"""

from __future__ import annotations

import numpy as np

from eomopt.formulations.base import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import parse_motions, parse_torque
from eomopt.mechanics.orientation import as_orientation, parse_orientation
from eomopt.model.muscles import parse_muscles, subset_label
from eomopt.model.problem_file import DEFAULT_PROBLEM, load_problem, resolve_problem
from eomopt.solvers.engine import ForceSolver


def case_row(problem_name, problem, solution, *, hill, muscles) -> dict:
    """One tidy row: case keys, then the solution's own fields."""
    yaw, pitch, roll = problem.orientation.fick()
    row = {
        "problem": problem_name,
        "motion": problem.motion or "torque",
        "yaw_deg": float(yaw), "pitch_deg": float(pitch), "roll_deg": float(roll),
        "hill": bool(hill),
        "muscles": "all" if muscles is None else subset_label(muscles),
    }
    row.update(solution.row())
    return row


def solve_cases(*, problem=None, motion=None, torque=None, magnitude=None, orientation=None, muscles=None,
                hill=False, formulations="l2", solver=None, weights=None, rho=None, max_muscles=3,
                null_vector=None) -> list[dict]:
    """Solve every (motion, formulation) case; one row per case.

    Args:
        problem: problem file or bundled name (default kim2020).
        motion: motion name, comma list or 'all' (default 'all' when no torque is given).
        torque: torque vector (N·m) or ``"TX,TY,TZ"``.
        magnitude: torque magnitude (N·m).
        orientation: Fick angles (deg) as a sequence or ``"YAW,PITCH,ROLL"``.
        muscles: muscle subset (``"MR,SR,IR"`` or names), default all.
        hill: apply Hill bounds.
        formulations: one name, a comma list or a list of names.
        solver: solver name, default per formulation.
        weights, rho, max_muscles, null_vector: formulation settings, see
            :func:`eomopt.formulations.problem.force_problem`.
    """
    path = resolve_problem(problem or DEFAULT_PROBLEM)
    model = load_problem(path)
    orient = parse_orientation(orientation) if isinstance(orientation, str) or orientation is None \
        else as_orientation(orientation)
    subset = parse_muscles(muscles)
    if isinstance(formulations, str):
        formulations = [f.strip() for f in formulations.split(",") if f.strip()]
    solvers = [ForceSolver(get_formulation(f), solver) for f in formulations]
    if torque is not None:
        vec = parse_torque(torque) if isinstance(torque, str) else np.asarray(torque, dtype=float)
        targets = [dict(torque=vec)]
    else:
        targets = [dict(motion=m) for m in parse_motions(motion or "all")]
    settings = dict(weights=weights, max_muscles=max_muscles, null_vector=null_vector)
    if rho is not None:
        settings["rho"] = rho
    rows = []
    for target in targets:
        fp = force_problem(model, magnitude=magnitude, orientation=orient, hill=hill, muscles=subset,
                           **settings, **target)
        for fs in solvers:
            rows.append(case_row(model.name, fp, fs.solve(fp), hill=hill, muscles=subset))
    return rows
