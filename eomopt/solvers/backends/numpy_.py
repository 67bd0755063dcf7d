"""``numpy``: the closed forms, min ½‖c x − r‖² s.t. A x = b, by x = A⁺ b + (I − A⁺A) e, e = r / c.

This is the paper's Eq. 6 (e the null vector, A = G) and, on the muscles Table 4 keeps,
Eq. 9. When b is outside the range of A the formula gives the least-squares x nearest to
e, and the checks report ``torque_not_met``. The equality duals ν = −c² (A⁺)ᵀ (x − e)
satisfy stationarity c² (x − e) + Aᵀν = 0 when A has full row rank.
"""

from __future__ import annotations

import time
from importlib import metadata

import numpy as np

from eomopt.solvers.backends.base import Backend, ProgramClass
from eomopt.solvers.raw import Duals, RawResult


class NumpyBackend(Backend):
    """The closed-form backend (programs of kind ``closed-form`` only)."""

    family = "numpy"
    capabilities = (ProgramClass({"closed-form"}, inequalities=False, upper=False),)
    gives_duals = True

    @classmethod
    def names(cls) -> list[str]:
        """The solver names this backend serves."""
        return ["numpy"]

    @classmethod
    def from_name(cls, name: str) -> "NumpyBackend":
        return cls("numpy", "numpy", metadata.version("numpy"))

    def solve(self, program, settings) -> RawResult:
        start = time.perf_counter()
        A, b, c = program.A, program.b, program.R[0, 0]
        e = program.r / c
        A_pinv = np.linalg.pinv(A)
        x = A_pinv @ b + e - A_pinv @ (A @ e)
        nu = -c * c * (A_pinv.T @ (x - e))
        return RawResult(x, "optimal", "closed form", Duals(eq=nu), time.perf_counter() - start)
