r"""Mixed-integer muscle selection (solved through cvxpy with SCIP or HiGHS).

Both formulations add one binary z_i per muscle, "muscle i is recruited": the program's
variables are (F, z), twelve of them, with the coupling rows

.. math::

    F_i - (U_i - \ell_i)\, z_i \le \ell_i, \qquad \ell_i \le F_i \le U_i, \qquad z_i \in \{0, 1\},

so a muscle not recruited carries exactly its passive (Hill lower-bound) force ℓ_i, zero
without Hill bounds. U_i is the Hill upper bound when bounds are on and a big-M,
:data:`~eomopt.formulations.base.BIG_M` times the problem's force scale, otherwise.
Switched-off muscles have F_i and z_i fixed at 0.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from eomopt.formulations.base import BIG_M, FORCE_LABELS, SUPPORT_RTOL, Formulation, force_scale
from eomopt.formulations.params import Interval, Param
from eomopt.formulations.program import Program, ProgramShape
from eomopt.model.muscles import MUSCLES, N_MUSCLES

_LABELS = FORCE_LABELS + tuple(f"z_{m}" for m in MUSCLES)


def _selection_program(problem, *, R=None, q=None, k: int | None = None, kind: str) -> Program:
    """The (F, z) program with G F = T, the coupling rows and, if k is given, Σ z_i <= k."""
    n = N_MUSCLES
    on = problem.active
    lower = problem.effective_lower
    upper = problem.effective_upper
    big = BIG_M * (force_scale(problem) or 1.0)
    top = np.where(np.isfinite(upper), upper, lower + big)
    top = np.where(on, top, 0.0)
    span = np.maximum(top - lower, 0.0)
    C = np.hstack([np.eye(n), -np.diag(span)])
    d = lower.copy()
    if k is not None:
        C = np.vstack([C, np.concatenate([np.zeros(n), np.ones(n)])])
        d = np.append(d, float(k))
    on_f = on.astype(float)
    return Program.assemble(
        q=np.zeros(2 * n) if q is None else q,
        A=np.hstack([problem.G, np.zeros((3, n))]), b=problem.torque,
        lower=np.concatenate([lower, np.zeros(n)]), upper=np.concatenate([top, on_f]),
        R=R, C=C, d=d, integrality=np.concatenate([np.zeros(n, bool), np.ones(n, bool)]), kind=kind,
        labels=_LABELS,
    )


def _recruited_forces(problem, x) -> np.ndarray:
    """F with every muscle not recruited (z_i < ½) at exactly its passive force."""
    x = np.asarray(x, dtype=float)
    return np.where(x[N_MUSCLES:] > 0.5, x[:N_MUSCLES], problem.effective_lower)


class Cardinality(Formulation):
    r"""MIQP: min ‖F‖² s.t. G F = T, ℓ <= F <= ℓ + (U − ℓ)∘z, Σ z_i <= k, z ∈ {0,1}⁶.

    The least-squares forces among muscle sets of at most k muscles.

    Args:
        k: the largest number of recruited muscles (1 to 6), default 3.
    """

    name, kind = "cardinality", "miqp"
    parameters = {"k": Param(Interval(1, N_MUSCLES, integer=True), 3, "", "largest number of recruited muscles")}

    def shape(self):
        return ProgramShape(kind="miqp", n=2 * N_MUSCLES, n_eq=3, n_ineq=N_MUSCLES + 1, upper_bounded=True)

    def force_boxes(self, problem):
        """One box per set S of min(k, active) muscles: S in [ℓ, u], the others at their passive force.

        A smaller set's box lies inside a larger one's (a muscle not recruited sits at ℓ_i,
        which [ℓ_i, u_i] contains), so the sets of exactly min(k, active) muscles cover all.
        """
        on = np.flatnonzero(problem.active)
        lower, upper = problem.effective_lower, problem.effective_upper
        boxes = []
        for subset in combinations(on, min(self.k, len(on))):
            hi = lower.copy()
            hi[list(subset)] = upper[list(subset)]
            boxes.append((lower, hi))
        return boxes

    def program(self, problem):
        R = np.hstack([math.sqrt(2.0) * np.eye(N_MUSCLES), np.zeros((N_MUSCLES, N_MUSCLES))])
        return _selection_program(problem, R=R, k=self.k, kind="miqp")

    def forces(self, problem, x):
        return _recruited_forces(problem, x)

    def objective(self, problem, forces):
        """‖F‖² (N²)."""
        with np.errstate(over="ignore", under="ignore"):
            return float(np.dot(forces, forces))


class FewestMuscles(Formulation):
    r"""MILP: min Σ z_i s.t. G F = T, ℓ <= F <= ℓ + (U − ℓ)∘z, z ∈ {0,1}⁶; then polish.

    The smallest muscle set that balances T. The forces the MILP returns are arbitrary
    within its set, so they are replaced by the ``l2`` forces on the chosen support
    (:attr:`polish`); the objective reported is the number of recruited muscles.
    """

    name, kind = "fewest-muscles", "milp"
    polish = "l2"

    def shape(self):
        return ProgramShape(kind="milp", n=2 * N_MUSCLES, n_eq=3, n_ineq=N_MUSCLES, upper_bounded=True)

    def program(self, problem):
        q = np.concatenate([np.zeros(N_MUSCLES), np.ones(N_MUSCLES)])
        return _selection_program(problem, q=q, kind="milp")

    def forces(self, problem, x):
        return _recruited_forces(problem, x)

    def objective(self, problem, forces):
        """Number of muscles pulling above their passive force (lower bound)."""
        forces = np.asarray(forces)
        top = float(np.max(np.abs(forces))) if np.all(np.isfinite(forces)) else 0.0
        return float(np.sum(forces - problem.effective_lower > SUPPORT_RTOL * top)) if top > 0 else 0.0
