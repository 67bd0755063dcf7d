"""``eomopt search``: every muscle subset against a torque target, with certificates.

Prints, per motion, the minimal balanced sets ranked by l2 cost with their forces, and
optionally writes one CSV row per (problem, motion, orientation, subset) following
:data:`eomopt.tables.SEARCH`.
"""

from __future__ import annotations

import argparse
import sys
import time

from eomopt.cli.common import add_case_arguments, check_number, check_outputs, check_positive_int, no_case_succeeded
from eomopt.errors import InputError

#: Shown in --help; equals :data:`eomopt.analysis.search.DEFAULT_RTOL` (tested), which is not imported here.
DEFAULT_RTOL_TEXT = "1e-9"


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "search", help="which muscle sets balance a motion (all 63 subsets, with certificates)",
        description="Test every non-empty muscle subset: does it balance the target torque with "
                    "non-negative (or Hill-bounded) forces? Minimal sets are ranked by l2 cost; "
                    "every unbalanced set gets a checked Farkas certificate.")
    add_case_arguments(p, muscles=False)
    p.add_argument("--max-size", type=int, default=6, metavar="K", help="largest subset size tested (1-6, default 6)")
    p.add_argument("--rtol", type=float, default=None,
                   help=f"relative tolerance of the balance test (default {DEFAULT_RTOL_TEXT})")
    p.add_argument("--method", choices=("exact", "lp"), default="exact",
                   help="exact: the exact engine, batched, every answer checked, a subset it cannot settle "
                        "settled by the LP path (default); lp: a HiGHS balance LP and QP solvers per subset")
    p.add_argument("--load", choices=("inertial", "orbital", "hold"), default="inertial",
                   help="what the torque answers: inertial (the motion alone, default), orbital (the motion plus the "
                        "orbit's elastic torque at --orientation) or hold (static fixation at --orientation, no --motion)")
    p.add_argument("--engine", dest="method", choices=("exact", "lp"), help=argparse.SUPPRESS)  # its former name
    p.add_argument("--output", metavar="FILE.csv", help="write one CSV row per subset")
    return p


def run(args) -> int:
    from eomopt.cli.solve import check_case_arguments

    check_outputs(args.output)
    check_positive_int(args.max_size, "--max-size", maximum=6)
    check_number(args.rtol, "--rtol", positive=True)
    load = getattr(args, "load", "inertial")
    if load == "hold":
        if args.motion is not None or args.torque is not None or args.magnitude is not None:
            raise InputError("--load hold is static fixation at --orientation: give no --motion, --torque or "
                             "--magnitude")
        model = check_case_arguments(args, muscles=False, hold=True)
    else:
        model = check_case_arguments(args, muscles=False)

    import numpy as np

    from eomopt.analysis.search import DEFAULT_RTOL, search_subsets
    from eomopt.files import write_csv
    from eomopt.mechanics.motions import parse_motions, parse_torque
    from eomopt.mechanics.orientation import parse_orientation
    from eomopt.model.problem_file import DEFAULT_PROBLEM, problem_hash, resolve_problem
    from eomopt.tables import SEARCH

    rtol = DEFAULT_RTOL if args.rtol is None else args.rtol
    path = resolve_problem(args.problem or DEFAULT_PROBLEM)
    orientation = parse_orientation(args.orientation)
    if load == "hold":
        targets = [dict()]
    elif args.torque is not None:
        vec = parse_torque(args.torque)
        if not np.any(vec != 0):
            raise InputError("--torque is zero: every muscle set balances it with F = 0; give a non-zero torque")
        targets = [dict(torque=vec)]
    else:
        targets = [dict(motion=m) for m in parse_motions(args.motion or "all")]
    out = sys.stdout
    yaw, pitch, roll = orientation.fick()
    print(f"problem {model.name} ({path.name}, sha256 {problem_hash(path, short=True)}), orientation "
          f"(yaw, pitch, roll) = ({yaw:.6g}, {pitch:.6g}, {roll:.6g}) deg, Hill bounds "
          f"{'on' if args.hill else 'off'}, load {load}, rtol {rtol:g}, method {args.method}", file=out)
    rows = []
    start = time.perf_counter()
    for target in targets:
        result = search_subsets(model, orientation=orientation, hill=args.hill, max_size=args.max_size,
                                rtol=rtol, magnitude=args.magnitude, engine=args.method, load=load, **target)
        rows.extend(result.rows())
        _print_result(result, out)
    elapsed = time.perf_counter() - start
    print(f"{len(rows)} subsets in {elapsed:.2f} s", file=out)
    if args.output:
        write_csv(SEARCH.frame(rows), args.output)
        print(f"wrote {len(rows)} rows to {args.output}", file=out)
    return no_case_succeeded("search", [r["status"] for r in rows])


def _print_result(result, out) -> None:
    """Summary line and the ranked minimal sets of one target."""
    import numpy as np
    import pandas as pd

    from eomopt.model.muscles import MUSCLES

    t = result.torque
    name = result.motion or f"torque ({t[0]:.3e}, {t[1]:.3e}, {t[2]:.3e}) N·m"
    n_bal = sum(s.balanced for s in result.subsets)
    problems = [s for s in result.subsets if s.status != "ok"]
    minimal = result.minimal_sets()
    print(f"\n{name}: |T| = {float(np.hypot.reduce(t)):.4e} N·m, {len(result.subsets)} subsets, {n_bal} balanced, "
          f"fewest muscles {result.min_size() or '-'}, {len(minimal)} minimal sets ({result.elapsed_s:.2f} s)",
          file=out)
    if problems:
        print("  not settled: " + ", ".join(f"{s.label} ({s.status}: {s.message})" for s in problems), file=out)
    if not minimal:
        print("  no tested set balances this torque", file=out)
        return
    frame = pd.DataFrame({
        "rank": range(1, len(minimal) + 1),
        "muscles": [s.label for s in minimal],
        "cost_l2 N²": [f"{s.cost_l2:.4e}" for s in minimal],
        "cost_l1 mN": [f"{s.cost_l1 * 1e3:.4f}" for s in minimal],
        "margin": [f"{s.margin:.4f}" for s in minimal],
        "margin_arms": [f"{s.margin_arms:.4f}" for s in minimal],
        **{f"{m} mN": [f"{f * 1e3:.4f}" for f in (s.forces[i] for s in minimal)] for i, m in enumerate(MUSCLES)},
    })
    print("  " + frame.to_string(index=False).replace("\n", "\n  "), file=out)
