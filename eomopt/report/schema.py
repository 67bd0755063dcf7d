"""Column schemas of the tables eomopt writes, each declared once.

Column names carry their units (``force_LR_N``, ``residual_Nm``, ``yaw_deg``). Writers
validate a table against its schema before writing (:func:`validate_columns`).
"""

from __future__ import annotations

from eomopt.errors import EomoptError
from eomopt.model.muscles import MUSCLES

FORCE_COLUMNS = [f"force_{m}_N" for m in MUSCLES]
TORQUE_COLUMNS = [f"torque_{a}_Nm" for a in "xyz"]
TARGET_COLUMNS = [f"target_{a}_Nm" for a in "xyz"]
ORIENTATION_COLUMNS = ["yaw_deg", "pitch_deg", "roll_deg"]

#: One row per solved case (``eomopt solve``, sweep task ``solve``).
SOLVE_COLUMNS = [
    "problem", "motion", *ORIENTATION_COLUMNS, "hill", "muscles", "formulation", "solver", "status",
    *FORCE_COLUMNS, *TORQUE_COLUMNS, *TARGET_COLUMNS, "residual_Nm", "residual_rel", "bound_violation_N",
    "support", "support_size", "objective", "build_time_s", "solve_time_s", "solver_version", "solver_status",
    "message",
]


def validate_columns(frame, columns, *, what: str = "table"):
    """Raise unless ``frame`` has exactly ``columns``; return it with columns in that order."""
    have = list(frame.columns)
    missing = [c for c in columns if c not in have]
    extra = [c for c in have if c not in columns]
    if missing or extra:
        raise EomoptError(f"{what} does not match its schema: missing {missing}, unexpected {extra}")
    return frame[list(columns)]
