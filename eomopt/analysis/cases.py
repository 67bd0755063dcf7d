"""Solve a batch of cases (motions × formulations) and return tidy rows.

Shared by ``eomopt solve`` and the ``solve`` task of sweeps: every row follows
:data:`eomopt.tables.SOLVE`. Bad input (an unknown name, a formulation that cannot apply
to a case, such as ``pinv-augmented`` on a bare torque) is refused before any solve; once
solving, each (case, formulation) is its own row, and a failure of one is that row's
status, never an abort of the others.
"""

from __future__ import annotations

import logging

import numpy as np

from eomopt.errors import EomoptError, InputError
from eomopt.formulations import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.loading import internal_loading, warn_if_exceeds_f0
from eomopt.mechanics.motions import parse_motions, parse_torque
from eomopt.mechanics.orbit import parse_load
from eomopt.mechanics.orientation import as_orientation, parse_orientation
from eomopt.mechanics.paths import muscle_geometry
from eomopt.model.muscles import MUSCLES, parse_muscles, subset_label
from eomopt.model.problem_file import DEFAULT_PROBLEM, load_problem, resolve_problem
from eomopt.model.source import ProblemSource, file_source
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.result import failed_solution

log = logging.getLogger(__name__)


def solution_extras(model, problem, solution, *, warn: bool = True) -> dict:
    """Tensions, internal loading (eomopt.mechanics.loading) and ``exceeds_f0`` of a solution's forces.

    With ``warn`` a tension above F0 is logged as a warning (the row's status is not changed).
    """
    loading = internal_loading(model, solution.forces, muscle_geometry(model, problem.orientation))
    if warn:
        warn_if_exceeds_f0(loading, f"{model.name} {problem.motion or 'torque'} {solution.formulation}")
    return loading.row()


def load_row(problem, solution=None) -> dict:
    """The load columns of a row (``load``, ``load_{x,y,z}_Nm``) and, with a solution, its activations
    a = (F − lower) / (upper − lower) under the Hill bounds (NaN without them, or for a muscle that is off
    or slack)."""
    row = {"load": problem.load, **{f"load_{a}_Nm": float(v) for a, v in zip("xyz", problem.load_torque)}}
    if solution is not None:
        capacity = problem.effective_upper - problem.effective_lower
        free = problem.active & np.isfinite(capacity) & (capacity > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            a = np.where(free, (solution.forces - problem.effective_lower) / np.where(free, capacity, 1.0), np.nan)
        row.update({f"activation_{m}": float(v) for m, v in zip(MUSCLES, a)})
    return row


def case_row(problem_name, problem, solution, *, hill, muscles, model, source=None) -> dict:
    """One tidy row: case keys (the Fick angles as given), the solution's own fields, its tensions and
    loading, the problem's source."""
    yaw, pitch, roll = problem.fick_deg
    row = {
        "problem": problem_name,
        "motion": problem.motion or ("hold" if problem.load == "hold" else "torque"),
        "yaw_deg": float(yaw), "pitch_deg": float(pitch), "roll_deg": float(roll),
        "hill": bool(hill),
        "muscles": "all" if muscles is None else subset_label(muscles),
    }
    row.update(solution.row())
    row.update(solution_extras(model, problem, solution))
    row.update(load_row(problem, solution))
    row.update((source or ProblemSource()).row())
    return row


def formulation_params(name, *, weights=None, rho=None, max_muscles=None, null_vector=None) -> dict:
    """The given settings that formulation ``name`` declares as parameters (k is ``max_muscles``)."""
    given = {"weights": weights, "rho": rho, "k": max_muscles, "null_vector": null_vector}
    declared = get_formulation(name).parameters
    return {k: v for k, v in given.items() if v is not None and k in declared}


def solve_cases(*, problem=None, motion=None, torque=None, magnitude=None, orientation=None, muscles=None,
                hill=False, formulations="l2", solver=None, weights=None, rho=None, max_muscles=3,
                null_vector=None, load="inertial") -> list[dict]:
    """Solve every (motion, formulation) case; one row per case.

    Args:
        problem: problem file or bundled name (default kim2020).
        motion: motion name, comma list or 'all' (default 'all' when no torque is given).
        torque: torque vector (N·m) or ``"TX,TY,TZ"``.
        magnitude: torque magnitude (N·m).
        orientation: Fick angles (deg) as a sequence or ``"YAW,PITCH,ROLL"``.
        muscles: muscle subset (``"MR,SR,IR"`` or names), default all.
        hill: apply Hill bounds.
        formulations: one name, a comma list or a list of names (or Formulation objects).
        solver: solver name, default per formulation.
        weights: l1 weights (6,); rho: elastic-net ρ (N); max_muscles: k of
            ``cardinality``; null_vector: e (N) of the pseudo-inverses. Each goes to the
            formulations that declare it.
        load: ``inertial`` (default), ``orbital`` or ``hold`` (static fixation at the orientation;
            no motion or torque), see :mod:`eomopt.mechanics.orbit`.

    Raises:
        EomoptError: bad input, before any case is solved.
    """
    path = resolve_problem(problem or DEFAULT_PROBLEM)
    model = load_problem(path)
    source = file_source(path)
    orient = parse_orientation(orientation) if isinstance(orientation, str) or orientation is None \
        else as_orientation(orientation)
    subset = parse_muscles(muscles)
    if isinstance(formulations, str):
        formulations = [f.strip() for f in formulations.split(",")]
        if not all(formulations):
            raise InputError("--formulation: give formulation names separated by commas, e.g. l2,l1; "
                              "see 'eomopt solve --list'")
    settings = dict(weights=weights, rho=rho, max_muscles=max_muscles, null_vector=null_vector)
    solvers = [ForceSolver(get_formulation(f, **formulation_params(f, **settings)) if isinstance(f, str) else f,
                           solver) for f in formulations]
    load = parse_load(load)
    if load == "hold":
        if torque is not None or motion is not None or magnitude is not None:
            raise InputError("--load hold is static fixation at --orientation: give no --motion, --torque or "
                             "--magnitude")
        targets = [dict()]
    elif torque is not None:
        vec = parse_torque(torque) if isinstance(torque, str) else np.asarray(torque, dtype=float)
        targets = [dict(torque=vec)]
    else:
        targets = [dict(motion=m) for m in parse_motions(motion or "all")]
    problems = [force_problem(model, magnitude=magnitude, orientation=orient, hill=hill, muscles=subset, load=load, **t)
                for t in targets]
    for fp in problems:  # refuse what cannot apply before any work
        for fs in solvers:
            fs.formulation.check(fp)
    sols = [_solve_all(fs, problems) for fs in solvers]  # each solver's problems in one solve_many
    return [case_row(model.name, fp, by[i], hill=hill, muscles=subset, model=model, source=source)
            for i, fp in enumerate(problems) for by in sols]


def _solve_all(fs, problems) -> list:
    """fs.solve_many(problems); when it raises, case by case, a case's failure being its row (status error)."""
    try:
        return fs.solve_many(problems)
    except EomoptError:
        pass
    out = []
    for fp in problems:
        try:
            out.append(fs.solve(fp))
        except EomoptError as exc:  # this case's failure is its row
            log.warning("%s on %s: %s", fs.formulation.name, fp.motion or "torque", exc)
            out.append(failed_solution(fp, formulation=fs.formulation.name, solver=fs.solver_name,
                                       solver_version=fs.spec.version, status="error", message=str(exc)))
    return out
