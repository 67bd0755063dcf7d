"""The numeric data of one force-distribution problem, independent of any solver.

A :class:`ForceProblem` holds the moment matrix G (N·m per unit F), the target torque
T (N·m), bounds on F, the muscles allowed to pull and the formulation's weights. It is
built from an eye model by :func:`force_problem`; formulations read it, solvers never
modify it. All arrays are in the canonical muscle order LR, MR, SR, IR, SO, IO.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from eomopt.errors import InputError
from eomopt.mechanics.hill import ForceBounds, hill_bounds
from eomopt.mechanics.motions import motion_axis, motion_torque
from eomopt.mechanics.orientation import Orientation, as_orientation
from eomopt.mechanics.paths import muscle_geometry
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import N_MUSCLES, parse_muscles, subset_mask

#: Default elastic-net weight ρ (N): comparable to the forces of a 10°/0.1 s saccade.
DEFAULT_RHO_N = 1e-3


def _vec(name, value, n):
    arr = np.asarray(value, dtype=float)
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
        weights: l1 weights w_i (dimensionless), shape (6,).
        f0: maximal isometric force in units of F (N), for the activation cost.
        rho: elastic-net weight ρ (N).
        max_muscles: k of the cardinality formulation.
        null_vector: e of the pseudo-inverse null-space term (I − B⁺B) e (N), shape (6,).
        motion: name of the primitive motion, if the torque is one.
        orientation: eye orientation the matrix was computed at.
    """

    G: np.ndarray
    torque: np.ndarray
    lower: np.ndarray = field(default_factory=lambda: np.zeros(N_MUSCLES))
    upper: np.ndarray = field(default_factory=lambda: np.full(N_MUSCLES, np.inf))
    active: np.ndarray = field(default_factory=lambda: np.ones(N_MUSCLES, dtype=bool))
    weights: np.ndarray = field(default_factory=lambda: np.ones(N_MUSCLES))
    f0: np.ndarray = field(default_factory=lambda: np.ones(N_MUSCLES))
    rho: float = DEFAULT_RHO_N
    max_muscles: int = 3
    null_vector: np.ndarray = field(default_factory=lambda: np.zeros(N_MUSCLES))
    motion: str | None = None
    orientation: Orientation = field(default_factory=Orientation.primary)

    def __post_init__(self):
        G = np.asarray(self.G, dtype=float)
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
        active = np.asarray(self.active, dtype=bool)
        if active.shape != (N_MUSCLES,) or not active.any():
            raise InputError("at least one muscle must be active")
        object.__setattr__(self, "active", active)
        weights, f0 = _vec("weights", self.weights, N_MUSCLES), _vec("f0", self.f0, N_MUSCLES)
        if np.any(~np.isfinite(weights)) or np.any(weights <= 0):
            raise InputError("l1 weights must be positive and finite")
        if np.any(~np.isfinite(f0)) or np.any(f0 <= 0):
            raise InputError("f0 must be positive and finite")
        object.__setattr__(self, "weights", weights)
        object.__setattr__(self, "f0", f0)
        if not (np.isfinite(self.rho) and self.rho >= 0):
            raise InputError(f"rho must be a non-negative number of N, got {self.rho!r}")
        null = _vec("null_vector", self.null_vector, N_MUSCLES)
        if not np.all(np.isfinite(null)):
            raise InputError("null_vector must be finite")
        object.__setattr__(self, "null_vector", null)
        if not (1 <= int(self.max_muscles) <= N_MUSCLES):
            raise InputError(f"max_muscles must be between 1 and 6, got {self.max_muscles!r}")

    @property
    def effective_lower(self) -> np.ndarray:
        """Lower bounds with inactive muscles forced to zero (N)."""
        return np.where(self.active, self.lower, 0.0)

    @property
    def effective_upper(self) -> np.ndarray:
        """Upper bounds with inactive muscles forced to zero (N)."""
        return np.where(self.active, self.upper, 0.0)

    def with_torque(self, torque) -> "ForceProblem":
        """Same problem, another target torque (N·m)."""
        return replace(self, torque=np.asarray(torque, dtype=float))


def force_problem(
    model: EyeModel,
    *,
    motion: str | None = None,
    torque=None,
    magnitude: float | None = None,
    orientation=None,
    hill: bool = False,
    muscles=None,
    weights=None,
    rho: float = DEFAULT_RHO_N,
    max_muscles: int = 3,
    null_vector=None,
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
        weights: l1 weights (6,), default ones.
        rho: elastic-net weight ρ (N).
        max_muscles: k for the cardinality formulation.
        null_vector: e (N) for the pseudo-inverse null-space term, default zeros.
    """
    if (motion is None) == (torque is None):
        raise InputError("give exactly one of a motion or a torque vector")
    orient = as_orientation(orientation)
    if motion is not None:
        motion_axis(motion)
        target = motion_torque(model, motion, magnitude)
    else:
        target = np.asarray(torque, dtype=float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise InputError(f"torque must be 3 finite numbers (N·m), got {torque!r}")
        if magnitude is not None:
            norm = np.linalg.norm(target)
            if norm == 0:
                raise InputError("cannot rescale a zero torque to a magnitude")
            target = target / norm * float(magnitude)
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
        weights=np.ones(N_MUSCLES) if weights is None else weights,
        f0=model.f0 / model.tension_scale,
        rho=rho,
        max_muscles=max_muscles,
        null_vector=np.zeros(N_MUSCLES) if null_vector is None else null_vector,
        motion=motion,
        orientation=orient,
    )
