"""The paper's closed-form baselines (Kim, Imran & Yi 2020, Eq. 6–9 and Table 4).

Neither formula knows that muscles only pull: their forces may be negative, and the
result record then says ``bounds_violated``; eomopt never clips them. Both are
least-distance programs, min ½‖F − e‖² s.t. G F = T over the muscles they use, of kind
``closed-form``: the ``numpy`` backend solves them by the formula.
"""

from __future__ import annotations

import math

import numpy as np

from eomopt.errors import FormulationError
from eomopt.formulations.base import FORCE_LABELS, Formulation
from eomopt.formulations.params import Optional_, Param, Vector
from eomopt.formulations.program import Program
from eomopt.model.muscles import N_MUSCLES, PAPER_TO_CANONICAL
from eomopt.model.paper_data import TABLE4_PAPER  # [A] of Table 4 (paper order, α = 0)


def table4_matrix(motion: str) -> np.ndarray:
    """[A] of Table 4 for a motion, with columns in the canonical order LR, MR, SR, IR, SO, IO."""
    key = str(motion).lower()
    if key not in TABLE4_PAPER:
        raise FormulationError(f"Table 4 has no row for motion '{motion}'")
    a_paper = np.asarray(TABLE4_PAPER[key], dtype=float)
    a = np.zeros_like(a_paper)
    a[:, PAPER_TO_CANONICAL] = a_paper
    return a


def table4_active(motion: str) -> tuple[int, ...]:
    """Canonical indices of the muscles Table 4 keeps active for a motion."""
    excluded = np.flatnonzero(table4_matrix(motion).sum(axis=0))
    return tuple(i for i in range(N_MUSCLES) if i not in excluded)


def selection_matrix(active: np.ndarray) -> np.ndarray:
    """[A] that switches off every muscle outside ``active`` (one row per switched-off muscle)."""
    off = np.flatnonzero(~np.asarray(active, dtype=bool))
    a = np.zeros((len(off), N_MUSCLES))
    a[np.arange(len(off)), off] = 1.0
    return a


def _selected(A) -> np.ndarray | None:
    """Indices selected by A when every row of A is a unit vector e_iᵀ, else None."""
    A = np.asarray(A)
    if len(A) and np.all((A == 0) | (A == 1)) and np.all(A.sum(axis=1) == 1):
        idx = np.argmax(A, axis=1)
        return idx if len(set(idx)) == len(idx) else None
    return None


def augmented_solution(G, torque, A, alpha, e) -> np.ndarray:
    """Eq. 9 with [A] enforced: (G; A) F = (T; α) read as "A F = α exactly, G F ≈ T".

    When [A] only selects muscles (rows e_iᵀ, as in Table 4) this computes the reduced
    system, F_A = α and F_S = G_S⁺ (T − G_A α) + (I − G_S⁺ G_S) e_S: switched-off
    muscles carry exactly α, and the others are the least-squares (minimum-norm) solution
    of the torque rows. That is the literal F = B⁺ (T; α) + (I − B⁺ B) e, B = (G; A),
    only when (G; A) F = (T; α) is consistent, e.g. Table 4's three-muscle sets (B square
    and invertible). When it is not (a two-muscle set: seven equations, six unknowns) the
    literal B⁺ is a least-squares compromise between the torque rows (N·m) and the [A]
    rows (N): it lets switched-off muscles carry force, and its answer changes with the
    units (``eomopt paper`` reports both readings). Other [A] use the literal formula.
    """
    G, torque, e = np.asarray(G), np.asarray(torque), np.asarray(e)
    sel = _selected(A)
    if sel is not None:
        forces = np.zeros(N_MUSCLES)
        forces[sel] = alpha
        keep = np.setdiff1d(np.arange(N_MUSCLES), sel)
        Gs = G[:, keep]
        Gs_pinv = np.linalg.pinv(Gs)
        rhs = torque - G[:, sel] @ np.asarray(alpha)
        forces[keep] = Gs_pinv @ rhs + (np.eye(len(keep)) - Gs_pinv @ Gs) @ e[keep]
        return forces
    B = np.vstack([G, A]) if len(A) else G
    rhs = np.concatenate([torque, alpha])
    B_pinv = np.linalg.pinv(B)
    return B_pinv @ rhs + (np.eye(N_MUSCLES) - B_pinv @ B) @ e


_SQRT2 = math.sqrt(2.0)


def _least_distance_program(problem, active, null_vector) -> Program:
    """min ‖F − e‖² s.t. G F = T with the muscles outside ``active`` fixed at 0 (closed form)."""
    on = np.asarray(active, dtype=bool)
    e = np.zeros(N_MUSCLES) if null_vector is None else null_vector
    return Program.assemble(q=np.zeros(N_MUSCLES), A=problem.G, b=problem.torque, lower=np.where(on, -np.inf, 0.0),
                   upper=np.where(on, np.inf, 0.0), R=_SQRT2 * np.eye(N_MUSCLES), r=_SQRT2 * e,
                   kind="closed-form", labels=FORCE_LABELS)


_NULL_VECTOR = Param(Optional_(Vector(N_MUSCLES)), None, "N",
                     "e of the null-space term (I − B⁺B) e, LR, MR, SR, IR, SO, IO (default 0)")


class Pinv(Formulation):
    r"""The paper's Eq. 6: F = G⁺ T + (I − G⁺ G) e (e = 0 by default).

    The minimum-norm solution of G F = T with no sign constraint: F minimises ‖F − e‖²
    subject to G F = T (when T is in the range of G; otherwise G⁺ T is the least-squares
    torque). With a muscle subset the columns of the excluded muscles are removed first
    (Eq. 9 with the matching [A] in its reduced reading, see :func:`augmented_solution`);
    bounds are not enforced, only checked. Program (closed form): min ‖F − e‖² s.t.
    G F = T, inactive muscles fixed at 0.

    Args:
        null_vector: e (N), shape (6,); None for zeros.
    """

    name, kind = "pinv", "closed-form"
    parameters = {"null_vector": _NULL_VECTOR}

    def program(self, problem):
        return _least_distance_program(problem, problem.active, self.null_vector)

    def objective(self, problem, forces):
        """‖F‖² (N²)."""
        with np.errstate(over="ignore", under="ignore"):
            return float(np.dot(forces, forces))


class PinvAugmented(Formulation):
    r"""The paper's load-distribution algorithm, Eq. 8–9:

    (G; A) F = (T; α),   F = B⁺ (T; α) + (I − B⁺ B) e,   B = (G; A).

    [A] and α come from Table 4 for the problem's motion (the paper's order SR, SO, LR,
    MR, IR, IO is mapped to LR, MR, SR, IR, SO, IO), or from the problem's muscle subset
    when one is given: each excluded muscle adds a row e_iᵀ with α_i = 0. Every such [A]
    only selects muscles, so the forces are computed on the reduced system (see
    :func:`augmented_solution`), which enforces [A] F = α exactly; for a set of fewer than
    three muscles that differs from the literal B⁺ (a unit-dependent least-squares
    compromise). The program is that of ``pinv`` on the muscles [A] keeps.

    Args:
        null_vector: e (N), shape (6,); None for zeros.
    """

    name, kind = "pinv-augmented", "closed-form"
    parameters = {"null_vector": _NULL_VECTOR}

    def check(self, problem):
        if problem.active.all() and problem.motion is None:
            raise FormulationError(
                "pinv-augmented needs a primitive motion (Table 4) or a muscle subset (--muscles)"
            )

    def constraint(self, problem) -> tuple[np.ndarray, np.ndarray]:
        """([A], α) used for this problem."""
        self.check(problem)
        A = selection_matrix(problem.active) if not problem.active.all() else table4_matrix(problem.motion)
        return A, np.zeros(len(A))

    def program(self, problem):
        A, _ = self.constraint(problem)
        return _least_distance_program(problem, A.sum(axis=0) == 0, self.null_vector)

    def objective(self, problem, forces):
        """‖F‖² (N²)."""
        with np.errstate(over="ignore", under="ignore"):
            return float(np.dot(forces, forces))
