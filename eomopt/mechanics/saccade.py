r"""Motion profiles of a simulated eye rotation: the paper's constant acceleration and a saccade.

A profile gives the angle φ(t) (rad) about the motion axis, its velocity φ'(t) (rad/s) and
acceleration φ''(t) (rad/s²), from rest at t = 0.

* ``constant`` (the paper's, section IV): φ'' = α, φ = ½ α t² (10° in 0.1 s: peak velocity
  200 °/s at the end, no deceleration).
* ``saccade``: a human saccade of amplitude A from the *main sequence*. Its peak velocity
  V_p(A) is interpolated linearly through the measured horizontal saccades, 213, 352 and
  455 °/s at 5°, 15° and 30° (Hopf et al. 2018, PLoS One 13:e0204008, n = 100), from
  (0°, 0 °/s), up to the saturation of 502 °/s at 40° and beyond (Collewijn, Erkelens &
  Steinman 1988, J Physiol 404:157). Its velocity has the symmetric bell shape

  .. math::  φ'(t) = V_p \, (4 s (1 - s))^{p}, \qquad s = t / D,\ 0 \le s \le 1,

  with p = :data:`SHAPE_EXPONENT` = 1.25: peak-to-mean velocity ratio
  Q = 1 / (4^p B(p+1, p+1)) = 1.60, so the duration is D = Q A / V_p. A 10° saccade then
  peaks at 282.5 °/s and lasts 56.7 ms, inside the 45–60 ms the main sequence gives
  (about 280–330 °/s and 45–60 ms, interpolated from the two sources above). The
  exponent is a kinematic choice (minimum jerk, p = 2, Q = 1.875, would make the 10°
  saccade last 66 ms); no force is fitted to it. The angle is φ = A I_s(p+1, p+1) (the
  regularised incomplete beta function), the acceleration
  φ'' = (V_p / D) 4 p (1 − 2 s) (4 s (1 − s))^{p−1}: zero at onset and at the end,
  largest (3.1 V_p / D for p = 1.25) at s = (1 − 1/√(2p − 1)) / 2 = 0.09. After D the eye is at rest at A.

All angles inside are in radians (degrees only in the main-sequence constants, whose names
say so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import beta, betainc

from eomopt.errors import InputError

#: The motion profiles (:func:`constant_profile`, :func:`saccade_profile`).
PROFILES = ("constant", "saccade")
#: Main sequence of horizontal saccades: (amplitude deg, peak velocity deg/s). Hopf et al. 2018
#: (5°, 15°, 30°; means of 100 subjects) and the saturation of Collewijn et al. 1988 (40° and more).
MAIN_SEQUENCE_DEG = ((0.0, 0.0), (5.0, 213.0), (15.0, 352.0), (30.0, 455.0), (40.0, 502.0))
#: Exponent p of the saccade's velocity shape (4 s (1 − s))^p (dimensionless; module docstring).
SHAPE_EXPONENT = 1.25


def peak_velocity_deg_s(amplitude_deg: float) -> float:
    """Main-sequence peak velocity (deg/s) of a saccade of ``amplitude_deg`` (deg > 0), saturating at 40°."""
    a = float(amplitude_deg)
    if not (math.isfinite(a) and a > 0):
        raise InputError(f"saccade amplitude must be a positive number of degrees, got {amplitude_deg!r}")
    amps, vels = zip(*MAIN_SEQUENCE_DEG)
    return float(np.interp(a, amps, vels))


def peak_to_mean(p: float = SHAPE_EXPONENT) -> float:
    """Q = peak velocity / mean velocity of the shape (4 s (1 − s))^p: 1 / (4^p B(p+1, p+1))."""
    return 1.0 / (4.0**p * float(beta(p + 1.0, p + 1.0)))


@dataclass(frozen=True)
class MotionProfile:
    """φ(t), φ'(t), φ''(t) of a motion from rest (module docstring).

    Attributes:
        kind: ``constant`` or ``saccade``.
        amplitude: φ at the end of the motion (rad): ½ α T for ``constant`` over T, A for ``saccade``.
        duration: the motion's own duration (s): the simulated time for ``constant``, D for ``saccade``.
        accel: α (rad/s²) of ``constant``; the largest acceleration of ``saccade``.
        peak_velocity: largest φ' (rad/s).
    """

    kind: str
    amplitude: float
    duration: float
    accel: float
    peak_velocity: float
    exponent: float = SHAPE_EXPONENT

    def _s(self, t):
        return np.clip(np.asarray(t, dtype=float) / self.duration, 0.0, 1.0)

    def angle(self, t):
        """φ(t) (rad)."""
        t = np.asarray(t, dtype=float)
        if self.kind == "constant":
            return 0.5 * self.accel * t**2
        p = self.exponent
        return self.amplitude * betainc(p + 1.0, p + 1.0, self._s(t))

    def velocity(self, t):
        """φ'(t) (rad/s)."""
        t = np.asarray(t, dtype=float)
        if self.kind == "constant":
            return self.accel * t
        s = self._s(t)
        return self.peak_velocity * (4.0 * s * (1.0 - s)) ** self.exponent

    def acceleration(self, t):
        """φ''(t) (rad/s²)."""
        t = np.asarray(t, dtype=float)
        if self.kind == "constant":
            return np.full_like(t, self.accel)
        s = self._s(t)
        p = self.exponent
        inside = (np.asarray(t) > 0) & (np.asarray(t) < self.duration)
        u = 4.0 * s * (1.0 - s)
        with np.errstate(divide="ignore", invalid="ignore"):
            out = self.peak_velocity / self.duration * 4.0 * p * (1.0 - 2.0 * s) * np.where(u > 0, u, 1.0) ** (p - 1)
        return np.where(inside, out, 0.0)


def constant_profile(accel: float, duration: float) -> MotionProfile:
    """The paper's constant acceleration α (rad/s²) over ``duration`` (s)."""
    return MotionProfile("constant", 0.5 * accel * duration**2, duration, accel, accel * duration)


def saccade_profile(amplitude_deg: float, exponent: float = SHAPE_EXPONENT) -> MotionProfile:
    """A main-sequence saccade of ``amplitude_deg`` (deg) (module docstring)."""
    vp = math.radians(peak_velocity_deg_s(amplitude_deg))
    amp = math.radians(float(amplitude_deg))
    duration = peak_to_mean(exponent) * amp / vp
    p = exponent
    s_star = 0.5 - 0.5 / math.sqrt(2.0 * p - 1.0) if p > 1 else 0.0  # where φ'' is largest
    u = 4 * s_star * (1 - s_star)
    peak_acc = vp / duration * 4 * p * (1 - 2 * s_star) * u ** (p - 1) if p > 1 else vp / duration * 4 * p
    return MotionProfile("saccade", amp, duration, peak_acc, vp, exponent)
