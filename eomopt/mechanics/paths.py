"""Muscle paths over a wrap sphere, lengths, moment arms and the moment matrix G.

Each path runs origin → via points → pulley (all fixed to the orbit), then from the
pulley P to the insertion p on the globe, wrapping over a sphere of radius r and centre
c fixed to the globe — the path OpenSim's ``WrapSphere`` computes. In the plane through
c, P and p, with a = P − c, b = p − c, d₁ = |a|, d₂ = |b| (d₂ ≥ r: the insertion lies
on or outside the sphere), γ = ∠(a, b) and βᵢ = arccos(r / dᵢ):

* wrapping (γ > β₁ + β₂, i.e. the straight segment p–P enters the sphere): straight
  from P to the tangent point T₁, along the great circle to the tangent point T₂, and
  straight from T₂ to p. Its length from P is

      l = √(d₁² − r²) + r (γ − β₁ − β₂) + √(d₂² − r²);

* not wrapping (γ ≤ β₁ + β₂): the straight segment, l = |P − p|.

At γ = β₁ + β₂ the arc has zero length and both give the same length and direction, so
lengths and moments are continuous through the transition. The total length adds the
orbit-fixed part (origin → via points → pulley).

The globe is one rigid body carrying the insertion and the sphere, and the sphere's
contact forces pass through c, so the moment of a unit tension about the globe centre
(the frame origin) is that of the tension where the path leaves the globe, E × u with
E = T₁ (wrapping) or p (straight) and u the unit direction from E towards P. By the
envelope theorem this is exactly −∂l/∂θ for a rotation θ of the globe about any axis
through its centre.

The paper's tangent-point model (Assumption 4) is the special case d₂ = r (β₂ = 0, T₂
= p): in ``insertion`` and ``eyeball`` wrap modes the insertion is taken onto its
sphere (:attr:`EyeModel.wrap_insertions`), in ``sphere`` mode it stays where it is.

:func:`wrap_paths` is the kernel, vectorised over any leading batch dimensions;
:func:`muscle_geometry` (one orientation) and :func:`batch_geometry` (N orientations)
apply it to a model. Insertion, pulley and centre in a line with the insertion opposite
the pulley (the wrapping plane undefined, the moment discontinuous) is refused with a
:class:`ProblemError` naming the muscle and the orientation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from eomopt.errors import InputError, ProblemError
from eomopt.mechanics.orientation import Orientation, as_orientation
from eomopt.model.eye import COLLINEAR_SINE, EyeModel
from eomopt.model.muscles import MUSCLES


@dataclass(frozen=True)
class WrapPaths:
    """Result of :func:`wrap_paths`; every array has the inputs' batch shape ``B`` in front (SI units).

    Attributes:
        lengths: path length (m), shape B: the fixed part plus pulley → insertion.
        arms: moment of a unit tension about the frame origin (m = N·m/N), shape B + (3,).
        wrapping: True where the path wraps over the sphere, shape B.
        tangent_points: where the path leaves the globe towards the pulley, T₁ (m); the
            insertion where the path is straight, shape B + (3,).
        arc_starts: where the path meets the sphere coming from the insertion, T₂ (m); the
            insertion where it lies on the sphere or the path is straight, shape B + (3,).
        directions: unit direction of pull on the globe, from the tangent point towards
            the pulley, shape B + (3,).
        arc_angles: angle of the great-circle arc γ − β₁ − β₂ (rad), 0 where straight, shape B.
        degenerate: insertion, pulley and centre in a line with the path wrapping (the
            wrapping plane undefined); the other arrays are NaN there, shape B.
    """

    lengths: np.ndarray
    arms: np.ndarray
    wrapping: np.ndarray
    tangent_points: np.ndarray
    arc_starts: np.ndarray
    directions: np.ndarray
    arc_angles: np.ndarray
    degenerate: np.ndarray


#: Insertions within this many units of rounding of their sphere count as on it.
_ON_SPHERE_ULPS = 16


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(v * v, axis=-1))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis: numpy's own formula, component by component.

    The same products and differences as ``np.cross`` (so the same bits), without its
    axis juggling, which costs more than the arithmetic on a few vectors (a simulation
    evaluates six paths thousands of times).
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def wrap_paths(pulleys, insertions, radii, centres=None, fixed_lengths=None) -> WrapPaths:
    """Paths from pulleys to insertions over wrap spheres, vectorised (see the module docstring).

    Every argument broadcasts against the others over the leading batch dimensions B
    (e.g. N orientations × A anatomies × 6 muscles).

    Args:
        pulleys: last orbit-fixed point of each path P (m), shape B + (3,).
        insertions: insertion p in the orbit frame, at the current orientation (m), shape
            B + (3,); on or outside its sphere (|p − c| ≥ r; a point inside by rounding
            counts as on it).
        radii: wrap-sphere radius r (m), shape B.
        centres: wrap-sphere centre c at the current orientation (m), shape B + (3,);
            default the frame origin.
        fixed_lengths: length of the orbit-fixed part, origin → via points → pulley (m),
            shape B; default 0.

    Returns:
        WrapPaths.
    """
    P = np.asarray(pulleys, dtype=float)
    p = np.asarray(insertions, dtype=float)
    r = np.asarray(radii, dtype=float)
    c = np.zeros(3) if centres is None else np.asarray(centres, dtype=float)
    fixed = 0.0 if fixed_lengths is None else np.asarray(fixed_lengths, dtype=float)
    shape = np.broadcast_shapes(P.shape[:-1], p.shape[:-1], r.shape, c.shape[:-1], np.shape(fixed))
    P, p, c = (np.broadcast_to(x, shape + (3,)) for x in (P, p, c))
    r = np.broadcast_to(r, shape)

    a, b = P - c, p - c
    d1, d2 = _norm(a), _norm(b)
    normal = _cross(a, b)
    s = _norm(normal)
    gamma = np.arctan2(s, np.sum(a * b, axis=-1))
    t1 = np.sqrt(np.maximum(d1 * d1 - r * r, 0.0))  # tangent lengths
    # An insertion put on its sphere (|p − c| = r up to rounding) is on it: without this the
    # square root would turn a rounding error of 1e-16 r into a tangent of 1e-8 r.
    on_sphere = d2 <= r * (1.0 + _ON_SPHERE_ULPS * np.finfo(float).eps)
    t2 = np.where(on_sphere, 0.0, np.sqrt(np.maximum(d2 * d2 - r * r, 0.0)))
    beta1 = np.arctan2(t1, r)
    beta2 = np.arctan2(t2, r)
    arc = gamma - beta1 - beta2
    wrapping = arc > 0
    degenerate = wrapping & (s < COLLINEAR_SINE * d1 * d2)

    with np.errstate(invalid="ignore", divide="ignore"):
        e1 = a / d1[..., None]
        n_hat = normal / s[..., None]
        e2 = _cross(n_hat, e1)  # in the plane, towards the insertion
        phi2 = (gamma - beta2)[..., None]
        T1 = c + r[..., None] * (np.cos(beta1)[..., None] * e1 + np.sin(beta1)[..., None] * e2)
        T2 = c + r[..., None] * (np.cos(phi2) * e1 + np.sin(phi2) * e2)
    w = wrapping[..., None]
    exit_point = np.where(w, T1, p)
    arc_start = np.where(w, T2, p)
    leg = np.where(wrapping, t1 + t2 + r * arc, _norm(P - p))
    towards = P - exit_point
    u = towards / _norm(towards)[..., None]
    arms = _cross(exit_point, u)
    lengths = leg + fixed
    arc_angles = np.where(wrapping, arc, 0.0)
    if degenerate.any():
        bad = degenerate[..., None]
        lengths = np.where(degenerate, np.nan, lengths)
        arms, exit_point, arc_start, u = (np.where(bad, np.nan, x) for x in (arms, exit_point, arc_start, u))
        arc_angles = np.where(degenerate, np.nan, arc_angles)
    return WrapPaths(lengths=lengths, arms=arms, wrapping=wrapping, tangent_points=exit_point,
                     arc_starts=arc_start, directions=u, arc_angles=arc_angles, degenerate=degenerate)


@dataclass(frozen=True)
class MuscleGeometry:
    """Paths of the six muscles at one orientation (SI units).

    Attributes:
        arms: unscaled moment arm per unit tension about the world axes x, y, z
            (m = N·m/N), shape (3, 6): −∂l/∂θ for a rotation θ about each axis.
        G: moment matrix (N·m per unit F), ``arms`` times the column scale, shape (3, 6).
        lengths: path length origin → via points → pulley → (tangent point → arc →)
            insertion (m), shape (6,).
        wrapping: True where the muscle wraps on its sphere, shape (6,).
        insertions: insertion points the paths use, in the orbit frame (m), shape (6, 3).
        tangent_points: where each muscle leaves the globe towards its pulley (m); the
            insertion when the path is straight, shape (6, 3).
        arc_starts: where each muscle meets its sphere coming from the insertion (m); the
            insertion when it lies on the sphere or the path is straight, shape (6, 3).
        directions: unit direction of pull on the globe, from the tangent point towards
            the pulley, shape (6, 3).
        radii: wrap-sphere radius of each muscle (m), shape (6,).
    """

    arms: np.ndarray
    G: np.ndarray
    lengths: np.ndarray
    wrapping: np.ndarray
    insertions: np.ndarray
    tangent_points: np.ndarray
    arc_starts: np.ndarray
    directions: np.ndarray
    radii: np.ndarray


@dataclass(frozen=True)
class BatchGeometry:
    """Paths of the six muscles at N orientations, stacked (SI units).

    Attributes:
        rotations: the N orientations (a scipy Rotation holding N rotations).
        arms: moment arms about the world axes (m), shape (N, 3, 6).
        G: moment matrices (N·m per unit F), shape (N, 3, 6).
        moment_arms: −∂l/∂(yaw, pitch, roll) (m), shape (N, 3, 6) (see :func:`moment_arms`).
        lengths: path lengths (m), shape (N, 6).
        wrapping: shape (N, 6).
        insertions, tangent_points, arc_starts, directions: shape (N, 6, 3) (see MuscleGeometry).
        radii: wrap-sphere radii (m), shape (6,).
    """

    rotations: Rotation
    arms: np.ndarray
    G: np.ndarray
    moment_arms: np.ndarray
    lengths: np.ndarray
    wrapping: np.ndarray
    insertions: np.ndarray
    tangent_points: np.ndarray
    arc_starts: np.ndarray
    directions: np.ndarray
    radii: np.ndarray

    def __len__(self) -> int:
        return self.lengths.shape[0]


def _as_rotations(orientations) -> Rotation:
    """N orientations as one scipy Rotation: a Rotation (single or stacked), a sequence of
    Orientations / Rotations / Fick triples, or an (N, 3) array of Fick angles in degrees."""
    if isinstance(orientations, Rotation):
        return orientations if not orientations.single else Rotation.concatenate([orientations])
    if isinstance(orientations, Orientation):
        return Rotation.concatenate([orientations.rotation])
    if isinstance(orientations, np.ndarray):
        from eomopt.arrays import real_array

        angles = real_array(orientations, "orientations")  # real floats and integers only
        if angles.ndim == 1:
            angles = angles[None, :]
        if angles.ndim != 2 or angles.shape[1] != 3:
            raise InputError(f"orientations must be an (N, 3) array of Fick angles in degrees, got "
                             f"{orientations.shape}")
        if not len(angles):
            return Rotation.from_quat(np.empty((0, 4)))  # an empty batch: an empty result
        return Rotation.concatenate([Orientation.from_fick(*row).rotation for row in angles.tolist()])
    try:
        items = list(orientations)
    except TypeError:
        raise InputError(f"orientations must be a sequence of orientations or an (N, 3) array of Fick angles "
                         f"in degrees, got {type(orientations).__name__}") from None
    if not items:
        return Rotation.from_quat(np.empty((0, 4)))
    return Rotation.concatenate([as_orientation(o).rotation for o in items])


def _fick_text(rot: Rotation) -> str:
    y, p, r = Orientation(rot).fick()
    return f"(yaw, pitch, roll) = ({y:.6g}, {p:.6g}, {r:.6g}) deg"


def _geometry_arrays(model: EyeModel, rotations: Rotation) -> tuple[WrapPaths, np.ndarray]:
    """The kernel on a model at N orientations, and the insertions it used; arrays have (N, 6) in front."""
    rot = rotations.as_matrix()  # (N, 3, 3)
    insertions = np.einsum("nij,mj->nmi", rot, model.wrap_insertions)
    centres = np.einsum("nij,mj->nmi", rot, model.wrap_centres)
    paths = wrap_paths(model.points("pulley")[None], insertions, model.wrap_radii[None], centres,
                       model.fixed_lengths[None])
    if paths.degenerate.any():
        n, i = np.argwhere(paths.degenerate)[0]
        raise ProblemError(
            f"insertion, pulley and wrap-sphere centre are in a line at orientation {_fick_text(rotations[int(n)])}"
            " (the insertion diametrically opposite the pulley): the wrapping plane, and so the moment, is "
            "undefined there", file=model.source, muscle=MUSCLES[int(i)],
        )
    return paths, insertions


def fick_axes(rotations: Rotation) -> np.ndarray:
    """Instantaneous world axes of the Fick coordinates (yaw, pitch, roll), shape (N, 3, 3), axes as columns.

    With R = R_z(θ) R_x(φ) R_y(ψ): ∂R/∂θ Rᵀ, ∂R/∂φ Rᵀ, ∂R/∂ψ Rᵀ are the cross-product
    matrices of ẑ, R_z(θ) x̂ and R_z(θ) R_x(φ) ŷ.
    """
    angles = np.atleast_2d(rotations.as_euler("ZXY"))
    yaw, pitch = angles[:, 0], angles[:, 1]
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    out = np.zeros((len(angles), 3, 3))
    out[:, 2, 0] = 1.0
    out[:, 0, 1], out[:, 1, 1] = cy, sy
    out[:, 0, 2], out[:, 1, 2], out[:, 2, 2] = -sy * cp, cy * cp, sp
    return out


def batch_geometry(model: EyeModel, orientations) -> BatchGeometry:
    """Paths of the six muscles at N orientations, stacked (see :class:`BatchGeometry`).

    Args:
        model: the eye model.
        orientations: a stacked scipy Rotation, a sequence of Orientations, Rotations or
            Fick triples (deg), or an (N, 3) array of Fick angles in degrees.

    Raises:
        ProblemError: at some orientation a muscle's insertion, pulley and sphere centre
            are in a line (names the muscle and the orientation).
    """
    rotations = _as_rotations(orientations)
    paths, insertions = _geometry_arrays(model, rotations)
    arms = np.swapaxes(paths.arms, 1, 2)  # (N, 3, 6)
    coord = np.einsum("nak,nam->nkm", fick_axes(rotations), arms)
    return BatchGeometry(
        rotations=rotations, arms=arms, G=arms * model.column_scale, moment_arms=coord, lengths=paths.lengths,
        wrapping=paths.wrapping, insertions=insertions, tangent_points=paths.tangent_points,
        arc_starts=paths.arc_starts, directions=paths.directions, radii=model.wrap_radii,
    )


def muscle_geometry(model: EyeModel, orientation=None) -> MuscleGeometry:
    """Moment arms, moment matrix and path lengths at ``orientation`` (default primary).

    Args:
        model: the eye model.
        orientation: an Orientation, a scipy Rotation or Fick angles in degrees.

    Raises:
        ProblemError: insertion, pulley and sphere centre of a muscle are in a line there.
    """
    rotations = Rotation.concatenate([as_orientation(orientation).rotation])
    paths, insertions = _geometry_arrays(model, rotations)
    arms = paths.arms[0].T.copy()
    return MuscleGeometry(
        arms=arms, G=arms * model.column_scale[None, :], lengths=paths.lengths[0], wrapping=paths.wrapping[0],
        insertions=insertions[0], tangent_points=paths.tangent_points[0], arc_starts=paths.arc_starts[0],
        directions=paths.directions[0], radii=model.wrap_radii,
    )


def moment_matrix(model: EyeModel, orientation=None) -> np.ndarray:
    """The moment matrix G (N·m per unit force), shape (3, 6), columns LR, MR, SR, IR, SO, IO."""
    return muscle_geometry(model, orientation).G


def path_lengths(model: EyeModel, orientation=None) -> np.ndarray:
    """Path lengths of the six muscles (m), shape (6,), in the order LR, MR, SR, IR, SO, IO."""
    return muscle_geometry(model, orientation).lengths


def moment_arms(model: EyeModel, orientation=None) -> np.ndarray:
    """Moment arms about the Fick coordinates, −∂l/∂(yaw, pitch, roll) (m), shape (3, 6).

    Rows yaw, pitch, roll (angles in rad); columns LR, MR, SR, IR, SO, IO. Each row is
    the projection of the moment of a unit tension on that coordinate's instantaneous
    joint axis (ẑ, R_z(θ) x̂, R_z(θ) R_x(φ) ŷ), the convention of OpenSim's
    ``computeMomentArm`` for a joint whose coordinates are the Fick angles. Unscaled by
    λ in either strength mode. At primary position the rows are the x (pitch), y (roll)
    and z (yaw) rows of :attr:`MuscleGeometry.arms`, reordered.
    """
    rot = as_orientation(orientation).rotation
    arms = muscle_geometry(model, rot).arms
    return fick_axes(Rotation.concatenate([rot]))[0].T @ arms
