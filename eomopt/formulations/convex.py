"""Convex formulations: QPs and LPs over the force box (F >= 0 or Hill bounds) with G F = T.

Each class gives its objective twice: as the canonical program of its problem
(:meth:`program`, SI units, ½‖R F − r‖² + qᵀF) and recomputed from the forces in SI units
(:meth:`objective`, to check solvers). Switched-off muscles are fixed at F_i = 0 by their
bounds, and removed before a backend sees the program.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.formulations.base import FORCE_LABELS, Formulation, bounds_of
from eomopt.formulations.params import Interval, Optional_, Param, Vector
from eomopt.formulations.program import Program, ProgramShape
from eomopt.model.muscles import N_MUSCLES

_SQRT2 = math.sqrt(2.0)


def _constant(arr) -> np.ndarray:
    """A read-only array shared by every program that uses it."""
    arr.setflags(write=False)
    return arr


#: ½‖√2 F‖² = ‖F‖², and no linear term: the same arrays for every problem.
_R_L2 = _constant(_SQRT2 * np.eye(N_MUSCLES))
_ZEROS = _constant(np.zeros(N_MUSCLES))


def _sum_squares(v) -> float:
    """Σ v_i² (overflows to inf, or underflows to 0, only when the value itself is out of range)."""
    with np.errstate(over="ignore", under="ignore"):
        return float(np.dot(v, v))


def _torque_program(problem, *, R=None, r=None, q=None, kind="qp") -> Program:
    """The program with G F = T and the problem's force box (R, if any, diagonal)."""
    lower, upper = bounds_of(problem)
    return Program.assemble(q=_ZEROS if q is None else q, A=problem.G, b=problem.torque, lower=lower,
                            upper=upper, R=R, r=r, kind=kind, labels=FORCE_LABELS, separable=True)


class L2(Formulation):
    r"""Least-squares forces: min ‖F‖² s.t. G F = T, lower <= F <= upper.

    The non-negative counterpart of the paper's pseudo-inverse (which is the same problem
    without F >= 0). Program: R = √2 I.
    """

    name, kind, kernel = "l2", "qp", "l2"

    def program(self, problem):
        return _torque_program(problem, R=_R_L2)

    def objective(self, problem, forces):
        """‖F‖² (N²)."""
        return _sum_squares(forces)

    def objectives(self, problems, forces):
        """‖F‖² of each case, by stacked matmul (the numbers of np.dot case by case, bit for bit)."""
        F = np.asarray(forces, dtype=float)
        with np.errstate(over="ignore", under="ignore"):
            return (F[:, None, :] @ F[:, :, None])[:, 0, 0]


class Activation(Formulation):
    r"""OpenSim static optimisation: min Σ (F_i / F0_i)² s.t. G F = T, bounds.

    F0_i (the problem's ``f0``, N) is the maximal isometric force in units of F, so
    F_i / F0_i is the activation of a muscle at optimal length (exponent 2, OpenSim's
    default). Program: R = √2 diag(1 / F0).
    """

    name, kind, kernel = "activation", "qp", "activation"

    def program(self, problem):
        return _torque_program(problem, R=_SQRT2 * np.diag(1.0 / problem.f0))

    def objective(self, problem, forces):
        """Σ (F_i / F0_i)² (dimensionless)."""
        return _sum_squares(np.asarray(forces) / problem.f0)


class L1(Formulation):
    r"""Weighted total force: min Σ w_i F_i s.t. G F = T, bounds (an LP).

    Sparse by construction: a vertex of the feasible polytope has at most 3 non-zero
    forces when only F >= 0 binds.

    Args:
        weights: w (dimensionless, positive), shape (6,); None for all ones.
    """

    name, kind, kernel = "l1", "lp", "l1"
    parameters = {"weights": Param(Optional_(Vector(N_MUSCLES, positive=True)), None, "1",
                                   "per-muscle weights w_i, LR, MR, SR, IR, SO, IO (default all 1)")}

    @property
    def w(self) -> np.ndarray:
        """The weights in use (dimensionless)."""
        return np.ones(N_MUSCLES) if self.weights is None else self.weights

    def kernel_params(self):
        return {"weights": self.w}

    def program(self, problem):
        return _torque_program(problem, q=self.w, kind="lp")

    def objective(self, problem, forces):
        """Σ w_i F_i (N)."""
        with np.errstate(over="ignore", under="ignore"):
            return float(self.w @ np.asarray(forces))


class Elastic(Formulation):
    r"""Elastic net: min ‖F‖² + ρ Σ F_i s.t. G F = T, bounds.

    Interpolates between ``l2`` (ρ = 0) and ``l1`` (ρ → ∞). Program: R = √2 I, q = ρ 1.

    Args:
        rho: ρ (N), >= 0; default 1e-3 N, comparable to the forces of a 10°/0.1 s saccade.
    """

    name, kind, kernel = "elastic", "qp", "elastic"
    parameters = {"rho": Param(Interval(0.0, None), 1e-3, "N", "weight ρ of the linear term Σ F_i")}

    def kernel_params(self):
        return {"rho": float(self.rho)}

    def program(self, problem):
        return _torque_program(problem, R=_R_L2, q=np.full(N_MUSCLES, self.rho))

    def objective(self, problem, forces):
        """‖F‖² + ρ Σ F_i (N²)."""
        with np.errstate(over="ignore", under="ignore"):
            return _sum_squares(forces) + self.rho * float(np.sum(forces))


class Nnls(Formulation):
    r"""Soft torque: min ‖G F − T‖² s.t. bounds (no torque equality).

    Its optimum is the residual torque a muscle set cannot deliver: zero exactly when the
    set balances T. The minimiser is not unique (F may move in the null space of G), so
    the program adds a tie-break ε g_s² ‖F‖² with ε = 1e-9 and g_s = max |G_ij| over the
    active columns (ε ‖x‖² in the scaled units of the solvers): the least-norm minimiser,
    with a residual changed by O(ε) relative. Program: R = √2 (G; √ε g_s I), r = √2 (T; 0).
    """

    name, kind, kernel = "nnls", "qp", "nnls"
    exact_torque = False
    #: ε of the tie-break (dimensionless).
    tie_break = 1e-9

    def kernel_params(self):
        return {"tie_break": self.tie_break}

    def shape(self):
        return ProgramShape(kind="qp", n=N_MUSCLES, n_eq=0, separable=False)

    def program(self, problem):
        g = float(np.max(np.abs(problem.G[:, problem.active])))
        R = _SQRT2 * np.vstack([problem.G, math.sqrt(self.tie_break) * g * np.eye(N_MUSCLES)])
        r = _SQRT2 * np.concatenate([problem.torque, np.zeros(N_MUSCLES)])
        lower, upper = bounds_of(problem)
        return Program.assemble(q=np.zeros(N_MUSCLES), lower=lower, upper=upper, R=R, r=r, kind="qp", labels=FORCE_LABELS)

    def objective(self, problem, forces):
        """‖G F − T‖² ((N·m)²)."""
        return _sum_squares(problem.G @ np.asarray(forces) - problem.torque)
