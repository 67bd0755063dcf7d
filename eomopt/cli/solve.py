"""``eomopt solve``: forces for motions or torques at one orientation."""

from __future__ import annotations

import argparse
import sys

from eomopt.cli.common import (
    add_case_arguments,
    check_distinct_outputs,
    check_number,
    check_outputs,
    check_positive_int,
    load_problem_arg,
    naming,
    no_case_succeeded,
    split_list,
)
from eomopt.errors import InputError


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("solve", help="muscle forces for a motion or torque",
                       description="Solve G F = T for the six muscle forces with a chosen formulation and solver.")
    add_case_arguments(p)
    p.add_argument("--load", choices=("inertial", "orbital", "hold"), default="inertial",
                   help="what the torque answers: inertial (the motion alone, default), orbital (the motion "
                        "against the orbit's tissues) or hold (static fixation at --orientation, no --motion)")
    p.add_argument("--formulation", default="l2",
                   help="formulation, or several separated by commas (default l2; see 'eomopt solve --list')")
    p.add_argument("--solver", default=None, help="solver name (default: exact wherever the exact engine takes the formulation, else numpy "
                   "for the closed forms)")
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


def parse_vector6(text, option, *, positive: bool = False):
    """Parse six comma-separated finite (``positive``: and positive) numbers (LR, MR, SR, IR, SO, IO), or None."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 6:
        raise InputError(f"{option} expects 6 numbers (LR, MR, SR, IR, SO, IO), got {text!r}")
    for v in values:
        check_number(v, option, positive=positive)
    return values


def check_case_arguments(args, *, muscles: bool = True, hold: bool = False):
    """Check the case arguments (problem, target, orientation, muscles) before any solver is imported.

    Returns:
        The loaded model (its problem file resolved and validated).
    """
    from eomopt.mechanics.motions import MOTIONS, parse_motions, parse_torque
    from eomopt.model.muscles import parse_muscles

    model = load_problem_arg(args.problem)
    if hold:  # static fixation: no target to check
        pass
    elif args.torque is not None:
        with naming("--torque", args.torque):
            parse_torque(args.torque)
    else:
        if args.motion is not None and args.motion.strip().lower() != "all":
            split_list(args.motion.lower(), "--motion", allowed=tuple(MOTIONS) + ("all",), what="motion")
        with naming("--motion", args.motion):
            parse_motions(args.motion if args.motion is not None else "all")
    check_number(args.magnitude, "--magnitude", unit="(N·m)", positive=True)
    from eomopt.mechanics.orientation import parse_orientation  # scipy: after the cheaper checks

    with naming("--orientation", args.orientation):
        parse_orientation(args.orientation)
    if muscles and args.muscles is not None:
        with naming("--muscles", args.muscles):
            if not str(args.muscles).strip(" ,+"):
                raise InputError("no muscle given; name one or more of LR, MR, SR, IR, SO, IO")
            parse_muscles(args.muscles)
    return model


def run(args) -> int:
    if args.list:
        from eomopt import available_solvers, formulation_names

        print("formulations:", ", ".join(formulation_names()))
        print("solvers:", ", ".join(available_solvers()))
        return 0
    check_outputs(args.output)
    check_outputs(args.sto, what="--sto")
    check_distinct_outputs(("--output", args.output), ("--sto", args.sto))
    formulations = split_list(args.formulation, "--formulation", what="formulation")
    if args.solver is not None and not args.solver.strip():
        raise InputError("--solver '': no solver given; see 'eomopt solve --list' for the installed ones")
    check_number(args.rho, "--rho", unit="(N)", nonneg=True)
    check_positive_int(args.max_muscles, "--max-muscles", maximum=6)
    weights = parse_vector6(args.weights, "--weights", positive=True)
    null_vector = parse_vector6(args.null_vector, "--null-vector")
    if args.load == "hold":
        if args.motion is not None or args.torque is not None or args.magnitude is not None:
            raise InputError("--load hold is static fixation at --orientation: give no --motion, --torque or "
                             "--magnitude")
        check_case_arguments(args, hold=True)
    else:
        check_case_arguments(args)

    import pandas as pd

    from eomopt.analysis.cases import solve_cases
    from eomopt.errors import SolverNotFoundError
    from eomopt.files import write_csv
    from eomopt.formulations import formulation_names
    from eomopt.report.tables import print_forces_table
    from eomopt.tables import SOLVE

    split_list(args.formulation.lower(), "--formulation", allowed=formulation_names(), what="formulation")
    with naming("--solver", args.solver, SolverNotFoundError):
        solutions = solve_cases(
            problem=args.problem, motion=args.motion, torque=args.torque, magnitude=args.magnitude,
            orientation=args.orientation, muscles=args.muscles, hill=args.hill,
            formulations=formulations, solver=args.solver,
            weights=weights, rho=args.rho, max_muscles=args.max_muscles, null_vector=null_vector,
            load=args.load,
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
    return no_case_succeeded("solve", frame["status"])
