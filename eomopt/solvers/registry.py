"""Which solvers are installed, their versions, and which formulation each can solve.

Names: ``numpy`` (closed-form formulas), any solver cvxpy reports as installed, in lower
case (``clarabel``, ``scip``, ``highs``, ``osqp``, ...), and ``qpsolvers:<name>`` for every
backend qpsolvers discovered (``qpsolvers:daqp``, ``qpsolvers:quadprog``, ...).
Discovery happens once, at first use, and is listed by :func:`available_solvers`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import metadata

from eomopt.errors import FormulationError, SolverNotFoundError

#: Default solver of each formulation kind. cvxpy's own default for QPs is OSQP; ours is Clarabel.
DEFAULT_SOLVER = {"closed-form": "numpy", "qp": "clarabel", "lp": "clarabel", "miqp": "scip", "milp": "highs"}

#: Python package that carries each solver, for its version.
_PACKAGES = {
    "clarabel": "clarabel", "scs": "scs", "ecos": "ecos", "ecos_bb": "ecos", "osqp": "osqp",
    "scip": "PySCIPOpt", "highs": "highspy", "scipy": "scipy", "piqp": "piqp", "proxqp": "proxsuite",
    "daqp": "daqp", "quadprog": "quadprog", "cvxopt": "cvxopt", "gurobi": "gurobipy", "mosek": "Mosek",
    "qpalm": "qpalm", "qpoases": "qpoases", "hpipm": "hpipm", "qpswift": "qpSWIFT", "kvxopt": "kvxopt",
    "numpy": "numpy", "jaxopt_osqp": "jaxopt", "sip": "sip-python",
}
#: cvxpy solvers that accept integer variables.
_MIP_CAPABLE = {"scip", "highs", "ecos_bb", "gurobi", "mosek", "cbc", "glpk_mi", "cplex", "xpress", "copt", "scipy"}
#: cvxpy solvers that take only linear objectives (LP / MILP).
_NO_QP = {"glpk", "glpk_mi", "cbc", "scipy"}
#: qpsolvers backends that need a positive-definite P, hence no LP (P = 0).
_NEEDS_PD = {"quadprog", "ecos"}


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "unknown"


@functools.cache
def _cvxpy_solvers() -> tuple[str, ...]:
    import cvxpy as cp

    return tuple(s.lower() for s in cp.installed_solvers())


@functools.cache
def _qpsolvers_solvers() -> tuple[str, ...]:
    import qpsolvers

    return tuple(qpsolvers.available_solvers)


@dataclass(frozen=True)
class SolverSpec:
    """A resolved solver.

    Attributes:
        name: the name as eomopt writes it (``clarabel``, ``qpsolvers:daqp``, ``numpy``).
        backend: ``numpy``, ``cvxpy`` or ``qpsolvers``.
        native: the backend's own name (``CLARABEL``, ``daqp``).
        version: version of the package that carries the solver.
    """

    name: str
    backend: str
    native: str
    version: str

    def supports(self, kind: str) -> bool:
        """Whether this solver can solve a formulation of the given kind."""
        if kind == "closed-form":
            return self.backend == "numpy"
        if self.backend == "numpy":
            return False
        if kind in ("miqp", "milp"):
            if self.backend != "cvxpy" or self.name not in _MIP_CAPABLE:
                return False
            return kind == "milp" or self.name not in ("highs", "scipy", "glpk_mi", "cbc")
        if self.backend == "cvxpy" and kind == "qp" and self.name in _NO_QP:
            return False
        if self.backend == "qpsolvers" and kind == "lp" and self.native in _NEEDS_PD:
            return False
        return True


def available_solvers() -> list[str]:
    """Every solver name eomopt can use on this machine."""
    return ["numpy", *_cvxpy_solvers(), *(f"qpsolvers:{s}" for s in _qpsolvers_solvers())]


def resolve_solver(name: str) -> SolverSpec:
    """Resolve a solver name; raises SolverNotFoundError listing the installed ones."""
    key = str(name).strip().lower()
    if key == "numpy":
        return SolverSpec("numpy", "numpy", "numpy", _version("numpy"))
    if key.startswith("qpsolvers:"):
        native = key.split(":", 1)[1]
        if native in _qpsolvers_solvers():
            return SolverSpec(key, "qpsolvers", native, _version(_PACKAGES.get(native, native)))
    elif key in _cvxpy_solvers():
        return SolverSpec(key, "cvxpy", key.upper(), _version(_PACKAGES.get(key, key)))
    raise SolverNotFoundError(name, available_solvers())


def solver_for(formulation, solver: str | None) -> SolverSpec:
    """The solver to use for a formulation: the given one (checked) or the default."""
    spec = resolve_solver(solver or DEFAULT_SOLVER[formulation.kind])
    if not spec.supports(formulation.kind):
        usable = [s for s in available_solvers() if resolve_solver(s).supports(formulation.kind)]
        raise FormulationError(
            f"solver '{spec.name}' cannot solve the {formulation.kind} formulation '{formulation.name}'; "
            f"use one of: {', '.join(usable)}"
        )
    return spec


def solver_versions() -> dict[str, str]:
    """Versions of cvxpy, qpsolvers and every installed solver, for provenance headers."""
    out = {"cvxpy": _version("cvxpy"), "qpsolvers": _version("qpsolvers"), "numpy": _version("numpy"),
           "scipy": _version("scipy")}
    for name in available_solvers():
        spec = resolve_solver(name)
        out[spec.name] = spec.version
    return out
