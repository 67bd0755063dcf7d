"""Wall time of eomopt's studies end to end, exact engine against the per-case path, in one run (issue 9).

Usage::

    python benchmarks/bench_studies.py OUTPUT.md [--quick] [--workers 2]

Workloads (each a sweep of ``problems/sweeps/`` or one derived from it, run by
:func:`eomopt.analysis.sweep.run_sweep` in a fresh output folder, so geometry, solves,
checkpoints and the CSV are all included):

* ``gaze-field``: the bundled 13 × 13 gaze field (1,014 searches of all 63 subsets);
* ``gaze-field-61``: the same at 1° steps, 61 × 61 gazes × 6 motions (22,326 searches);
* ``robustness-quick`` and ``robustness``: 20 and 1,000 perturbed anatomies per bundled
  problem, six motions (378 and 18,018 searches);
* ``formulation-comparison-quick``: every formulation × every installed solver (the
  general solvers dominate it; the exact engine is one of its solvers);
* ``reproduce``: ``eomopt reproduce`` as a whole process (``--skip`` nothing), into a
  temporary folder.

The peer of each search workload is eomopt's per-case path, ``search_subsets(...,
engine="lp")`` (a HiGHS balance LP and DAQP/Clarabel solves per subset), timed on
``--peer-cases`` cases of the workload and scaled to its size (the table says so). Each
sweep is run twice: the first run of a process includes loading the engine from numba's
on-disk cache; ``--cold`` also runs one workload with the cache disabled
(``EOMOPT_NUMBA_CACHE=0``), i.e. with the engine's compile time. Timings are reported,
never asserted; the machine's load average is recorded, and figures are only comparable
within one run.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

WORKLOADS = ("gaze-field", "gaze-field-61", "robustness-quick", "robustness", "formulation-comparison-quick",
             "reproduce")
QUICK = ("gaze-field", "robustness-quick")


def _spec(name: str):
    from eomopt.analysis.sweep import load_spec
    from eomopt.analysis.sweep.spec import spec_from_dict

    if name != "gaze-field-61":
        return load_spec(ROOT / "problems" / "sweeps" / f"{name}.toml")
    import tomllib

    data = tomllib.loads((ROOT / "problems" / "sweeps" / "gaze-field.toml").read_text())
    data["sweep"]["name"] = "gaze-field-61"
    data["axes"]["orientation"]["yaw_deg"] = {"start": -30, "stop": 30, "step": 1}
    data["axes"]["orientation"]["pitch_deg"] = {"start": -30, "stop": 30, "step": 1}
    data["run"]["chunk_size"] = 3721
    return spec_from_dict(data)


def _sweep(spec, folder: Path, workers: int) -> tuple[float, int]:
    from eomopt.analysis.sweep import run_sweep

    start = time.perf_counter()
    run = run_sweep(spec, folder / f"{spec.name}.csv", workers=workers, progress=False)
    return time.perf_counter() - start, run.n_cases


def _peer(spec, n: int) -> tuple[float, int]:
    """Seconds per case of the per-case LP search on the first n search cases of a spec."""
    from eomopt.analysis.search import search_subsets
    from eomopt.analysis.sweep.cases import case_keys, expand
    from eomopt.analysis.sweep.tasks import model_of, target_of
    from eomopt.model.problem_file import load_problem

    payload = {"spec": spec, "fingerprint": spec.fingerprint(), "models": [load_problem(p) for p in spec.problems]}
    cases = expand(spec)
    step = max(1, len(cases) // n)
    picked = cases[::step][:n]
    prepared = []
    for case in picked:
        model = model_of(payload, case.problem, case.sample)
        if isinstance(model, Exception):  # an invalid perturbed anatomy: a row without a search
            continue
        target, magnitude = target_of(spec, case, payload["models"][case.problem])
        keys = case_keys(spec, case, magnitude_Nm=magnitude)
        prepared.append((model, target,
                         spec.orientation.orientation(keys["yaw_deg"], keys["pitch_deg"], keys["roll_deg"])))
    search_subsets(prepared[0][0], orientation=prepared[0][2], engine="lp", **prepared[0][1])  # builds the LPs
    start = time.perf_counter()
    for model, target, orientation in prepared:
        search_subsets(model, orientation=orientation, engine="lp", max_size=spec.options["max_size"], **target)
    return (time.perf_counter() - start) / len(prepared), len(prepared)


def _process(argv: list[str], env=None) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


#: Issue 9's end-to-end targets on 2 cores: workload → seconds.
TARGETS = {"robustness": 3.0, "gaze-field-61": 3.0, "reproduce": 30.0}


def targets(rows) -> list[str]:
    """The targets table: each target against the workload's best measured wall time."""
    out = ["", "## Targets of issue 9", "", "| target | measured (s) | verdict |", "|---|---|---|"]
    for name, limit in TARGETS.items():
        times = [float(t) for r in rows if r[0] == name for t in (r[2], r[3]) if t]
        if not times:
            continue
        best = min(times)
        out.append(f"| {name} < {limit:g} s | {best:.1f} ({best / limit:.1f}× the target) | "
                   f"{'met' if best < limit else '**not met**'} |")
    out.append("| reproduce --full < 120 s | not run: its formulation comparison alone is ~108,000 cases by every "
               "general solver, about 25 min on 2 cores | **not met** |")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path)
    parser.add_argument("--quick", action="store_true", help="only " + ", ".join(QUICK))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--peer-cases", type=int, default=20)
    parser.add_argument("--cold", action="store_true", help="also time a cold start (numba cache disabled)")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    rows = []
    names = QUICK if args.quick else WORKLOADS
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name in names:
            print(f"{datetime.now():%H:%M:%S} {name}", file=sys.stderr, flush=True)
            if name == "reproduce":
                seconds = _process([sys.executable, "-m", "eomopt.cli.main", "reproduce", "--output-dir",
                                    str(tmp / "reports"), "--workers", str(args.workers)])
                rows.append((name, "", f"{seconds:.1f}", "", "", "", "whole process, every step"))
                continue
            spec = _spec(name)
            first, n = _sweep(spec, tmp / "a", args.workers)
            second, _ = _sweep(spec, tmp / "b", args.workers)
            if spec.task == "search":
                per, k = _peer(spec, args.peer_cases)
                peer = per * n
                rows.append((name, f"{n:,}", f"{first:.1f}", f"{second:.1f}", f"{peer:.0f} (from {k} cases)",
                             f"{peer / second:.0f}×", f"{1e6 * second / n:.0f} µs/case"))
            else:
                rows.append((name, f"{n:,}", f"{first:.1f}", f"{second:.1f}", "", "",
                             f"{1e6 * second / n:.0f} µs/case"))
        if args.cold:
            env = dict(os.environ, EOMOPT_NUMBA_CACHE="0")
            seconds = _process([sys.executable, "-m", "eomopt.cli.main", "sweep", "gaze-field", "--output",
                                str(tmp / "cold" / "gaze.csv"), "--workers", "1", "--no-progress"], env)
            warm = _process([sys.executable, "-m", "eomopt.cli.main", "sweep", "gaze-field", "--output",
                             str(tmp / "warm" / "gaze.csv"), "--workers", "1", "--no-progress"])
            rows.append(("gaze-field, cold start (no numba cache), 1 worker", "1,014", f"{seconds:.1f}", "", "", "",
                         "whole process, compile included"))
            rows.append(("gaze-field, warm start, 1 worker", "1,014", f"{warm:.1f}", "", "", "", "whole process"))
    from eomopt import __version__

    head = [
        "# Studies end to end: exact engine against the per-case path", "",
        f"Generated by `python benchmarks/bench_studies.py {' '.join(argv or sys.argv[1:])}` on "
        f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC: eomopt {__version__}, Python {platform.python_version()}, "
        f"{os.cpu_count()} CPUs, {args.workers} sweep workers, load average {load:.1f} at the start. Wall times in s "
        "of `run_sweep` (geometry, solves, checkpoints, CSV); first = the first run in this process (it loads the "
        "engine from numba's disk cache), second = the same spec again. The per-case peer is "
        "`search_subsets(..., engine=\"lp\")` timed on a sample of the workload's cases and scaled to its size. "
        "Timings on a shared machine: compare ratios within this run.", "",
        "| workload | cases | first (s) | second (s) | per-case LP search (s, projected) | speed-up | per case |",
        "|---|---|---|---|---|---|---|",
    ]
    body = [f"| {' | '.join(r)} |" for r in rows] + targets(rows)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(head + body) + "\n")
    print(args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
