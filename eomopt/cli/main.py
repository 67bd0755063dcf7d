"""The ``eomopt`` command: a thin argparse layer over the library.

Each sub-command lives in its own module of this package with ``add_parser(sub)`` and
``run(args) -> int``. Errors eomopt raises on purpose become one line on stderr and
exit code 2; nothing the user typed produces a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys

from eomopt import __version__
from eomopt.errors import EomoptError

COMMANDS = ("solve", "search", "paper", "simulate", "sweep", "reproduce", "geometry", "convert")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    parser = argparse.ArgumentParser(
        prog="eomopt",
        description="Extraocular muscle forces by optimisation (six muscles, three torque axes).",
    )
    parser.add_argument("--version", action="version", version=f"eomopt {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"eomopt.cli.{name}")
        sp = module.add_parser(sub)
        sp.set_defaults(_run=module.run)
    return parser


def main(argv=None) -> int:
    """Entry point; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)],
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except EomoptError as exc:
        print(f"eomopt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"eomopt {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Output piped into a command that stopped reading (e.g. `| head`): not an error of ours.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
