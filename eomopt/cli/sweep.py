"""``eomopt sweep``: run a sweep spec into one tidy CSV (resumable, local or dask)."""

from __future__ import annotations

import argparse

from eomopt.cli.common import check_outputs, check_positive_int, no_case_succeeded

#: The sweep executors (equal to :data:`eomopt.analysis.sweep.engines.ENGINES`, tested; not imported here).
ENGINES = ("local", "dask")


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "sweep", help="run a sweep spec (TOML) into one CSV",
        description="Cross the axes of a sweep spec (problems/sweeps/*.toml) and write one row per case. "
                    "Work is checkpointed in FILE.csv.ckpt/; after an interruption run the same command "
                    "with --resume: the CSV is byte-identical to an uninterrupted run, and a damaged "
                    "checkpoint is recomputed with a warning. Timings go to FILE.timing.csv. A second sweep "
                    "on the same --output is refused while the first runs (lock FILE.csv.lock). "
                    "Progress: a bar on a terminal, a log line every 10 s otherwise. On a real cluster: start "
                    "'dask scheduler' on one machine and 'dask worker tcp://HOST:8786 --nthreads 1' on the "
                    "others (same eomopt installed), then pass --executor dask --scheduler tcp://HOST:8786.",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="sweep specification (a file, or a bundled spec's name "
                                                     "such as gaze-field)")
    p.add_argument("--output", required=True, metavar="FILE.csv", help="CSV file to write")
    p.add_argument("--resume", action="store_true", help="re-use the checkpoints of an interrupted run")
    p.add_argument("--executor", choices=ENGINES, default="local",
                   help="local processes (default) or a dask.distributed cluster")
    p.add_argument("--engine", dest="executor", choices=ENGINES, help=argparse.SUPPRESS)  # its former name
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="dask scheduler address (tcp://host:8786); default: start a LocalCluster")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (default: number of CPUs; a search sweep of fewer than 100,000 "
                        "cases runs in this process, where the compiled search already uses every CPU)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or progress lines")
    return p


#: The bundled study that is not a TOML spec: fixation tensions under the hold load (eomopt.analysis.physiology).
FIXATION_TENSION = "fixation-tension"


def _fixation_tension(args) -> int:
    """``eomopt sweep fixation-tension``: the horizontal meridian of the physiological model(s), one solve row
    per (problem, gaze, formulation); runs in one process in seconds (no checkpoints, engines or workers)."""
    import time

    from eomopt.errors import InputError

    if args.resume or args.executor != "local" or args.scheduler is not None or args.workers is not None:
        raise InputError("fixation-tension runs in one process in seconds: it takes no --resume, --executor, "
                         "--scheduler or --workers")
    check_outputs(args.output)
    import pandas as pd

    from eomopt.analysis.physiology import fixation_tension
    from eomopt.files import write_csv
    from eomopt.tables import SOLVE

    start = time.perf_counter()
    frame = SOLVE.validate(pd.DataFrame(fixation_tension()))
    write_csv(frame, args.output)
    counts = ", ".join(f"{k} {v}" for k, v in frame["status"].value_counts().items())
    print(f"{FIXATION_TENSION}: {len(frame)} rows ({counts}) -> {args.output} in {time.perf_counter() - start:.1f} s")
    return 0


def run(args) -> int:
    from pathlib import Path

    from eomopt.analysis.sweep.checkpoints import checkpoint_dir, lock_path, timing_path
    from eomopt.errors import InputError

    if args.spec == FIXATION_TENSION:
        return _fixation_tension(args)
    check_positive_int(args.workers, "--workers")
    if args.scheduler is not None and args.executor != "dask":
        raise InputError("--scheduler needs --executor dask")
    check_outputs(args.output)
    output = Path(args.output)
    check_outputs(output, timing_path(output), lock_path(output))
    check_outputs(dirs=[checkpoint_dir(output)])

    from eomopt.analysis.sweep.spec import load_spec

    spec = load_spec(args.spec)  # every key checked before the solvers are imported

    from eomopt.analysis.sweep.runner import run_sweep

    result = run_sweep(spec, args.output, resume=args.resume, engine=args.executor, workers=args.workers,
                       scheduler=args.scheduler, progress=False if args.no_progress else None)
    counts = ", ".join(f"{k} {v}" for k, v in result.statuses.items())
    print(f"{spec.name}: {result.n_cases} cases, {result.n_rows} rows ({counts}) -> {result.output} "
          f"in {result.elapsed_s:.1f} s ({result.engine}; {result.chunks_resumed} chunks resumed)")
    return no_case_succeeded("sweep", [k for k, v in result.statuses.items() for _ in range(v)])
