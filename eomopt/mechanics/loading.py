r"""Internal loading of the globe: tensions, net force, co-contraction, tension stiffness.

Tension. The variable F_i of the paper's Eq. 5 is a *scaled* force. In the default
``moment`` strength mode λ_i scales the columns of G, so muscle i pulls with the physical
tension t_i = λ_i F_i (N); in ``capacity`` mode G holds the physical moment arms and
t_i = F_i (:attr:`EyeModel.tension_scale`). F0 (N) bounds the tension, not F.

Direction of pull. A muscle hands the globe its tension where it leaves the globe, at
the tangent point E_i (the insertion when the path is straight), towards its pulley P_i:

.. math::  u_i = (P_i - E_i) / \lVert P_i - E_i \rVert .

For a wrapped muscle the frictionless arc also presses on the globe, but the arc is a
massless free body: the pull t_i u_i at E_i, the globe's contact forces and the pull at
the insertion sum to zero, so the muscle's total force on the globe is t_i u_i, and its
moment about the centre is E_i × t_i u_i (the contact forces point through the centre).

Net force. The force the muscles put on the globe,

.. math::  f = \sum_i t_i u_i \quad (N),

is what the orbit must bear to keep the centre in place (the paper's Assumption 1); its
components answer the paper's translational claims (Fig. 4: the arrangement "keeps the
eyeball from translation along the x-axis").

Co-contraction. With τ_i = g_i F_i the moment of muscle i (N·m),

.. math::

    c_\tau = 1 - \frac{\lVert \sum_i \tau_i \rVert}{\sum_i \lVert \tau_i \rVert}, \qquad
    c_f = 1 - \frac{\lVert \sum_i t_i u_i \rVert}{\sum_i t_i} .

Both lie in [0, 1] by the triangle inequality: 0 when every muscle's moment (pull)
points the same way — pure load sharing —, approaching 1 when they cancel — the paper's
"fighting", antagonistic internal loading. c_τ is the fraction of the moments the muscles
produce that they spend against each other (Σ‖τ_i‖ = ‖T‖ / (1 − c_τ)); NaN when no muscle
pulls. Both are independent of the torque's magnitude (tensions scale with it).

Tension stiffness. Hold the tensions fixed (the muscle as a force source; the Thelen
active force–length curve is flat at optimal length, f_L'(1) = 0, so near primary
position a muscle adds no stiffness of its own to first order). Turning the globe by a
small rotation vector δ (applied in the orbit frame on top of the orientation R) changes
the muscles' torque τ(δ) = G(exp(δ) R) F; its Jacobian J = −∂τ/∂δ (N·m/rad) is not
symmetric when τ ≠ 0, and its symmetric part

.. math::  K = \tfrac12 (J + J^\top) = \frac{\partial^2}{\partial\delta^2} \sum_i t_i\, l_i(\exp(\delta) R)

is the Hessian of the tensions' potential Σ t_i l_i (moment arm = −∂l/∂θ): the
*tension-induced rotational stiffness*; the rest of J is ½ [τ]× (the torque turning
with the globe). A rotation δ away raises that potential by
½ δᵀ K δ; positive eigenvalues resist it, negative ones help it. K scales with the
tensions. Computed by central differences of G with step h (error O(h²)).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from eomopt.mechanics.orientation import as_orientation
from eomopt.mechanics.paths import MuscleGeometry, muscle_geometry
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import MUSCLES, N_MUSCLES

log = logging.getLogger(__name__)

_AXES = "xyz"
#: Step (rad) of the central differences of :func:`tension_stiffness`.
STIFFNESS_STEP_RAD = 1e-5


def pull_directions(model: EyeModel, tangent_points) -> np.ndarray:
    """Unit direction of pull on the globe of each muscle, tangent point → pulley, shape (6, 3).

    Args:
        model: the eye model (its pulleys, fixed to the orbit).
        tangent_points: where each path leaves the globe (m), shape (6, 3)
            (:attr:`MuscleGeometry.tangent_points`).
    """
    d = model.points("pulley") - np.asarray(tangent_points, dtype=float)
    return d / np.linalg.norm(d, axis=1)[:, None]


def tensions(model: EyeModel, forces) -> np.ndarray:
    """Physical tensions t = tension_scale ∘ F (N), shape (6,)."""
    return np.asarray(forces, dtype=float) * model.tension_scale


@dataclass(frozen=True)
class InternalLoading:
    """What the muscles' forces do to the globe besides turning it (SI units).

    Attributes:
        tensions_N: physical tension t_i of each muscle (N), shape (6,).
        directions: unit direction of pull u_i, shape (6, 3).
        moments_Nm: moment τ_i = g_i F_i of each muscle (N·m), shape (3, 6).
        f0_N: maximal isometric force F0 of each muscle (N), shape (6,).
    """

    tensions_N: np.ndarray
    directions: np.ndarray
    moments_Nm: np.ndarray
    f0_N: np.ndarray

    @property
    def net_force_N(self) -> np.ndarray:
        """f = Σ t_i u_i, the force on the globe (N), shape (3,)."""
        return self.tensions_N @ self.directions

    @property
    def tension_total_N(self) -> float:
        """Σ t_i (N)."""
        return float(np.sum(self.tensions_N))

    @property
    def cocontraction_torque(self) -> float:
        """c_τ = 1 − |Σ τ_i| / Σ |τ_i| (dimensionless), NaN when nothing pulls."""
        total = float(np.sum(np.linalg.norm(self.moments_Nm, axis=0)))
        if not (total > 0 and np.isfinite(total)):
            return float("nan")
        return float(min(max(1.0 - np.linalg.norm(self.moments_Nm.sum(axis=1)) / total, 0.0), 1.0))

    @property
    def cocontraction_force(self) -> float:
        """c_f = 1 − |Σ t_i u_i| / Σ |t_i| (dimensionless), NaN when nothing pulls."""
        total = float(np.sum(np.abs(self.tensions_N)))
        if not (total > 0 and np.isfinite(total)):
            return float("nan")
        return float(min(max(1.0 - np.linalg.norm(self.net_force_N) / total, 0.0), 1.0))

    @property
    def exceeds_f0(self) -> np.ndarray:
        """Muscles whose tension exceeds F0, bool (6,)."""
        with np.errstate(invalid="ignore"):
            return np.asarray(self.tensions_N > self.f0_N, dtype=bool)

    def row(self) -> dict:
        """Table columns ``tension_{m}_N``, ``net_force_{a}_N``, ``net_force_N``, ``tension_total_N``,
        ``cocontraction_torque``, ``cocontraction_force``, ``exceeds_f0`` (see eomopt.tables)."""
        out = {f"tension_{m}_N": float(t) for m, t in zip(MUSCLES, self.tensions_N)}
        net = self.net_force_N
        out.update({f"net_force_{a}_N": float(v) for a, v in zip(_AXES, net)})
        out.update(net_force_N=float(np.linalg.norm(net)), tension_total_N=self.tension_total_N,
                   cocontraction_torque=self.cocontraction_torque, cocontraction_force=self.cocontraction_force,
                   exceeds_f0=bool(self.exceeds_f0.any()))
        return out


def internal_loading(model: EyeModel, forces, geometry: MuscleGeometry | None = None,
                     orientation=None) -> InternalLoading:
    """Tensions, pull directions and moments of the forces F at an orientation.

    Args:
        model: the eye model.
        forces: F of Eq. 5 (units of F, see the module docstring), shape (6,); NaN allowed.
        geometry: the muscle geometry at the orientation (computed when not given).
        orientation: used only when ``geometry`` is not given (default primary).
    """
    forces = np.asarray(forces, dtype=float).reshape(N_MUSCLES)
    if geometry is None:
        geometry = muscle_geometry(model, orientation)
    return InternalLoading(tensions(model, forces), pull_directions(model, geometry.tangent_points),
                           np.asarray(geometry.G) * forces[None, :], model.f0)


def warn_if_exceeds_f0(loading: InternalLoading, where: str) -> bool:
    """Log a warning naming each muscle whose tension exceeds F0; True when one does."""
    over = np.flatnonzero(loading.exceeds_f0)
    if len(over):
        log.warning("%s: tension above F0 for %s (the model's forces are then not physiological; "
                    "the status does not say so)", where,
                    ", ".join(f"{MUSCLES[i]} {loading.tensions_N[i]:.4g} N > F0 {loading.f0_N[i]:.4g} N"
                              for i in over))
    return bool(len(over))


def torque_jacobian(model: EyeModel, forces, orientation=None, *, step: float = STIFFNESS_STEP_RAD) -> np.ndarray:
    """J = −∂τ/∂δ (N·m/rad) with τ(δ) = G(exp(δ) R) F at fixed F, shape (3, 3); J[:, b] = −∂τ/∂δ_b."""
    rot = as_orientation(orientation).rotation
    forces = np.asarray(forces, dtype=float).reshape(N_MUSCLES)
    J = np.empty((3, 3))
    for b in range(3):
        e = np.zeros(3)
        e[b] = step
        plus = muscle_geometry(model, Rotation.from_rotvec(e) * rot).G @ forces
        minus = muscle_geometry(model, Rotation.from_rotvec(-e) * rot).G @ forces
        J[:, b] = -(plus - minus) / (2.0 * step)
    return J


def tension_stiffness(model: EyeModel, forces, orientation=None, *, step: float = STIFFNESS_STEP_RAD) -> np.ndarray:
    """K = ½ (J + Jᵀ) (N·m/rad), the tension-induced rotational stiffness (module docstring), shape (3, 3)."""
    J = torque_jacobian(model, forces, orientation, step=step)
    return 0.5 * (J + J.T)
