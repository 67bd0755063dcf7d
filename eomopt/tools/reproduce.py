"""``eomopt reproduce`` as a library function: every table, figure and report in one call.

:func:`reproduce` runs, in order (each step can be skipped):

1. ``paper``: every claim of Kim, Imran & Yi (2020) on the bundled anatomies under the
   four pulley-sign choices (:func:`eomopt.paper.evaluation.evaluate_paper`);
2. ``simulations``: the paper's three simulated cases on its own anatomy (kim2020), with
   their history CSV, the time-series figure and the globe picture (top, side and 3-D
   views at rest and at the end). The results are those the claims used: each case is
   simulated once. Then the paper report (``paper-claims.md`` and its CSV tables) is
   written, linking these figures;
3. ``opensim``: eomopt's path lengths and moment arms of the bundled UPAT models against
   OpenSim's own (live when ``opensim`` imports, else its stored reference):
   ``opensim-agreement.md``, its CSV and figure (:mod:`eomopt.report.opensim_agreement`);
4. ``studies``: the gaze-field, anatomical-robustness and formulation-comparison sweeps of
   ``problems/sweeps/`` at their quick sizes (the formulation comparison: every solver on the
   4 cases that discriminate them, feasible, at the Hill bounds, infeasible, and the exact
   engine on every case of the quick field; ``full=True``: 1000 anatomies per problem,
   the 5° gaze field for every formulation × solver, 20–30 minutes each on two cores, and
   the 10⁵-anatomy ``population`` sweep with its P(Table 4's set balances) figure);
5. ``REPORT.md``: a one-page summary of the findings, the provenance (eomopt version and
   commit, date, CPU, Python, solver versions, problem-file hashes), one section per step
   with a caption for every figure, and a list linking every file written.

It returns a :class:`ReproduceResult` saying what it ran; it prints nothing (the CLI does).
"""

from __future__ import annotations

import logging
import os
import platform
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from eomopt.errors import InputError
from eomopt.files import REPORT_PRECISION, float_precision, write_text_atomic
from eomopt.model.paper_data import PAPER_CASES
from eomopt.model.problem_file import PROBLEMS_DIR, load_problem, problem_hash
from eomopt.tools import REPRODUCE_STEPS
from eomopt.paper.anatomy import Anatomy
from eomopt.paper.evaluation import DEFAULT_PROBLEMS, PaperResults, evaluate_paper

log = logging.getLogger(__name__)

#: Steps of :func:`reproduce`, in order.
STEPS = REPRODUCE_STEPS


@dataclass(frozen=True)
class Study:
    """One sweep study of the report.

    Attributes:
        title: section title.
        quick: spec run by default (a file of ``problems/sweeps/`` or a path).
        full: spec run with ``full=True``.
        kind: ``gaze``, ``robustness`` or ``formulations`` (which report it gets).
        quick_extra: a second spec run with the quick one (not with ``full``), whose rows join the
            report: the formulation comparison's exact engine on every case of the quick field,
            while the quick spec runs every solver on the cases that discriminate them.
    """

    title: str
    quick: str | os.PathLike
    full: str | os.PathLike
    kind: str
    quick_extra: str | os.PathLike | None = None

    @staticmethod
    def _path(name) -> Path:
        name = Path(name)
        return name if name.is_absolute() or name.exists() else PROBLEMS_DIR / "sweeps" / name

    def spec(self, full: bool) -> Path:
        """The spec file to run."""
        return self._path(self.full if full else self.quick)

    def extra(self, full: bool) -> Path | None:
        """The second spec to run with the quick one (None with ``full`` or when there is none)."""
        return None if full or self.quick_extra is None else self._path(self.quick_extra)


STUDIES = (
    Study("Gaze field", "gaze-field.toml", "gaze-field.toml", "gaze"),
    Study("Anatomical robustness", "robustness-quick.toml", "robustness.toml", "robustness"),
    Study("Formulation comparison", "formulation-comparison-quick.toml", "formulation-comparison.toml",
          "formulations", "formulation-comparison-exact-quick.toml"),
)


@dataclass(frozen=True)
class Step:
    """What one step ran and wrote.

    Attributes:
        name: ``paper``, ``simulations`` or the study's kind.
        title: section title in REPORT.md.
        seconds: wall time.
        files: files written.
        markdown: its section of REPORT.md.
        findings: sentences for the summary of findings.
    """

    name: str
    title: str
    seconds: float
    files: tuple[Path, ...] = ()
    markdown: str = ""
    findings: tuple[str, ...] = ()


@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` ran.

    Attributes:
        output_dir: the folder written.
        report: the path of REPORT.md.
        steps: the steps run, in order.
        files: every file linked from REPORT.md (CSV, PNG, Markdown), sorted.
        paper: the evaluated claims (None when the paper step was skipped).
        simulations: the paper's cases on its anatomy, ``{case key: SimulationResult}`` (nnls).
        full: the studies ran at full size.
        elapsed_s: total wall time.
    """

    output_dir: Path
    report: Path
    steps: tuple[Step, ...]
    files: tuple[Path, ...]
    paper: PaperResults | None = None
    simulations: dict = field(default_factory=dict)
    full: bool = False
    elapsed_s: float = 0.0

    def step(self, name: str) -> Step:
        """The step called ``name``."""
        for s in self.steps:
            if s.name == name:
                return s
        raise KeyError(f"step {name!r} was not run")


# --- provenance ---------------------------------------------------------------------------------
def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit(root: Path = PROBLEMS_DIR.parent) -> str:
    """The commit of a checkout, with a note when code or problem files are uncommitted; ``unknown`` outside git."""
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
    """The provenance table of REPORT.md (Markdown)."""
    from eomopt import __version__
    from eomopt.solvers.registry import solver_versions

    problems = sorted(PROBLEMS_DIR.glob("*.toml"))
    lines = [
        "| | |", "|---|---|",
        f"| eomopt | {__version__}, commit {git_commit()} |",
        f"| date | {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} |",
        f"| command | `eomopt reproduce{' --full' if full else ''}` ({'full' if full else 'quick'} study sizes) |",
        f"| CPU | {_cpu()}, {os.cpu_count()} logical cores |",
        f"| OS | {platform.platform()} |",
        f"| Python | {platform.python_version()} ({platform.python_implementation()}) |",
        "| solvers | " + ", ".join(f"{k} {v}" for k, v in solver_versions().items()) + " |",
        "| problem files (SHA-256, first 12 hex) | "
        + ", ".join(f"`{p.name}` {problem_hash(p, short=True)}" for p in problems) + " |",
    ]
    return "\n".join(lines)


# --- steps -------------------------------------------------------------------------------------
def _simulation_outputs(anat: Anatomy, folder: Path) -> tuple[dict, list[Path], list[tuple[str, Path]], str]:
    """History CSV, time-series figure and globe picture of each paper case (simulated once, via ``anat``)."""
    from scipy.spatial.transform import Rotation

    from eomopt.model.muscles import parse_muscles
    from eomopt.report.figures import simulation_figure
    from eomopt.report.globe import globe_figure

    folder.mkdir(parents=True, exist_ok=True)
    results, files, figures, rows = {}, [], [], []
    for case in PAPER_CASES:
        res = anat.simulation(case, "nnls")
        results[case.key] = res
        csv = res.write_csv(folder / f"{res.label}.csv")
        png = simulation_figure(res, folder / f"{res.label}.png")
        last = res.history.iloc[-1]
        end = Rotation.from_rotvec([last[f"rotvec_{a}_rad"] for a in "xyz"])
        names = {anat.model.muscles[i].name for i in parse_muscles(case.muscles)}
        globe = globe_figure(anat.model, {"at rest (primary position)": None,
                                          f"after {case.motion} by {case.muscles.replace(',', '+')}, "
                                          f"{res.summary['target_angle_deg']:g}° in 0.1 s": end},
                             folder / f"{res.label}-globe.png", highlight=names)
        files += [csv, png, globe]
        s = res.summary
        label = f"{case.motion} by {s['muscles']}"
        figures += [(f"{anat.base}, {label} ({case.figures}): tensions, length changes, rotation, residual torque, "
                     "per-muscle torques about x, y, z and the net force on the globe (nnls forces, geometry "
                     "following the eye).", png),
                    (f"{anat.base}, right eye, {label}: muscle paths at rest and after the motion (thick: the set; "
                     "dotted: at rest), top, side and 3-D views, like the paper's Figs. 7b, 9b, 11b; each row's "
                     "orientation as a rotation vector (x, y, z components in degrees, + = counter-clockwise: the "
                     "convention of the text). 2-D views are projections: paths behind the globe are drawn over it.", globe)]
        rows.append(f"| {case.motion} | {s['muscles']} | {case.figures} | {s['final_angle_deg']:.4f} | "
                    f"{s['off_axis_deg']:.4f} | {s['off_axis_words']} | [{csv.name}](simulations/{csv.name}) | "
                    f"[{png.name}](simulations/{png.name}), [{globe.name}](simulations/{globe.name}) |")
    table = "\n".join([
        f"{anat.base}, 10° from rest in 0.1 s at constant angular acceleration (the amplitude is eomopt's "
        "assumption), geometry following the eye, formulation `nnls` (the forces whose torque is closest to the "
        "target: exact for a set that balances it), solve_ivp RK45 (rtol 1e-9). The same results decide the "
        "paper report's simulation claims.", "",
        "| motion | muscles | paper | angle about the axis (deg) | off-axis rotation (deg) | residual rotation | "
        "history | figures |", "|---|---|---|---|---|---|---|---|", *rows])
    return results, files, figures, table


def _study(study: Study, out: Path, *, full, engine, workers, scheduler, resume) -> Step:
    from eomopt.analysis.sweep import load_spec, run_sweep
    from eomopt.report import studies

    spec_path = study.spec(full)
    spec = load_spec(spec_path)
    csv = out / f"{spec.name}.csv"
    start = time.perf_counter()
    run = run_sweep(spec, csv, resume=resume, engine=engine, workers=workers, scheduler=scheduler)
    extra_path, extra = study.extra(full), None
    if extra_path is not None:
        extra_spec = load_spec(extra_path)
        # the exact engine's cases are cheap: worker processes would cost more to start than they save
        extra_workers = 1 if workers is None and engine == "local" else workers
        extra = run_sweep(extra_spec, out / f"{extra_spec.name}.csv", resume=resume, engine=engine,
                          workers=extra_workers, scheduler=scheduler)
    elapsed = time.perf_counter() - start
    figures_dir = out / "figures"
    link = lambda p: os.path.relpath(p, out)  # noqa: E731
    if study.kind == "gaze":
        body, files = studies.gaze_field_report(csv, figures_dir, stem=spec.name, link=link)
        findings = ["Gaze field (Table 4's set: where it is the cheapest minimal set, where it balances): "
                    + " / ".join(studies.gaze_field_findings(studies.read_sweep(csv)))]
    elif study.kind == "robustness":
        body, files = studies.robustness_report(csv, figures_dir, stem=spec.name, link=link)
        table = studies.robustness_table(studies.read_sweep(csv))
        findings = [f"Anatomical noise ({spec.description.split('(')[0].strip()}): P(Table 4's set balances) "
                    "[95 % CI] on " + studies.robustness_findings(table)[0] + " (the other anatomies in the section)"]
        if full:  # the 10^5-anatomy population (issue 18.4): --full only
            pop_csv = out / "population.csv"
            pop = run_sweep(load_spec(PROBLEMS_DIR / "sweeps" / "population.toml"), pop_csv, resume=resume,
                            engine=engine, workers=workers, scheduler=scheduler)
            pop_body, pop_files = studies.population_report(pop_csv, figures_dir, link=link)
            body += "\n\n" + pop_body
            files += [pop_csv, pop.timing, *pop_files]
            elapsed = time.perf_counter() - start  # the step's wall time includes the population's sweep
            findings.append("Population: P(Table 4's set balances) [95 % CI] on "
                            + studies.population_findings(studies.population_table(pop_csv))[0])
    elif study.kind == "formulations":
        body, table = studies.formulation_report(
            csv, timing_csv=run.timing, rtol=spec.options["rtol"], table_csv=out / f"{spec.name}-by-solver.csv",
            exact_csv=None if extra is None else extra.output, exact_timing_csv=None if extra is None else extra.timing)
        files = [out / f"{spec.name}-by-solver.csv"]
        findings = ["Formulations: " + " ".join(studies.formulation_findings(table))]
    else:
        raise InputError(f"unknown study kind {study.kind!r}; expected gaze, robustness or formulations")
    head = _run_text(spec_path, spec, run)
    outputs = [csv, run.timing]
    if extra is not None:
        head += " " + _run_text(extra_path, extra_spec, extra)
        outputs += [extra.output, extra.timing]
    head += f" In {elapsed:.0f} s ({run.engine})."
    return Step(study.kind, study.title, elapsed, (*outputs, *files), head + "\n\n" + body, tuple(findings))


def _run_text(spec_path: Path, spec, run) -> str:
    """``Spec <link>: <description> N cases, M rows (statuses). Table: ...; timings: ...`` of one sweep."""
    try:
        shown = spec_path.resolve().relative_to(PROBLEMS_DIR.parent.resolve()).as_posix()
        spec_link = f"[`{shown}`](../{shown})"
    except ValueError:
        spec_link = f"`{spec_path}`"
    counts = ", ".join(f"{k} {v}" for k, v in run.statuses.items())
    csv, timing = Path(run.output), Path(run.timing)
    return (f"Spec {spec_link}: {spec.description} {run.n_cases} cases, {run.n_rows} rows ({counts}). Table: "
            f"[{csv.name}]({csv.name}); timings: [{timing.name}]({timing.name}).")


def _report_text(out: Path, steps: Sequence[Step], paper: PaperResults | None, full: bool, total: float) -> tuple[str,
                                                                                                            list[Path]]:
    from eomopt.paper.markdown import summary_lines

    lines = ["# eomopt: reproduced results", "",
             "Generated by `eomopt reproduce`; do not edit by hand. Re-run the command to regenerate every file below.",
             "", "## Summary of findings", ""]
    if paper is not None:
        lines += ["The paper's claims ([paper-claims.md](paper-claims.md)), at the assumed 10° in 0.1 s:", "",
                  *summary_lines(paper, link="paper-claims.md"), ""]
    other = [f for s in steps if s.name != "paper" for f in s.findings]
    if other:
        lines += ["The simulations and studies:", "", *[f"- {f}" for f in other], ""]
    lines += ["## Provenance", "", provenance(full), "",
              "Wall time per step: " + ", ".join(f"{s.title} {s.seconds:.0f} s" for s in steps)
              + f"; total {total:.0f} s.", ""]
    for s in steps:
        lines += [f"## {s.title}", "", s.markdown, ""]
    benches = [(name, what, script) for name, what, script in (
        ("benchmarks.md", "Speed of every formulation × solver relative to Clarabel l2", "bench_formulations.py"),
        ("benchmarks-exact.md", "The exact engine against every peer, µs per problem for N = 10²–10⁵",
         "bench_exact.py"),
        ("benchmarks-studies.md", "The studies end to end, exact engine against the per-case path",
         "bench_studies.py"),
    ) if (out / name).exists()]
    if benches:
        lines += ["## Benchmarks", "", *[f"- {what}: [{name}]({name}) (`python benchmarks/{script}`)"
                                           for name, what, script in benches],
                  "", "Not re-run by this command.", ""]
    files = sorted(p for p in out.rglob("*") if p.is_file() and p.suffix in (".csv", ".png", ".md")
                   and p.name != "REPORT.md" and ".ckpt" not in str(p))
    lines += ["## Every file", ""]
    lines += [f"* [{p.relative_to(out).as_posix()}]({p.relative_to(out).as_posix()})" for p in files]
    return "\n".join(lines) + "\n", files


@float_precision(REPORT_PRECISION)  # CSV files byte-stable across machines (10 significant digits)
def reproduce(output_dir: str | os.PathLike = "reports", *, full: bool = False,
              problems: Sequence[str] = DEFAULT_PROBLEMS, skip: Sequence[str] = (),
              studies: Sequence[Study] = STUDIES, engine: str = "local", workers: int | None = None,
              scheduler: str | None = None, resume: bool = False,
              progress: Callable[[str], None] | None = None) -> ReproduceResult:
    """Run the paper report, its simulated cases, the OpenSim agreement and the studies, and write REPORT.md
    (module docstring).

    Args:
        output_dir: folder to write (created).
        full: run the studies at full size.
        problems: the anatomies of the paper report, the paper's own first.
        skip: steps to skip, any of :data:`STEPS`.
        studies: the sweep studies to run (default :data:`STUDIES`).
        engine, workers, scheduler, resume: how the study sweeps run (see eomopt.analysis.sweep).
        progress: called with each step's title before it runs (e.g. to print it); default logs it.

    Returns:
        A :class:`ReproduceResult`: the steps with their files and wall times, the claims'
        results and the simulated cases.

    Raises:
        InputError: an unknown step in ``skip``.
    """
    skip = {s.strip() for s in ([skip] if isinstance(skip, str) else skip) if s.strip()}
    unknown = skip - set(STEPS)
    if unknown:
        raise InputError(f"--skip: unknown step(s) {', '.join(sorted(unknown))}; expected {', '.join(STEPS)}")
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda text: log.info("reproduce: %s", text))
    t0 = time.perf_counter()
    steps: list[Step] = []
    paper = None
    if "paper" not in skip:
        say("the paper's claims")
        start = time.perf_counter()
        paper = evaluate_paper(problems)
        paper_seconds = time.perf_counter() - start
    simulations, figures = {}, []
    if "simulations" not in skip:
        say("the paper's simulated cases")
        start = time.perf_counter()
        if paper is not None:
            anat = paper.anatomy(paper.main)
        else:
            model = load_problem(list(problems)[0])
            anat = Anatomy(model.name, model)
        simulations, files, figures, table = _simulation_outputs(anat, out / "simulations")
        captions = "\n".join(f"![{Path(p).stem}](simulations/{Path(p).name})\n\n*{cap}*\n" for cap, p in figures)
        z = simulations["depression-SO+IR"].summary
        steps.append(Step("simulations", "The paper's simulated cases", time.perf_counter() - start, tuple(files),
                          table + "\n\n" + captions,
                          (f"Simulated (geometry following the eye): SR+MR+IR adduction and SO+IR+MR depression "
                           f"stay on their axis; SO+IR depression ends {z['final_angle_deg']:.3f}° about the axis "
                           f"and {z['off_axis_words']} off it.",)))
    if paper is not None:
        from eomopt.paper.markdown import CSV_NAMES, write_report

        start = time.perf_counter()
        written = write_report(paper, out / "paper-claims.md", figures=figures)
        md = (f"Every claim of Kim, Imran & Yi (2020), one per row, on {', '.join(paper.bases)}, with {paper.main} "
              "under the four choices of the two pulley heights whose sign the paper lost; the numbers behind each "
              f"verdict, the amplitude dependence, both readings of Eq. 9, internal loading: "
              f"[paper-claims.md](paper-claims.md) (tables: " + ", ".join(f"[{n}]({n})" for n in CSV_NAMES.values())
              + ").")
        steps.insert(0, Step("paper", "The paper's claims", paper_seconds + time.perf_counter() - start,
                             tuple(written), md))
    if "opensim" not in skip:
        from eomopt.report.opensim_agreement import write_opensim_agreement

        say("agreement with OpenSim")
        start = time.perf_counter()
        try:
            summary, written = write_opensim_agreement(out)
        except Exception as exc:  # noqa: BLE001 - a live OpenSim failure must not lose the other steps
            log.warning("live comparison with OpenSim failed (%s: %s); using its stored reference",
                        type(exc).__name__, exc)
            summary, written = write_opensim_agreement(out, live=False)
        steps.append(Step("opensim", "Agreement with OpenSim", time.perf_counter() - start,
                          tuple(written), summary))
    if "physiology" not in skip:  # issue 16: tensions against measured human eyes (reports/physiology.md)
        from eomopt.report.physiology import write_physiology_report

        say("physiological forces")
        start = time.perf_counter()
        summary, written, findings = write_physiology_report(out)
        steps.append(Step("physiology", "Physiological forces", time.perf_counter() - start, tuple(written),
                          summary, findings))
    if "studies" not in skip:
        for study in studies:
            say(study.title)
            steps.append(_study(study, out, full=full, engine=engine, workers=workers, scheduler=scheduler,
                                resume=resume))
    text, files = _report_text(out, steps, paper, full, time.perf_counter() - t0)
    report = write_text_atomic(out / "REPORT.md", text)
    return ReproduceResult(out, report, tuple(steps), tuple(files), paper, simulations, full,
                           time.perf_counter() - t0)
