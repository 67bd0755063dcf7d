"""Eye orientation: Fick angles, rotation vectors and Listing's law (docs/conventions.md §6).

Fick angles as in SEE++: yaw θ about z first, then pitch φ about the rotated x, then
roll ψ about the rotated y (intrinsic z-x'-y''). Positive yaw = adduction, positive pitch =
elevation, positive roll = extorsion (right eye). All rotations are scipy ``Rotation``s.

Every Fick angle given as input lies strictly between −90° and 90° (the one rule of
:mod:`eomopt.mechanics.fick`). An :class:`Orientation` made from Fick angles keeps them as
given, and tables record those, not angles recomputed from the rotation.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from eomopt.errors import InputError
from eomopt.mechanics.fick import FICK_LIMIT_DEG, FICK_RULE, check_fick_angles  # noqa: F401 - re-exported

_FICK_SEQ = "ZXY"  # upper case: intrinsic rotations
_Y = np.array([0.0, 1.0, 0.0])

@dataclass(frozen=True)
class Orientation:
    """Orientation of the globe relative to primary position.

    Args:
        rotation: the rotation taking primary-position (globe) coordinates to orbit ones.
        given_fick_deg: the Fick angles (deg) the orientation was made from, if any: what
            :meth:`fick` returns and tables record. Made by :meth:`from_fick` and
            :meth:`listing`; None for a rotation given otherwise.
    """

    rotation: Rotation
    given_fick_deg: tuple[float, float, float] | None = field(default=None, compare=False)

    def __post_init__(self):
        if not isinstance(self.rotation, Rotation) or not self.rotation.single:
            raise InputError("Orientation needs a single scipy Rotation")
        if not np.all(np.isfinite(self.rotation.as_quat())):
            raise InputError("orientation is not finite")
        if self.given_fick_deg is not None:
            object.__setattr__(self, "given_fick_deg", check_fick_angles(self.given_fick_deg))

    @classmethod
    def primary(cls) -> "Orientation":
        """Primary position (identity)."""
        return cls(Rotation.identity())

    @classmethod
    def from_fick(cls, yaw: float, pitch: float, roll: float = 0.0, *, degrees: bool = True) -> "Orientation":
        """From Fick angles (yaw, pitch, roll), in degrees unless ``degrees=False`` (rad).

        Raises:
            InputError: an angle that is not finite or breaks :data:`FICK_RULE`.
        """
        angles = np.array([yaw, pitch, roll], dtype=float)
        if not np.all(np.isfinite(angles)):
            raise InputError(f"Fick angles must be finite numbers, got {tuple(float(a) for a in angles)}")
        deg = angles if degrees else np.degrees(angles)
        given = check_fick_angles(deg)
        return cls(Rotation.from_euler(_FICK_SEQ, deg, degrees=True), given)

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
        """Listing's-law orientation for the gaze of Fick yaw and pitch (roll follows the law).

        Its :meth:`fick` angles are the given yaw and pitch and the roll of :func:`listing_roll`.
        """
        yp = np.array([yaw, pitch], dtype=float)
        deg = yp if degrees else np.degrees(yp)
        yaw_d, pitch_d = check_fick_angles(deg, "Listing orientation")
        gaze = Rotation.from_euler("ZX", [yaw_d, pitch_d], degrees=True).apply(_Y)
        return cls(cls.from_gaze(gaze).rotation, (yaw_d, pitch_d, listing_roll(yaw_d, pitch_d) + 0.0))

    def fick(self, *, degrees: bool = True) -> np.ndarray:
        """Fick angles (yaw, pitch, roll), degrees by default: as given, else computed from the rotation.

        Computed angles of a rotation at gimbal lock (pitch ±90°) are one valid choice of
        yaw and roll (scipy sets roll to 0 there); its warning is not passed on.
        """
        if self.given_fick_deg is not None:
            out = np.array(self.given_fick_deg)
            return (out if degrees else np.radians(out)) + 0.0
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Gimbal lock detected")
            return self.rotation.as_euler(_FICK_SEQ, degrees=degrees) + 0.0  # no "-0"

    @property
    def fick_deg(self) -> tuple[float, float, float]:
        """Fick angles (deg) as a tuple of floats (see :meth:`fick`)."""
        return tuple(float(a) for a in self.fick())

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


def listing_rotations(yaw_deg, pitch_deg) -> Rotation:
    """:meth:`Orientation.listing` for N gazes at once, as one stacked Rotation.

    The same construction, vectorised: the line of sight g of Fick yaw and pitch (deg),
    then the rotation about ŷ × g by arccos(ŷ · g) (no torsional component); the primary
    gaze is the identity. Equal to the one-at-a-time construction to rounding (~1e-16).
    Angles are not checked here: callers pass angles already validated (sweep specs).
    """
    yp = np.column_stack([np.asarray(yaw_deg, dtype=float).ravel(), np.asarray(pitch_deg, dtype=float).ravel()])
    g = Rotation.from_euler("ZX", yp, degrees=True).apply(_Y)
    g = g / np.sqrt(np.sum(g * g, axis=1))[:, None]
    axis = np.cross(_Y, g)
    s = np.sqrt(np.sum(axis * axis, axis=1))
    angle = np.arctan2(s, g @ _Y)
    primary = s < 1e-15
    with np.errstate(invalid="ignore", divide="ignore"):
        rotvec = np.where(primary[:, None], 0.0, axis / s[:, None] * angle[:, None])
    return Rotation.from_rotvec(rotvec)


def fick_rotations(angles_deg) -> Rotation:
    """:meth:`Orientation.from_fick` for N (yaw, pitch, roll) triples (deg, already validated) at once."""
    return Rotation.from_euler(_FICK_SEQ, np.asarray(angles_deg, dtype=float).reshape(-1, 3), degrees=True)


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
    from eomopt.arrays import real_array

    try:
        angles = real_array(value, "orientation")  # a complex or string angle is refused, not truncated
    except InputError:
        raise InputError(f"orientation must be Fick angles (yaw, pitch, roll) in degrees, got {value!r}") from None
    if angles.shape != (3,):  # (yaw, pitch) is refused too: roll is not silently 0
        raise InputError(f"orientation needs 3 Fick angles (yaw, pitch, roll) in degrees, got {angles.size} "
                         f"({value!r})")
    return Orientation.from_fick(*angles.tolist())


def parse_orientation(text: str | None, what: str = "--orientation") -> Orientation:
    """Parse ``"YAW,PITCH,ROLL"`` (degrees) from the command line; the angles follow :data:`FICK_RULE`."""
    if text is None:
        return Orientation.primary()
    try:
        parts = [float(p) for p in str(text).split(",")]
    except ValueError:
        raise InputError(f"{what} expects YAW,PITCH,ROLL in degrees, got {text!r}") from None
    if len(parts) != 3:
        raise InputError(f"{what} expects 3 numbers YAW,PITCH,ROLL in degrees, got {text!r}")
    return Orientation.from_fick(*check_fick_angles(parts, what))
