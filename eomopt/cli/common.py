"""Command-line arguments shared by several commands, and the checks every command runs first.

Everything here is light (no numpy, solvers or pandas at import): the commands call these
checks before they import the heavy libraries, so that bad arguments and unusable output
paths are reported at once, before any work.
"""

from __future__ import annotations

import contextlib
import math

from eomopt.errors import InputError
from eomopt.mechanics.fick import FICK_RULE


def add_case_arguments(p, *, muscles: bool = True):
    """Arguments shared by the commands that set up a torque target at one orientation."""
    p.add_argument("--problem", default=None, help="problem file or bundled name (default problems/kim2020.toml)")
    target = p.add_mutually_exclusive_group()
    target.add_argument("--motion", default=None, help="primitive motion, comma-separated list, or 'all'")
    target.add_argument("--torque", default=None, metavar="TX,TY,TZ", help="torque vector (N·m)")
    p.add_argument("--magnitude", type=float, default=None, metavar="NM",
                   help="torque magnitude (N·m); default I·α for 10° in 0.1 s")
    p.add_argument("--orientation", default=None, metavar="YAW,PITCH,ROLL", help=f"Fick angles (deg), default 0,0,0; {FICK_RULE}")
    if muscles:
        p.add_argument("--muscles", default=None, metavar="LR,MR,...", help="muscles allowed to pull (default all)")
    p.add_argument("--hill", action="store_true", help="apply Hill force bounds at the orientation")


def check_outputs(*files, dirs=(), what: str = "--output") -> None:
    """Pre-flight check of every output path a command was given, before any work.

    Args:
        files: files the command will write (``None`` entries are skipped).
        dirs: folders the command will write into.
        what: the option that named them, for the message.

    Raises:
        OutputError: a path is not (or cannot become) a regular file, or a folder, that can
            be written (see :func:`eomopt.files.check_output_file`).
    """
    from eomopt.files import check_output_dir, check_output_file

    for path in files:
        if path is not None:
            check_output_file(path, what=what)
    for path in dirs:
        if path is not None:
            check_output_dir(path, what=what)


#: Exit code of a command that ran but in which no case succeeded (equal to
#: :data:`eomopt.cli.main.EXIT_NO_CASE_SUCCEEDED`).
EXIT_NO_CASE_SUCCEEDED = 3
#: Row statuses that carry no answer: a case with one of these did not succeed.
FAILED_STATUSES = ("error", "not_converged")


def no_case_succeeded(command: str, statuses) -> int:
    """The exit code for a finished command: 0, or 3 when it had cases and every one failed.

    A case failed when its status is one of :data:`FAILED_STATUSES` (an ``infeasible``
    with its certificate, an ``unproven`` search row, ... are answers). Prints one line on
    stderr saying so, after the outputs were written.
    """
    statuses = [str(s) for s in statuses]
    if not statuses or not all(s in FAILED_STATUSES for s in statuses):
        return 0
    import sys
    from collections import Counter

    counts = ", ".join(f"{k} {v}" for k, v in sorted(Counter(statuses).items()))
    n = len(statuses)
    print(f"eomopt {command}: no case succeeded ({n} case{'s' if n != 1 else ''}: {counts}); exit code "
          f"{EXIT_NO_CASE_SUCCEEDED}", file=sys.stderr)
    return EXIT_NO_CASE_SUCCEEDED


def check_distinct_outputs(*named) -> None:
    """Refuse two outputs of one command on one path (the second would overwrite the first).

    Args:
        named: ``(how it was given, path)`` pairs (``("--sto", "x.csv")``); ``None`` paths
            are skipped. Paths are compared after resolving symbolic links, ``..`` and case
            of the working folder, and by device and inode when both exist (hard links).

    Raises:
        InputError: naming both options and the path.
    """
    import os

    seen = []
    for what, path in named:
        if path is None:
            continue
        real = os.path.realpath(os.path.abspath(os.fspath(path)))
        for other_what, other_path, other_real in seen:
            same = real == other_real
            if not same and os.path.exists(real) and os.path.exists(other_real):
                same = os.path.samefile(real, other_real)
            if same:
                raise InputError(f"{other_what} {os.fspath(other_path)!r} and {what} {os.fspath(path)!r} are the "
                                 "same file: one output would overwrite the other; give two different paths")
        seen.append((what, path, real))


def split_list(text, option: str, *, allowed=None, what: str = "value") -> list[str]:
    """Split a comma-separated option value; refuse empty lists, empty items and duplicates.

    Args:
        text: the option's value.
        option: the option's name (``--formulation``), named in every message.
        allowed: the valid items, if known; an unknown item is refused with the list.
        what: what an item is, for the message (``formulation``).

    Returns:
        The items, stripped of surrounding spaces, in the order given.

    Raises:
        InputError: naming the option, the value and what was expected.
    """
    expected = f"; expected one or more of {', '.join(allowed)}" if allowed else ""
    raw = str(text)
    if not raw.strip().strip(","):
        raise InputError(f"{option} {raw!r}: no {what} given{expected}")
    items = [part.strip() for part in raw.split(",")]
    for i, item in enumerate(items, 1):
        if not item:
            raise InputError(f"{option} {raw!r}: {what} {i} of {len(items)} is empty (a stray comma?)")
    seen = set()
    for item in items:
        if item in seen:
            raise InputError(f"{option} {raw!r}: {what} {item!r} is listed twice")
        seen.add(item)
        if allowed is not None and item not in allowed:
            raise InputError(f"{option} {raw!r}: unknown {what} {item!r}{expected}")
    return items


def check_number(value, option: str, *, unit: str = "", positive: bool = False, nonneg: bool = False,
                 within=None):
    """Refuse a non-finite (or non-positive / negative, or outside ``within = (low, high)``) number; None passes.

    Every message states what is allowed (the range, when there is one), NaN's included.
    """
    if value is None:
        return None
    unit = f" {unit}" if unit else ""
    allowed = f" from {within[0]:g} to {within[1]:g}" if within is not None else (
        " > 0" if positive else (" >= 0" if nonneg else ""))
    if not math.isfinite(value):
        raise InputError(f"{option} expects a finite number{allowed}{unit}, got {value!r}")
    if within is not None and not within[0] <= value <= within[1]:
        raise InputError(f"{option} expects a number{allowed}{unit}, got {value!r}")
    if positive and not value > 0:
        raise InputError(f"{option} expects a positive number{unit}, got {value!r}")
    if nonneg and value < 0:
        raise InputError(f"{option} expects a number >= 0{unit}, got {value!r}")
    return value


def check_positive_int(value, option: str, *, maximum: int | None = None):
    """Refuse a non-positive integer (or one above ``maximum``) given to ``option``; None passes."""
    if value is None:
        return None
    if value < 1 or (maximum is not None and value > maximum):
        limit = f" from 1 to {maximum}" if maximum is not None else " >= 1"
        raise InputError(f"{option} expects an integer{limit}, got {value}")
    return value


def load_problem_arg(text, option: str = "--problem"):
    """Resolve and load the problem a command names (default kim2020); errors name the option.

    Returns:
        The validated :class:`~eomopt.model.eye.EyeModel`.
    """
    from eomopt.errors import ProblemError
    from eomopt.model.problem_file import DEFAULT_PROBLEM, bundled_problems, load_problem, resolve_problem

    if text is not None and not str(text).strip():
        raise InputError(f"{option} {text!r}: no problem given; give a problem file or a bundled name "
                         f"({', '.join(bundled_problems())})")
    try:
        path = resolve_problem(DEFAULT_PROBLEM if text is None else text)
    except ProblemError as exc:
        raise InputError(f"{option} {text!r}: {exc.reason}") from None
    return load_problem(path)  # a malformed file: the ProblemError names the file, the muscle and the field


@contextlib.contextmanager
def naming(option: str, value, errors=(InputError,)):
    """Prefix an error raised inside (InputError, or ``errors``) with the option and its value.

    The error becomes an :class:`InputError` ``"--option 'value': message"``; one that
    already starts with the option's name is left as it is.
    """
    try:
        yield
    except errors as exc:
        if str(exc).startswith(option):
            raise
        raise InputError(f"{option} {value!r}: {exc}") from None
