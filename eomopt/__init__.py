"""eomopt: extraocular muscle forces by convex and mixed-integer optimisation.

The layers, bottom up: ``model`` (eye anatomy from problem files, SI units) →
``mechanics`` (orientation, muscle paths, moment matrix G, Hill bounds, motions) →
``formulations`` (what is optimised) → ``solvers`` (cvxpy, qpsolvers, closed forms; one
checked Solution record) → ``analysis`` (muscle-set search, simulation, sweeps) →
``report`` (console tables, figures, study reports) → ``paper`` (the paper's claims checked,
``reproduce``) → ``api`` (the commands as Python calls) → ``cli``.

The public names below are imported on first use (PEP 562): ``import eomopt`` itself
loads no solver, scipy, pandas or matplotlib, so the command line starts at once.
"""

import importlib

__version__ = "0.1.0"

#: Public name -> module that defines it.
_EXPORTS = {
    "EomoptError": "eomopt.errors", "FormulationError": "eomopt.errors", "InputError": "eomopt.errors",
    "OutputError": "eomopt.errors", "ProblemError": "eomopt.errors", "SolverNotFoundError": "eomopt.errors",
    "formulation_names": "eomopt.formulations", "get_formulation": "eomopt.formulations",
    "ForceProblem": "eomopt.formulations.problem", "force_problem": "eomopt.formulations.problem",
    "hill_bounds": "eomopt.mechanics.hill",
    "MOTIONS": "eomopt.mechanics.motions", "motion_torque": "eomopt.mechanics.motions",
    "Orientation": "eomopt.mechanics.orientation",
    "batch_geometry": "eomopt.mechanics.paths", "moment_arms": "eomopt.mechanics.paths",
    "moment_matrix": "eomopt.mechanics.paths", "muscle_geometry": "eomopt.mechanics.paths",
    "path_lengths": "eomopt.mechanics.paths", "wrap_paths": "eomopt.mechanics.paths",
    "DEFAULT_PROBLEM": "eomopt.model", "MUSCLES": "eomopt.model", "EyeModel": "eomopt.model",
    "Muscle": "eomopt.model", "load_problem": "eomopt.model",
    "ForceSolver": "eomopt.solvers.engine", "solve": "eomopt.solvers.engine",
    "available_solvers": "eomopt.solvers.registry",
    "solve_batch": "eomopt.exact",
    "Solution": "eomopt.solvers.result",
    "sweep": "eomopt.api", "search": "eomopt.api", "simulate": "eomopt.api",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'eomopt' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
