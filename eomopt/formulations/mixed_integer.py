"""Mixed-integer muscle selection (solved through cvxpy with SCIP or HiGHS).

Both formulations add one binary z_i per muscle, "muscle i is recruited", with
lower_i <= F_i <= lower_i + (U_i − lower_i) z_i: a muscle not recruited carries exactly
its passive (Hill lower-bound) force, zero without Hill bounds. U_i is the Hill upper
bound when bounds are on and a big-M (1e3 times the problem's force scale) otherwise.
"""

from __future__ import annotations

import numpy as np

from eomopt.formulations.base import Formulation, register


@register
class Cardinality(Formulation):
    r"""MIQP: min ‖F‖² s.t. G F = T, lower <= F <= lower + (U − lower)∘z, Σ z_i <= k, z ∈ {0,1}⁶.

    The least-squares forces among muscle sets of at most k muscles (k default 3).
    """

    name, kind = "cardinality", "miqp"

    def objective(self, problem, forces):
        """‖F‖² (N²)."""
        return float(forces @ forces)


@register
class FewestMuscles(Formulation):
    r"""MILP: min Σ z_i s.t. G F = T, lower <= F <= lower + (U − lower)∘z, z ∈ {0,1}⁶; then polish.

    The smallest muscle set that balances T. The forces the MILP returns are arbitrary
    within its set, so they are replaced by the ``l2`` forces on the chosen support
    (solved by Clarabel); the objective reported is the number of recruited muscles.
    """

    name, kind = "fewest-muscles", "milp"

    def objective(self, problem, forces):
        """Number of muscles pulling above their passive force (lower bound)."""
        from eomopt.solvers.result import SUPPORT_RTOL

        forces = np.asarray(forces)
        top = float(np.max(np.abs(forces))) if np.all(np.isfinite(forces)) else 0.0
        return float(np.sum(forces - problem.effective_lower > SUPPORT_RTOL * top)) if top > 0 else 0.0
