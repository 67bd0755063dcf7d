"""The Formulation base class: what is optimised, with its own parameters.

A formulation says *what* is optimised (its math, in its docstring), never *how*:
solvers live in :mod:`eomopt.solvers`. It carries its parameters (scikit-learn style:
declared once in :attr:`Formulation.parameters`, validated by
:func:`~eomopt.formulations.params.validate_params` in the constructor), turns a
:class:`~eomopt.formulations.problem.ForceProblem` into one canonical
:class:`~eomopt.formulations.program.Program` in SI units (:meth:`Formulation.program`),
reads the forces back from the program's solution (:meth:`Formulation.forces`) and
recomputes its own objective from the forces in SI units (:meth:`Formulation.objective`),
so that solvers are compared on equal terms.

Formulations compare equal, and hash, by class and parameters; their repr shows them:
``L1(weights=None)``, ``Elastic(rho=0.001)``.

The exact kernel. A formulation the exact engine (:mod:`eomopt.exact`) solves says so
itself, and the engine never guesses it back from a program. It provides two things:

* :attr:`Formulation.kernel`: the kernel's objective code, one of ``l2`` (min ‖x‖²),
  ``activation`` (min Σ (x_i / f0_i)²), ``elastic`` (min ‖x‖² + ρ Σ x_i), ``l1``
  (min Σ w_i x_i) and ``nnls`` (min ‖A x − b‖² + t g_s² ‖x‖², no equality), each over
  A x = b (except nnls), lower <= x <= upper, x_i = 0 where inactive; None (the default)
  when the kernel cannot solve it;
* :meth:`Formulation.kernel_params`: the code's parameters, from the formulation's own
  (``weights`` for l1, ``rho`` for elastic, ``tie_break`` for nnls).

The kernel's arrays are those of the formulation's own program (:meth:`Formulation.program`,
reduced and scaled by the ForceSolver, :mod:`eomopt.solvers.backends.exact_`): a formulation
in other variables (activations a with F = p + c a) gives its A, b and bounds of x there, and
:meth:`Formulation.forces` maps the kernel's x back to F.
"""

from __future__ import annotations

import numpy as np

from eomopt.formulations.params import Param, validate_params
from eomopt.formulations.program import ProgramShape
from eomopt.model.muscles import MUSCLES, N_MUSCLES

#: Big-M bound of the mixed-integer formulations without Hill bounds, in units of the
#: problem's force scale (see :func:`force_scale`).
BIG_M = 1e3

#: Forces below this fraction of the largest force count as zero in a support.
SUPPORT_RTOL = 1e-6

#: Variable labels of the forces.
FORCE_LABELS = tuple(f"F_{m}" for m in MUSCLES)


def force_scale(problem) -> float:
    """A force (N) typical of the problem (see :attr:`ForceProblem.force_scale`)."""
    return problem.force_scale


class Formulation:
    """Base class. Subclasses set :attr:`name`, :attr:`kind`, :attr:`parameters` and implement
    :meth:`program` and :meth:`objective`.

    Attributes:
        name: the catalogue name (``l2``, ``pinv``, ...).
        kind: ``closed-form``, ``qp``, ``lp``, ``miqp`` or ``milp`` (the kind of its program).
        exact_torque: True when G F = T is a constraint (False for ``nnls``).
        parameters: the declared parameters, name → :class:`~eomopt.formulations.params.Param`.
        polish: name of the formulation whose forces replace this one's on the support
            it chose (``l2`` for ``fewest-muscles``), or None.
    """

    name: str = ""
    kind: str = ""
    exact_torque: bool = True
    parameters: dict[str, Param] = {}
    polish: str | None = None
    #: The exact kernel's objective code (module docstring), or None when it cannot solve this formulation.
    kernel: str | None = None

    def __init__(self, **params):
        for key, value in validate_params(type(self).__name__, self.parameters, params).items():
            object.__setattr__(self, key, value)

    def __setattr__(self, key, value):
        raise AttributeError(f"{type(self).__name__} is immutable; make a new one with other parameters")

    # --- parameters ----------------------------------------------------------------
    def get_params(self) -> dict:
        """The parameters, name → value."""
        return {k: getattr(self, k) for k in self.parameters}

    def with_params(self, **params) -> "Formulation":
        """A new formulation of the same class with some parameters changed."""
        return type(self)(**{**self.get_params(), **params})

    def _key(self) -> tuple:
        return (type(self),) + tuple(
            (k, tuple(v.tolist()) if isinstance(v, np.ndarray) else v) for k, v in self.get_params().items())

    def __eq__(self, other) -> bool:
        return isinstance(other, Formulation) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        def show(v):
            return repr(v.tolist()) if isinstance(v, np.ndarray) else repr(v)

        return f"{type(self).__name__}({', '.join(f'{k}={show(v)}' for k, v in self.get_params().items())})"

    # --- the program -----------------------------------------------------------------
    def check(self, problem) -> None:
        """Raise FormulationError when this formulation cannot apply to ``problem`` (default: it can)."""

    def program(self, problem):  # pragma: no cover - abstract
        """The canonical Program of ``problem`` in SI units (forces in N, torque rows in N·m)."""
        raise NotImplementedError

    def shape(self) -> ProgramShape:
        """The structure of this formulation's program for six active muscles (for capability checks)."""
        return ProgramShape(kind=self.kind, n=N_MUSCLES, n_eq=3 if self.exact_torque else 0)

    def force_boxes(self, problem) -> list[tuple[np.ndarray, np.ndarray]] | None:
        """The force boxes (lower, upper in N) whose union holds every admissible F.

        The problem is infeasible exactly when no box reaches T; eomopt proves that with
        one Farkas certificate per box. None when the formulation cannot be infeasible
        (``nnls``) or reports otherwise (the closed forms say ``torque_not_met``).
        """
        if not self.exact_torque or self.kind == "closed-form":
            return None
        return [(problem.effective_lower, problem.effective_upper)]

    def kernel_params(self) -> dict:
        """The exact kernel's parameters of this formulation (module docstring); default none."""
        return {}

    def forces(self, problem, x) -> np.ndarray:
        """The forces F (N), shape (6,), from the program's solution x (default: the first six variables)."""
        return np.asarray(x[:N_MUSCLES], dtype=float)

    def objective(self, problem, forces) -> float:  # pragma: no cover - abstract
        """The formulation's objective at F, in SI units."""
        raise NotImplementedError

    def objectives(self, problems, forces) -> np.ndarray:
        """:meth:`objective` of N problems at forces (N, 6), as an (N,) array (default: case by case)."""
        return np.array([self.objective(p, f) for p, f in zip(problems, np.asarray(forces, dtype=float))],
                        dtype=float).reshape(len(problems))


def bounds_of(problem, *, free: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on F (N) for a program: the problem's box (inactive muscles fixed at 0).

    With ``free=True`` (closed forms) active muscles are unbounded: the formula does not
    enforce F >= 0, the checks report it.
    """
    if free:
        on = problem.active
        return np.where(on, -np.inf, 0.0), np.where(on, np.inf, 0.0)
    return problem.effective_lower, problem.effective_upper
