r"""Static optimisation with muscle physiology: minimise activations, not forces.

With a rigid tendon each muscle's tension at its current length l is (Thelen 2003 curves,
:mod:`eomopt.mechanics.hill`)

.. math::  t_i = F0_i \, (a_i f_L(\tilde l_i) + f_{PE}(\tilde l_i)) = p_i + c_i a_i,
           \qquad a_{min} \le a_i \le 1 ,

with p_i = F0_i f_PE (the passive force) and c_i = F0_i f_L (the active capacity), both in
units of F. These are the Hill bounds of the force problem: p = ``lower`` and
p + c = ``upper`` (build the problem with ``hill=True``); without Hill bounds each muscle is
taken at optimal length (f_L = 1, f_PE = 0: p = 0, c = F0, so ``physiological`` is
``activation`` with F <= F0). At fixed geometry the tension is
affine in the activation a, so G t = T becomes

.. math::  (G \operatorname{diag}(c))\, a = T - G p ,

and the formulations are QPs in a:

* ``physiological``: min Σ a_i² (OpenSim's static optimisation with
  ``use_muscle_physiology``, exponent 2). Program: variable a, R = √2 I, r = 0, bounds
  [a_min, 1] — an ``activation`` program with f0 = 1, which the exact engine solves and
  certifies.
* ``physiological-tonic``: min Σ (a_i − a_0)², a tonic level a_0 the activations deviate
  from (co-contraction at rest that fades when a muscle is unloaded down to a_min).
  Program: R = √2 I, r = √2 a_0 1. Its minimiser lies inside the box, which the exact
  engine's formulations (targets at or below the lower bound) cannot express: it goes to
  the general QP backends (Clarabel by default) and is certified by eomopt's own dual bound,
  like every QP.

Switched-off muscles (and a muscle whose tendon is slack, c_i = 0) have a_i = 0 and carry
no tension. The forces read back are the tensions t (units of F); :meth:`activations`
recovers a from them.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.errors import FormulationError
from eomopt.formulations.base import Formulation
from eomopt.formulations.params import Interval, Param
from eomopt.formulations.physiology_defaults import TONIC_ACTIVATION
from eomopt.formulations.program import Program
from eomopt.model.muscles import MUSCLES, N_MUSCLES

_SQRT2 = math.sqrt(2.0)
#: Activations this close to a bound are put on it (dimensionless; far below any physiological meaning).
SNAP = 1e-12
#: Variable labels of the activations.
ACTIVATION_LABELS = tuple(f"a_{m}" for m in MUSCLES)


def muscle_curves(problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p, c, free): passive force p (units of F), active capacity c (units of F) and the muscles whose
    activation is free (active and c > 0).

    With Hill bounds, p = lower and c = upper − lower (the curves at the current length). A muscle
    without a finite upper bound (no Hill bounds) is taken at optimal length: f_L = 1, f_PE = 0, so
    p = lower (0) and c = F0 (the problem's ``f0``).
    """
    passive = problem.effective_lower
    upper = problem.effective_upper
    capacity = np.where(np.isfinite(upper), upper - passive, problem.f0)
    capacity = np.where(problem.active, capacity, 0.0)
    return passive, capacity, problem.active & (capacity > 0)


class Physiological(Formulation):
    r"""min Σ a_i² s.t. G (p + c ∘ a) = T, a_min <= a <= 1 (module docstring).

    Args:
        a_min: lowest activation a_min (dimensionless, 0 <= a_min < 1); default 0.
    """

    name, kind = "physiological", "qp"
    #: In the activations a its program is the exact kernel's ``activation`` program with f0 = 1.
    kernel = "activation"
    parameters = {"a_min": Param(Interval(0.0, 0.99), 0.0, "1", "lowest activation of an active muscle")}
    #: The tonic level a_0 the activations deviate from (0 here).
    tonic = 0.0

    def _a0(self) -> float:
        return self.tonic

    def program(self, problem):
        passive, capacity, free = muscle_curves(problem)
        A = problem.G * capacity[None, :]
        b = problem.torque - problem.G @ passive
        lower = np.where(free, self.a_min, 0.0)
        upper = np.where(free, 1.0, 0.0)
        r = np.where(free, _SQRT2 * self._a0(), 0.0)
        return Program(q=np.zeros(N_MUSCLES), A=A, b=b, lower=lower, upper=upper, R=_SQRT2 * np.eye(N_MUSCLES),
                       r=r, kind="qp", labels=ACTIVATION_LABELS)

    def forces(self, problem, x) -> np.ndarray:
        """Tensions t = p + c a (units of F) of the free muscles, 0 for the others.

        Activations within :data:`SNAP` of a bound are put on it: a solver's round-off there
        (1e-17 where a = 0 is the only answer) would otherwise count against the torque
        residual of a zero torque, which is relative to the forces themselves.
        """
        passive, capacity, free = muscle_curves(problem)
        a = np.asarray(x[:N_MUSCLES], dtype=float)
        lo = np.where(free, self.a_min, 0.0)
        a = np.where(np.abs(a - lo) <= SNAP, lo, np.where(np.abs(a - 1.0) <= SNAP, 1.0, a))
        a = np.clip(a, lo, 1.0)
        return np.where(free, passive + capacity * a, 0.0)

    def force_boxes(self, problem):
        passive, capacity, free = muscle_curves(problem)
        return [(np.where(free, passive + self.a_min * capacity, 0.0), np.where(free, passive + capacity, 0.0))]

    def activations(self, problem, forces) -> np.ndarray:
        """a = (t − p) / c of the free muscles (dimensionless), 0 for the others."""
        passive, capacity, free = muscle_curves(problem)
        return np.where(free, (np.asarray(forces, dtype=float) - passive) / np.where(free, capacity, 1.0), 0.0)

    def objective(self, problem, forces):
        """Σ (a_i − a_0)² over the six muscles (dimensionless; a fixed muscle has a_i = 0)."""
        passive, capacity, free = muscle_curves(problem)
        a = self.activations(problem, forces)
        d = np.where(free, a - self._a0(), -self._a0())
        return float(d @ d)


class PhysiologicalTonic(Physiological):
    r"""min Σ (a_i − a_0)² s.t. G (p + c ∘ a) = T, a_min <= a <= 1 (module docstring).

    Args:
        a0: tonic activation a_0 (dimensionless, 0 <= a_0 <= 1). The default is calibrated on
            the bundled ``upat-physiological`` problem to the lateral rectus' tension at primary
            gaze (docs/physiology.md; :func:`eomopt.analysis.physiology.calibrate_tonic`).
        a_min: lowest activation (dimensionless).
    """

    name = "physiological-tonic"
    #: min Σ (a − a_0)² is no objective code of the exact kernel: a general QP solver (Clarabel).
    kernel = None
    parameters = {
        "a0": Param(Interval(0.0, 1.0), TONIC_ACTIVATION, "1", "tonic activation a_0 the activations deviate from"),
        **Physiological.parameters,
    }

    def __init__(self, **params):
        super().__init__(**params)
        if self.a0 < self.a_min:
            raise FormulationError(f"PhysiologicalTonic: a0 must be >= a_min ({self.a_min:g}), got {self.a0!r}")

    def _a0(self) -> float:
        return self.a0
