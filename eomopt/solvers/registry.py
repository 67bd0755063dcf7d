"""Which solvers are installed, their versions, and which formulations each can solve.

Names: ``numpy`` (closed-form formulas), ``exact`` (the exact engine, :mod:`eomopt.exact`), any solver cvxpy reports as installed, in lower
case (``clarabel``, ``scip``, ``highs``, ``osqp``, ...), and ``qpsolvers:<name>`` for every
backend qpsolvers discovered (``qpsolvers:daqp``, ``qpsolvers:quadprog``, ...). Each name is
served by one backend family of :data:`BACKENDS`; discovery happens once, at first use,
and is listed by :func:`available_solvers`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import metadata

from eomopt.errors import FormulationError, SolverNotFoundError
from eomopt.formulations.program import ProgramShape
from eomopt.solvers.backends.cvxpy_ import CvxpyBackend
from eomopt.solvers.backends.exact_ import ExactBackend
from eomopt.solvers.backends.numpy_ import NumpyBackend
from eomopt.solvers.backends.qpsolvers_ import QpsolversBackend
from eomopt.solvers.enumeration import ENUMERATED

#: Backend families, in the order names are looked up (see :mod:`eomopt.solvers.backends`).
BACKENDS = {"numpy": NumpyBackend, "cvxpy": CvxpyBackend, "exact": ExactBackend, "qpsolvers": QpsolversBackend}

#: Solver of each formulation kind where the exact engine does not apply (:func:`default_solver`), and the
#: fallback of the programs it refuses. cvxpy's own default for QPs is OSQP; ours is Clarabel.
DEFAULT_SOLVER = {"closed-form": "numpy", "qp": "clarabel", "lp": "clarabel", "miqp": "scip", "milp": "highs"}

#: A representative program of each kind (six forces, three torque rows) for :meth:`SolverSpec.supports`.
_SHAPES = {
    "closed-form": ProgramShape("closed-form", 6, 3, lower_bounded=False),
    "qp": ProgramShape("qp", 6, 3), "lp": ProgramShape("lp", 6, 3),
    "miqp": ProgramShape("miqp", 12, 3, 7, upper_bounded=True), "milp": ProgramShape("milp", 12, 3, 6, upper_bounded=True),
}


@functools.cache
def _names() -> dict[str, str]:
    """Every installed solver name → its backend family."""
    out = {}
    for family, cls in BACKENDS.items():
        for name in cls.names():
            out.setdefault(name, family)
    return out


@dataclass(frozen=True)
class SolverSpec:
    """A resolved solver.

    Attributes:
        name: the name as eomopt writes it (``clarabel``, ``qpsolvers:daqp``, ``numpy``).
        backend: the backend family, ``numpy``, ``cvxpy``, ``exact`` or ``qpsolvers``.
        native: the solver's own lower-case name (``clarabel``, ``daqp``).
        version: version of the package that carries the solver.
    """

    name: str
    backend: str
    native: str
    version: str

    def make(self):
        """A new backend adapter for this solver (it owns its builds)."""
        return BACKENDS[self.backend].from_name(self.name)

    def refuses(self, formulation_or_shape) -> str | None:
        """Why this solver cannot solve a formulation (or a program shape), or None when it can."""
        if self.backend == "exact" and getattr(formulation_or_shape, "name", None) in ENUMERATED:
            return None  # solved by enumerating the subsets (eomopt.solvers.enumeration)
        if isinstance(formulation_or_shape, ProgramShape):
            return _probe(self).refuses(formulation_or_shape)
        return _probe(self).refuses_formulation(formulation_or_shape) or \
            _probe(self).refuses(formulation_or_shape.shape())

    def supports(self, kind_or_formulation) -> bool:
        """Whether this solver can solve a formulation, or any formulation of a kind (``qp``, ``milp``, ...)."""
        if isinstance(kind_or_formulation, str):
            return self.refuses(_SHAPES[kind_or_formulation]) is None
        return self.refuses(kind_or_formulation) is None


@functools.cache
def _probe(spec: SolverSpec):
    """An adapter used only to read capabilities (never to solve)."""
    return spec.make()


def available_solvers() -> list[str]:
    """Every solver name eomopt can use on this machine."""
    return list(_names())


def resolve_solver(name: str) -> SolverSpec:
    """Resolve a solver name; raises SolverNotFoundError listing the installed ones."""
    key = str(name).strip().lower()
    family = _names().get(key)
    if family is None:
        raise SolverNotFoundError(name, available_solvers())
    native = key.split(":", 1)[1] if ":" in key else key
    return SolverSpec(key, family, native, _probe_version(family, key))


@functools.cache
def _probe_version(family: str, name: str) -> str:
    return BACKENDS[family].from_name(name).version


def solver_for(formulation, solver: str | None) -> SolverSpec:
    """The solver to use for a formulation: the given one (checked) or :func:`default_solver`.

    Raises:
        SolverNotFoundError: an unknown or uninstalled solver.
        FormulationError: a solver that cannot solve the formulation; names the usable ones.
    """
    spec = resolve_solver(solver or default_solver(formulation))
    why = spec.refuses(formulation)
    if why is not None:
        usable = [s for s in available_solvers() if resolve_solver(s).refuses(formulation) is None]
        raise FormulationError(
            f"solver '{spec.name}' cannot solve the {formulation.kind} formulation '{formulation.name}' "
            f"({why}); use one of: {', '.join(usable)}"
        )
    return spec


def default_solver(formulation) -> str:
    """The one default solver of a formulation (name or object): ``exact`` when the exact engine takes the
    formulation (its adapter accepts the shape, or it enumerates the subsets: ``cardinality``,
    ``fewest-muscles``), else the solver of its kind (:data:`DEFAULT_SOLVER`).

    The shape is checked, not each program: a program the engine then cannot take (a negative lower
    bound, a non-uniform elastic weight) goes to the kind's solver (the ForceSolver's fallback).
    """
    from eomopt.formulations import get_formulation

    form = get_formulation(formulation)
    if "exact" in _names() and resolve_solver("exact").refuses(form) is None:
        return "exact"
    return DEFAULT_SOLVER[form.kind]


def solver_versions() -> dict[str, str]:
    """Versions of cvxpy, qpsolvers and every installed solver, for provenance headers."""
    def version(package):
        try:
            return metadata.version(package)
        except metadata.PackageNotFoundError:
            return "unknown"

    out = {"cvxpy": version("cvxpy"), "qpsolvers": version("qpsolvers"), "numpy": version("numpy"),
           "scipy": version("scipy")}
    for name in available_solvers():
        out[name] = resolve_solver(name).version
    return out
