"""Formulation base class, the registry of formulations, and problem scaling.

A formulation says *what* is optimised (its math, in its docstring), never *how*: solvers
live in :mod:`eomopt.solvers`. Every formulation recomputes its own objective from the
forces in SI units, so that solvers can be compared on equal terms.

Scaling. Moment arms are ~1e-2 m and forces ~1e-3 N, far from the unit scale solvers are
tuned for, so solvers see x = F / f_s with Ĝ = G / g_s, T̂ = T / (g_s f_s), where g_s is
the largest |G_ij| and f_s = max(|T| / g_s, max lower bound). The constraints are
equivalent; objectives are rescaled by positive constants, so minimisers are unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eomopt.errors import FormulationError

#: Upper bound (in scaled units, x = F / f_s) standing for "no upper bound".
FREE_UPPER = 1e6
#: Big-M bound (scaled units) of the mixed-integer formulations when no Hill bound is set.
BIG_M = 1e3


@dataclass(frozen=True)
class Scaling:
    """Scale factors g_s (m) and f_s (N) of a problem."""

    g: float
    f: float

    @classmethod
    def of(cls, problem) -> "Scaling":
        """Scaling of a ForceProblem (see module docstring)."""
        g = float(np.max(np.abs(problem.G[:, problem.active]))) or 1.0
        f = max(float(np.linalg.norm(problem.torque)) / g, float(np.max(problem.effective_lower)))
        return cls(g, f if f > 0 else 1e-3)

    def data(self, problem, *, upper_cap: float = FREE_UPPER) -> dict:
        """Scaled arrays: Gh (3,6), Th (3,), lb (6,), ub (6,)."""
        ub = problem.effective_upper / self.f
        return {
            "Gh": problem.G / self.g,
            "Th": problem.torque / (self.g * self.f),
            "lb": problem.effective_lower / self.f,
            "ub": np.minimum(np.where(np.isfinite(ub), ub, upper_cap), upper_cap),
        }


class Formulation:
    """Base class. Subclasses set ``name``, ``kind`` and implement :meth:`objective`.

    Attributes:
        name: registry name (``l2``, ``pinv``, ...).
        kind: ``closed-form``, ``qp``, ``lp``, ``miqp`` or ``milp``.
        exact_torque: True when G F = T is a constraint (False for ``nnls``).
    """

    name: str = ""
    kind: str = ""
    exact_torque: bool = True

    def objective(self, problem, forces: np.ndarray) -> float:  # pragma: no cover - abstract
        """Objective value at F (SI units)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<formulation {self.name} ({self.kind})>"


_REGISTRY: dict[str, Formulation] = {}


def register(cls):
    """Class decorator adding one instance of a formulation to the registry."""
    _REGISTRY[cls.name] = cls()
    return cls


def get_formulation(name: str | Formulation) -> Formulation:
    """Look up a formulation by name; the error lists the known ones."""
    if isinstance(name, Formulation):
        return name
    _ensure_loaded()
    key = str(name).strip().lower()
    if key not in _REGISTRY:
        raise FormulationError(f"unknown formulation '{name}'; expected one of {', '.join(_REGISTRY)}")
    return _REGISTRY[key]


def formulation_names() -> list[str]:
    """Names of all formulations, in registration order."""
    _ensure_loaded()
    return list(_REGISTRY)


def _ensure_loaded():
    # Importing the modules registers their formulations.
    from eomopt.formulations import closed_form, convex, mixed_integer  # noqa: F401
