"""The one rule for Fick angles given as input (command line, Python API, sweep specs).

Each Fick angle (yaw, pitch, roll) lies strictly between −90° and 90°. Pitch ±90° is the
gimbal lock of the z-x'-y'' sequence (yaw and roll are no longer distinct there), and an
angle beyond ±90° would be wrapped silently into other angles. This module is plain
Python (no numpy or scipy), so that the command line can state the rule in ``--help``
without importing the mechanics.
"""

from __future__ import annotations

import math

from eomopt.errors import InputError

#: Every Fick angle must satisfy |angle| < FICK_LIMIT_DEG (deg).
FICK_LIMIT_DEG = 90.0
#: The rule, as stated in messages and in ``--help``.
FICK_RULE = "every Fick angle (yaw, pitch, roll) lies strictly between -90 and 90 deg"


def check_fick_angles(angles, what: str = "orientation") -> tuple[float, ...]:
    """Validate Fick angles (deg) against :data:`FICK_RULE`; return them as floats.

    Raises:
        InputError: a non-number, a non-finite angle or one with |angle| >= 90 deg; the
            message names ``what`` (e.g. ``--orientation``).
    """
    try:
        values = tuple(float(a) for a in angles)
    except (TypeError, ValueError):
        raise InputError(f"{what}: Fick angles must be numbers (deg), got {angles!r}") from None
    for v in values:
        if not math.isfinite(v):
            raise InputError(f"{what}: Fick angles must be finite numbers (deg); {FICK_RULE}; got {values}")
        if abs(v) >= FICK_LIMIT_DEG:
            raise InputError(f"{what}: {FICK_RULE} (pitch ±90 is gimbal lock); got {v:g}")
    return values
