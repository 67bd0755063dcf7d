"""The backend interface: one signature, ``solve(program, settings) -> RawResult`` (and its batch
form ``solve_many(programs, settings)``), and a declaration of what the backend can solve.

A backend adapts one solver (or a family, like cvxpy's) to the canonical
:class:`~eomopt.formulations.program.Program`. It declares its capabilities as
:class:`ProgramClass` es; a program is accepted when its
:class:`~eomopt.formulations.program.ProgramShape` fits one of them. The programs it is
given are already reduced (no fixed variable) and scaled (data of order one); it returns
x of that program, its claim and, where the solver gives them, the duals in the
convention of :mod:`eomopt.solvers.raw`. It never raises for a solver failure: the
engine turns an exception into an ``error`` result anyway, but a backend that knows why
says so in ``message``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ProgramClass:
    """A class of programs a backend solves.

    Args:
        kinds: program kinds (``closed-form``, ``qp``, ``lp``, ``miqp``, ``milp``).
        max_vars: largest number of variables, None for any.
        max_eq: largest number of equality rows, None for any.
        inequalities: rows C x <= d are accepted.
        separable_only: P must be diagonal.
        upper: finite upper bounds are accepted.
    """

    kinds: frozenset
    max_vars: int | None = None
    max_eq: int | None = None
    inequalities: bool = True
    separable_only: bool = False
    upper: bool = True

    def __post_init__(self):
        object.__setattr__(self, "kinds", frozenset(self.kinds))

    def refuses(self, shape) -> str | None:
        """Why a program of this shape (a ProgramShape, or a Program) is outside the class, or None.

        Attributes are read only for the restrictions the class has, so that checking a Program
        costs next to nothing for unrestricted classes.
        """
        if shape.kind not in self.kinds:
            return f"a {shape.kind} program"
        if self.max_vars is not None and shape.n > self.max_vars:
            return f"{shape.n} variables (at most {self.max_vars})"
        if self.max_eq is not None and shape.n_eq > self.max_eq:
            return f"{shape.n_eq} equality rows (at most {self.max_eq})"
        if not self.inequalities and shape.n_ineq:
            return "inequality rows"
        if self.separable_only and not shape.separable:  # computed only when asked
            return "a non-diagonal quadratic term"
        if not self.upper and shape.upper_bounded:
            return "upper bounds"
        return None


class Backend:
    """Base class of the adapters.

    Attributes:
        family: ``numpy``, ``cvxpy``, ``qpsolvers`` or ``exact``.
        solver: the name eomopt writes (``clarabel``, ``qpsolvers:daqp``, ``numpy``).
        native: the solver's own lower-case name (``clarabel``, ``daqp``).
        version: version of the package that carries the solver.
        capabilities: the ProgramClasses it solves.
        gives_duals: it returns duals (for information and as candidates of the dual bound).
    """

    family: str = ""
    capabilities: tuple[ProgramClass, ...] = ()
    gives_duals: bool = False

    def __init__(self, solver: str, native: str, version: str):
        self.solver, self.native, self.version = solver, native, version

    def refuses(self, shape) -> str | None:
        """Why this backend cannot solve a program of this shape (or this Program), or None when it can."""
        first = "no capability declared"
        for i, c in enumerate(self.capabilities):
            why = c.refuses(shape)
            if why is None:
                return None
            if i == 0:
                first = why
        return first

    def refuses_formulation(self, formulation) -> str | None:
        """Why this backend cannot solve a formulation whatever its program's shape, or None (default)."""
        return None

    def for_formulation(self, formulation) -> "Backend":
        """This backend for one formulation (default: itself; the exact engine binds the kernel code)."""
        return self

    def solve(self, program, settings):  # pragma: no cover - abstract
        """Solve a reduced, scaled Program with these Settings; return a RawResult."""
        raise NotImplementedError

    def solve_many(self, programs, settings) -> list:
        """One RawResult per program (default: :meth:`solve` on each; a backend with a batch method,
        the exact engine's, overrides it). May raise for the whole list: the ForceSolver then calls
        :meth:`solve` program by program."""
        return [self.solve(p, settings) for p in programs]

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.solver} {self.version}>"
