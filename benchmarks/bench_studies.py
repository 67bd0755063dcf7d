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
never asserted. Each timed run first waits (``--quiet-timeout``, default 240 s) until the
1-minute load falls below ``--quiet-load`` (default 1.0), so that one workload's own load
does not count against the next, records the 1-minute load before and after it and samples
every 0.5 s the runnable threads of the processes *outside* this benchmark's process tree
(its sweep workers and the commands it starts are its own); a target is judged only when
the load before its run was at most 1.5 and the others' mean during it at most 1.5
(:class:`machine.Window`). Each missed target gets a "where the time goes" section: the
sweep's phase timings (:attr:`eomopt.analysis.sweep.SweepRun.phases`, for the population
from its ``-v`` log) or reproduce's wall time per step, measured in the same run. Ratios
within one run stay the headline.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from machine import LOAD_LIMIT, QUIET_LOAD, QUIET_TIMEOUT_S, LoadRecord, Window  # noqa: E402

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


def _sweep(spec, folder: Path, workers: int, quiet) -> tuple[float, int, dict, Window]:
    """(wall time s, cases, phase timings, load window) of one sweep, after waiting for a quiet machine."""
    from eomopt.analysis.sweep import run_sweep

    with quiet() as window:
        start = time.perf_counter()
        run = run_sweep(spec, folder / f"{spec.name}.csv", workers=workers, progress=False)
        seconds = time.perf_counter() - start
    return seconds, run.n_cases, run.phases, window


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


def _process(argv: list[str], env=None, quiet=None) -> tuple[float, Window]:
    """(wall time s, load window) of a whole command, after waiting for a quiet machine."""
    with (quiet or Window)() as window:
        start = time.perf_counter()
        subprocess.run(argv, check=True, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        seconds = time.perf_counter() - start
    return seconds, window


def _step_times(report: Path) -> dict:
    """reproduce's wall time per step (s), from the 'Wall time per step' line of its REPORT.md."""
    try:
        text = report.read_text(encoding="utf-8")
    except OSError:
        return {}
    m = re.search(r"Wall time per step: ([^\n]*)", text)
    if not m:
        return {}
    steps = {k.strip(): float(v) for k, v in re.findall(r"([^,;]+?) (\d+(?:\.\d+)?) s", m.group(1))}
    steps.pop("total", None)  # the line ends "; total N s": the sum, not a step
    return steps


def _logged_phases(text: str) -> dict:
    """The phase timings a sweep logs at -v ('time by phase ... {json}')."""
    m = re.search(r"time by phase [^{]*(\{.*\})", text)
    try:
        return json.loads(m.group(1)) if m else {}
    except ValueError:
        return {}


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


def _process_peak(argv: list[str], env=None, quiet=None) -> tuple[float, float, str, Window]:
    """(wall time s, peak resident memory MB of the process tree sampled every 0.2 s, its stderr, load window)
    of a whole command, after waiting for a quiet machine."""
    with tempfile.TemporaryFile("w+") as err, (quiet or Window)() as window:
        start = time.perf_counter()
        proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=err, text=True)
        peak = 0.0
        while proc.poll() is None:
            peak = max(peak, _tree_rss_mb(proc.pid))
            time.sleep(0.2)
        seconds = time.perf_counter() - start
        err.seek(0)
        stderr = err.read()
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, argv, stderr=stderr[-2000:])
    return seconds, peak, stderr, window


#: Issue 18's end-to-end targets on 2 cores: workload → seconds (issue 9's were the same or looser).
TARGETS = {"robustness": 3.0, "gaze-field-61": 3.0, "reproduce": 30.0, "reproduce, cold start": 60.0,
           "solve --solver exact, cold start": 10.0, "search, cold start": 10.0, "population": 60.0}
#: Issue 18: the population sweep's memory, MB.
POPULATION_MB = 2048.0

CLI = [sys.executable, "-m", "eomopt.cli.main"]
COLD = {"solve --solver exact": ["solve", "--motion", "adduction", "--solver", "exact"],
        "search": ["search", "--motion", "adduction"]}


def _best(runs: list) -> tuple[float, Window, dict] | None:
    """The fastest of a workload's timed runs [(seconds, window, phases)]."""
    return min(runs, key=lambda r: r[0]) if runs else None


def targets(runs: dict, peak_mb: float | None) -> list[str]:
    """The targets table: each target against the workload's fastest timed run, judged by that run's window."""
    out = ["", "## Targets of issue 18", "",
           f"Each timed run waited (up to its timeout) for the 1-minute load to fall below the quiet level first. "
           f"A target is judged only when the 1-minute load before its run was <= {LOAD_LIMIT:g} and the other "
           f"processes' load during it (mean runnable threads outside this benchmark's process tree, sampled every "
           f"0.5 s; its own sweep workers and commands are not 'outside') was <= {LOAD_LIMIT:g}.", "",
           "| target | measured (s) | that run's load | verdict |", "|---|---|---|---|"]
    for name, limit in TARGETS.items():
        best = _best(runs.get(name, []))
        if best is None:
            out.append(f"| {name} ≤ {limit:g} s | not run | | – |")
            continue
        seconds, window, _ = best
        out.append(f"| {name} ≤ {limit:g} s | {seconds:.1f} ({seconds / limit:.2f}× the target) | {window.text()} | "
                   f"{window.verdict(seconds <= limit)} |")
    if peak_mb is not None:
        # memory does not depend on the load: judged either way
        out.append(f"| population ≤ {POPULATION_MB:g} MB | {peak_mb:.0f} MB peak resident (process tree) | | "
                   f"{'met' if peak_mb <= POPULATION_MB else '**not met**'} |")
    return out


def where_the_time_goes(runs: dict) -> list[str]:
    """For each target missed (judged or not): the phase timings of its fastest run, measured in that run."""
    out = []
    for name, limit in TARGETS.items():
        best = _best(runs.get(name, []))
        if best is None or best[0] <= limit:
            continue
        seconds, window, phases = best
        out += ["", f"### {name}: {seconds:.1f} s, {seconds - limit:.1f} s over its {limit:g} s target", ""]
        if not phases:
            out.append("No phase timings for this workload (a whole process: compile, imports and every step).")
            continue
        summed = sum(phases.values())
        note = ("seconds by phase, the sweep's own (SweepRun.phases): this process's, and the chunks' summed over "
                "every worker, so with several workers they add up to more than the wall time"
                if "reproduce" not in name else "reproduce's wall time per step (its REPORT.md)")
        out += [f"{note}; {window.text()}.", "", "| phase | s | share of the wall time |", "|---|---|---|"]
        for phase_name, t in sorted(phases.items(), key=lambda kv: -kv[1]):
            out.append(f"| {phase_name} | {t:.2f} | {t / seconds:.0%} |")
        if "reproduce" not in name:
            out.append(f"| (sum of the phases) | {summed:.2f} | {summed / seconds:.0%} |")
    return ["", "## Where the time goes (missed targets)", *out] if out else []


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
    parser.add_argument("--quiet-load", type=float, default=QUIET_LOAD,
                        help="each timed run waits for the 1-minute load to fall below this (default %(default)s)")
    parser.add_argument("--quiet-timeout", type=float, default=QUIET_TIMEOUT_S,
                        help="... for at most this many seconds (default %(default)s; the report says a timeout)")
    args = parser.parse_args(argv)

    def quiet() -> Window:
        print(f"{datetime.now():%H:%M:%S}   waiting for load < {args.quiet_load:g} (at most {args.quiet_timeout:g} s)",
              file=sys.stderr, flush=True)
        return Window.quiet(args.quiet_load, args.quiet_timeout)

    load = LoadRecord()
    wargs = [] if args.workers is None else ["--workers", str(args.workers)]
    rows = []
    runs: dict = {}  # workload -> [(seconds, window, phases)] of its timed runs (a cold start: its first only)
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
                cold, w_cold = _process(CLI + argv_, fresh, quiet)
                warm, w_warm = _process(CLI + argv_, fresh, quiet)
                runs[f"{name}, cold start"] = [(cold, w_cold, {})]
                rows.append((f"{name}, cold start", "1", f"{cold:.1f}", f"{warm:.1f}", "", "",
                             f"whole process on an empty numba cache ({w_cold.text()}), then again ({w_warm.text()})"))
            print(f"{datetime.now():%H:%M:%S} reproduce, cold", file=sys.stderr, flush=True)
            seconds, window = _process(CLI + ["reproduce", "--output-dir", str(tmp / "cold-reports"), *wargs], env,
                                       quiet)
            runs["reproduce, cold start"] = [(seconds, window, _step_times(tmp / "cold-reports" / "REPORT.md"))]
            rows.append(("reproduce, cold start", "", f"{seconds:.1f}", "", "", "",
                         f"whole process, every step, compile included ({window.text()})"))
        for name in names:
            print(f"{datetime.now():%H:%M:%S} {name}", file=sys.stderr, flush=True)
            if name == "reproduce":
                # warm: after --cold, on the cache the cold run wrote (else on the installed cache)
                seconds, window = _process(CLI + ["reproduce", "--output-dir", str(tmp / "reports"), *wargs],
                                           env if args.cold else None, quiet)
                runs[name] = [(seconds, window, _step_times(tmp / "reports" / "REPORT.md"))]
                rows.append((name, "", f"{seconds:.1f}", "", "", "",
                             f"whole process, every step, warm cache ({window.text()})"))
                continue
            spec = _spec(name)
            first, n, p1, w1 = _sweep(spec, tmp / "a", args.workers, quiet)
            second, _, p2, w2 = _sweep(spec, tmp / "b", args.workers, quiet)
            runs[name] = [(first, w1, p1), (second, w2, p2)]
            loads = f"first: {w1.text()}; second: {w2.text()}"
            if spec.task == "search":
                per, k = _peer(spec, args.peer_cases)
                peer = per * n
                rows.append((name, f"{n:,}", f"{first:.1f}", f"{second:.1f}", f"{peer:.0f} (from {k} cases)",
                             f"{peer / second:.0f}×", f"{1e6 * second / n:.0f} µs/case ({loads})"))
            else:
                rows.append((name, f"{n:,}", f"{first:.1f}", f"{second:.1f}", "", "",
                             f"{1e6 * second / n:.0f} µs/case ({loads})"))
        if args.population:
            print(f"{datetime.now():%H:%M:%S} population", file=sys.stderr, flush=True)
            seconds, peak_mb, stderr, window = _process_peak(
                CLI + ["sweep", args.population_spec, "--output", str(tmp / "population" / "population.csv"),
                       *wargs, "--no-progress", "-v"], env if args.cold else None, quiet)
            from eomopt.analysis.sweep import load_spec

            n_pop = load_spec(args.population_spec).n_cases
            name = "population" if n_pop == 600_006 else f"population ({args.population_spec})"
            runs[name] = [(seconds, window, _logged_phases(stderr))]
            rows.append((name, f"{n_pop:,}", f"{seconds:.1f}", "", "", "",
                         f"whole process; peak resident memory of its process tree {peak_mb:.0f} MB "
                         f"({window.text()})"))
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
        f"{os.cpu_count()} CPUs, sweep workers {args.workers or 'eomopt default'}. " + " ".join(load.lines(per_run=True)) + " "
        f"Judging, per run: each timed run first waits (at most {args.quiet_timeout:g} s) for the 1-minute load to "
        f"fall below {args.quiet_load:g}, so that one workload's own load does not count against the next; its "
        f"1-minute load before and after and the other processes' load during it (mean runnable threads outside "
        f"this benchmark's process tree, sampled every 0.5 s) are recorded beside it, and its target is judged only "
        f"when the load before was <= {LOAD_LIMIT:g} and the others' load during it <= {LOAD_LIMIT:g}. "
        "Wall times in s of `run_sweep` (geometry, solves, checkpoints, CSV); first = the first run in this process "
        "(it loads the engine from numba's disk cache), second = the same spec again. The per-case peer is "
        "`search_subsets(..., engine=\"lp\")` timed on a sample of the workload's cases and scaled to its size. "
        "Timings on a shared machine: compare ratios within this run.", "",
        "| workload | cases | first (s) | second (s) | per-case LP search (s, projected) | speed-up | per case |",
        "|---|---|---|---|---|---|---|",
    ]
    body = [f"| {' | '.join(r)} |" for r in rows] + targets(runs, peak_mb) + where_the_time_goes(runs) + population_md
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text("\n".join(head + body) + "\n")
    print(args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
