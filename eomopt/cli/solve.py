"""``eomopt solve``: forces for motions or torques at one orientation."""

from __future__ import annotations

import argparse
import sys

import pandas as pd

from eomopt.analysis.cases import solve_cases
from eomopt.cli.common import add_case_arguments
from eomopt.errors import InputError
from eomopt.files import write_csv
from eomopt.report.tables import print_forces_table
from eomopt.tables import SOLVE


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("solve", help="muscle forces for a motion or torque",
                       description="Solve G F = T for the six muscle forces with a chosen formulation and solver.")
    add_case_arguments(p)
    p.add_argument("--formulation", default="l2",
                   help="formulation, or several separated by commas (default l2; see 'eomopt solve --list')")
    p.add_argument("--solver", default=None, help="solver name (default per formulation: numpy, clarabel, scip, highs)")
    p.add_argument("--weights", default=None, metavar="W1,...,W6", help="l1 weights (LR, MR, SR, IR, SO, IO)")
    p.add_argument("--rho", type=float, default=None, metavar="N", help="elastic-net weight ρ (N), default 1e-3")
    p.add_argument("--max-muscles", type=int, default=3, metavar="K", help="k of the cardinality MIQP (default 3)")
    p.add_argument("--null-vector", default=None, metavar="E1,...,E6",
                   help="e of the pseudo-inverse null-space term (I − B⁺B) e (N)")
    p.add_argument("--output", metavar="FILE.csv", help="write one CSV row per case")
    p.add_argument("--sto", metavar="FILE.sto", help="also write an OpenSim storage file, one row per case "
                   "(tensions N, activations F/F0, lengths m)")
    p.add_argument("--list", action="store_true", help="list formulations and installed solvers, then exit")
    return p


def parse_vector6(text, option):
    """Parse six comma-separated numbers (muscle order LR, MR, SR, IR, SO, IO), or None."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 6:
        raise InputError(f"{option} expects 6 numbers (LR, MR, SR, IR, SO, IO), got {text!r}")
    return values


def run(args) -> int:
    if args.list:
        from eomopt import available_solvers, formulation_names

        print("formulations:", ", ".join(formulation_names()))
        print("solvers:", ", ".join(available_solvers()))
        return 0
    solutions = solve_cases(
        problem=args.problem, motion=args.motion, torque=args.torque, magnitude=args.magnitude,
        orientation=args.orientation, muscles=args.muscles, hill=args.hill,
        formulations=args.formulation, solver=args.solver,
        weights=parse_vector6(args.weights, "--weights"), rho=args.rho, max_muscles=args.max_muscles,
        null_vector=parse_vector6(args.null_vector, "--null-vector"),
    )
    frame = SOLVE.validate(pd.DataFrame(solutions))
    print_forces_table(frame, sys.stdout)
    if args.output:
        write_csv(frame, args.output)
        print(f"wrote {len(frame)} rows to {args.output}")
    if args.sto:
        from eomopt.model.problem_file import DEFAULT_PROBLEM, load_problem
        from eomopt.report.sto import solve_sto

        solve_sto(frame, load_problem(args.problem or DEFAULT_PROBLEM), args.sto)
        print(f"wrote {len(frame)} cases to {args.sto}")
    return 0
