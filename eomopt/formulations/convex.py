"""Convex formulations: QPs and LPs over F >= 0 (or Hill bounds) with G F = T.

Each class gives its objective three ways: in SI (:meth:`objective`, to check solvers),
as a cvxpy expression of the scaled variable x (:meth:`cvxpy_objective`), and as the
(P, q) of ½ xᵀ P x + qᵀ x (:meth:`qp_objective`) for qpsolvers. Parameters ``w`` (weights
normalised to max 1) and ``rho`` (ρ / f_s) are cvxpy Parameters, so one built problem
serves every torque, orientation, bound and weight.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from eomopt.formulations.base import Formulation, register


class ConvexFormulation(Formulation):
    """Shared helpers of the QP/LP formulations."""

    def weights(self, problem) -> np.ndarray:
        """Normalised per-muscle weights handed to the solver (dimensionless, max 1)."""
        return np.ones(6)

    def rho(self, problem, scaling) -> float:
        """Scaled linear weight handed to the solver."""
        return 0.0


@register
class L2(ConvexFormulation):
    r"""Least-squares forces: min ‖F‖² s.t. G F = T, lower <= F <= upper.

    The non-negative counterpart of the paper's pseudo-inverse (which is the same problem
    without F >= 0).
    """

    name, kind = "l2", "qp"

    def objective(self, problem, forces):
        """‖F‖² (N²)."""
        return float(forces @ forces)

    def cvxpy_objective(self, x, par):
        return cp.sum_squares(x)

    def qp_objective(self, data, w, rho):
        return 2.0 * np.eye(6), np.zeros(6)


@register
class Activation(ConvexFormulation):
    r"""OpenSim static optimisation: min Σ (F_i / F0_i)² s.t. G F = T, bounds.

    F0_i is the maximal isometric force in units of F, so F_i / F0_i is the activation
    of a muscle at optimal length (exponent 2, OpenSim's default).
    """

    name, kind = "activation", "qp"

    def objective(self, problem, forces):
        """Σ (F_i / F0_i)² (dimensionless)."""
        return float(np.sum((forces / problem.f0) ** 2))

    def weights(self, problem):
        w = 1.0 / problem.f0
        return w / w.max()

    def cvxpy_objective(self, x, par):
        return cp.sum_squares(cp.multiply(par["w"], x))

    def qp_objective(self, data, w, rho):
        return 2.0 * np.diag(w**2), np.zeros(6)


@register
class L1(ConvexFormulation):
    r"""Weighted total force: min Σ w_i F_i s.t. G F = T, bounds (an LP; weights default 1).

    Sparse by construction: a vertex of the feasible polytope has at most 3 non-zero
    forces when only F >= 0 binds.
    """

    name, kind = "l1", "lp"

    def objective(self, problem, forces):
        """Σ w_i F_i (N)."""
        return float(problem.weights @ forces)

    def weights(self, problem):
        return problem.weights / problem.weights.max()

    def cvxpy_objective(self, x, par):
        return par["w"] @ x

    def qp_objective(self, data, w, rho):
        return np.zeros((6, 6)), w.copy()


@register
class Elastic(ConvexFormulation):
    r"""Elastic net: min ‖F‖² + ρ Σ F_i s.t. G F = T, bounds (ρ in N, default 1e-3 N).

    Interpolates between ``l2`` (ρ = 0) and ``l1`` (ρ → ∞).
    """

    name, kind = "elastic", "qp"

    def objective(self, problem, forces):
        """‖F‖² + ρ Σ F_i (N²)."""
        return float(forces @ forces + problem.rho * np.sum(forces))

    def rho(self, problem, scaling):
        return problem.rho / scaling.f

    def cvxpy_objective(self, x, par):
        return cp.sum_squares(x) + par["rho"] * cp.sum(x)

    def qp_objective(self, data, w, rho):
        return 2.0 * np.eye(6), np.full(6, rho)


@register
class NNLS(ConvexFormulation):
    r"""Soft torque: min ‖G F − T‖² s.t. bounds (no torque equality).

    Its optimum is the residual torque a muscle set cannot deliver: zero exactly when the
    set balances T. The minimiser is not unique (F may move in the null space of G), so
    the solver sees ‖Ĝx − T̂‖² + ε‖x‖² with ε = 1e-9 in scaled units: the least-norm
    minimiser, with a residual changed by O(ε) relative.
    """

    name, kind = "nnls", "qp"
    exact_torque = False

    def objective(self, problem, forces):
        """‖G F − T‖² ((N·m)²)."""
        r = problem.G @ forces - problem.torque
        return float(r @ r)

    tie_break = 1e-9

    def cvxpy_objective(self, x, par):
        return cp.sum_squares(par["Gh"] @ x - par["Th"]) + self.tie_break * cp.sum_squares(x)

    def qp_objective(self, data, w, rho):
        Gh, Th = data["Gh"], data["Th"]
        return 2.0 * (Gh.T @ Gh + self.tie_break * np.eye(6)), -2.0 * Gh.T @ Th
