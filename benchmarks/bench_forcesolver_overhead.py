"""Per-call cost of ``ForceSolver.solve`` against the solver it wraps, in one run.

Usage::

    python benchmarks/bench_forcesolver_overhead.py [--n 1000] [--repeats 5] [--solver qpsolvers:daqp]

The same n l2 problems (kim2020, six motions on a 5 × 5 Listing gaze grid within ±30°, built
once, not timed) are solved three ways, best of ``--repeats``: through
``ForceSolver("l2", solver).solve`` (eomopt's whole pipeline: program, reductions, backend,
checks, duality gap), through ``qpsolvers.solve_problem`` on the same scaled programs
(prepared beforehand), and, for DAQP, through DAQP's own ``daqp.solve``. The output is µs
per call and the share of a ForceSolver call spent outside the solver. Timings are
reported, never asserted.
"""

from __future__ import annotations

import argparse
import sys
import timeit
from ctypes import c_int
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eomopt.formulations.problem import force_problem  # noqa: E402
from eomopt.mechanics.motions import MOTIONS  # noqa: E402
from eomopt.mechanics.orientation import Orientation  # noqa: E402
from eomopt.model.problem_file import load_problem  # noqa: E402
from eomopt.solvers.engine import ForceSolver  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--solver", default="qpsolvers:daqp")
    args = parser.parse_args(argv)
    import qpsolvers

    model = load_problem("kim2020")
    grid = [force_problem(model, motion=m, orientation=Orientation.listing(y, p)) for m in MOTIONS
            for y in (-30, -15, 0, 15, 30) for p in (-30, -15, 0, 15, 30)]
    problems = (grid * (args.n // len(grid) + 1))[:args.n]
    fs = ForceSolver("l2", args.solver)
    fs.solve(problems[0])

    def per_call(fn) -> float:
        return min(timeit.repeat(fn, number=1, repeat=args.repeats)) / len(problems) * 1e6

    rows = [("ForceSolver.solve", per_call(lambda: [fs.solve(p) for p in problems]))]
    scaled = [fs.reductions.apply(fs.formulation.program(p))[0] for p in problems]
    if fs.spec.backend == "qpsolvers":
        qps = [qpsolvers.Problem(s.P, s.q_total, A=s.A, b=s.b, lb=s.lower) for s in scaled]
        rows.append(("qpsolvers.solve_problem", per_call(
            lambda: [qpsolvers.solve_problem(q, solver=fs.spec.native) for q in qps])))
    if fs.spec.native == "daqp":
        import daqp

        sense = np.concatenate([np.zeros(6, dtype=c_int), np.full(3, 5, dtype=c_int)])
        data = [(s.P.copy(), s.q_total.copy(), s.A.copy(), np.concatenate([np.full(6, 1e30), s.b]),
                 np.concatenate([s.lower, s.b])) for s in scaled]
        rows.append(("daqp.solve (own API)", per_call(
            lambda: [daqp.solve(H, f, A, bu, bl, sense) for H, f, A, bu, bl in data])))
    base = rows[0][1]
    for name, us in rows:
        print(f"{name:26s} {us:8.1f} µs/call   {us / base:6.2f} of ForceSolver")
    if len(rows) > 1:
        print(f"outside the solver: {100 * (1 - rows[1][1] / base):.0f} % of a ForceSolver call")
    return 0


if __name__ == "__main__":
    sys.exit(main())
