r"""The load a force problem asks the muscles to carry: inertial, orbital or hold.

The orbit's tissues resist a rotation of the globe away from primary position. With θ the
rotation vector from primary (rad, orbit frame) and ω the angular velocity (rad/s), the
tissues put the restoring torque

.. math::  T_{orbit}(θ, ω) = -k_p θ - k_c |θ|^2 θ - k_v ω \quad (N·m)

on the globe. Its elastic part is the gradient of the energy
E(θ) = ½ k_p |θ|² + ¼ k_c |θ|⁴ (J): T_elastic = −∇E. The muscles must deliver whatever the
orbit and the motion ask for, so the *target torque* of a force problem under each load is

* ``inertial`` (the paper's): T = I α, the torque of the motion alone;
* ``orbital``: T = I α + k_p θ + k_c |θ|² θ + k_v ω, the motion against the orbit;
* ``hold`` (static fixation): T = k_p θ + k_c |θ|² θ, the orbit's elastic torque at that gaze.

The *load torque* recorded in rows (``load_{x,y,z}_Nm``) is the orbit's part,
k_p θ + k_c |θ|² θ (+ k_v ω for ``orbital``): the torque the muscles deliver on top of the
motion's (zero for ``inertial``).

Parameters (N·m/rad, N·m/rad³, N·m·s/rad) come from the model (a problem file's ``[orbit]``
table or an OpenSim model's ``SpringGeneralizedForce``), else the defaults below, which are
those of the UPAT OpenSim eye model (Filip, Stanev & Moustakas 2018, arXiv:1807.07332, read
in the bundled ``.osim`` files). The stiffness measured in awake humans, about 1 g/deg
(Collins et al. 1981, IOVS 20:652; 0.52–1.26 g/deg, Simonsz et al. 1986, Arch Ophthalmol
104:1495), is about three times UPAT's k_p; eomopt's physiological problem uses the
measured value (docs/physiology.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eomopt.errors import InputError

#: The loads, in the order tables list them.
LOADS = ("inertial", "orbital", "hold")
#: Default linear orbital stiffness k_p (N·m/rad): UPAT eye model (0.33 g/deg at r = 12 mm).
DEFAULT_STIFFNESS_NM_PER_RAD = 2.225e-3
#: Default cubic orbital stiffness k_c (N·m/rad³): UPAT eye model's .osim (the arXiv text prints 10× more).
DEFAULT_CUBIC_NM_PER_RAD3 = 3.453e-3
#: Default orbital viscosity k_v (N·m·s/rad): UPAT eye model.
DEFAULT_VISCOSITY_NMS_PER_RAD = 2e-3
#: One gram-force per degree at a 12 mm globe radius, in N·m/rad (9.80665e-3 N × 0.012 m × 180/π).
G_PER_DEG_NM_PER_RAD = 9.80665e-3 * 0.012 * 180.0 / np.pi


def parse_load(value) -> str:
    """A load name (``inertial``, ``orbital``, ``hold``), lower case; InputError otherwise."""
    key = str(value).strip().lower() if value is not None else ""
    if key not in LOADS:
        raise InputError(f"--load: expected one of {', '.join(LOADS)}, got {value!r}")
    return key


@dataclass(frozen=True)
class OrbitalTissue:
    """The orbit's passive restoring torque −k_p θ − k_c |θ|² θ − k_v ω.

    Args:
        stiffness: k_p (N·m/rad), >= 0.
        cubic: k_c (N·m/rad³), >= 0.
        viscosity: k_v (N·m·s/rad), >= 0.
    """

    stiffness: float = DEFAULT_STIFFNESS_NM_PER_RAD
    cubic: float = DEFAULT_CUBIC_NM_PER_RAD3
    viscosity: float = DEFAULT_VISCOSITY_NMS_PER_RAD

    def __post_init__(self):
        for name in ("stiffness", "cubic", "viscosity"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InputError(f"orbital {name} must be a number >= 0, got {value!r}") from None
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"orbital {name} must be a finite number >= 0, got {value!r}")
            object.__setattr__(self, name, value)

    @classmethod
    def of(cls, model) -> "OrbitalTissue":
        """The model's orbital parameters, each defaulting to UPAT's (module docstring)."""
        get = lambda name, default: default if getattr(model, name, None) is None else getattr(model, name)  # noqa: E731
        return cls(get("orbital_stiffness", DEFAULT_STIFFNESS_NM_PER_RAD),
                   get("orbital_cubic_stiffness", DEFAULT_CUBIC_NM_PER_RAD3),
                   get("orbital_damping", DEFAULT_VISCOSITY_NMS_PER_RAD))

    def energy(self, rotvec) -> float:
        """Elastic energy E(θ) = ½ k_p |θ|² + ¼ k_c |θ|⁴ (J) at rotation vector θ (rad)."""
        s = float(np.dot(rotvec, rotvec))
        return 0.5 * self.stiffness * s + 0.25 * self.cubic * s * s

    def elastic(self, rotvec) -> np.ndarray:
        """∇E = k_p θ + k_c |θ|² θ (N·m): what the muscles must deliver to hold θ (rad)."""
        th = np.asarray(rotvec, dtype=float)
        return (self.stiffness + self.cubic * float(th @ th)) * th

    def restoring(self, rotvec, omega) -> np.ndarray:
        """The tissues' torque on the globe, −k_p θ − k_c |θ|² θ − k_v ω (N·m)."""
        return -self.elastic(rotvec) - self.viscosity * np.asarray(omega, dtype=float)


def load_torque(load: str, tissue: OrbitalTissue, rotvec, omega=None) -> np.ndarray:
    """The orbit's part of the target torque (N·m) under ``load`` (module docstring).

    Args:
        load: ``inertial``, ``orbital`` or ``hold``.
        tissue: the orbit's parameters.
        rotvec: rotation vector θ from primary (rad), shape (3,).
        omega: angular velocity ω (rad/s), shape (3,); None = at rest (``orbital`` only).
    """
    load = parse_load(load)
    if load == "inertial":
        return np.zeros(3)
    out = tissue.elastic(rotvec)
    if load == "orbital" and omega is not None:
        out = out + tissue.viscosity * np.asarray(omega, dtype=float)
    return out
