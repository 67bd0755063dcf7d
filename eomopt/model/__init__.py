"""The eye model (SI units) and its problem files."""

from eomopt.model.eye import EyeModel, Muscle
from eomopt.model.muscles import MUSCLES
from eomopt.model.problem_file import (
    DEFAULT_PROBLEM,
    PROBLEMS_DIR,
    dump_problem,
    load_problem,
    problem_hash,
    resolve_problem,
)

__all__ = [
    "DEFAULT_PROBLEM",
    "MUSCLES",
    "PROBLEMS_DIR",
    "EyeModel",
    "Muscle",
    "dump_problem",
    "load_problem",
    "problem_hash",
    "resolve_problem",
]
