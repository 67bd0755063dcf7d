"""``eomopt reproduce``: everything a reader needs, in one command, into ``reports/``.

Steps (each one's outputs are linked from ``REPORT.md``):

1. the paper report (``eomopt paper``: claims of Kim, Imran & Yi 2020 checked on the
   three bundled anatomies), when the ``eomopt.report.paper`` module is installed;
2. the paper's simulated cases (adduction by SR+MR+IR, depression by SO+IR and by
   SO+IR+MR, 10° in 0.1 s, geometry following the eye): history CSV and figure each;
3. the three studies of ``problems/sweeps/`` — gaze field (always at full size: 13×13
   gazes, 6 motions, 63 subsets, about 2 minutes on two cores), anatomical robustness and
   formulation comparison at their quick sizes (20 anatomies per problem; a 3×3 gaze
   grid), or with ``--full`` at the sizes of the issue (1000 anatomies per problem, the 5°
   gaze field for every formulation × solver: 20–30 minutes each on two cores);
4. ``REPORT.md`` with a provenance header (eomopt version and commit, date, CPU, Python,
   solver versions, problem-file hashes), one section per step, the wall time of each,
   and a list linking every CSV and PNG written.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import logging
import os
import platform
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from eomopt.analysis.sweep.engines import ENGINES
from eomopt.errors import EomoptError

log = logging.getLogger(__name__)

#: Studies: (title, quick spec, full spec, report kind).
STUDIES = (
    ("Gaze field", "gaze-field.toml", "gaze-field.toml", "gaze"),
    ("Anatomical robustness", "robustness-quick.toml", "robustness.toml", "robustness"),
    ("Formulation comparison", "formulation-comparison-quick.toml", "formulation-comparison.toml", "formulations"),
)

#: The paper's simulated cases: (motion, muscles). Formulation nnls: the forces that
#: deliver the torque closest to the target, exact for a set that balances it.
PAPER_SIMULATIONS = (("adduction", "SR,MR,IR"), ("depression", "SO,IR"), ("depression", "SO,IR,MR"))


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "reproduce", help="run the paper report, simulations and studies into reports/",
        description="Regenerate every table and figure: the paper report, the paper's simulated cases, the "
                    "gaze-field, robustness and formulation-comparison studies, and REPORT.md linking them.",
    )
    p.add_argument("--full", action="store_true",
                   help="run the studies at full size (1000 anatomies per problem, 5° field for every solver)")
    p.add_argument("--output-dir", default="reports", metavar="DIR", help="where to write (default reports/)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="worker processes for the studies")
    p.add_argument("--engine", choices=ENGINES, default="local", help="sweep engine for the studies")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="dask scheduler address (--engine dask)")
    p.add_argument("--resume", action="store_true", help="resume interrupted study sweeps from their checkpoints")
    p.add_argument("--skip", default="", metavar="STEPS",
                   help="comma list of steps to skip: paper, simulations, studies")
    return p


# --- provenance ---------------------------------------------------------------------------------
def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _git_commit(root: Path) -> str:
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, timeout=10, check=False)
        # only the code and the problem files decide the results (not reports/ being rewritten)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--",
                                "eomopt", "problems", "benchmarks"],
                               capture_output=True, text=True, timeout=10, check=False)
        if out.returncode == 0:
            return out.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return "unknown"


def provenance(full: bool) -> str:
    """The provenance header of REPORT.md (Markdown)."""
    from eomopt import __version__
    from eomopt.model.problem_file import PROBLEMS_DIR, problem_hash
    from eomopt.solvers.registry import solver_versions

    versions = solver_versions()
    problems = sorted(PROBLEMS_DIR.glob("*.toml"))
    lines = [
        "| | |", "|---|---|",
        f"| eomopt | {__version__}, commit {_git_commit(PROBLEMS_DIR.parent)} |",
        f"| date | {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} |",
        f"| command | `eomopt reproduce{' --full' if full else ''}` ({'full' if full else 'quick'} study sizes) |",
        f"| CPU | {_cpu()}, {os.cpu_count()} logical cores |",
        f"| OS | {platform.platform()} |",
        f"| Python | {platform.python_version()} ({platform.python_implementation()}) |",
        "| solvers | " + ", ".join(f"{k} {v}" for k, v in versions.items()) + " |",
        "| problem files (SHA-256, first 12 hex) | "
        + ", ".join(f"`{p.name}` {problem_hash(p, short=True)}" for p in problems) + " |",
    ]
    return "\n".join(lines)


# --- steps -------------------------------------------------------------------------------------
def _paper(out: Path) -> tuple[str, list[Path]]:
    """Run ``eomopt paper`` into ``out/paper-claims.md``; its own figures stay where it puts them."""
    if importlib.util.find_spec("eomopt.report.paper") is None or importlib.util.find_spec("eomopt.cli.paper") is None:
        return "_The paper report (`eomopt.report.paper`) is not installed in this version; step skipped._", []
    from eomopt.cli.main import main

    target = out / "paper-claims.md"
    before = set(out.rglob("*"))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["paper", "--output", str(target)])
    if code != 0:
        raise EomoptError(f"eomopt paper failed with exit code {code}")
    files = sorted(p for p in set(out.rglob("*")) - before if p.is_file())
    if target not in files and target.exists():
        files.insert(0, target)
    return (f"The claims of Kim, Imran & Yi (2020) checked one by one on the three bundled anatomies, each "
            f"with the model's numbers and a verdict: [{target.name}]({target.name})."), files


def _simulations(out: Path) -> tuple[str, list[Path]]:
    """The paper's three simulated cases on kim2020: CSV history and figure each."""
    if importlib.util.find_spec("eomopt.analysis.simulate") is None:
        return "_The simulator (`eomopt.analysis.simulate`) is not installed in this version; step skipped._", []
    from eomopt.analysis.simulate import simulate
    from eomopt.report.figures import simulation_figure

    folder = out / "simulations"
    folder.mkdir(parents=True, exist_ok=True)
    rows, files = [], []
    for motion, muscles in PAPER_SIMULATIONS:
        result = simulate("kim2020", motion=motion, muscles=muscles, formulation="nnls", angle_deg=10.0,
                          duration_s=0.1)
        csv = result.write_csv(folder / f"{result.label}.csv")
        png = simulation_figure(result, folder / f"{result.label}.png")
        files += [csv, png]
        s = result.summary
        rows.append(f"| {motion} | {s['muscles']} | {s['final_angle_deg']:.4f} | {s['off_axis_deg']:.4f} | "
                    f"{s['off_axis_words']} | [{csv.name}](simulations/{csv.name}) | "
                    f"[{png.name}](simulations/{png.name}) |")
    text = [
        "kim2020, 10° from rest in 0.1 s at constant angular acceleration, geometry following the eye, "
        "formulation `nnls` (the forces whose torque is closest to the target: exact for a set that "
        "balances it), solve_ivp RK45 (rtol 1e-9).",
        "",
        "| motion | muscles | angle about the axis (deg) | off-axis rotation (deg) | residual rotation | "
        "history | figure |",
        "|---|---|---|---|---|---|---|",
        *rows,
    ]
    return "\n".join(text), files


def _study(title, spec_name, kind, out: Path, args) -> tuple[str, list[Path], float]:
    from eomopt.analysis.sweep import load_spec, run_sweep
    from eomopt.model.problem_file import PROBLEMS_DIR
    from eomopt.report import studies

    spec_path = PROBLEMS_DIR / "sweeps" / spec_name
    spec = load_spec(spec_path)
    csv = out / f"{spec.name}.csv"
    start = time.perf_counter()
    run = run_sweep(spec, csv, resume=args.resume, engine=args.engine, workers=args.workers,
                    scheduler=args.scheduler)
    elapsed = time.perf_counter() - start
    figures_dir = out / "figures"
    link = lambda p: os.path.relpath(p, out)  # noqa: E731
    if kind == "gaze":
        body, files = studies.gaze_field_report(csv, figures_dir, stem=spec.name, link=link)
    elif kind == "robustness":
        body, files = studies.robustness_report(csv, figures_dir, stem=spec.name, link=link)
    else:
        body, _ = studies.formulation_report(csv, timing_csv=run.timing, rtol=spec.options["rtol"])
        files = []
    counts = ", ".join(f"{k} {v}" for k, v in run.statuses.items())
    head = (f"Spec [`problems/sweeps/{spec_name}`](../problems/sweeps/{spec_name}): {spec.description} "
            f"{run.n_cases} cases, {run.n_rows} rows ({counts}) in {elapsed:.0f} s ({run.engine}). "
            f"Table: [{csv.name}]({csv.name}); timings: [{run.timing.name}]({run.timing.name}).")
    return head + "\n\n" + body, [csv, run.timing, *files], elapsed


def run(args) -> int:
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    unknown = skip - {"paper", "simulations", "studies"}
    if unknown:
        raise EomoptError(f"--skip: unknown step(s) {', '.join(sorted(unknown))}; expected paper, simulations, "
                          "studies")
    t0 = time.perf_counter()
    sections, timings = [], []

    def step(title, fn, *a):
        start = time.perf_counter()
        print(f"reproduce: {title} ...", file=sys.stderr, flush=True)
        result = fn(*a)
        elapsed = time.perf_counter() - start
        timings.append((title, elapsed))
        sections.append((title, result[0]))
        return result

    if "paper" not in skip:
        step("Paper report", _paper, out)
    if "simulations" not in skip:
        step("The paper's simulated cases", _simulations, out)
    if "studies" not in skip:
        for title, quick, full, kind in STUDIES:
            step(title, lambda *_a, t=title, s=(full if args.full else quick), k=kind: _study(t, s, k, out, args)[:2])

    bench = out / "benchmarks.md"
    lines = [
        "# eomopt: reproduced results",
        "",
        "Generated by `eomopt reproduce`; do not edit by hand. Re-run the command to regenerate every file below.",
        "",
        provenance(args.full),
        "",
        "Wall time per step: " + ", ".join(f"{t} {s:.0f} s" for t, s in timings)
        + f"; total {time.perf_counter() - t0:.0f} s.",
        "",
    ]
    for title, body in sections:
        lines += [f"## {title}", "", body, ""]
    if bench.exists():
        lines += ["## Benchmarks", "",
                  f"Speed of every formulation × solver relative to Clarabel l2: [{bench.name}]({bench.name}) "
                  "(`python benchmarks/bench_formulations.py`; not re-run by this command).", ""]
    files = sorted(p for p in out.rglob("*") if p.is_file() and p.suffix in (".csv", ".png", ".md")
                   and p.name != "REPORT.md" and ".ckpt" not in str(p))
    lines += ["## Every file", ""]
    lines += [f"* [{p.relative_to(out).as_posix()}]({p.relative_to(out).as_posix()})" for p in files]
    report = out / "REPORT.md"
    from eomopt.files import write_text_atomic

    write_text_atomic(report, "\n".join(lines) + "\n")
    from eomopt.model.problem_file import DEFAULT_PROBLEM, load_problem
    from eomopt.report.headline import headline

    print(headline(load_problem(DEFAULT_PROBLEM)))
    print(f"\nwrote {report} ({len(files)} files linked) in {time.perf_counter() - t0:.0f} s; "
          f"the paper's claims checked one by one: {out / 'paper-claims.md'}")
    return 0
