"""``eomopt paper``: write the Markdown report of the paper's claims against the model."""

from __future__ import annotations

import argparse
import time

from eomopt.report.paper import DEFAULT_OUTPUT, DEFAULT_PROBLEMS, write_paper_report


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "paper", help="check the paper's claims on the bundled anatomies (Markdown report)",
        description="Evaluate every claim of Kim, Imran & Yi (2020) (Tables 1, 3, 4, the worked examples, "
                    "'three muscles'), with the model's numbers and a verdict per anatomy, plus the "
                    "search's minimal sets and their sensitivity to the LR/MR pulley heights.")
    p.add_argument("--problem", default=None,
                   help="problem file or bundled name, or several separated by commas "
                        f"(default {','.join(DEFAULT_PROBLEMS)})")
    p.add_argument("--output", default=str(DEFAULT_OUTPUT), metavar="FILE.md",
                   help=f"Markdown file to write (default {DEFAULT_OUTPUT})")
    return p


def run(args) -> int:
    problems = DEFAULT_PROBLEMS if args.problem is None else args.problem
    start = time.perf_counter()
    path = write_paper_report(args.output, problems)
    print(f"wrote {path} in {time.perf_counter() - start:.1f} s")
    return 0
