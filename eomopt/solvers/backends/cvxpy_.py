"""``cvxpy``: any solver cvxpy knows, by its name (``clarabel``, ``scip``, ``highs``, ``osqp``, ...).

Each program *structure* (sizes, which variables are integer, which bounds are finite)
is built once as a parametric cvxpy problem, DPP, with every array of the program a
Parameter, and re-solved with new values. The quadratic term is ½ Σ p_j x_j² with
p = diag(RᵀR) a Parameter when P is diagonal (a compact QP; ½‖√p ∘ x‖², one cone, for
solvers that cvxpy reaches through cones only, such as SCIP), and ½‖R x − r‖² with R a
Parameter otherwise (``nnls``): changing the torque, the orientation, the bounds or a weight never rebuilds it.
A different muscle subset is a different number of variables, hence one more build.

Duals are read from the constraints and mapped to the convention of
:mod:`eomopt.solvers.raw` (the bound multipliers of x >= ℓ enter with a minus sign).
"""

from __future__ import annotations

import time
import warnings
from importlib import metadata

import numpy as np

from eomopt.solvers.backends.base import Backend, ProgramClass
from eomopt.solvers.quiet import quiet_fd1
from eomopt.solvers.raw import Duals, RawResult

#: cvxpy solvers that accept integer variables.
MIP_CAPABLE = {"scip", "highs", "ecos_bb", "gurobi", "mosek", "cbc", "glpk_mi", "cplex", "xpress", "copt", "scipy"}
#: ... of which these take only linear objectives with integers.
MILP_ONLY = {"highs", "scipy", "glpk_mi", "cbc"}
#: cvxpy solvers that take only linear objectives (LP / MILP).
NO_QP = {"glpk", "glpk_mi", "cbc", "scipy"}
#: Python package that carries each solver, for its version.
PACKAGES = {
    "clarabel": "clarabel", "scs": "scs", "ecos": "ecos", "ecos_bb": "ecos", "osqp": "osqp",
    "scip": "PySCIPOpt", "highs": "highspy", "scipy": "scipy", "piqp": "piqp", "proxqp": "proxsuite",
    "daqp": "daqp", "quadprog": "quadprog", "cvxopt": "cvxopt", "gurobi": "gurobipy", "mosek": "Mosek",
    "qpalm": "qpalm", "qpoases": "qpoases", "hpipm": "hpipm", "qpswift": "qpSWIFT", "kvxopt": "kvxopt",
    "numpy": "numpy", "jaxopt_osqp": "jaxopt", "sip": "sip-python",
}


def version_of(solver: str) -> str:
    """Version of the package that carries a solver ('unknown' when not found)."""
    try:
        return metadata.version(PACKAGES.get(solver, solver))
    except metadata.PackageNotFoundError:
        return "unknown"


def _quad_objective(native: str) -> bool:
    """Whether cvxpy hands this solver a quadratic objective (else it reformulates squares as cones)."""
    from cvxpy.reductions.solvers.defines import SOLVER_MAP_CONIC, SOLVER_MAP_QP

    name = native.upper()
    if name in SOLVER_MAP_QP:
        return True
    solver = SOLVER_MAP_CONIC.get(name)
    return bool(solver is not None and getattr(solver, "supports_quad_obj", lambda: False)())


def _claim(status: str) -> str:
    if status in ("optimal", "optimal_inaccurate"):
        return "optimal"  # eomopt's own checks decide
    if status in ("infeasible", "infeasible_inaccurate"):
        return "infeasible"
    if status == "solver_error":
        return "error"
    return "not_converged"  # unbounded (impossible here), user_limit, infeasible_or_unbounded


class _Build:
    """One parametric cvxpy problem for one program structure.

    Matrices whose sparsity pattern is not full (the mixed-integer coupling rows, the zero
    columns of the binaries in G F = T) are built on their pattern only, so the solver sees
    no explicit zeros; a diagonal quadratic term covers only its non-zero diagonal.
    """

    def __init__(self, program, quad_objective: bool = True):
        import cvxpy as cp
        import scipy.sparse as sp

        start = time.perf_counter()
        n = program.n
        integer = program.integrality
        binary = _binaries(program)
        if integer.any():
            # Integer and continuous variables apart (cvxpy's per-index integer attribute fails on
            # vectors), stacked and put back in the program's order. Integers bounded by [0, 1] are
            # declared boolean: the solver then knows them as binaries, and their bounds are not rows.
            self.order = np.concatenate([np.flatnonzero(~integer), np.flatnonzero(integer)])
            kind = {"boolean": True} if binary[integer].all() else {"integer": True}
            self.parts = [cp.Variable(int((~integer).sum()), name="x"),
                          cp.Variable(int(integer.sum()), name="z", **kind)]
            if "integer" in kind:
                binary = np.zeros(n, dtype=bool)
            x = cp.hstack(self.parts)[np.argsort(self.order)]
        else:
            self.order = None
            self.parts = [cp.Variable(n, name="x")]
            x = self.parts[0]
        self.par, self.pattern, self.loaded = {}, {}, {}

        def par(name, shape, **kw):
            self.par[name] = p = cp.Parameter(shape, name=name, **kw)
            return p

        def rows(name, M):
            """M @ x with M a Parameter, on M's sparsity pattern when it is not full."""
            mask = M != 0
            if mask.all():
                return par(name, M.shape) @ x
            r, c = np.nonzero(mask)
            self.pattern[name] = (r, c)
            S = sp.csr_matrix((np.ones(r.size), (r, np.arange(r.size))), shape=(M.shape[0], r.size))
            return S @ cp.multiply(par(name, r.size), x[c])

        self.separable = program.separable
        self.sqrt_p = not quad_objective
        if not program.R.shape[0]:
            objective = par("q", n) @ x
        elif self.separable:
            # ½ Σ p_j x_j² over the non-zero p = diag(RᵀR), a Parameter: for a solver with a quadratic
            # objective a compact QP, Σ p_j x_j²; for a conic one, one second-order cone, ‖√p ∘ x‖².
            self.quad = np.flatnonzero(program.p_diagonal)
            xq = x[self.quad]
            weight = par("p", self.quad.size, nonneg=True)
            quad = cp.sum_squares(cp.multiply(weight, xq)) if self.sqrt_p else cp.sum(cp.multiply(weight, cp.square(xq)))
            objective = par("qt", n) @ x + 0.5 * quad
        else:
            objective = par("q", n) @ x + 0.5 * cp.sum_squares(par("R", program.R.shape) @ x
                                                              - par("r", program.R.shape[0]))
        self.eq = self.ineq = self.lo = self.hi = None
        cons = []
        if program.n_eq:
            self.eq = rows("A", program.A) == par("b", program.n_eq)
            cons.append(self.eq)
        if program.n_ineq:
            self.ineq = rows("C", program.C) <= par("d", program.n_ineq)
            cons.append(self.ineq)
        self.lo_idx = np.flatnonzero(np.isfinite(program.lower) & ~binary)
        self.hi_idx = np.flatnonzero(np.isfinite(program.upper) & ~binary)
        if self.lo_idx.size:
            self.lo = x[self.lo_idx] >= par("lb", self.lo_idx.size)
            cons.append(self.lo)
        if self.hi_idx.size:
            self.hi = x[self.hi_idx] <= par("ub", self.hi_idx.size)
            cons.append(self.hi)
        self.problem = cp.Problem(cp.Minimize(objective), cons)
        if not self.problem.is_dpp():  # a programming error, not a user error
            raise RuntimeError("the cvxpy problem of a canonical program is not DPP")
        self.build_time_s = time.perf_counter() - start

    def value(self) -> np.ndarray | None:
        """x of the last solve, or None."""
        if any(var.value is None for var in self.parts):
            return None
        if self.order is None:
            return np.asarray(self.parts[0].value, dtype=float)
        x = np.empty(self.order.size)
        x[self.order] = np.concatenate([np.asarray(v.value, dtype=float).reshape(-1) for v in self.parts])
        return x

    def load(self, program):
        values = {"q": program.q, "R": program.R, "r": program.r, "A": program.A, "b": program.b,
                  "C": program.C, "d": program.d, "lb": program.lower[self.lo_idx], "ub": program.upper[self.hi_idx]}
        if "p" in self.par:
            p = program.p_diagonal[self.quad]
            values.update(p=np.sqrt(p) if self.sqrt_p else p, qt=program.q_total)
        for name, (r, c) in self.pattern.items():
            values[name] = values[name][r, c]
        last = self.loaded
        for name, p in self.par.items():
            v = values[name]
            # cvxpy validates every assignment; a value that did not change (a constant R, q = 0) is skipped.
            if name not in last or not np.array_equal(last[name], v):
                p.value = v
                last[name] = v


def _binaries(program) -> np.ndarray:
    """Integer variables with bounds exactly [0, 1]."""
    return program.integrality & (program.lower == 0) & (program.upper == 1)


def structure(program) -> tuple:
    """What decides the cvxpy problem's form: sizes, integer variables, finite bounds, sparsity patterns."""
    quad = (program.p_diagonal != 0).tobytes() if program.R.shape[0] and program.separable else b""
    return (program.n, program.n_eq, program.n_ineq, program.R.shape[0], program.separable,
            program.integrality.tobytes(), np.isfinite(program.lower).tobytes(), np.isfinite(program.upper).tobytes(),
            (program.A != 0).tobytes(), (program.C != 0).tobytes(), quad, _binaries(program).tobytes())


class CvxpyBackend(Backend):
    """One cvxpy solver; builds once per program structure (see the module docstring)."""

    family = "cvxpy"
    gives_duals = True

    def __init__(self, solver: str, native: str, version: str):
        super().__init__(solver, native, version)
        kinds = {"lp"}
        if native not in NO_QP:
            kinds.add("qp")
        if native in MIP_CAPABLE:
            kinds.add("milp")
            if native not in MILP_ONLY:
                kinds.add("miqp")
        self.capabilities = (ProgramClass(kinds),)
        self.builds: dict[tuple, _Build] = {}
        self.quad_objective = _quad_objective(native)

    @classmethod
    def names(cls) -> list[str]:
        import cvxpy as cp

        return [s.lower() for s in cp.installed_solvers()]

    @classmethod
    def from_name(cls, name: str) -> "CvxpyBackend":
        return cls(name, name, version_of(name))

    def build_for(self, program) -> tuple[_Build, float]:
        """The build of this program's structure (made on first use) and the time it took (0 if re-used)."""
        key = structure(program)
        build = self.builds.get(key)
        if build is not None:
            return build, 0.0
        build = self.builds[key] = _Build(program, self.quad_objective)
        return build, build.build_time_s

    def solve(self, program, settings) -> RawResult:
        build, build_time = self.build_for(program)
        build.load(program)
        start = time.perf_counter()
        with warnings.catch_warnings(), quiet_fd1(settings.quiet):
            # cvxpy warns on *_INACCURATE statuses; eomopt's own checks judge the answer.
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            build.problem.solve(solver=self.native.upper(), warm_start=False, **settings.options)
        elapsed = time.perf_counter() - start
        raw = str(build.problem.status)
        claim = _claim(raw)
        x = build.value()
        duals = None
        if claim == "optimal" and x is not None and not program.integrality.any():
            duals = self._duals(build, program)
        return RawResult(x, claim, raw, duals, elapsed, build_time)

    @staticmethod
    def _duals(build, program) -> Duals | None:
        def value(con):
            v = None if con is None else con.dual_value
            return None if v is None else np.asarray(v, dtype=float).reshape(-1)

        eq, ineq = value(build.eq), value(build.ineq)
        bound = np.zeros(program.n)
        lo, hi = value(build.lo), value(build.hi)
        if lo is not None:
            bound[build.lo_idx] -= lo
        if hi is not None:
            bound[build.hi_idx] += hi
        return Duals(eq=eq, ineq=ineq, bound=bound)
