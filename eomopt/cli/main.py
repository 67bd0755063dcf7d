"""The ``eomopt`` command: a thin argparse layer over the library.

Each sub-command lives in its own module of this package with ``add_parser(sub)`` and
``run(args) -> int``. Only the module of the command being run is imported (the others
get a one-line entry from :data:`COMMANDS`), and the command modules import the heavy
libraries (cvxpy, scipy, pandas, matplotlib, dask) inside ``run``, so that ``--help`` and
errors in the arguments come back at once.

Exit codes: 0 success; 3 the command ran, but no case succeeded (every row has status
``error`` or ``not_converged``; the outputs are written); 1 a fault of the machine while writing an output (disk full, a
file-size limit) or any other operating-system error, one line; 2 bad input (arguments,
problem files, sweep specs, an output path that cannot be written, a sweep already
running on the same output), one line naming the input, checked before any work where it
can be; 130 interrupted by SIGINT (Ctrl-C), 143 terminated by SIGTERM. Nothing the user
typed produces a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import re
import signal
import sys
import threading
from pathlib import Path

from eomopt import __version__
from eomopt.errors import EomoptError

#: Sub-commands and their one-line help, in the order ``eomopt --help`` lists them.
COMMANDS = {
    "solve": "muscle forces for a motion or torque",
    "search": "which muscle sets balance a motion (all 63 subsets, with certificates)",
    "paper": "check the paper's claims on the bundled anatomies (Markdown report and CSV tables)",
    "simulate": "simulate a motion: force, torque and length histories, residual rotation",
    "sweep": "run a sweep spec (TOML) into one CSV",
    "reproduce": "run the paper report, simulations and studies into reports/",
    "geometry": "path lengths, moment arms and wrap state of each muscle at an orientation",
    "convert": "convert an OpenSim model (.osim) into a problem file (.toml)",
}

#: Exit code of a run stopped by SIGTERM (128 + 15, the shell's convention).
EXIT_TERMINATED = 128 + signal.SIGTERM


#: Exit code of a run in which no case succeeded (every row ``error`` or ``not_converged``).
EXIT_NO_CASE_SUCCEEDED = 3


class Parser(argparse.ArgumentParser):
    """argparse with the CLI's two promises: negative numbers are values, every error is one line.

    argparse takes any word starting with ``-`` for an option unless it is a plain number
    (``-10``), so ``--orientation -10,0,0`` failed with "expected one argument". Here a
    word that starts with a minus sign followed by a digit, a point or ``inf`` / ``nan``
    (``-10,0,0``, ``-.5``, ``-1e-5,0,0``, ``-inf``) is a value (no option of eomopt looks
    like that). Errors are printed as ``eomopt CMD: error: <message>`` on one line, without
    the usage, with exit code 2.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message):
        text = " ".join(str(message).split())
        self.exit(2, f"{self.prog}: error: {text} (see '{self.prog} --help')\n")


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that it unwinds like Ctrl-C (workers stopped, files kept)."""


def _verbosity_parent() -> argparse.ArgumentParser:
    """``-v`` accepted after the sub-command too (``eomopt solve -v``); added to the one before it."""
    parent = Parser(add_help=False)
    parent.add_argument("-v", "--verbose", action="count", default=0, dest="verbose_after",
                        help="more log output (-vv for debug)")
    return parent


def _command_of(argv) -> str | None:
    """The sub-command named in ``argv`` (the first word that is not an option), if any."""
    for token in argv:
        if token == "--":
            return None
        if not token.startswith("-"):
            return token
    return None


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The argument parser.

    Args:
        argv: the arguments about to be parsed; only the sub-command they name gets its
            full parser (its module is imported). ``None``: every sub-command's.
    """
    parser = Parser(
        prog="eomopt",
        description="Extraocular muscle forces by optimisation (six muscles, three torque axes).",
        epilog="Exit codes: 0 done; 1 a fault while writing (disk full, file-size limit) or another "
               "operating-system error; 2 bad input or an output path that cannot be written; "
               "3 ran, but no case succeeded (every row error or not_converged; outputs written); "
               "130 interrupted (Ctrl-C); 143 terminated (SIGTERM).",
    )
    parser.add_argument("--version", action="version", version=f"eomopt {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = None if argv is None else _command_of(argv)
    parent = _verbosity_parent()
    for name, summary in COMMANDS.items():
        if argv is not None and name != chosen:
            sub.add_parser(name, help=summary, add_help=False)
            continue
        module = importlib.import_module(f"eomopt.cli.{name}")
        sp = module.add_parser(_WithParents(sub, parent))
        sp.set_defaults(_run=module.run)
    return parser


class _WithParents:
    """The sub-parsers action, adding the shared ``-v`` option to every parser a command module adds."""

    def __init__(self, sub, parent):
        self._sub, self._parent = sub, parent

    def add_parser(self, name, **kwargs):
        kwargs["parents"] = [*kwargs.get("parents", ()), self._parent]
        return self._sub.add_parser(name, **kwargs)


def _raise_terminated(signum, frame):
    raise Terminated()


def _usable_folder(path: Path) -> bool:
    """matplotlib's own test of its folder: create it if missing, then a writable directory."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return path.is_dir() and os.access(path, os.W_OK)


def matplotlib_config_dir() -> str | None:
    """Point matplotlib at a temporary folder when its own config or cache folder cannot be written.

    Without a writable ``~/.config/matplotlib`` and ``~/.cache/matplotlib`` (a read-only
    HOME, a container without one) matplotlib prints two warnings when it is imported and
    then uses a temporary folder anyway. The command line does the same, quietly: it sets
    ``MPLCONFIGDIR`` to a temporary folder (removed at exit) only when ``MPLCONFIGDIR`` is
    unset and a default folder is not writable. Nothing is changed otherwise; the library
    never changes the environment.

    Returns:
        The folder set, or None.
    """
    if os.environ.get("MPLCONFIGDIR"):
        return None
    try:
        home = Path.home()
    except (RuntimeError, KeyError):  # no HOME and no password entry
        home = None
    if sys.platform.startswith(("linux", "freebsd")):
        bases = [os.environ.get("XDG_CONFIG_HOME") or (home and home / ".config"),
                 os.environ.get("XDG_CACHE_HOME") or (home and home / ".cache")]
        folders = [None if b is None else Path(b) / "matplotlib" for b in bases]
    else:
        folders = [None if home is None else home / ".matplotlib"]
    if all(f is not None and _usable_folder(f) for f in folders):
        return None
    import atexit
    import shutil
    import tempfile

    folder = tempfile.mkdtemp(prefix="eomopt-matplotlib-")
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    os.environ["MPLCONFIGDIR"] = folder
    return folder


def main(argv=None) -> int:
    """Entry point; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    args, extra = parser.parse_known_args(argv)
    if extra:  # named by the sub-command's parser ("eomopt solve: error: ..."), one line, exit 2
        sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
        own = sub.choices.get(getattr(args, "command", None)) if sub is not None else None
        (own or parser).error(f"unrecognized arguments: {' '.join(extra)}")
    verbose = args.verbose + getattr(args, "verbose_after", 0)
    logging.basicConfig(
        level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)],
        format="%(levelname)s %(name)s: %(message)s",
    )
    # progress lines (off a terminal) show by default; each command's --no-progress turns them off
    logging.getLogger("eomopt.progress").setLevel(logging.INFO)
    if not getattr(args, "_run", None):
        print(f"eomopt: error: no command given; expected one of {', '.join(COMMANDS)} (see 'eomopt --help')",
              file=sys.stderr)
        return 2
    matplotlib_config_dir()
    previous = None
    if threading.current_thread() is threading.main_thread():  # handlers can only be set there
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        return int(args._run(args) or 0)
    except EomoptError as exc:
        print(f"eomopt {args.command}: error: {exc}", file=sys.stderr)
        return int(getattr(exc, "exit_code", 2))
    except Terminated:
        print(f"eomopt {args.command}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"eomopt {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Output piped into a command that stopped reading (e.g. `| head`): not an error of ours.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as exc:
        # the machine, not the input: a file that vanished, a device error ... one line, no traceback
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"eomopt {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
