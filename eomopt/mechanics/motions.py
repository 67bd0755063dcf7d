"""Primitive motions, their torque axes and the default torque magnitude (docs/conventions.md).

Unit torque axes: elevation +x, depression −x, extorsion +y, intorsion −y,
adduction +z, abduction −z. The default magnitude is I α with the paper's trajectory:
constant angular acceleration α = 2 θ / t² that turns the eye by θ = 10° from rest in
t = 0.1 s (≈ 34.9 rad/s², T ≈ 1.506e-5 N·m for the kim2020 globe).
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.errors import InputError
from eomopt.model.eye import EyeModel

MOTIONS: dict[str, np.ndarray] = {
    "elevation": np.array([1.0, 0.0, 0.0]),
    "depression": np.array([-1.0, 0.0, 0.0]),
    "extorsion": np.array([0.0, 1.0, 0.0]),
    "intorsion": np.array([0.0, -1.0, 0.0]),
    "adduction": np.array([0.0, 0.0, 1.0]),
    "abduction": np.array([0.0, 0.0, -1.0]),
}

DEFAULT_ANGLE_DEG = 10.0
DEFAULT_DURATION_S = 0.1


def motion_axis(name: str) -> np.ndarray:
    """Unit torque axis of a primitive motion."""
    key = str(name).strip().lower()
    if key not in MOTIONS:
        raise InputError(f"unknown motion '{name}'; expected one of {', '.join(MOTIONS)} (or 'all')")
    return MOTIONS[key].copy()


def parse_motions(spec: str) -> list[str]:
    """``"all"`` or a comma-separated list of motion names, validated."""
    if str(spec).strip().lower() == "all":
        return list(MOTIONS)
    names = [s.strip().lower() for s in str(spec).split(",") if s.strip()]
    if not names:
        raise InputError("no motion given; expected one of " + ", ".join(MOTIONS))
    for n in names:
        motion_axis(n)
    return names


def constant_acceleration(angle_deg: float = DEFAULT_ANGLE_DEG, duration_s: float = DEFAULT_DURATION_S) -> float:
    """Angular acceleration α = 2 θ / t² (rad/s²) that turns θ (deg) from rest in t (s)."""
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise InputError(f"duration must be a positive number of seconds, got {duration_s!r}")
    if not math.isfinite(angle_deg):
        raise InputError(f"angle must be a finite number of degrees, got {angle_deg!r}")
    return 2.0 * math.radians(angle_deg) / duration_s**2


def default_magnitude(model: EyeModel) -> float:
    """Default torque magnitude I α (N·m) for 10° in 0.1 s from rest."""
    return model.inertia * constant_acceleration()


def motion_torque(model: EyeModel, motion: str, magnitude: float | None = None) -> np.ndarray:
    """Torque vector (N·m) of a primitive motion; magnitude defaults to I α."""
    mag = default_magnitude(model) if magnitude is None else float(magnitude)
    if not (math.isfinite(mag) and mag > 0):
        raise InputError(f"torque magnitude must be a positive number of N·m, got {magnitude!r}")
    return mag * motion_axis(motion)


def parse_torque(text: str) -> np.ndarray:
    """Parse ``"TX,TY,TZ"`` (N·m) into a finite vector."""
    try:
        t = np.array([float(p) for p in str(text).split(",")])
    except ValueError:
        raise InputError(f"--torque expects TX,TY,TZ in N·m, got {text!r}") from None
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise InputError(f"--torque expects 3 finite numbers TX,TY,TZ in N·m, got {text!r}")
    return t
