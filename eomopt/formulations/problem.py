"""The physics of one force-distribution problem, independent of any formulation or solver.

A :class:`ForceProblem` holds the moment matrix G (N·m per unit F), the target torque
T (N·m), bounds on F (N), the muscles allowed to pull, the maximal isometric forces F0
(N, the physics behind the activation cost) and where the problem comes from (motion,
orientation with its Fick angles as given). What is optimised, and with which weights,
ρ, k or null vector, belongs to the formulation (:mod:`eomopt.formulations`). It is built
from an eye model by :func:`force_problem`; formulations read it, solvers never modify it.
All arrays are in the canonical muscle order LR, MR, SR, IR, SO, IO.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from eomopt.errors import InputError
from eomopt.arrays import real_array
from eomopt.mechanics.hill import ForceBounds, hill_bounds
from eomopt.mechanics.motions import motion_axis, motion_torque
from eomopt.mechanics.orbit import OrbitalTissue, load_torque, parse_load
from eomopt.mechanics.orientation import Orientation, as_orientation
from eomopt.mechanics.paths import muscle_geometry
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import N_MUSCLES, parse_muscles, subset_mask


def _vec(name, value, n):
    arr = real_array(value, name)  # real floats and integers only (a complex array is refused, not truncated)
    if arr.shape != (n,):
        raise InputError(f"{name} must have shape ({n},), got {arr.shape}")
    return arr


@dataclass(frozen=True)
class ForceProblem:
    """Find F (6,) with G F = T, lower <= F <= upper, F_i = 0 outside ``active``.

    Args:
        G: moment matrix (N·m per unit F), shape (3, 6).
        torque: target torque T (N·m), shape (3,).
        lower: lower bounds on F (N), shape (6,); 0 without Hill bounds.
        upper: upper bounds on F (N), shape (6,); +inf without Hill bounds.
        active: muscles allowed to carry force, bool shape (6,).
        f0: maximal isometric force in units of F (N), for the activation cost.
        motion: name of the primitive motion, if the torque is one.
        orientation: eye orientation the matrix was computed at (it keeps the Fick angles
            it was given, see :attr:`fick_deg`).
        load: what the torque answers: ``inertial`` (the motion alone), ``orbital`` (the
            motion against the orbit's tissues) or ``hold`` (static fixation), see
            :mod:`eomopt.mechanics.orbit`.
        load_torque: the orbit's part of ``torque`` (N·m), shape (3,); zero for ``inertial``.
    """

    G: np.ndarray
    torque: np.ndarray
    lower: np.ndarray = field(default_factory=lambda: np.zeros(N_MUSCLES))
    upper: np.ndarray = field(default_factory=lambda: np.full(N_MUSCLES, np.inf))
    active: np.ndarray = field(default_factory=lambda: np.ones(N_MUSCLES, dtype=bool))
    f0: np.ndarray = field(default_factory=lambda: np.ones(N_MUSCLES))
    motion: str | None = None
    orientation: Orientation = field(default_factory=Orientation.primary)
    load: str = "inertial"
    load_torque: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        G = real_array(self.G, "G")
        if G.shape != (3, N_MUSCLES) or not np.all(np.isfinite(G)):
            raise InputError(f"G must be a finite (3, 6) matrix, got shape {G.shape}")
        object.__setattr__(self, "G", G)
        torque = _vec("torque", self.torque, 3)
        if not np.all(np.isfinite(torque)):
            raise InputError("torque must be finite")
        object.__setattr__(self, "torque", torque)
        lower, upper = _vec("lower", self.lower, N_MUSCLES), _vec("upper", self.upper, N_MUSCLES)
        if np.any(~np.isfinite(lower)) or np.any(lower < 0) or np.any(np.isnan(upper)) or np.any(upper < lower):
            raise InputError("bounds must satisfy 0 <= lower <= upper (lower finite)")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        active = real_array(self.active, "active", kinds="biu", dtype=bool)
        if active.shape != (N_MUSCLES,) or not active.any():
            raise InputError("at least one muscle must be active")
        object.__setattr__(self, "active", active)
        f0 = _vec("f0", self.f0, N_MUSCLES)
        if np.any(~np.isfinite(f0)) or np.any(f0 <= 0):
            raise InputError("f0 must be positive and finite")
        object.__setattr__(self, "f0", f0)
        if self.motion is not None and not isinstance(self.motion, str):
            raise InputError(f"motion must be a name or None, got {self.motion!r}")
        object.__setattr__(self, "orientation", as_orientation(self.orientation))
        object.__setattr__(self, "load", parse_load(self.load))
        load_torque = _vec("load_torque", self.load_torque, 3)
        if not np.all(np.isfinite(load_torque)):
            raise InputError("load_torque must be finite")
        object.__setattr__(self, "load_torque", load_torque)

    @cached_property
    def effective_lower(self) -> np.ndarray:
        """Lower bounds with inactive muscles forced to zero (N)."""
        return np.where(self.active, self.lower, 0.0)

    @cached_property
    def effective_upper(self) -> np.ndarray:
        """Upper bounds with inactive muscles forced to zero (N)."""
        return np.where(self.active, self.upper, 0.0)

    @cached_property
    def force_scale(self) -> float:
        """A force (N) typical of the problem: |T|∞ / max |G_ij| over the active columns, or the largest
        lower bound if larger; 0 for a zero torque without passive forces. No square is formed, so it
        neither overflows nor underflows."""
        G = self.G if self.active.all() else self.G[:, self.active]
        g = float(np.abs(G).max())
        t = float(np.abs(self.torque).max())
        return max(t / g if g > 0 else 0.0, float(self.effective_lower.max()))

    @cached_property
    def torque_norm(self) -> float:
        """|T| (N·m), without overflow or underflow of the squares."""
        return float(np.hypot.reduce(self.torque))

    @property
    def fick_deg(self) -> tuple[float, float, float]:
        """Fick angles (yaw, pitch, roll) in degrees, as given when the orientation was made."""
        return self.orientation.fick_deg

    def with_torque(self, torque) -> "ForceProblem":
        """Same problem, another target torque (N·m)."""
        return replace(self, torque=np.asarray(torque, dtype=float))


def target_torque(model: EyeModel, *, motion: str | None = None, torque=None,
                  magnitude: float | None = None) -> np.ndarray:
    """The target torque T (N·m) of a motion or a torque vector, as :func:`force_problem` builds it.

    Args:
        model: the eye model (its inertia gives a motion's default magnitude I α).
        motion: a primitive motion name (exclusive with ``torque``).
        torque: a torque vector (N·m) (exclusive with ``motion``).
        magnitude: torque magnitude (N·m); with ``torque``, rescales it to this norm.
    """
    if (motion is None) == (torque is None):
        raise InputError("give exactly one of a motion or a torque vector")
    if motion is not None:
        motion_axis(motion)
        return motion_torque(model, motion, magnitude)
    target = real_array(torque, "torque")
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise InputError(f"torque must be 3 finite numbers (N·m), got {torque!r}")
    if magnitude is not None:
        norm = float(np.hypot.reduce(target))  # |T| without overflow or underflow of the squares
        if norm == 0:
            raise InputError("cannot rescale a zero torque to a magnitude")
        target = target / norm * float(magnitude)
    return target


def force_problem(
    model: EyeModel,
    *,
    motion: str | None = None,
    torque=None,
    magnitude: float | None = None,
    orientation=None,
    hill: bool = False,
    muscles=None,
    load: str = "inertial",
    angular_velocity=None,
    tissue: OrbitalTissue | None = None,
) -> ForceProblem:
    """Build the ForceProblem of a motion or a torque at an orientation.

    Args:
        model: the eye model.
        motion: a primitive motion name (exclusive with ``torque``).
        torque: a torque vector (N·m) (exclusive with ``motion``).
        magnitude: torque magnitude (N·m); default I α (10° in 0.1 s). With ``torque``,
            rescales it to this norm.
        orientation: Orientation or Fick angles (deg); default primary position.
        hill: apply the Hill force bounds at this orientation.
        muscles: the muscle subset allowed to pull (names or indices); default all.
        load: ``inertial`` (default, the paper's: T = I α), ``orbital`` (T = I α + the orbit's
            elastic and viscous torque k_p θ + k_c |θ|² θ + k_v ω) or ``hold`` (static
            fixation: T = k_p θ + k_c |θ|² θ; no motion or torque is given), see
            :mod:`eomopt.mechanics.orbit`.
        angular_velocity: ω (rad/s, orbit frame) for the viscous term of ``orbital``; default at rest.
        tissue: the orbit's parameters; default the model's (:meth:`OrbitalTissue.of`).

    Formulation settings (l1 weights, ρ, k, the null vector e) are parameters of the
    formulation: ``get_formulation("l1", weights=...)``.
    """
    load = parse_load(load)
    if load == "hold":
        if motion is not None or torque is not None or magnitude is not None:
            raise InputError("the hold load is static fixation: give no motion, torque or magnitude")
    elif (motion is None) == (torque is None):  # refused before the orientation is read, as always
        raise InputError("give exactly one of a motion or a torque vector")
    orient = as_orientation(orientation)
    target = np.zeros(3) if load == "hold" else target_torque(model, motion=motion, torque=torque,
                                                                 magnitude=magnitude)
    tissue = OrbitalTissue.of(model) if tissue is None else tissue
    orbit = load_torque(load, tissue, orient.rotvec, angular_velocity)
    target = target + orbit
    geom = muscle_geometry(model, orient)
    bounds = hill_bounds(model, lengths=geom.lengths) if hill else ForceBounds.unbounded()
    if muscles is None:
        active = np.ones(N_MUSCLES, dtype=bool)
    elif isinstance(muscles, str) or all(isinstance(m, str) for m in muscles):
        active = subset_mask(parse_muscles(muscles))
    else:
        active = subset_mask(muscles)
    return ForceProblem(
        G=geom.G,
        torque=target,
        lower=bounds.lower,
        upper=bounds.upper,
        active=active,
        f0=model.f0 / model.tension_scale,
        motion=None if motion is None else str(motion).strip().lower(),
        orientation=orient,
        load=load,
        load_torque=orbit,
    )
