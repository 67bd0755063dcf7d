"""eomopt: extraocular muscle forces by convex and mixed-integer optimisation.

The layers, bottom up: ``model`` (eye anatomy from problem files, SI units) →
``mechanics`` (orientation, muscle paths, moment matrix G, Hill bounds, motions) →
``formulations`` (what is optimised) → ``solvers`` (cvxpy, qpsolvers, closed forms; one
checked Solution record) → ``analysis`` (muscle-set search, simulation, sweeps) →
``report`` (console tables, figures, study reports) → ``paper`` (the paper's claims checked,
``reproduce``) → ``cli``.
"""

__version__ = "0.1.0"

from eomopt.errors import EomoptError, FormulationError, InputError, ProblemError, SolverNotFoundError  # noqa: E402
from eomopt.formulations import formulation_names, get_formulation  # noqa: E402
from eomopt.formulations.problem import ForceProblem, force_problem  # noqa: E402
from eomopt.mechanics.hill import hill_bounds  # noqa: E402
from eomopt.mechanics.motions import MOTIONS, motion_torque  # noqa: E402
from eomopt.mechanics.orientation import Orientation  # noqa: E402
from eomopt.mechanics.paths import (  # noqa: E402
    batch_geometry,
    moment_arms,
    moment_matrix,
    muscle_geometry,
    path_lengths,
    wrap_paths,
)
from eomopt.model import DEFAULT_PROBLEM, MUSCLES, EyeModel, Muscle, load_problem  # noqa: E402
from eomopt.solvers.engine import ForceSolver, solve  # noqa: E402
from eomopt.solvers.registry import available_solvers  # noqa: E402
from eomopt.solvers.result import Solution  # noqa: E402

__all__ = [
    "DEFAULT_PROBLEM", "MOTIONS", "MUSCLES", "EomoptError", "EyeModel", "ForceProblem", "ForceSolver",
    "FormulationError", "InputError", "Muscle", "Orientation", "ProblemError", "Solution",
    "SolverNotFoundError", "available_solvers", "batch_geometry", "force_problem", "formulation_names",
    "get_formulation", "hill_bounds", "load_problem", "moment_arms", "moment_matrix", "motion_torque",
    "muscle_geometry", "path_lengths", "solve", "wrap_paths",
]
