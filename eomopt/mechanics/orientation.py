"""Eye orientation: Fick angles, rotation vectors and Listing's law (docs/conventions.md §6).

Fick angles as in SEE++: yaw θ about z first, then pitch φ about the rotated x, then
roll ψ about the rotated y (intrinsic z-x'-y''). Positive yaw = adduction, positive pitch =
elevation, positive roll = extorsion (right eye). All rotations are scipy ``Rotation``s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from eomopt.errors import InputError

_FICK_SEQ = "ZXY"  # upper case: intrinsic rotations
_Y = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class Orientation:
    """Orientation of the globe relative to primary position.

    Args:
        rotation: the rotation taking primary-position (globe) coordinates to orbit ones.
    """

    rotation: Rotation

    def __post_init__(self):
        if not isinstance(self.rotation, Rotation) or not self.rotation.single:
            raise InputError("Orientation needs a single scipy Rotation")
        if not np.all(np.isfinite(self.rotation.as_quat())):
            raise InputError("orientation is not finite")

    @classmethod
    def primary(cls) -> "Orientation":
        """Primary position (identity)."""
        return cls(Rotation.identity())

    @classmethod
    def from_fick(cls, yaw: float, pitch: float, roll: float = 0.0, *, degrees: bool = True) -> "Orientation":
        """From Fick angles (yaw, pitch, roll), in degrees unless ``degrees=False`` (rad)."""
        angles = np.array([yaw, pitch, roll], dtype=float)
        if not np.all(np.isfinite(angles)):
            raise InputError(f"Fick angles must be finite numbers, got {tuple(float(a) for a in angles)}")
        return cls(Rotation.from_euler(_FICK_SEQ, angles, degrees=degrees))

    @classmethod
    def from_rotvec(cls, rotvec) -> "Orientation":
        """From a rotation vector (rad), axis times angle."""
        v = np.asarray(rotvec, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise InputError(f"rotation vector must be 3 finite numbers, got {rotvec!r}")
        return cls(Rotation.from_rotvec(v))

    @classmethod
    def from_gaze(cls, gaze) -> "Orientation":
        """Listing's-law orientation that points the line of sight along ``gaze`` (unit-free).

        Rotates about n = (ŷ × g)/|ŷ × g| by arccos(ŷ · g): the rotation vector has no
        torsional (y) component.
        """
        g = np.asarray(gaze, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)) or np.linalg.norm(g) == 0:
            raise InputError(f"gaze direction must be 3 finite numbers, not all zero, got {gaze!r}")
        g = g / np.linalg.norm(g)
        axis = np.cross(_Y, g)
        s = np.linalg.norm(axis)
        angle = np.arctan2(s, float(_Y @ g))
        if s < 1e-15:
            if angle > np.pi / 2:
                raise InputError("gaze straight backwards has no Listing orientation")
            return cls.primary()
        return cls(Rotation.from_rotvec(axis / s * angle))

    @classmethod
    def listing(cls, yaw: float, pitch: float, *, degrees: bool = True) -> "Orientation":
        """Listing's-law orientation for the gaze of Fick yaw and pitch (roll follows the law)."""
        gaze = Rotation.from_euler("ZX", [yaw, pitch], degrees=degrees).apply(_Y)
        return cls.from_gaze(gaze)

    def fick(self, *, degrees: bool = True) -> np.ndarray:
        """Fick angles (yaw, pitch, roll), degrees by default."""
        return self.rotation.as_euler(_FICK_SEQ, degrees=degrees) + 0.0  # no "-0"

    @property
    def rotvec(self) -> np.ndarray:
        """Rotation vector (rad)."""
        return self.rotation.as_rotvec()

    @property
    def matrix(self) -> np.ndarray:
        """Rotation matrix, shape (3, 3)."""
        return self.rotation.as_matrix()

    @property
    def gaze(self) -> np.ndarray:
        """Unit line of sight in the orbit frame."""
        return self.rotation.apply(_Y)


def listing_roll(yaw: float, pitch: float, *, degrees: bool = True) -> float:
    """Fick roll that Listing's law gives for a Fick yaw and pitch: ψ = −2 atan(tan(θ/2) tan(φ/2))."""
    if degrees:
        yaw, pitch = np.radians(yaw), np.radians(pitch)
    psi = -2.0 * np.arctan(np.tan(yaw / 2.0) * np.tan(pitch / 2.0))
    return float(np.degrees(psi)) if degrees else float(psi)


def as_orientation(value) -> Orientation:
    """Coerce None (primary), an Orientation, a Rotation or Fick angles in degrees."""
    if value is None:
        return Orientation.primary()
    if isinstance(value, Orientation):
        return value
    if isinstance(value, Rotation):
        return Orientation(value)
    try:
        angles = [float(a) for a in value]
    except (TypeError, ValueError):
        raise InputError(f"orientation must be Fick angles (yaw, pitch, roll) in degrees, got {value!r}") from None
    if len(angles) == 2:
        angles.append(0.0)
    if len(angles) != 3:
        raise InputError(f"orientation needs 3 Fick angles (yaw, pitch, roll) in degrees, got {len(angles)}")
    return Orientation.from_fick(*angles)


def parse_orientation(text: str | None) -> Orientation:
    """Parse ``"YAW,PITCH,ROLL"`` (degrees) from the command line."""
    if text is None:
        return Orientation.primary()
    try:
        parts = [float(p) for p in str(text).split(",")]
    except ValueError:
        raise InputError(f"--orientation expects YAW,PITCH,ROLL in degrees, got {text!r}") from None
    if len(parts) != 3:
        raise InputError(f"--orientation expects 3 numbers YAW,PITCH,ROLL in degrees, got {text!r}")
    return as_orientation(parts)
