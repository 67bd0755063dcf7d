r"""How the results depend on the amplitude of the motion, which the paper does not give.

The paper's trajectory is "constant angular acceleration for 0.1 second"; the angle is
eomopt's assumption (10°). What depends on it:

* the torque T = I α with α = 2θ/t², hence every force, tension, net force and
  stiffness, which scale linearly with θ (without Hill bounds);
* the off-axis rotation a set that cannot balance T leaves: with frozen geometry
  θ_off = r_⊥ t²/(2I) and r_⊥ ∝ |T| ∝ θ, so θ_off = k θ with k = |r_⊥|/|T| independent of
  θ; with the geometry following the eye k drifts slowly with θ;
* whether passive (Hill) tensions are negligible: they grow exponentially with the
  stretch, the active tensions linearly with θ.

What does not: which sets balance a motion (cones are invariant under scaling), the sign
of every residual, the *ratio* of its components (e.g. y/z for SO+IR), co-contraction and
every relative margin.

:func:`amplitude_study` simulates the SO+IR depression at several amplitudes, finds the
amplitude at which the paper's 0.86° clockwise about z would follow (Brent's method on
the simulation; and θ = 0.86°/k from the static slope k), and converts the paper's own
torque figure (T_z = 4.8e-8 N·m, Fig. 8) into the amplitude it implies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from eomopt.mechanics.motions import DEFAULT_ANGLE_DEG
from eomopt.model.eye import EyeModel
from eomopt.model.paper_data import ADDUCTION_TZ_NM, SO_IR_RESIDUAL_Z_DEG, TRAJECTORY_DURATION_S
from eomopt.paper.simulation import offaxis, simulate_case, static_offaxis, trajectory_angle_deg

#: Amplitudes (deg in 0.1 s) at which the SO+IR depression is simulated for the report.
AMPLITUDES_DEG = (1.0, 2.0, 5.0, 10.0, 15.0, 20.0)
#: The case whose residual the paper quantifies.
CASE = "depression-SO+IR"


@dataclass(frozen=True)
class AmplitudeStudy:
    """The SO+IR depression residual as a function of the amplitude (one anatomy).

    Attributes:
        amplitudes_deg: simulated amplitudes θ (deg in 0.1 s), shape (n,).
        offaxis_deg: simulated off-axis rotation at the end (deg, x, y, z), shape (n, 3).
        static_slope: off-axis rotation per degree of amplitude from the static residual at
            primary position (deg/deg, x, y, z), shape (3,).
        amplitude_for_paper_deg: amplitude at which the simulation gives |z| = 0.86°
            (NaN when none in the bracket searched).
        static_amplitude_for_paper_deg: 0.86° / |static z slope|.
        paper_torque_amplitude_deg: the amplitude the paper's T_z = 4.8e-8 N·m implies.
        offaxis_at_paper_torque_deg: the off-axis rotation (x, y, z, deg) at that amplitude,
            from the static slope.
    """

    amplitudes_deg: np.ndarray
    offaxis_deg: np.ndarray
    static_slope: np.ndarray
    amplitude_for_paper_deg: float
    static_amplitude_for_paper_deg: float
    paper_torque_amplitude_deg: float
    offaxis_at_paper_torque_deg: np.ndarray

    def at(self, amplitude_deg: float) -> np.ndarray:
        """Simulated off-axis rotation (deg) at one of the studied amplitudes."""
        k = int(np.flatnonzero(np.isclose(self.amplitudes_deg, amplitude_deg))[0])
        return self.offaxis_deg[k]

    @property
    def static_yz_ratio(self) -> float:
        """|y| / |z| of the static residual at primary position: exactly independent of the amplitude."""
        return float(abs(self.static_slope[1] / self.static_slope[2]))

    @property
    def yz_ratio(self) -> np.ndarray:
        """|y| / |z| of the simulated residual rotation at each amplitude (amplitude-free to first order)."""
        return np.abs(self.offaxis_deg[:, 1]) / np.abs(self.offaxis_deg[:, 2])


def amplitude_study(model: EyeModel, *, amplitudes_deg=AMPLITUDES_DEG, known: dict | None = None,
                    bracket_deg=(1.0, 60.0), xtol_deg: float = 1e-3, formulation="nnls",
                    load: str = "inertial") -> AmplitudeStudy:
    """Simulate SO+IR depression at each amplitude and solve for the paper's 0.86°.

    Args:
        model: the eye model.
        amplitudes_deg: amplitudes to report.
        known: already simulated results {amplitude_deg: SimulationResult} to re-use.
        bracket_deg: bracket of the root search on |z(θ)| = 0.86°.
        xtol_deg: absolute tolerance of the root (deg of amplitude).
        formulation: the force rule (``nnls`` or a Formulation, e.g. eomopt.paper.rules.TwoAxes); the
            static slope is nnls's when the rule is nnls, else the simulated slope at small amplitude.
        load: the simulations' load (``inertial`` or ``orbital``; the static slope is at rest, where
            the orbit adds no torque).
    """
    known = dict(known or {})
    amps = np.asarray(amplitudes_deg, dtype=float)

    def off(theta: float) -> np.ndarray:
        if theta not in known:
            known[theta] = simulate_case(model, CASE, formulation, angle_deg=theta, output_points=2, load=load)
        return offaxis(known[theta])

    table = np.array([off(float(a)) for a in amps])
    target = abs(SO_IR_RESIDUAL_Z_DEG)
    if formulation == "nnls":
        slope = static_offaxis(model, CASE, angle_deg=DEFAULT_ANGLE_DEG) / DEFAULT_ANGLE_DEG
    else:  # the frozen-geometry slope of another rule: its simulated off-axis rotation at the smallest amplitude
        slope = table[0] / amps[0]
    lo, hi = bracket_deg
    f = lambda theta: abs(off(float(theta))[2]) - target  # noqa: E731
    try:
        root = brentq(f, lo, hi, xtol=xtol_deg) if f(lo) < 0 < f(hi) else float("nan")
    except ValueError:
        root = float("nan")
    static_root = target / abs(slope[2]) if slope[2] != 0 else float("nan")
    paper_theta = trajectory_angle_deg(ADDUCTION_TZ_NM, model.inertia, TRAJECTORY_DURATION_S)
    return AmplitudeStudy(amps, table, slope, float(root), float(static_root), paper_theta, slope * paper_theta)
