"""One settings table for every backend: the accuracy options of each solver, in its own words.

Every row is used wherever the solver is reached: the same CLARABEL options go to
``clarabel`` (through cvxpy) and to ``qpsolvers:clarabel``, because both hand options to
the solver verbatim. Tolerances are tight because eomopt recomputes residuals, bounds and
a duality gap anyway and would rather certify an accurate answer than reject a loose one.
Users add or override options with ``ForceSolver(..., options={...})``.

A row also says whether the solver may print from C code to file descriptor 1 (HiGHS's
banner, OSQP's "Polishing not needed"), which :func:`~eomopt.solvers.quiet.quiet_fd1`
then silences. Only the solvers known to be silent (DAQP, quadprog) are called without
that redirection, which saves a few system calls on the fastest path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType


@dataclass(frozen=True)
class SolverSettings:
    """The settings row of one solver.

    Args:
        options: native option name → value (tolerances, iteration limits).
        prints: the solver may write to fd 1 from C code.
    """

    options: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    prints: bool = True

    def __post_init__(self):
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))


#: The table, by the solver's lower-case native name.
SOLVER_SETTINGS: dict[str, SolverSettings] = {
    "clarabel": SolverSettings({"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "tol_ktratio": 1e-8}),
    "osqp": SolverSettings({"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 200000, "polishing": True}),
    "scs": SolverSettings({"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200000}),
    "ecos": SolverSettings({"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10}),
    # PIQP's duality-gap tolerances are separate; at their defaults cvxpy + PIQP stopped 1.1e-7 off the l2 optimum.
    "piqp": SolverSettings({"eps_abs": 1e-12, "eps_rel": 1e-12, "eps_duality_gap_abs": 1e-12,
                            "eps_duality_gap_rel": 1e-12}),
    "proxqp": SolverSettings({"eps_abs": 1e-12, "eps_rel": 0.0}),
    # SCIP derives its LP tolerance as feastol x 1e-3 and refuses < 1e-10 without GMP.
    "scip": SolverSettings({"scip_params": {"numerics/feastol": 1e-7, "limits/gap": 0.0}}),
    "highs": SolverSettings({"mip_feasibility_tolerance": 1e-9, "primal_feasibility_tolerance": 1e-9,
                             "output_flag": False, "log_to_console": False, "mip_rel_gap": 0.0}),
    "daqp": SolverSettings(prints=False),
    "quadprog": SolverSettings(prints=False),
}

#: The row of a solver the table does not list: no options, silenced in case it prints.
UNLISTED = SolverSettings()


@dataclass(frozen=True)
class Settings:
    """What a backend is given with each program.

    Args:
        solver: the solver's native name, lower case (``clarabel``, ``daqp``).
        options: native options: the table's row, then the user's overrides.
        quiet: silence fd 1 around the call.
    """

    solver: str
    options: MappingProxyType
    quiet: bool = True

    @classmethod
    def for_solver(cls, solver: str, overrides: dict | None = None) -> "Settings":
        """The settings of a solver: its row of :data:`SOLVER_SETTINGS` with ``overrides`` on top."""
        row = SOLVER_SETTINGS.get(solver.lower(), UNLISTED)
        options = {**row.options, **(overrides or {})}
        quiet = row.prints and not options.get("verbose", False)
        return cls(solver.lower(), MappingProxyType(options), quiet)


def settings_table() -> list[tuple[str, str]]:
    """(solver, options as ``name=value, ...``) for every row, for reports."""
    return [(name, ", ".join(f"{k}={v}" for k, v in row.options.items()) or "defaults")
            for name, row in SOLVER_SETTINGS.items()]
