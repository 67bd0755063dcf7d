"""``eomopt reproduce``: every table, figure and report into ``reports/`` (a thin layer over
:func:`eomopt.tools.reproduce.reproduce`)."""

from __future__ import annotations

import argparse
import re
import sys

from eomopt.analysis.sweep.engines import ENGINES
from eomopt.tools import REPRODUCE_STEPS as STEPS


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "reproduce", help="run the paper report, simulations and studies into reports/",
        description="Regenerate every table and figure: the paper's claims under every sign choice, its simulated "
                    "cases with pictures of the muscle paths, the gaze-field, robustness and formulation-comparison "
                    "studies, and REPORT.md (a summary of findings first) linking them.",
    )
    p.add_argument("--full", action="store_true",
                   help="run the studies at full size (1000 anatomies per problem, 5° field for every solver)")
    p.add_argument("--output-dir", default="reports", metavar="DIR", help="where to write (default reports/)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="worker processes for the studies")
    p.add_argument("--executor", choices=ENGINES, default="local", help="where the studies' sweeps run")
    p.add_argument("--engine", dest="executor", choices=ENGINES, help=argparse.SUPPRESS)  # its former name
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="dask scheduler address (--executor dask)")
    p.add_argument("--resume", action="store_true", help="resume interrupted study sweeps from their checkpoints")
    p.add_argument("--skip", default="", metavar="STEPS",
                   help="comma list of steps to skip: " + ", ".join(STEPS))
    return p


def run(args) -> int:
    from eomopt.cli.common import check_outputs, check_positive_int, split_list

    skip = split_list(args.skip, "--skip", allowed=STEPS, what="step") \
        if args.skip else []
    check_positive_int(args.workers, "--workers")
    check_outputs(dirs=[args.output_dir], what="--output-dir")

    from eomopt.model.problem_file import DEFAULT_PROBLEM, load_problem
    from eomopt.paper.markdown import summary_lines
    from eomopt.tools.reproduce import reproduce
    from eomopt.report.headline import headline

    result = reproduce(
        args.output_dir, full=args.full, skip=skip, engine=args.executor,
        workers=args.workers, scheduler=args.scheduler, resume=args.resume,
        progress=lambda title: print(f"reproduce: {title} ...", file=sys.stderr, flush=True),
    )
    print(headline(load_problem(DEFAULT_PROBLEM)))
    if result.paper is not None:
        print("\nThe paper's claims (details in paper-claims.md):")
        for line in summary_lines(result.paper):
            print(re.sub(r"\[([^\]]+)\]\([^)]*\)", r"\1", line.replace("**", "")))
    studies = [f for s in result.steps if s.name != "paper" for f in s.findings]
    if studies:
        print("\nThe simulations and studies (details in REPORT.md):")
        for line in studies:
            print(f"- {line}")
    print(f"\nwrote {result.report} ({len(result.files)} files linked) in {result.elapsed_s:.0f} s")
    return 0
