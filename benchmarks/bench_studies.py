"""Wall time of eomopt's studies end to end, exact engine against the per-case path, in one run (issues 9, 18).

Usage::

    python benchmarks/bench_studies.py OUTPUT.md [--quick] [--workers N] [--cold] [--population]
                                       [--population-spec FILE]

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
  temporary folder;
* ``population`` (``--population``): the bundled 10⁵-anatomy sweep as a whole process, with
  the peak resident memory of its process tree; its result, P(the paper's Table 4 set
  balances) per motion with its Wilson interval, is added to the report (table and figure
  in ``figures/`` next to OUTPUT.md). ``--population-spec FILE`` runs a smaller copy instead,
  to try the script.

``--cold`` adds the cold start of a fresh install: ``eomopt solve --motion adduction
--solver exact``, ``eomopt search --motion adduction`` and ``eomopt reproduce``, each a
whole process against an empty ``NUMBA_CACHE_DIR`` (what a fresh install sees: the first
solve and search are answered by the engine's interpreted kernels, reproduce compiles it),
then the solve and the search again, and reproduce again on the cache the cold run wrote.

The peer of each search workload is eomopt's per-case path, ``search_subsets(...,
engine="lp")`` (a HiGHS balance LP and DAQP/Clarabel solves per subset), timed on
``--peer-cases`` cases of the workload and scaled to its size (the table says so). Each
sweep is run twice: the first run of a process includes loading the engine from numba's
on-disk cache; ``--cold`` also runs one workload with the cache disabled
(an empty ``NUMBA_CACHE_DIR``), i.e. with the engine's compile time. Timings are reported,
never asserted; the machine's load average is recorded before and after, and the targets
are judged only when it stayed at most 1.5 (:mod:`machine`); ratios within one run stay
the headline.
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
sys.path.insert(0, str(ROOT / "benchmarks"))

from machine import LOAD_LIMIT, LoadRecord  # noqa: E402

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


def _tree_rss_mb(root: int) -> float:
    """Resident memory of a process and all its descendants now, in MB (Linux /proc; NaN elsewhere)."""
    try:
        parents = {}
        for d in os.listdir("/proc"):
            if d.isdigit():
                try:
                    with open(f"/proc/{d}/stat") as f:
                        parents[int(d)] = int(f.read().rsplit(")", 1)[1].split()[1])
                except (OSError, IndexError, ValueError):
                    pass
    except OSError:
        return float("nan")
    tree, todo = {root}, [root]
    while todo:
        p = todo.pop()
        for child, parent in parents.items():
            if parent == p and child not in tree:
                tree.add(child)
                todo.append(child)
    total = 0
    for pid in tree:
        try:
            with open(f"/proc/{pid}/status") as f:
                total += next((int(line.split()[1]) for line in f if line.startswith("VmRSS:")), 0)
        except OSError:
            pass
    return total / 1024.0


def _process_peak(argv: list[str], env=None) -> tuple[float, float]:
    """(wall time s, peak resident memory MB of the process tree, sampled every 0.2 s) of a whole command."""
    start = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    peak = 0.0
    while proc.poll() is None:
        peak = max(peak, _tree_rss_mb(proc.pid))
        time.sleep(0.2)
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, argv)
    return time.perf_counter() - start, peak


def _load1() -> str:
    return f"load {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else "load ?"


#: Issue 18's end-to-end targets on 2 cores: workload → seconds (issue 9's were the same or looser).
TARGETS = {"robustness": 3.0, "gaze-field-61": 3.0, "reproduce": 30.0, "reproduce, cold start": 60.0,
           "solve --solver exact, cold start": 10.0, "search, cold start": 10.0, "population": 60.0}
#: Issue 18: the population sweep's memory, MB.
POPULATION_MB = 2048.0

CLI = [sys.executable, "-m", "eomopt.cli.main"]
COLD = {"solve --solver exact": ["solve", "--motion", "adduction", "--solver", "exact"],
        "search": ["search", "--motion", "adduction"]}


def targets(rows, load: LoadRecord, peak_mb: float | None) -> list[str]:
    """The targets table: each target against the workload's best measured wall time."""
    out = ["", "## Targets of issue 18", "",
           f"Judged only when the 1-minute load stayed <= {LOAD_LIMIT:g} before and after the run.", "",
           "| target | measured (s) | verdict |", "|---|---|---|"]
    for name, limit in TARGETS.items():
        # a cold start is its first run only (the second column is then the same command warm)
        times = [float(t) for r in rows if r[0] == name for t in ((r[2],) if "cold" in name else (r[2], r[3])) if t]
        if not times:
            out.append(f"| {name} ≤ {limit:g} s | not run | – |")
            continue
        best = min(times)
        out.append(f"| {name} ≤ {limit:g} s | {best:.1f} ({best / limit:.2f}× the target) | "
                   f"{load.verdict(best <= limit)} |")
    if peak_mb is not None:
        # memory does not depend on the load: judged either way
        out.append(f"| population ≤ {POPULATION_MB:g} MB | {peak_mb:.0f} MB peak resident (process tree) | "
                   f"{'met' if peak_mb <= POPULATION_MB else '**not met**'} |")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path)
    parser.add_argument("--quick", action="store_true", help="only " + ", ".join(QUICK))
    parser.add_argument("--workers", type=int, default=None,
                        help="sweep worker processes (default: eomopt's own choice, as a user gets)")
    parser.add_argument("--peer-cases", type=int, default=20)
    parser.add_argument("--cold", action="store_true",
                        help="also time the cold start of a fresh install (empty numba cache directory)")
    parser.add_argument("--population", action="store_true", help="also run the bundled 10^5-anatomy sweep")
    parser.add_argument("--population-spec", default="population",
                        help="the spec --population runs (default: the bundled one; a smaller copy to try the script)")
    args = parser.parse_args(argv)
    load = LoadRecord()
    wargs = [] if args.workers is None else ["--workers", str(args.workers)]
    rows = []
    peak_mb = None
    population_md: list[str] = []
    names = QUICK if args.quick else WORKLOADS
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = None
        if args.cold:  # first, so that nothing in this process has touched the fresh cache directory
            env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "fresh-numba-cache"))
            for name, argv_ in COLD.items():
                print(f"{datetime.now():%H:%M:%S} {name}, cold", file=sys.stderr, flush=True)
                fresh = dict(env, NUMBA_CACHE_DIR=str(tmp / f"fresh-{name.split()[0]}"))
                before = _load1()
                cold = _process(CLI + argv_, fresh)
                warm = _process(CLI + argv_, fresh)
                rows.append((f"{name}, cold start", "1", f"{cold:.1f}", f"{warm:.1f}", "", "",
                             f"whole process on an empty numba cache, then again ({before} → {_load1()})"))
            print(f"{datetime.now():%H:%M:%S} reproduce, cold", file=sys.stderr, flush=True)
            before = _load1()
            seconds = _process(CLI + ["reproduce", "--output-dir", str(tmp / "cold-reports"), *wargs], env)
            rows.append(("reproduce, cold start", "", f"{seconds:.1f}", "", "", "",
                         f"whole process, every step, compile included ({before} → {_load1()})"))
        for name in names:
            print(f"{datetime.now():%H:%M:%S} {name}", file=sys.stderr, flush=True)
            if name == "reproduce":
                before = _load1()
                # warm: after --cold, on the cache the cold run wrote (else on the installed cache)
                seconds = _process(CLI + ["reproduce", "--output-dir", str(tmp / "reports"), *wargs],
                                   env if args.cold else None)
                rows.append((name, "", f"{seconds:.1f}", "", "", "",
                             f"whole process, every step, warm cache ({before} → {_load1()})"))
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
        if args.population:
            print(f"{datetime.now():%H:%M:%S} population", file=sys.stderr, flush=True)
            before = _load1()
            seconds, peak_mb = _process_peak(CLI + ["sweep", args.population_spec, "--output",
                                                    str(tmp / "population" / "population.csv"),
                                                    *wargs, "--no-progress"],
                                             env if args.cold else None)
            from eomopt.analysis.sweep import load_spec

            n_pop = load_spec(args.population_spec).n_cases
            rows.append(("population" if n_pop == 600_006 else f"population ({args.population_spec})", f"{n_pop:,}",
                         f"{seconds:.1f}", "", "", "",
                         f"whole process; peak resident memory of its process tree {peak_mb:.0f} MB "
                         f"({before} → {_load1()})"))
            # its result: P(Table 4's set balances) per motion, table and figure next to this report
            from eomopt.report.studies import population_report

            section = population_report(tmp / "population" / "population.csv", args.output.parent / "figures",
                                        link=lambda p: os.path.relpath(p, args.output.parent), link_csv=False)
            if section is not None:
                population_md = ["", "## The population's result", "", section[0]]
    load.finish()
    from eomopt import __version__

    head = [
        "# Studies end to end: exact engine against the per-case path", "",
        f"Generated by `python benchmarks/bench_studies.py {' '.join(argv or sys.argv[1:])}` on "
        f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC: eomopt {__version__}, Python {platform.python_version()}, "
        f"{os.cpu_count()} CPUs, sweep workers {args.workers or 'eomopt default'}. " + " ".join(load.lines()) + " Wall times in s "
        "of `run_sweep` (geometry, solves, checkpoints, CSV); first = the first run in this process (it loads the "
        "engine from numba's disk cache), second = the same spec again. The per-case peer is "
        "`search_subsets(..., engine=\"lp\")` timed on a sample of the workload's cases and scaled to its size. "
        "Timings on a shared machine: compare ratios within this run.", "",
        "| workload | cases | first (s) | second (s) | per-case LP search (s, projected) | speed-up | per case |",
        "|---|---|---|---|---|---|---|",
    ]
    body = [f"| {' | '.join(r)} |" for r in rows] + targets(rows, load, peak_mb) + population_md
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(head + body) + "\n")
    print(args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
