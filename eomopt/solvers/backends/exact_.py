r"""``exact``: the exact batched engine (:mod:`eomopt.exact`) as a backend, one program per call.

The formulation says which of the engine's objectives it is (``formulation.kernel`` and
``formulation.kernel_params()``, see :mod:`eomopt.formulations.base`): the ForceSolver
binds it to this backend (:meth:`ExactBackend.for_formulation`), and a formulation
without a kernel is refused before any solve. The engine never guesses a formulation
back from a program. The program it is given (reduced and scaled by the ForceSolver's
reductions) supplies the arrays in the layout the code fixes. With n <= 6 variables,
A (m <= 3, n), b, P = RᵀR and the linear term c = q − Rᵀr:

* ``l2``: P = p I, c = 0 (the scaled ‖x‖²: p = 2);
* ``activation``: P diagonal, p_i > 0, c = 0: f0_i = √(2 / p_i), since
  Σ (x_i / f0_i)² = ½ Σ p_i x_i²;
* ``elastic``: P = p I, c uniform: ρ = 2c / p in the program's units, since
  ½ p Σ x² + c Σ x = (p / 2)(Σ x² + ρ Σ x);
* ``l1``: an LP with weights c > 0 (the formulation's weights times the scale's factor);
* ``nnls``: no equality rows, R = √2 (Ĝ; s I), r = √2 (T̂; 0), q = 0 (Ĝ has at most 3
  rows): G = Ĝ, T = T̂ and the formulation's own tie-break t (scale-free).

A program that is not in the layout of its formulation's code is refused (claim
``error``, with what it cannot take). Every lower bound must be finite and >= 0. The
program is padded to the engine's six columns with inactive muscles and to three rows
with zero rows (the engine's QP, LP and certificates take rank-deficient G).

Claims: ``optimal`` only for an answer the engine certified by its KKT figures; the
engine's ``infeasible`` (with a Farkas certificate it verified) as ``infeasible``, for
which the ForceSolver seeks its own proof; an uncertified case is ``not_converged`` (no
fallback solver is called: the ForceSolver's checks are the only judge of a backend's
answer). Duals: the engine's multipliers λ of A x = b satisfy ∇f_e = Aᵀλ + z for its
objective f_e = κ f (κ = 1 for l2, activation, l1 and nnls, 2 / p for elastic), so in
the convention of :mod:`eomopt.solvers.raw` eq = −λ / κ and bound = −(∇f + Aᵀ eq).
"""

from __future__ import annotations

import math
import time

import numpy as np

from eomopt.solvers.backends.base import Backend, ProgramClass
from eomopt.solvers.raw import Duals, RawResult

_SQRT2 = math.sqrt(2.0)


class Refused(Exception):
    """The program is not one the engine solves (the message says why)."""


class Mapping:
    """A program mapped onto the engine: the arguments of :func:`eomopt.exact.solve_one` for one case.

    Attributes:
        formulation: engine formulation name.
        kwargs: keyword arguments of solve_one (G, torque, bounds, mask, parameters).
        kappa: engine objective / program objective (for the duals).
    """

    def __init__(self, formulation, kwargs, kappa):
        self.formulation, self.kwargs, self.kappa = formulation, kwargs, kappa


def _padded(program, G, T):
    """The engine's (3, 6) G, (3,) torque and (6,) bounds and mask for the program's n columns."""
    n, m = program.n, G.shape[0]
    G6 = np.zeros((3, 6))
    G6[:m, :n] = G
    T3 = np.zeros(3)
    T3[:m] = T
    lower, upper = np.zeros(6), np.full(6, np.inf)
    lower[:n], upper[:n] = program.lower, program.upper
    active = np.zeros(6, dtype=bool)
    active[:n] = True
    return dict(G=G6, torque=T3, lower=lower, upper=upper, active=active)


def _nnls_parts(program):
    """(Ĝ, T̂, s) of an nnls program R = √2 (Ĝ; s I), r = √2 (T̂; 0), q = 0; raises Refused otherwise."""
    R, r, n = program.R, program.r, program.n
    k = R.shape[0] - n
    if not 0 <= k <= 3:
        raise Refused(f"a non-diagonal quadratic term with {R.shape[0]} rows that is not eomopt's nnls "
                      "(‖G x − T‖² over at most 3 torque rows plus a tie-break ε‖x‖²)")
    tie = R[k:]
    s = tie[0, 0] / _SQRT2 if n else 0.0
    if program.q.any() or r[k:].any() or not s > 0 or not np.array_equal(tie, tie[0, 0] * np.eye(n)):
        raise Refused("a non-diagonal quadratic term that is not eomopt's nnls (‖G x − T‖² plus a uniform "
                      "tie-break ε‖x‖², no linear term)")
    return R[:k] / _SQRT2, r[:k] / _SQRT2, s


def map_program(program, kernel: str, params: dict | None = None) -> Mapping:
    """The engine's arguments for a reduced, scaled program of a formulation with kernel code ``kernel``.

    Args:
        program: the reduced, scaled Program.
        kernel: the formulation's kernel code (``formulation.kernel``).
        params: the formulation's ``kernel_params()`` (the nnls tie-break is taken from it).

    Raises:
        Refused: the program is not in the layout of its code (module docstring).
    """
    params = params or {}
    n = program.n
    if program.kind not in ("qp", "lp"):
        raise Refused(f"a {program.kind} program")
    if n > 6 or program.n_eq > 3 or program.n_ineq:
        raise Refused(f"{n} variables, {program.n_eq} equality rows and {program.n_ineq} inequality rows "
                      "(at most 6, 3 and 0)")
    if not n:
        raise Refused("a program without variables")
    if not (np.isfinite(program.lower).all() and (program.lower >= 0).all()):
        raise Refused("lower bounds that are negative or infinite (the engine solves F >= lower >= 0)")
    if kernel == "l1":
        c = program.q
        if program.kind != "lp" or not (c > 0).all():
            raise Refused("an l1 program that is not an LP with positive weights")
        return Mapping("l1", dict(_padded(program, program.A, program.b), weights=np.r_[c, np.ones(6 - n)]), 1.0)
    if kernel == "nnls":
        if program.kind != "qp" or program.n_eq:
            raise Refused("an nnls program with equality rows")
        G, T, _ = _nnls_parts(program)
        tie_break = params.get("tie_break")
        if tie_break is None:
            raise Refused("an nnls formulation without its tie-break")
        return Mapping("nnls", dict(_padded(program, G, T), tie_break=float(tie_break)), 1.0)
    if program.kind != "qp" or not program.separable:
        raise Refused(f"a {kernel} program that is not a separable QP")
    p, c = program.p_diagonal, program.q_total
    if not (p > 0).all():
        raise Refused("a QP with a variable outside the quadratic term (p_i = 0)")
    args = _padded(program, program.A, program.b)
    if kernel == "l2" and not c.any() and (p == p[0]).all():
        return Mapping("l2", args, 2.0 / p[0])
    if kernel == "activation" and not c.any():
        f0 = np.ones(6)
        f0[:n] = np.sqrt(2.0 / p)
        if not np.isfinite(f0).all():
            raise Refused("quadratic weights outside the float range")
        return Mapping("activation", dict(args, f0=f0), 1.0)
    if kernel == "elastic" and (p == p[0]).all() and (c == c[0]).all() and c[0] >= 0:
        rho = 2.0 * c[0] / p[0]
        if not rho < np.inf:
            raise Refused("an elastic weight ρ = 2c/p outside the float range")
        return Mapping("elastic", dict(args, rho=rho), 2.0 / p[0])
    raise Refused(f"a QP that is not in the layout of the {kernel} kernel (zero linear term for l2 and activation, "
                  "uniform quadratic and linear terms for elastic)")


class ExactBackend(Backend):
    """The exact engine's adapter (see the module docstring)."""

    family = "exact"
    capabilities = (
        ProgramClass({"qp", "lp"}, max_vars=6, max_eq=3, inequalities=False, separable_only=True),
        ProgramClass({"qp"}, max_vars=6, max_eq=0, inequalities=False),  # bound-constrained least squares (nnls)
    )
    gives_duals = True

    @classmethod
    def names(cls) -> list[str]:
        """The solver names this backend serves."""
        return ["exact"]

    def __init__(self, solver: str, native: str, version: str, kernel: str | None = None,
                 params: dict | None = None):
        super().__init__(solver, native, version)
        self.kernel, self.params = kernel, dict(params or {})

    @classmethod
    def from_name(cls, name: str) -> "ExactBackend":
        from eomopt import __version__

        return cls("exact", "exact", __version__)

    def refuses_formulation(self, formulation) -> str | None:
        if getattr(formulation, "kernel", None) is None:
            return f"the formulation '{formulation.name}', which has no exact kernel"
        return None

    def for_formulation(self, formulation) -> "ExactBackend":
        """This backend bound to a formulation's kernel code and parameters."""
        return ExactBackend(self.solver, self.native, self.version, formulation.kernel, formulation.kernel_params())

    def solve(self, program, settings) -> RawResult:
        return self.solve_many([program], settings)[0]

    def solve_many(self, programs, settings) -> list[RawResult]:
        """One RawResult per program, the engine called once for all it takes (:func:`eomopt.exact.solve_batch`;
        :func:`eomopt.exact.solve_one` for a single program: the same numbers, bit for bit)."""
        from eomopt.exact import solve_batch, solve_one

        start = time.perf_counter()
        if settings.options:
            return [RawResult(None, "error", "refused", message=(
                f"the exact engine takes no options, got {', '.join(sorted(settings.options))}"))] * len(programs)
        if self.kernel is None:
            return [RawResult(None, "error", "refused", message=(
                "the exact engine needs the formulation's kernel code (ForceSolver binds it)"))] * len(programs)
        out: list[RawResult | None] = [None] * len(programs)
        mapped = {}
        for i, program in enumerate(programs):
            try:
                mapped[i] = map_program(program, self.kernel, self.params)
            except Refused as why:
                out[i] = RawResult(None, "error", "refused", message=f"the exact engine cannot take {why}")
        if not mapped:
            return out
        order = list(mapped)
        code = mapped[order[0]].formulation
        if len(order) == 1:
            res = solve_one(formulation=code, **mapped[order[0]].kwargs)
        else:
            stacked = {key: np.stack([mapped[i].kwargs.get(key, default) for i in order])
                       for key, default in (("G", None), ("torque", None), ("lower", None), ("upper", None),
                                            ("active", None), ("f0", np.ones(6)), ("weights", np.ones(6)))}
            rho = np.array([mapped[i].kwargs.get("rho", 0.0) for i in order])
            res = solve_batch(stacked.pop("G"), stacked.pop("torque"), formulation=code, rho=rho,
                              tie_break=mapped[order[0]].kwargs.get("tie_break"), **stacked)
        elapsed = (time.perf_counter() - start) / len(order)
        for row, i in enumerate(order):
            out[i] = self._raw(programs[i], mapped[i], res, row, elapsed)
        return out

    def _raw(self, program, mapped, res, row, elapsed) -> RawResult:
        """The RawResult of one row of the engine's answer."""
        status = str(res.status[row])
        if status == "optimal" and res.certified[row]:
            x = res.forces[row, :program.n].copy()
            return RawResult(x, "optimal", "optimal (KKT certified)", self._duals(program, mapped, res.multipliers[row], x),
                             elapsed)
        if status == "infeasible":
            return RawResult(None, "infeasible", "infeasible (Farkas certified)", time_s=elapsed, message=(
                f"the exact engine proved the program infeasible (Farkas gap {res.farkas_gap[row]:.3e} in scaled "
                "units)"))
        if status == "error":
            return RawResult(None, "error", "error", time_s=elapsed,
                             message=res.messages.get(row) or "the exact engine failed on this program")
        return RawResult(None, "not_converged", status, time_s=elapsed,
                         message=res.messages.get(row) or "the exact engine could not certify this program")

    @staticmethod
    def _duals(program, mapped, multipliers, x) -> Duals:
        """The engine's multipliers in the convention of :mod:`eomopt.solvers.raw` (module docstring)."""
        grad = program.gradient(x)
        if not program.n_eq:
            return Duals(eq=None, bound=-grad)
        eq = -np.asarray(multipliers[:program.n_eq], dtype=float) / mapped.kappa
        if not np.isfinite(eq).all():
            return Duals(eq=None, bound=None)
        return Duals(eq=eq, bound=-(grad + program.A.T @ eq))
