"""Muscle paths and the moment-arm matrix G at any eye orientation.

Tangent-point model (the paper's Assumption 4). The insertion turns with the globe; the
pulley and the origin stay fixed to the orbit. Each muscle lies in the plane through the
globe centre, the insertion p and the pulley P. With wrapping radius r, d = |P|,
γ = ∠(p, P) and β = arccos(r / d) (the angle of the tangent point from P):

* wrapping (γ > β): the muscle follows the great circle from p to the tangent point T,
  then a straight line T → P. Per unit tension its moment is r n̂ with
  n̂ = (p × P) / |p × P|, oriented so that it pulls p towards P; its length is
  l = r (γ − β) + √(d² − r²) + |O − P|.
* not wrapping (γ ≤ β): a straight line p → P, moment p × (P − p)/|P − p|, length
  l = |P − p| + |O − P|.

At γ = β both give the same moment and length, so G is continuous through the transition,
and in both regimes the moment arm about a unit axis a equals −∂l/∂θ_a.

The insertion is taken on its wrapping sphere: with the default wrapping radius
|insertion| nothing changes; with another radius (``wrap_mode = "eyeball"`` or a
``wrap_radius`` field) the insertion is projected radially onto that sphere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eomopt.mechanics.orientation import as_orientation
from eomopt.model.eye import EyeModel


@dataclass(frozen=True)
class MuscleGeometry:
    """Paths of the six muscles at one orientation (SI units).

    Attributes:
        arms: unscaled moment arm per unit tension (m = N·m/N), shape (3, 6).
        G: moment matrix (N·m per unit F), ``arms`` times the column scale, shape (3, 6).
        lengths: path length origin → pulley → tangent point → insertion (m), shape (6,).
        wrapping: True where the muscle wraps on the globe, shape (6,).
        insertions: insertion points in the orbit frame (m), shape (6, 3).
        tangent_points: where each muscle leaves the globe (m), shape (6, 3).
    """

    arms: np.ndarray
    G: np.ndarray
    lengths: np.ndarray
    wrapping: np.ndarray
    insertions: np.ndarray
    tangent_points: np.ndarray


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def muscle_geometry(model: EyeModel, orientation=None) -> MuscleGeometry:
    """Moment arms, moment matrix and path lengths at ``orientation`` (default primary).

    Args:
        model: the eye model.
        orientation: an Orientation, a scipy Rotation or Fick angles in degrees.
    """
    rot = as_orientation(orientation).rotation
    radii = model.wrap_radii
    arms = np.empty((3, 6))
    lengths = np.empty(6)
    wrapping = np.empty(6, dtype=bool)
    insertions = np.empty((6, 3))
    tangents = np.empty((6, 3))
    for i, (m, r) in enumerate(zip(model.muscles, radii)):
        p = r * _unit(rot.apply(m.insertion))
        P, O = m.pulley, m.origin
        d = np.linalg.norm(P)
        tail = np.linalg.norm(O - P)
        cos_gamma = np.clip(p @ P / (r * d), -1.0, 1.0)
        gamma = np.arccos(cos_gamma)
        beta = np.arccos(r / d)
        normal = np.cross(p, P)
        insertions[i] = p
        if gamma > beta and np.linalg.norm(normal) > 0:
            n_hat = _unit(normal)
            arms[:, i] = r * n_hat
            lengths[i] = r * (gamma - beta) + np.sqrt(d * d - r * r) + tail
            wrapping[i] = True
            # T lies in the plane, at angle beta from P, on the insertion's side.
            e1 = P / d
            e2 = _unit(np.cross(e1, n_hat))
            tangents[i] = r * (np.cos(beta) * e1 + np.sin(beta) * e2)
        else:
            arms[:, i] = np.cross(p, _unit(P - p))
            lengths[i] = np.linalg.norm(P - p) + tail
            wrapping[i] = False
            tangents[i] = p
    G = arms * model.column_scale[None, :]
    return MuscleGeometry(arms, G, lengths, wrapping, insertions, tangents)


def moment_matrix(model: EyeModel, orientation=None) -> np.ndarray:
    """The moment matrix G (N·m per unit force), shape (3, 6), columns LR, MR, SR, IR, SO, IO."""
    return muscle_geometry(model, orientation).G


def path_lengths(model: EyeModel, orientation=None) -> np.ndarray:
    """Path lengths of the six muscles (m), shape (6,)."""
    return muscle_geometry(model, orientation).lengths
