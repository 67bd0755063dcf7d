"""``eomopt paper``: the Markdown report (and CSV tables) of the paper's claims against the model."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

#: The paper report's anatomies (equal to :data:`eomopt.paper.evaluation.DEFAULT_PROBLEMS`, tested; not
#: imported here, so that ``eomopt paper --help`` does not load the solvers).
DEFAULT_PROBLEMS = ("kim2020", "seekid", "volkmann")

#: The CSV tables written next to the report (equal to the values of
#: :data:`eomopt.paper.markdown.CSV_NAMES`, tested; not imported here).
CSV_NAMES = ("paper-claims.csv", "paper-sets.csv", "paper-loading.csv")

#: Default output file of ``eomopt paper``.
DEFAULT_OUTPUT = Path("reports") / "paper-claims.md"


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "paper", help="check the paper's claims on the bundled anatomies (Markdown report and CSV tables)",
        description="Evaluate every claim of Kim, Imran & Yi (2020) (Tables 1, 3, 4, Eq. 6-9, the simulated cases, "
                    "the muscle count, internal loading) on each anatomy under the four sign choices of the two "
                    "pulley heights the paper lost, with the model's numbers and a verdict; writes FILE.md and "
                    "paper-claims.csv, paper-sets.csv, paper-loading.csv next to it.")
    p.add_argument("--problem", default=None,
                   help="problem file or bundled name, or several separated by commas, the paper's own first "
                        f"(default {','.join(DEFAULT_PROBLEMS)})")
    p.add_argument("--load", choices=("inertial", "orbital"), default="inertial",
                   help="what the simulated cases' muscles answer: inertial (the paper's I θ'' alone, default) or "
                        "orbital (also the orbit's restoring torque; the static claims, at primary position at "
                        "rest, do not change)")
    p.add_argument("--output", default=str(DEFAULT_OUTPUT), metavar="FILE.md",
                   help=f"Markdown file to write (default {DEFAULT_OUTPUT})")
    return p


def run(args) -> int:
    from eomopt.cli.common import check_distinct_outputs, check_outputs, split_list

    check_outputs(args.output)
    folder = Path(args.output).parent
    check_distinct_outputs(("--output", args.output),
                           *((f"the table {name} written next to it", folder / name) for name in CSV_NAMES))
    problems = DEFAULT_PROBLEMS if args.problem is None else split_list(args.problem, "--problem", what="problem")

    from eomopt.paper.evaluation import evaluate_paper
    from eomopt.paper.markdown import write_report

    start = time.perf_counter()
    results = evaluate_paper(problems, load=args.load)
    paths = write_report(results, args.output)
    print(f"wrote {', '.join(str(p) for p in paths)} in {time.perf_counter() - start:.1f} s")
    return 0
