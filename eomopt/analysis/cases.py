"""Solve a batch of cases (motions × formulations) and return tidy rows.

Shared by ``eomopt solve`` and the ``solve`` task of sweeps: every row follows
:data:`eomopt.tables.SOLVE`.
"""

from __future__ import annotations

import numpy as np

from eomopt.formulations.base import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.loading import internal_loading, warn_if_exceeds_f0
from eomopt.mechanics.motions import parse_motions, parse_torque
from eomopt.mechanics.orientation import as_orientation, parse_orientation
from eomopt.mechanics.paths import muscle_geometry
from eomopt.model.muscles import parse_muscles, subset_label
from eomopt.model.problem_file import DEFAULT_PROBLEM, load_problem, resolve_problem
from eomopt.model.source import ProblemSource, file_source
from eomopt.solvers.engine import ForceSolver


def solution_extras(model, problem, solution, *, warn: bool = True) -> dict:
    """Tensions, internal loading (eomopt.mechanics.loading) and ``exceeds_f0`` of a solution's forces.

    With ``warn`` a tension above F0 is logged as a warning (the row's status is not changed).
    """
    loading = internal_loading(model, solution.forces, muscle_geometry(model, problem.orientation))
    if warn:
        warn_if_exceeds_f0(loading, f"{model.name} {problem.motion or 'torque'} {solution.formulation}")
    return loading.row()


def case_row(problem_name, problem, solution, *, hill, muscles, model, source=None) -> dict:
    """One tidy row: case keys, the solution's own fields, its tensions and loading, the problem's source."""
    yaw, pitch, roll = problem.orientation.fick()
    row = {
        "problem": problem_name,
        "motion": problem.motion or "torque",
        "yaw_deg": float(yaw), "pitch_deg": float(pitch), "roll_deg": float(roll),
        "hill": bool(hill),
        "muscles": "all" if muscles is None else subset_label(muscles),
    }
    row.update(solution.row())
    row.update(solution_extras(model, problem, solution))
    row.update((source or ProblemSource()).row())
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
    source = file_source(path)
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
            rows.append(case_row(model.name, fp, fs.solve(fp), hill=hill, muscles=subset, model=model,
                                 source=source))
    return rows
