"""The eye model: globe, six muscles and the model switches, all in SI units.

A problem file (mm, g) is turned into an :class:`EyeModel` (m, kg) by
:func:`eomopt.model.problem_file.load_problem`; every check lives here, in
``__post_init__``, so that a model built in Python is validated the same way.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from eomopt.errors import ProblemError
from eomopt.model.muscles import MUSCLES

#: Maximal isometric force of a muscle of strength 1 (N), 150 gf (docs/conventions.md §4).
F0_PER_STRENGTH_N = 1.471

WRAP_MODES = ("insertion", "eyeball")
STRENGTH_MODES = ("moment", "capacity")


def _vector3(value, *, file, muscle, name) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(
            f"expected 3 numbers (x, y, z), got {value!r}", file=file, muscle=muscle, field=name
        ) from None
    if arr.shape != (3,):
        raise ProblemError(
            f"expected a vector of 3 numbers (x, y, z), got {arr.size} values",
            file=file, muscle=muscle, field=name,
        )
    if not np.all(np.isfinite(arr)):
        raise ProblemError("expected finite numbers", file=file, muscle=muscle, field=name)
    return arr


def _positive(value, *, file, muscle, name, optional=False):
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ProblemError(f"expected a number, got {value!r}", file=file, muscle=muscle, field=name)
    value = float(value)
    if not math.isfinite(value):
        raise ProblemError("expected a finite number", file=file, muscle=muscle, field=name)
    if value <= 0:
        raise ProblemError(f"expected a positive number, got {value:g}", file=file, muscle=muscle, field=name)
    return value


@dataclass(frozen=True, eq=False)
class Muscle:
    """One extraocular muscle in the orbit frame at primary position.

    Args:
        name: one of LR, MR, SR, IR, SO, IO.
        origin: origin on the orbit (m), fixed to the orbit.
        insertion: insertion on the globe at primary position (m); turns with the globe.
        pulley: pulley (trochlea for SO) (m), fixed to the orbit.
        strength: the paper's λ (dimensionless).
        wrap_radius: wrapping radius (m); ``None`` lets the model choose (see EyeModel).
        optimal_length: Hill optimal fibre length l_opt (m); ``None`` = path length at
            primary position.
        f0: maximal isometric force F0 (N); ``None`` = λ × 1.471 N.
        file: source file, used in error messages only.
    """

    name: str
    origin: np.ndarray
    insertion: np.ndarray
    pulley: np.ndarray
    strength: float
    wrap_radius: float | None = None
    optimal_length: float | None = None
    f0: float | None = None
    file: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        f, m = self.file, self.name
        if self.name not in MUSCLES:
            raise ProblemError(f"unknown muscle; expected one of {', '.join(MUSCLES)}", file=f, muscle=m, field="name")
        for key in ("origin", "insertion", "pulley"):
            object.__setattr__(self, key, _vector3(getattr(self, key), file=f, muscle=m, name=key))
        object.__setattr__(self, "strength", _positive(self.strength, file=f, muscle=m, name="strength"))
        for key in ("wrap_radius", "optimal_length", "f0"):
            object.__setattr__(self, key, _positive(getattr(self, key), file=f, muscle=m, name=key, optional=True))
        if np.linalg.norm(self.insertion - self.pulley) < 1e-9:
            raise ProblemError("the insertion coincides with the pulley", file=f, muscle=m, field="pulley")
        if np.linalg.norm(self.insertion) < 1e-9:
            raise ProblemError("the insertion is at the centre of the globe", file=f, muscle=m, field="insertion")

    def __eq__(self, other):
        if not isinstance(other, Muscle):
            return NotImplemented
        return (self.name, self.strength, self.wrap_radius, self.optimal_length, self.f0) == (
            other.name, other.strength, other.wrap_radius, other.optimal_length, other.f0
        ) and all(np.array_equal(getattr(self, k), getattr(other, k)) for k in ("origin", "insertion", "pulley"))

    __hash__ = None  # mutable numpy fields: not hashable

    def moved(self, **points) -> "Muscle":
        """A copy with some of origin / insertion / pulley replaced (m)."""
        return dataclasses.replace(self, **points)


@dataclass(frozen=True)
class EyeModel:
    """Globe, muscles and model switches.

    Args:
        name: short name of the anatomy (e.g. ``kim2020``).
        mass: globe mass M (kg).
        radius: globe radius R (m).
        muscles: the six muscles, in the order LR, MR, SR, IR, SO, IO.
        wrap_mode: ``"insertion"`` (default): each muscle wraps on a sphere of radius
            |insertion| (SEE++'s virtual globe radius) unless it sets ``wrap_radius``;
            ``"eyeball"``: every insertion is projected radially onto the globe of
            radius R, the paper's perfect sphere.
        strength_mode: ``"moment"`` (default): λ scales the columns of G (Eq. 4–5) and a
            force F_i stands for a tension λ_i F_i; ``"capacity"``: G holds physical
            moment arms, F_i is the tension and λ only scales F0.
        source: the problem file, if any.
        provenance: free text on where the data come from.
    """

    name: str
    mass: float
    radius: float
    muscles: tuple[Muscle, ...]
    wrap_mode: str = "insertion"
    strength_mode: str = "moment"
    source: str | None = field(default=None, compare=False)
    provenance: str = field(default="", compare=False)

    def __post_init__(self):
        f = self.source
        object.__setattr__(self, "mass", _positive(self.mass, file=f, muscle=None, name="mass"))
        object.__setattr__(self, "radius", _positive(self.radius, file=f, muscle=None, name="radius"))
        if self.wrap_mode not in WRAP_MODES:
            raise ProblemError(f"expected one of {', '.join(WRAP_MODES)}, got {self.wrap_mode!r}", file=f, field="wrap_mode")
        if self.strength_mode not in STRENGTH_MODES:
            raise ProblemError(
                f"expected one of {', '.join(STRENGTH_MODES)}, got {self.strength_mode!r}", file=f, field="strength_mode"
            )
        names = [m.name for m in self.muscles]
        for name in names:
            if names.count(name) > 1:
                raise ProblemError("muscle defined twice", file=f, muscle=name)
        missing = [n for n in MUSCLES if n not in names]
        if missing:
            raise ProblemError("muscle missing; all six are needed", file=f, muscle=missing[0])
        ordered = tuple(self.muscles[names.index(n)] for n in MUSCLES)
        object.__setattr__(self, "muscles", ordered)
        for m, r in zip(ordered, self.wrap_radii):
            if np.linalg.norm(m.pulley) <= r:
                raise ProblemError(
                    f"the pulley lies inside the globe (|pulley| = {np.linalg.norm(m.pulley) * 1e3:.3f} mm "
                    f"<= wrapping radius {r * 1e3:.3f} mm)",
                    file=f, muscle=m.name, field="pulley",
                )

    # --- derived quantities -------------------------------------------------------
    @property
    def inertia(self) -> float:
        """Moment of inertia of a uniform solid sphere, (2/5) M R² (kg·m²)."""
        return 0.4 * self.mass * self.radius**2

    @property
    def wrap_radii(self) -> np.ndarray:
        """Wrapping radius of each muscle (m), shape (6,)."""
        out = []
        for m in self.muscles:
            if self.wrap_mode == "eyeball":
                out.append(self.radius)
            elif m.wrap_radius is not None:
                out.append(m.wrap_radius)
            else:
                out.append(float(np.linalg.norm(m.insertion)))
        return np.array(out)

    @property
    def strengths(self) -> np.ndarray:
        """λ of each muscle, shape (6,)."""
        return np.array([m.strength for m in self.muscles])

    @property
    def f0(self) -> np.ndarray:
        """Maximal isometric force of each muscle (N), shape (6,)."""
        return np.array([m.f0 if m.f0 is not None else m.strength * F0_PER_STRENGTH_N for m in self.muscles])

    @property
    def column_scale(self) -> np.ndarray:
        """Factor applied to each column of G: λ in ``moment`` mode, 1 in ``capacity`` mode."""
        return self.strengths if self.strength_mode == "moment" else np.ones(len(self.muscles))

    @property
    def tension_scale(self) -> np.ndarray:
        """Physical tension per unit of F_i (N/N): λ in ``moment`` mode, 1 in ``capacity``."""
        return self.column_scale

    def points(self, key: str) -> np.ndarray:
        """Stacked origins, insertions or pulleys (m), shape (6, 3)."""
        return np.stack([getattr(m, key) for m in self.muscles])

    def replace(self, **changes) -> "EyeModel":
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)
