"""The eye model: globe, six muscles and the model switches, all in SI units.

A problem file (mm, g) or an OpenSim model is turned into an :class:`EyeModel` (m, kg)
by :func:`eomopt.model.problem_file.load_problem`; every check lives here, in
``__post_init__``, so that a model built in Python is validated the same way.

Stated ranges (SI; anything outside is refused with a :class:`ProblemError` naming the
file, the muscle and the field, so that no number can overflow or underflow the
mechanics downstream):

=====================================  ===========================  ==============
field                                  range                        unit
=====================================  ===========================  ==============
point coordinates (origin, insertion,  each \\|x\\| <= 1               m
pulley, via points, wrap centre)
globe radius, wrap radius,             1e-6 … 1                     m
optimal length
tendon slack length                    0 … 1                        m
globe mass                             1e-6 … 1                     kg
moment of inertia                      1e-15 … 1                    kg·m²
strength λ                             1e-6 … 1e6                   1
f0                                     1e-6 … 1e4                   N
pennation angle                        0 … < π/2                    rad
orbital stiffness / damping / cubic    0 … 1                        N·m/rad, N·m·s/rad, N·m/rad³
=====================================  ===========================  ==============
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from eomopt.errors import ProblemError
from eomopt.model.muscles import MUSCLES


def _frozen_array(method):
    """A property computed once per model (models are immutable); each access returns a copy.

    The path kernel reads these arrays at every evaluation of a simulation; recomputing
    them from the muscles each time cost as much as the geometry itself. A copy (a few
    hundred ns) keeps callers free to modify what they get, and scipy, whose Rotation.apply
    refuses read-only buffers, working.
    """
    key = f"_cached_{method.__name__}"

    def get(self):
        value = self.__dict__.get(key)
        if value is None:
            value = np.asarray(method(self))
            self.__dict__[key] = value  # a frozen dataclass: bypass its __setattr__, as functools.cached_property does
        return value.copy()

    get.__doc__ = method.__doc__
    return property(get)


#: Maximal isometric force of a muscle of strength 1 (N), 150 gf (docs/conventions.md §4).
F0_PER_STRENGTH_N = 1.471

WRAP_MODES = ("insertion", "eyeball", "sphere")
STRENGTH_MODES = ("moment", "capacity")

#: Largest absolute coordinate of any point (m).
POSITION_LIMIT_M = 1.0
#: Allowed ranges (low, high) of the scalar fields, SI units.
LENGTH_RANGE_M = (1e-6, 1.0)
TENDON_RANGE_M = (0.0, 1.0)
MASS_RANGE_KG = (1e-6, 1.0)
INERTIA_RANGE_KGM2 = (1e-15, 1.0)
STRENGTH_RANGE = (1e-6, 1e6)
F0_RANGE_N = (1e-6, 1e4)
GAIN_RANGE = (0.0, 1.0)

#: An insertion, a pulley and the wrap-sphere centre count as "in a line" (the wrapping
#: plane undefined, the moment discontinuous) when the sine of the angle between
#: insertion and pulley seen from the centre is below this, with the two on opposite
#: sides. Such geometry is refused at load and at any orientation reached.
COLLINEAR_SINE = 1e-6
#: An insertion closer to its wrap-sphere centre than radius × (1 − this) lies inside it.
ON_SPHERE_RTOL = 1e-9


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
    if np.max(np.abs(arr)) > POSITION_LIMIT_M:
        raise ProblemError(
            f"expected coordinates within ±{POSITION_LIMIT_M:g} m of the globe centre, got "
            f"({', '.join(f'{v:.6g}' for v in arr)}) m", file=file, muscle=muscle, field=name,
        )
    return arr


def _number(value, *, file, muscle, name, optional=False, low=None, high=None, unit="", high_open=False):
    """A finite number in [low, high] (``high_open``: [low, high)); ``None`` allowed when optional."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ProblemError(f"expected a number, got {value!r}", file=file, muscle=muscle, field=name)
    value = float(value)
    if not math.isfinite(value):
        u = f" {unit}" if unit else ""
        allowed = "" if low is None or high is None else \
            f" from {low:g}{u} to {'below ' if high_open else ''}{high:g}{u}"
        raise ProblemError(f"expected a finite number{allowed}, got {value}", file=file, muscle=muscle, field=name)
    too_high = high is not None and (value >= high if high_open else value > high)
    if (low is not None and value < low) or too_high:
        u = f" {unit}" if unit else ""
        raise ProblemError(
            f"expected a number from {low:g}{u} to {'below ' if high_open else ''}{high:g}{u}, got {value:g}{u}",
            file=file, muscle=muscle, field=name,
        )
    return value


@dataclass(frozen=True, eq=False)
class Muscle:
    """One extraocular muscle in the orbit frame at primary position.

    Args:
        name: one of LR, MR, SR, IR, SO, IO.
        origin: origin on the orbit (m), fixed to the orbit.
        insertion: insertion on the globe at primary position (m); turns with the globe.
        pulley: pulley (trochlea for SO) (m), fixed to the orbit: the last orbit-fixed
            point of the path, from which the muscle runs to the globe.
        strength: the paper's λ (dimensionless).
        wrap_radius: wrapping radius (m); ``None`` lets the model choose (see EyeModel).
        optimal_length: Hill optimal fibre length l_opt (m); ``None`` = path length at
            primary position (less the tendon slack length).
        f0: maximal isometric force F0 (N); ``None`` = λ × 1.471 N.
        via_points: orbit-fixed points between origin and pulley (m), shape (k, 3).
        wrap_centre: centre of the wrap sphere at primary position (m), fixed to the
            globe (it turns with it); ``None`` = the globe centre. Only with
            ``wrap_mode = "sphere"``.
        tendon_slack_length: tendon slack length l_s (m); the rigid tendon takes l_s of
            the path, the fibres the rest. ``None`` = no tendon.
        pennation_angle: pennation at optimal fibre length α₀ (rad); ``None`` = 0.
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
    via_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    wrap_centre: np.ndarray | None = None
    tendon_slack_length: float | None = None
    pennation_angle: float | None = None
    file: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        f, m = self.file, self.name
        if self.name not in MUSCLES:
            raise ProblemError(f"unknown muscle; expected one of {', '.join(MUSCLES)}", file=f, muscle=m, field="name")
        for key in ("origin", "insertion", "pulley"):
            object.__setattr__(self, key, _vector3(getattr(self, key), file=f, muscle=m, name=key))
        if self.wrap_centre is not None:
            object.__setattr__(self, "wrap_centre", _vector3(self.wrap_centre, file=f, muscle=m, name="wrap_centre"))
        try:
            vias = list(self.via_points)
        except TypeError:
            raise ProblemError(f"expected a list of points [[x, y, z], ...], got {self.via_points!r}",
                               file=f, muscle=m, field="via_points") from None
        object.__setattr__(self, "via_points", np.stack(
            [_vector3(v, file=f, muscle=m, name=f"via_points[{k}]") for k, v in enumerate(vias)]
        ) if vias else np.zeros((0, 3)))
        num = dict(file=f, muscle=m)
        object.__setattr__(self, "strength", _number(self.strength, name="strength", low=STRENGTH_RANGE[0],
                                                     high=STRENGTH_RANGE[1], **num))
        for key in ("wrap_radius", "optimal_length"):
            object.__setattr__(self, key, _number(getattr(self, key), name=key, optional=True, low=LENGTH_RANGE_M[0],
                                                  high=LENGTH_RANGE_M[1], unit="m", **num))
        object.__setattr__(self, "f0", _number(self.f0, name="f0", optional=True, low=F0_RANGE_N[0],
                                               high=F0_RANGE_N[1], unit="N", **num))
        object.__setattr__(self, "tendon_slack_length", _number(
            self.tendon_slack_length, name="tendon_slack_length", optional=True, low=TENDON_RANGE_M[0],
            high=TENDON_RANGE_M[1], unit="m", **num))
        object.__setattr__(self, "pennation_angle", _number(
            self.pennation_angle, name="pennation_angle", optional=True, low=0.0, high=math.pi / 2, unit="rad",
            high_open=True, **num))
        if np.linalg.norm(self.insertion - self.pulley) < 1e-9:
            raise ProblemError("the insertion coincides with the pulley", file=f, muscle=m, field="pulley")
        if np.linalg.norm(self.insertion) < 1e-9:
            raise ProblemError("the insertion is at the centre of the globe", file=f, muscle=m, field="insertion")

    @property
    def path_points(self) -> np.ndarray:
        """Orbit-fixed points of the path in order: origin, via points, pulley (m), shape (k + 2, 3)."""
        return np.vstack([self.origin[None, :], self.via_points, self.pulley[None, :]])

    @property
    def fixed_length(self) -> float:
        """Length of the orbit-fixed part of the path, origin → via points → pulley (m)."""
        return float(np.sum(np.linalg.norm(np.diff(self.path_points, axis=0), axis=1)))

    def __eq__(self, other):
        if not isinstance(other, Muscle):
            return NotImplemented
        scalars = ("name", "strength", "wrap_radius", "optimal_length", "f0", "tendon_slack_length", "pennation_angle")
        arrays = ("origin", "insertion", "pulley", "via_points")
        centres = (self.wrap_centre, other.wrap_centre)
        same_centre = (centres[0] is None and centres[1] is None) or (
            None not in centres and np.array_equal(*centres))
        return (all(getattr(self, k) == getattr(other, k) for k in scalars) and same_centre
                and all(np.array_equal(getattr(self, k), getattr(other, k)) for k in arrays))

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
            |insertion| (SEE++'s virtual globe radius) unless it sets ``wrap_radius``,
            and the insertion is taken radially onto that sphere; ``"eyeball"``: every
            insertion is projected radially onto the globe of radius R, the paper's
            perfect sphere; ``"sphere"``: OpenSim's ``WrapSphere`` — each muscle wraps
            on a sphere of radius ``wrap_radius`` (default R) centred at ``wrap_centre``
            (default the globe centre), and the insertion stays where it is, on or
            outside that sphere, the muscle running straight from it to the sphere.
        strength_mode: ``"moment"`` (default): λ scales the columns of G (Eq. 4–5) and a
            force F_i stands for a tension λ_i F_i; ``"capacity"``: G holds physical
            moment arms, F_i is the tension and λ only scales F0.
        moment_of_inertia: globe inertia about any axis through its centre (kg·m²);
            ``None`` = (2/5) M R² (uniform solid sphere).
        orbital_stiffness: passive orbital stiffness k_p (N·m/rad) used by the orbital
            load; ``None`` = eomopt's default (docs/conventions.md §5).
        orbital_damping: passive orbital damping k_v (N·m·s/rad); ``None`` = default.
        orbital_cubic_stiffness: cubic orbital stiffness k_c (N·m/rad³) of the ``orbital`` and
            ``hold`` loads (:mod:`eomopt.mechanics.orbit`); ``None`` = default.
        mirrored: the data are a left eye, mirrored (x → −x) into eomopt's right-eye frame.
        source: the problem file, if any.
        provenance: free text on where the data come from.
    """

    name: str
    mass: float
    radius: float
    muscles: tuple[Muscle, ...]
    wrap_mode: str = "insertion"
    strength_mode: str = "moment"
    moment_of_inertia: float | None = None
    orbital_stiffness: float | None = None
    orbital_damping: float | None = None
    mirrored: bool = False
    orbital_cubic_stiffness: float | None = None
    source: str | None = field(default=None, compare=False)
    provenance: str = field(default="", compare=False)

    def __post_init__(self):
        f = self.source
        num = dict(file=f, muscle=None)
        object.__setattr__(self, "mass", _number(self.mass, name="mass", low=MASS_RANGE_KG[0],
                                                 high=MASS_RANGE_KG[1], unit="kg", **num))
        object.__setattr__(self, "radius", _number(self.radius, name="radius", low=LENGTH_RANGE_M[0],
                                                   high=LENGTH_RANGE_M[1], unit="m", **num))
        object.__setattr__(self, "moment_of_inertia", _number(
            self.moment_of_inertia, name="inertia", optional=True, low=INERTIA_RANGE_KGM2[0],
            high=INERTIA_RANGE_KGM2[1], unit="kg·m²", **num))
        for key, unit in (("orbital_stiffness", "N·m/rad"), ("orbital_damping", "N·m·s/rad"),
                          ("orbital_cubic_stiffness", "N·m/rad³")):
            object.__setattr__(self, key, _number(getattr(self, key), name=key, optional=True, low=GAIN_RANGE[0],
                                                  high=GAIN_RANGE[1], unit=unit, **num))
        if not isinstance(self.mirrored, bool):
            raise ProblemError(f"expected true or false, got {self.mirrored!r}", file=f, field="mirrored")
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
        self._check_geometry()

    def _check_geometry(self):
        """Pulleys outside their spheres; insertions on or outside (sphere mode); no collinear wrap."""
        f = self.source
        for m, r, c, p in zip(self.muscles, self.wrap_radii, self.wrap_centres, self.wrap_insertions):
            if self.wrap_mode != "sphere" and m.wrap_centre is not None:
                raise ProblemError(f"a wrap centre needs wrap_mode = \"sphere\" (the model's is {self.wrap_mode!r})",
                                   file=f, muscle=m.name, field="wrap_centre")
            d_pulley = np.linalg.norm(m.pulley - c)
            if d_pulley <= r:
                raise ProblemError(
                    f"the pulley lies inside the globe (|pulley - centre| = {d_pulley * 1e3:.3f} mm "
                    f"<= wrapping radius {r * 1e3:.3f} mm)",
                    file=f, muscle=m.name, field="pulley",
                )
            if self.wrap_mode == "sphere":
                d_ins = np.linalg.norm(p - c)
                if d_ins < r * (1.0 - ON_SPHERE_RTOL):
                    raise ProblemError(
                        f"the insertion lies inside its wrap sphere (|insertion - centre| = {d_ins * 1e3:.6f} mm "
                        f"< wrapping radius {r * 1e3:.6f} mm); expected it on or outside the sphere",
                        file=f, muscle=m.name, field="insertion",
                    )
                pts = m.path_points
                for k in range(len(pts) - 1):
                    if _segment_distance(c, pts[k], pts[k + 1]) < r:
                        raise ProblemError(
                            "the orbit-fixed part of the path (origin → via points → pulley) passes through the "
                            "wrap sphere; eomopt wraps only the segment from the pulley to the insertion",
                            file=f, muscle=m.name, field="via_points" if len(pts) > 2 else "origin",
                        )
            a, b = m.pulley - c, p - c
            sine = np.linalg.norm(np.cross(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b))
            if sine < COLLINEAR_SINE and a @ b < 0:
                raise ProblemError(
                    "insertion, pulley and wrap-sphere centre are in a line at primary position (the insertion "
                    "diametrically opposite the pulley): the wrapping plane, and so the moment, is undefined; "
                    "move the insertion or the pulley",
                    file=f, muscle=m.name, field="insertion",
                )

    # --- derived quantities -------------------------------------------------------
    @property
    def inertia(self) -> float:
        """Moment of inertia (kg·m²): the file's value, else a uniform solid sphere's (2/5) M R²."""
        if self.moment_of_inertia is not None:
            return self.moment_of_inertia
        return 0.4 * self.mass * self.radius**2

    @_frozen_array
    def wrap_radii(self) -> np.ndarray:
        """Wrapping radius of each muscle (m), shape (6,)."""
        # |insertion| as numpy's axis reduction (not the BLAS dot of a 1-d norm): the same bits as the
        # radii moved_models computes for a whole population at once
        norms = np.linalg.norm(self.points("insertion"), axis=1)
        out = []
        for m, norm in zip(self.muscles, norms.tolist()):
            if self.wrap_mode == "eyeball":
                out.append(self.radius)
            elif m.wrap_radius is not None:
                out.append(m.wrap_radius)
            elif self.wrap_mode == "sphere":
                out.append(self.radius)
            else:
                out.append(norm)
        return np.array(out)

    @_frozen_array
    def wrap_centres(self) -> np.ndarray:
        """Centre of each muscle's wrap sphere at primary position (m), shape (6, 3); turns with the globe."""
        return np.stack([m.wrap_centre if m.wrap_centre is not None else np.zeros(3) for m in self.muscles])

    @_frozen_array
    def wrap_insertions(self) -> np.ndarray:
        """Insertions the paths use at primary position (m), shape (6, 3).

        In ``insertion`` and ``eyeball`` modes each insertion is taken radially onto its
        wrap sphere (the paper's tangent-point model, Assumption 4); in ``sphere`` mode
        it is the insertion itself.
        """
        ins = self.points("insertion")
        if self.wrap_mode == "sphere":
            return ins
        return ins * (self.wrap_radii / np.linalg.norm(ins, axis=1))[:, None]

    @_frozen_array
    def fixed_lengths(self) -> np.ndarray:
        """Length of each path's orbit-fixed part, origin → via points → pulley (m), shape (6,)."""
        return np.array([m.fixed_length for m in self.muscles])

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


def _segment_distance(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance (m) from ``point`` to the segment a–b."""
    ab = b - a
    denom = ab @ ab
    t = 0.0 if denom == 0 else float(np.clip((point - a) @ ab / denom, 0.0, 1.0))
    return float(np.linalg.norm(a + t * ab - point))


#: Relative margin by which an array check of :func:`moved_models` must pass to be trusted;
#: a model closer than this to a threshold is built (and validated) by the dataclasses.
_CLEAR_MARGIN = 1e-6


def moved_models(model: EyeModel, points: np.ndarray, keys: tuple[str, ...] = ("origin", "pulley", "insertion")):
    """Copies of ``model`` with moved muscle points, validated in array form (population sweeps).

    ``points[s, i, j]`` is point ``keys[j]`` of muscle i (LR..IO) of copy s (m), shape
    (S, 6, len(keys), 3). A copy equals ``model.replace(muscles=tuple(m.moved(**...)))``
    field by field, but the checks those dataclasses make on moved points (finite
    coordinates within ±POSITION_LIMIT_M, insertion off the pulley and off the centre,
    pulley outside its wrap sphere, insertion, pulley and centre not in a line) run once
    over all copies. Checks are trusted only when they pass by a relative margin of
    ``_CLEAR_MARGIN``: a copy near any threshold, or failing one, is ``None``, and the
    caller builds it with the dataclasses (which raise the ProblemError that names the
    field). Models in ``sphere`` wrap mode or with wrap centres are never built here.

    Returns:
        list of S models or ``None``.
    """
    pts = np.asarray(points, dtype=float)
    n = pts.shape[0]
    arrays = moved_arrays(model, pts, keys)
    if arrays is None:
        return [None] * n
    ok, radii, wrap_ins, centres, fixed = (arrays[k] for k in ("ok", "wrap_radii", "wrap_insertions",
                                                              "wrap_centres", "fixed_lengths"))
    base = [{k: v for k, v in m.__dict__.items() if not k.startswith("_cached_")} for m in model.muscles]
    state = {k: v for k, v in model.__dict__.items() if not k.startswith("_cached_")}
    out = []
    for s in range(n):
        if not ok[s]:
            out.append(None)
            continue
        muscles = []
        for i, m in enumerate(base):
            new = object.__new__(Muscle)
            new.__dict__.update(m)
            for j, k in enumerate(keys):
                new.__dict__[k] = pts[s, i, j]
            muscles.append(new)
        copy = object.__new__(EyeModel)
        copy.__dict__.update(state)
        copy.__dict__["muscles"] = tuple(muscles)
        copy.__dict__["_cached_fixed_lengths"] = fixed[s].copy()
        copy.__dict__["_cached_wrap_radii"] = radii[s]
        copy.__dict__["_cached_wrap_insertions"] = wrap_ins[s]
        copy.__dict__["_cached_wrap_centres"] = centres
        out.append(copy)
    return out


def moved_arrays(model: EyeModel, points: np.ndarray, keys: tuple[str, ...] = ("origin", "pulley", "insertion")):
    """The array part of :func:`moved_models`: which copies clear every check, and the arrays their models
    would cache, without building them (a population's geometry needs the arrays only).

    Returns:
        None for a model :func:`moved_models` never builds (``sphere`` wrap mode, wrap centres), else a dict:
        ``ok`` (S,) bool, ``pulley`` (S, 6, 3), ``wrap_radii`` (S, 6), ``wrap_insertions`` (S, 6, 3),
        ``wrap_centres`` (6, 3) and ``fixed_lengths`` (S, 6), in m; the arrays of a copy not ``ok`` mean
        nothing.
    """
    pts = np.asarray(points, dtype=float)
    n = pts.shape[0]
    if model.wrap_mode == "sphere" or any(m.wrap_centre is not None for m in model.muscles):
        return None
    full = np.broadcast_to(np.stack([model.points(k) for k in ("origin", "pulley", "insertion")], axis=1),
                           (n, len(MUSCLES), 3, 3)).copy()
    for j, k in enumerate(keys):
        full[:, :, ("origin", "pulley", "insertion").index(k)] = pts[:, :, j]
    pulley, ins = full[:, :, 1], full[:, :, 2]
    lo, hi = 1.0 - _CLEAR_MARGIN, 1.0 + _CLEAR_MARGIN
    ok = np.all(np.isfinite(full), axis=(1, 2, 3)) & np.all(np.abs(full) < POSITION_LIMIT_M * lo, axis=(1, 2, 3))
    d_ins = np.sqrt(np.sum(ins * ins, axis=-1))
    ok &= np.all(np.sqrt(np.sum((ins - pulley) ** 2, axis=-1)) > 1e-9 * hi, axis=1) & np.all(d_ins > 1e-9 * hi, axis=1)
    fixed_r = np.array([np.nan if m.wrap_radius is None else m.wrap_radius for m in model.muscles])
    r = np.full_like(d_ins, model.radius) if model.wrap_mode == "eyeball" else \
        np.where(np.isnan(fixed_r), d_ins, fixed_r)
    d_pulley = np.sqrt(np.sum(pulley * pulley, axis=-1))
    ok &= np.all(d_pulley > r * hi, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        b = ins * (r / d_ins)[..., None]
        cr = np.cross(pulley, b)
        sine = np.sqrt(np.sum(cr * cr, axis=-1)) / (d_pulley * np.sqrt(np.sum(b * b, axis=-1)))
        dot = np.sum(pulley * b, axis=-1)
    ok &= np.all((sine > COLLINEAR_SINE * hi) | (dot > _CLEAR_MARGIN * d_pulley * r), axis=1)
    # the wrap radii, centres and insertions of every copy (EyeModel.wrap_radii, wrap_centres and
    # wrap_insertions: the same element-wise operations and axis reductions, so the same bits)
    radii = np.broadcast_to(np.where(np.isnan(fixed_r), np.linalg.norm(ins, axis=-1), fixed_r), (n, len(MUSCLES)))
    if model.wrap_mode == "eyeball":
        radii = np.full((n, len(MUSCLES)), float(model.radius))
    with np.errstate(invalid="ignore", divide="ignore"):
        wrap_ins = ins * (radii / np.linalg.norm(ins, axis=-1))[..., None]
    centres = np.zeros((len(MUSCLES), 3))
    # EyeModel.fixed_lengths of every copy in one pass: Muscle.fixed_length's reductions along the same
    # (last) axes, so the same bits; a population's geometry reads them for every copy
    fixed = np.stack([np.sum(np.linalg.norm(np.diff(np.concatenate(
        [full[:, i, 0, None], np.broadcast_to(m.via_points, (n, *np.shape(m.via_points))), full[:, i, 1, None]],
        axis=1), axis=1), axis=2), axis=1) for i, m in enumerate(model.muscles)], axis=1)
    return {"ok": ok, "pulley": pulley, "wrap_radii": radii, "wrap_insertions": wrap_ins, "wrap_centres": centres,
            "fixed_lengths": fixed}
