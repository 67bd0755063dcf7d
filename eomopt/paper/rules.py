r"""The force rules of the paper's two-muscle motions, side by side.

With two muscles the three torque rows G F = T have no exact solution, and what is left
over depends on the rule that picks F; the paper does not say which it used. Three rules:

* ``nnls``: F ≥ 0 minimising ‖G F − T‖ (eomopt's default for a set that cannot balance);
* ``two axes``: the two torque rows the paper's text refers to solved exactly with the two
  muscles, G_{xy,S} F_S = T_{xy} (:class:`TwoAxes`): for depression by SO+IR the x row
  (the motion) and the y row ("the y-directional torque has zero sum", Fig. 10); for
  elevation by SR+IO the same rows (Fig. 4a). The residual is then along z only;
* ``Eq. 9 literal, paper's units``: F = B⁺ (T; α) with B = (G; A) in mg·mm/s² and
  mg·mm²/s² (:func:`eomopt.paper.checks_tables.eq9_readings`), static at primary position.

The first two are simulated with the geometry following the eye (10° in 0.1 s); the third
is the static prediction θ_off = r_⊥ t²/(2I).
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.formulations.base import FORCE_LABELS, Formulation
from eomopt.formulations.program import Program
from eomopt.model.muscles import N_MUSCLES

#: The torque rows (x, y) the paper's text refers to for its two-muscle motions.
TWO_AXES = (0, 1)
#: Rule names, in the order the report shows them.
RULE_NNLS, RULE_TWO_AXES, RULE_LITERAL = "nnls", "two axes", "Eq. 9 literal (paper's units)"
RULES = (RULE_NNLS, RULE_TWO_AXES, RULE_LITERAL)
#: The literal reading's key in eq9_readings.
LITERAL_READING = "literal B⁺, the paper's units (mg·mm/s², mg·mm²/s²)"


class TwoAxes(Formulation):
    r"""Exact on the torque rows x and y only: min ‖F‖² s.t. G_{xy} F = T_{xy}, muscles outside the set at 0.

    A two-muscle set makes G_{xy,S} square, so F_S = G_{xy,S}⁻¹ T_{xy}; the z row is left as it
    falls. No sign constraint (a negative tension is reported ``bounds_violated`` by the checks).
    Program (closed form): min ‖F‖² s.t. G_{xy} F = T_{xy}, inactive muscles fixed at 0.
    """

    name, kind = "two-axes", "closed-form"
    exact_torque = False

    def program(self, problem):
        on = np.asarray(problem.active, dtype=bool)
        rows = list(TWO_AXES)
        return Program(q=np.zeros(N_MUSCLES), A=problem.G[rows], b=problem.torque[rows],
                       lower=np.where(on, -np.inf, 0.0), upper=np.where(on, np.inf, 0.0),
                       R=math.sqrt(2.0) * np.eye(N_MUSCLES), r=np.zeros(N_MUSCLES), kind="closed-form",
                       labels=FORCE_LABELS)

    def objective(self, problem, forces):
        """‖F‖² (N²)."""
        return float(np.dot(forces, forces))


def two_axes_forces(G: np.ndarray, torque: np.ndarray, subset) -> np.ndarray:
    """F (units of F, shape (6,)) solving the x and y torque rows exactly with the two muscles of ``subset``."""
    idx = list(subset)
    if len(idx) != 2:
        raise ValueError(f"the two-axes rule needs two muscles, got {len(idx)}")
    F = np.zeros(N_MUSCLES)
    F[idx] = np.linalg.solve(np.asarray(G)[np.ix_(list(TWO_AXES), idx)], np.asarray(torque)[list(TWO_AXES)])
    return F


__all__ = ["LITERAL_READING", "RULES", "RULE_LITERAL", "RULE_NNLS", "RULE_TWO_AXES", "TWO_AXES", "TwoAxes",
           "two_axes_forces"]
