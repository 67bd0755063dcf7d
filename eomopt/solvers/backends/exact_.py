r"""``exact``: the exact batched engine (:mod:`eomopt.exact`) as a backend, one program per call.

The engine solves the formulations of a force problem (G F = T, lower <= F <= upper,
F >= 0), not a general program, so the adapter *recognises* which of them a reduced,
scaled :class:`~eomopt.formulations.program.Program` is and refuses (claim ``error``, with
what it cannot take) anything else. With n <= 6 variables, A (m <= 3, n), b, P = RᵀR and
the linear term c = q − Rᵀr:

* QP, P diagonal with p_i > 0, c = 0: ``activation`` with f0_i = √(2 / p_i), since
  Σ (x_i / f0_i)² = ½ Σ p_i x_i² (``l2`` and ``activation`` programs);
* QP, p uniform and c uniform (c > 0): ``elastic`` with ρ = 2c / p, since
  ½ p Σ x² + c Σ x = (p / 2)(Σ x² + ρ Σ x) (``elastic`` programs);
* LP with c = q > 0: ``l1`` with weights c;
* QP without equality rows and R = √2 (Ĝ; s I), r = √2 (T̂; 0), q = 0 (``nnls``; Ĝ has at
  most 3 rows): ``nnls`` with G = Ĝ, T = T̂ and the tie-break t = (s / g_s)², g_s = max |Ĝ|,
  so that the engine's ‖Ĝ x − T̂‖² + t g_s² ‖x‖² is the program's objective exactly.

Every lower bound must be finite and >= 0. The program is padded to the engine's six
columns with inactive muscles and to three rows with zero rows (the engine's QP, LP and
certificates take rank-deficient G).

Claims: ``optimal`` only for an answer the engine certified by its KKT figures; the
engine's ``infeasible`` (with a Farkas certificate it verified) as ``infeasible``, for
which the ForceSolver seeks its own proof; an uncertified case is ``not_converged`` (no
fallback solver is called: the ForceSolver's checks are the only judge of a backend's
answer). Duals: the engine's multipliers λ of A x = b satisfy ∇f_e = Aᵀλ + z for its
objective f_e = κ f (κ = 1 for activation and l1, 2 / p for elastic), so in the
convention of :mod:`eomopt.solvers.raw` eq = −λ / κ and bound = −(∇f + Aᵀ eq).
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
    """A program mapped onto the engine: the arguments of :func:`eomopt.exact.solve_one`.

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


def map_program(program) -> Mapping:
    """The engine formulation and arguments of a reduced, scaled program (module docstring).

    Raises:
        Refused: the program is not one of the engine's formulations.
    """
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
    if program.kind == "lp":
        c = program.q
        if not (c > 0).all():
            raise Refused("an LP whose weights are not all positive (the engine's l1 needs w > 0)")
        return Mapping("l1", dict(_padded(program, program.A, program.b), weights=np.r_[c, np.ones(6 - n)]), 1.0)
    if not program.separable:
        if program.n_eq:
            raise Refused("a non-diagonal quadratic term with equality rows")
        G, T, s = _nnls_parts(program)
        gs = float(np.abs(G).max()) if G.size else 0.0
        tie_break = (s / gs) ** 2 if gs > 0 else s * s  # the engine takes g_s = 1 for an all-zero G
        if not (0 < tie_break < np.inf):
            raise Refused(f"an nnls tie-break outside the float range ({tie_break:.3g})")
        return Mapping("nnls", dict(_padded(program, G, T), tie_break=tie_break), 1.0)
    p, c = program.p_diagonal, program.q_total
    if not (p > 0).all():
        raise Refused("a QP with a variable outside the quadratic term (p_i = 0)")
    args = _padded(program, program.A, program.b)
    if not c.any():
        f0 = np.ones(6)
        f0[:n] = np.sqrt(2.0 / p)
        if not np.isfinite(f0).all():
            raise Refused("quadratic weights outside the float range")
        return Mapping("activation", dict(args, f0=f0), 1.0)
    if (p == p[0]).all() and (c == c[0]).all() and c[0] > 0:
        rho = 2.0 * c[0] / p[0]
        if not rho < np.inf:
            raise Refused("an elastic weight ρ = 2c/p outside the float range")
        return Mapping("elastic", dict(args, rho=rho), 2.0 / p[0])
    raise Refused("a QP whose linear term is not zero (l2, activation) or uniform and positive with a uniform "
                  "quadratic term (elastic)")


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

    @classmethod
    def from_name(cls, name: str) -> "ExactBackend":
        from eomopt import __version__

        return cls("exact", "exact", __version__)

    def solve(self, program, settings) -> RawResult:
        start = time.perf_counter()
        if settings.options:
            return RawResult(None, "error", "refused", message=(
                f"the exact engine takes no options, got {', '.join(sorted(settings.options))}"))
        try:
            mapped = map_program(program)
        except Refused as why:
            return RawResult(None, "error", "refused", message=f"the exact engine cannot take {why}")
        from eomopt.exact import solve_one

        res = solve_one(formulation=mapped.formulation, fallback=None, **mapped.kwargs)
        elapsed = time.perf_counter() - start
        n = program.n
        if res.status == "optimal" and res.certified:
            x = res.forces[:n].copy()
            return RawResult(x, "optimal", "optimal (KKT certified)", self._duals(program, mapped, res, x), elapsed)
        if res.status == "infeasible":
            return RawResult(None, "infeasible", "infeasible (Farkas certified)", time_s=elapsed, message=(
                f"the exact engine proved the program infeasible (Farkas gap {res.farkas_gap:.3e} in scaled "
                "units)"))
        if res.status == "error":
            return RawResult(None, "error", "error", time_s=elapsed,
                             message=res.message or "the exact engine failed on this program")
        return RawResult(None, "not_converged", res.status, time_s=elapsed,
                         message=res.message or "the exact engine could not certify this program")

    @staticmethod
    def _duals(program, mapped, res, x) -> Duals:
        """The engine's multipliers in the convention of :mod:`eomopt.solvers.raw` (module docstring)."""
        grad = program.gradient(x)
        if not program.n_eq:
            return Duals(eq=None, bound=-grad)
        eq = -np.asarray(res.multipliers[:program.n_eq], dtype=float) / mapped.kappa
        if not np.isfinite(eq).all():
            return Duals(eq=None, bound=None)
        return Duals(eq=eq, bound=-(grad + program.A.T @ eq))
