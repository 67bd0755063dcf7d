"""``qpsolvers:<name>``: the QP and LP programs handed to any solver qpsolvers discovered.

The program becomes min ½ xᵀPx + qᵀx s.t. A x = b, C x <= d, lb <= x <= ub with P = RᵀR
and q − Rᵀr. Without finite upper bounds no ``ub`` is passed at all (a large finite
stand-in stalls interior-point solvers); infinite entries among finite ones become
:data:`FREE_UPPER` (scaled units). qpsolvers reports only "found" or "not found", so a
backend claim here is ``optimal`` or ``not_converged``, never ``infeasible``: eomopt
proves infeasibility itself. Duals (y, z, z_box) are passed on where the solver gives them;
qpsolvers' convention is the one of :mod:`eomopt.solvers.raw`.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from eomopt.solvers.backends.base import Backend, ProgramClass
from eomopt.solvers.backends.cvxpy_ import version_of
from eomopt.solvers.quiet import quiet_fd1
from eomopt.solvers.raw import Duals, RawResult

#: Stand-in for an infinite upper bound among finite ones (scaled units, x = F / f_s).
FREE_UPPER = 1e6
#: qpsolvers backends that need a positive-definite P, hence no LP (P = 0).
NEEDS_PD = {"quadprog", "ecos"}


def _array(v, n):
    if v is None:
        return None
    a = np.asarray(v, dtype=float).reshape(-1)
    return a if a.shape == (n,) else None


class QpsolversBackend(Backend):
    """One qpsolvers solver (see the module docstring)."""

    family = "qpsolvers"
    gives_duals = True

    def __init__(self, solver: str, native: str, version: str):
        super().__init__(solver, native, version)
        kinds = {"qp"} if native in NEEDS_PD else {"qp", "lp"}
        self.capabilities = (ProgramClass(kinds),)

    @classmethod
    def names(cls) -> list[str]:
        import qpsolvers

        return [f"qpsolvers:{s}" for s in qpsolvers.available_solvers]

    @classmethod
    def from_name(cls, name: str) -> "QpsolversBackend":
        native = name.split(":", 1)[1]
        return cls(name, native, version_of(native))

    def solve(self, program, settings) -> RawResult:
        import qpsolvers

        n = program.n
        ub = None
        if program.upper_bounded:
            ub = np.minimum(program.upper, FREE_UPPER)
        qp = qpsolvers.Problem(
            program.P, program.q_total,
            G=program.C if program.n_ineq else None, h=program.d if program.n_ineq else None,
            A=program.A if program.n_eq else None, b=program.b if program.n_eq else None,
            lb=program.lower, ub=ub,
        )
        start = time.perf_counter()
        if settings.quiet or self.native not in qpsolvers.dense_solvers:
            from qpsolvers.warnings import SparseConversionWarning

            with warnings.catch_warnings(), quiet_fd1(settings.quiet):
                # Dense 6x6 matrices converted for sparse-only solvers: harmless at this size.
                warnings.simplefilter("ignore", SparseConversionWarning)
                sol = qpsolvers.solve_problem(qp, solver=self.native, **settings.options)
        else:  # a silent dense solver (DAQP, quadprog): the fastest path, no redirection, no filters
            sol = qpsolvers.solve_problem(qp, solver=self.native, **settings.options)
        elapsed = time.perf_counter() - start
        if not sol.found or sol.x is None:
            return RawResult(None, "not_converged", "not found", time_s=elapsed,
                             message=f"qpsolvers:{self.native} found no solution")
        duals = Duals(eq=_array(sol.y, program.n_eq) if program.n_eq else None,
                      ineq=_array(sol.z, program.n_ineq) if program.n_ineq else None,
                      bound=_array(sol.z_box, n))
        return RawResult(sol.x if sol.x.dtype == np.float64 else np.asarray(sol.x, dtype=float), "optimal", "found",
                         duals, elapsed)
