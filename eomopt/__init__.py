"""eomopt: extraocular muscle forces by convex and mixed-integer optimisation.

The layers, bottom up. A module imports only from its own layer or from the layers below
it, at module level and inside functions alike, and no import cycle exists anywhere
(``tests/test_layers.py`` builds the import graph with ``ast`` and checks both):

1. the bottom: ``errors`` (the exception hierarchy), ``names`` (the muscles' canonical
   order), ``arrays`` (real-array input checks), ``checks`` (the certificate arithmetic every checker uses: support function,
   Farkas gap and tilt, norms, the tolerance checks), ``tables`` (every table's columns),
   ``files`` and ``progress``; they import numpy and each other only;
2. ``exact``: the exact engine, a pure array kernel (stacked arrays and a formulation's
   kernel code and parameters in; forces, multipliers and Farkas vectors out); it imports
   nothing of eomopt but ``errors``, ``arrays`` and ``checks``, and calls no other solver;
3. ``model``: eye anatomy from problem files (SI units);
4. ``mechanics``: orientation, muscle paths, the moment matrix G, Hill bounds, motions;
5. ``formulations``: what is optimised (each says whether, and how, the exact kernel solves it);
6. ``solvers``: ForceSolver and the backends (cvxpy, qpsolvers, closed forms, the exact
   kernel), the fallback between them, one checked Solution record;
7. ``analysis``: muscle-set search, simulation, sweeps;
8. ``report``: console tables, figures, study reports;
9. ``paper``: the paper's claims checked;
10. ``api`` (the commands as Python calls: ``eomopt.sweep``, ``search``, ``simulate``) and
    ``tools``: orchestrators that run the layers below end to end (``eomopt.tools.reproduce``);
11. ``cli``: the command line.

The root package itself imports nothing: the public names below are imported on first
use (PEP 562), so ``import eomopt`` loads no solver, scipy, pandas or matplotlib and the
command line starts at once; ``from eomopt import X`` inside the package counts as an
import of the module that defines X.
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
