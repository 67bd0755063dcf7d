"""One exception hierarchy for eomopt.

Every error a user can cause derives from :class:`EomoptError`; the CLI turns it into a
one-line message and exit code 2. Each exception carries the data that explain it, and
its message says how to fix the input.
"""

from __future__ import annotations


class EomoptError(Exception):
    """Base class of every error eomopt raises on purpose."""


class ProblemError(EomoptError, ValueError):
    """A problem file (or an in-memory model) is malformed.

    Args:
        message: what was expected.
        file: path of the problem file, or ``None`` for an in-memory model.
        muscle: muscle name the error concerns, if any.
        field: field (key) the error concerns, if any.
    """

    def __init__(self, message: str, *, file=None, muscle=None, field=None):
        self.file = None if file is None else str(file)
        self.muscle = muscle
        self.field = field
        self.reason = message
        where = []
        if self.file:
            where.append(self.file)
        if muscle:
            where.append(f"muscle {muscle}")
        if field:
            where.append(f"field '{field}'")
        prefix = ": ".join([", ".join(where)]) if where else "problem"
        super().__init__(f"{prefix}: {message}")


class InputError(EomoptError, ValueError):
    """A function or command-line argument is invalid (unknown motion, muscle, ...)."""


class SolverNotFoundError(EomoptError, ValueError):
    """The requested solver is not installed; the message lists the installed ones.

    Args:
        solver: the name asked for.
        available: names of the solvers that can be used instead.
    """

    def __init__(self, solver: str, available):
        self.solver = solver
        self.available = list(available)
        super().__init__(
            f"unknown or uninstalled solver '{solver}'; installed: "
            + ", ".join(self.available)
        )


class FormulationError(EomoptError, ValueError):
    """A formulation was asked for something it cannot do (unknown name, wrong solver)."""


class SweepSpecError(EomoptError, ValueError):
    """A sweep specification is malformed; names the file and the key."""

    def __init__(self, message: str, *, file=None, key=None):
        self.file = None if file is None else str(file)
        self.key = key
        where = ", ".join(p for p in (self.file, f"key '{key}'" if key else None) if p)
        super().__init__(f"{where or 'sweep spec'}: {message}")


class OutputError(EomoptError):
    """An output path cannot be written (not a regular file, read-only, disk full, ...).

    Args:
        message: what failed and why (the operating system's reason).
        path: the file or folder concerned.
        what: how the path was given (``--output``, ``checkpoint``, ...).
        exit_code: the CLI's exit code: 2 for a path that cannot be used (checked before
            any work), 1 for a fault while writing (disk full, file-size limit).
    """

    def __init__(self, message: str, *, path=None, what: str = "output", exit_code: int = 2):
        self.path = None if path is None else str(path)
        self.what = what
        self.exit_code = exit_code
        where = f"{what} {self.path!r}" if self.path is not None else what
        super().__init__(f"{where}: {message}")
