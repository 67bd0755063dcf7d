"""What a backend returns: the raw result of one solve, before eomopt's checks.

A backend's word is a *claim*: :data:`CLAIMS` says what it may claim, and
:meth:`RawResult.sanitized` turns malformed answers (no x, NaN or inf entries, a wrong
shape) into ``not_converged`` or ``error`` before anything else looks at them. The
final status of a solve is settled by the one checker, :func:`eomopt.solvers.assess.assess`,
from the forces alone (residuals, bounds, a duality gap, a Farkas certificate), never from
the claim.

Duals follow the qpsolvers convention: at a solution of
min f(x) s.t. A x = b, C x <= d, l <= x <= u,

    ∇f(x) + Aᵀ eq + Cᵀ ineq + bound = 0,    ineq >= 0,
    bound_i > 0 where x_i is at its upper bound, < 0 at its lower bound.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

#: What a backend may claim about its answer.
CLAIMS = (
    "optimal",        # the backend says x solves the program (eomopt checks it)
    "infeasible",     # the backend says no x exists (eomopt looks for a proof)
    "not_converged",  # the backend stopped without an answer (iteration limit, "not found", ...)
    "error",          # the backend raised or returned something malformed
)


@dataclass(frozen=True)
class Duals:
    """Multipliers of the equality rows, inequality rows and bounds (see the module docstring).

    Each is an array, or None when the backend does not give it.
    """

    eq: np.ndarray | None = None
    ineq: np.ndarray | None = None
    bound: np.ndarray | None = None


@dataclass(frozen=True)
class RawResult:
    """One backend answer.

    Args:
        x: the solution of the program the backend was given, shape (n,), or None.
        status: the backend's claim, one of :data:`CLAIMS`.
        raw_status: the solver's own status string (``optimal``, ``found``, ``MAX_ITER``...).
        duals: multipliers where the backend gives them, else None.
        time_s: time inside the solver call (s).
        build_time_s: time spent building the solver's problem for this call (s), 0 when re-used.
        message: why, when the claim is not ``optimal``.
    """

    x: np.ndarray | None
    status: str
    raw_status: str = ""
    duals: Duals | None = None
    time_s: float = 0.0
    build_time_s: float = 0.0
    message: str = ""

    def __post_init__(self):
        if self.status not in CLAIMS:
            raise ValueError(f"backend claim must be one of {CLAIMS}, got {self.status!r}")

    def sanitized(self, n: int) -> "RawResult":
        """This result with a malformed answer downgraded: no x → ``not_converged``; NaN, inf or
        a wrong shape → ``error``. An x is dropped unless the claim is ``optimal``."""
        if self.status != "optimal":
            return replace(self, x=None) if self.x is not None else self
        x = self.x
        if isinstance(x, np.ndarray) and x.dtype == np.float64 and x.shape == (n,) and np.isfinite(x).all():
            return self
        if self.x is None:
            return replace(self, status="not_converged",
                           message=self.message or f"solver returned no solution ({self.raw_status or 'None'})")
        try:
            x = np.asarray(self.x, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return replace(self, x=None, status="error", message=f"solver returned a malformed x: {self.x!r}"[:300])
        if x.shape != (n,):
            return replace(self, x=None, status="error", message=f"solver returned x of shape {x.shape}, expected ({n},)")
        if not np.all(np.isfinite(x)):
            return replace(self, x=None, status="error", message="solver returned non-finite values (NaN or inf)")
        return replace(self, x=x)
