"""The ``eomopt`` entry point: -v anywhere, lazy imports, exit codes, progress off a terminal."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

from eomopt.cli import main as main_mod
from eomopt.cli.main import COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("cvxpy", "scipy", "pandas", "matplotlib", "dask", "distributed", "qpsolvers", "clarabel")


def _python(code: str, *args) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env,
                          timeout=120, cwd=ROOT)


def _imported_after(statement: str) -> dict:
    code = (f"import sys, json\n{statement}\n"
            f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({list(HEAVY)!r}))))")
    proc = _python(code)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_import_eomopt_loads_no_heavy_library():
    """`import eomopt` imports none of cvxpy, scipy, pandas, matplotlib, dask (checked in a fresh interpreter)."""
    assert _imported_after("import eomopt") == set()


def test_public_names_still_resolve():
    """Every name in eomopt.__all__ resolves (lazily) to the object of its module."""
    import eomopt
    from eomopt.solvers.engine import ForceSolver

    assert eomopt.ForceSolver is ForceSolver
    for name in eomopt.__all__:
        assert getattr(eomopt, name) is not None
    with pytest.raises(AttributeError):
        eomopt.no_such_name  # noqa: B018


@pytest.mark.parametrize("argv", [
    ["--help"], ["solve", "--help"], ["sweep", "--help"], ["simulate", "--help"], ["search", "--help"],
    ["solve", "--problem", "no-such-problem"], ["solve", "--motion", "sideways"], ["search", "--motion", "up"],
    ["simulate", "--motion", "sideways"], ["sweep", "no-such-spec.toml", "--output", "/tmp/x.csv"],
    ["solve", "--output", "/dev/null"], ["paper", "--help"], ["reproduce", "--help"], ["geometry", "--help"],
    ["convert", "--help"], ["geometry", "--problem", "no-such-problem"], ["convert", "no-such.osim", "--output", "x.toml"],
], ids=lambda a: " ".join(a))
def test_help_and_bad_input_import_no_solver(argv):
    """--help and input errors are answered without importing cvxpy, pandas, matplotlib or dask."""
    statement = ("from eomopt.cli.main import main\n"
                 "try:\n    code = main(sys.argv[1:])\nexcept SystemExit as e:\n    code = e.code\n"
                 "assert code in (0, 2), code")
    code = (f"import sys, json\n{statement}\n"
            f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({list(HEAVY)!r}))))")
    proc = _python(code, *argv)
    assert proc.returncode == 0, proc.stderr
    loaded = set(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert loaded <= {"scipy"} and not loaded & {"cvxpy", "pandas", "matplotlib", "dask", "distributed"}


def test_command_summaries_match_the_command_modules():
    """The one-line help main lists for each command is the one its module declares."""
    parser = build_parser()  # every command's full parser
    sub = next(a for a in parser._actions if a.dest == "command")
    helps = {c.dest: c.help for c in sub._choices_actions}
    assert helps == COMMANDS


def test_lazy_constants_equal_the_library_ones():
    """Constants the CLI keeps to avoid heavy imports equal the library's."""
    from eomopt.analysis import search, simulate
    from eomopt.analysis.sweep import engines
    from eomopt.cli import search as cli_search
    from eomopt.cli import simulate as cli_simulate
    from eomopt.cli import sweep as cli_sweep

    assert cli_simulate.MAX_STEPS == simulate.MAX_STEPS
    assert float(cli_search.DEFAULT_RTOL_TEXT) == search.DEFAULT_RTOL
    assert cli_sweep.ENGINES == engines.ENGINES
    assert cli_simulate.METHODS == simulate._METHODS
    from eomopt.cli import paper as cli_paper
    from eomopt.paper import evaluation

    assert cli_paper.DEFAULT_PROBLEMS == evaluation.DEFAULT_PROBLEMS


@pytest.mark.parametrize("where", ["before", "after"])
def test_verbose_works_before_and_after_the_command(where):
    """-vv before or after the sub-command turns on debug logging."""
    args = ["-vv", "solve", "--motion", "adduction"] if where == "before" else ["solve", "--motion", "adduction",
                                                                               "-vv"]
    proc = subprocess.run([sys.executable, "-m", "eomopt.cli.main", *args], capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "DEBUG " in proc.stderr


def test_verbose_counts_add_up(monkeypatch):
    """-v before and -v after the command count together (-v -v = debug)."""
    seen = {}
    monkeypatch.setattr(logging, "basicConfig", lambda **kw: seen.update(kw))
    assert main(["-v", "solve", "--list", "-v"]) == 0
    assert seen["level"] == logging.DEBUG


def test_os_error_is_one_line_exit_1(monkeypatch, capsys):
    """An OSError nobody anticipated (here from a command's run) is one line on stderr and exit code 1."""
    import eomopt.cli.solve as solve

    def broken(args):
        raise OSError(5, "Input/output error", "/some/file")

    monkeypatch.setattr(solve, "run", broken)
    assert main(["solve"]) == 1
    assert capsys.readouterr().err == "eomopt solve: error: Input/output error: /some/file\n"


def test_progress_lines_when_stderr_is_not_a_terminal(tmp_path, caplog, monkeypatch):
    """A sweep whose stderr is not a TTY logs progress lines with counts, percentage and time left."""
    from eomopt import progress
    from eomopt.analysis.sweep import load_spec, run_sweep

    monkeypatch.setattr(progress, "LOG_INTERVAL_S", 0.0)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\nname = "p"\ntask = "solve"\n[axes]\nproblems = ["kim2020"]\nmotions = "all"\n'
                    "[run]\nchunk_size = 2\n", encoding="utf-8")
    with caplog.at_level(logging.INFO, logger="eomopt.progress"):
        run_sweep(load_spec(spec), tmp_path / "p.csv", workers=1)
    lines = [r.getMessage() for r in caplog.records if r.name == "eomopt.progress"]
    assert lines[0].startswith("p: 2/6 cases (33.3 %)") and "left" in lines[0]
    assert lines[-1].startswith("p: 6/6 cases (100.0 %)")


def test_progress_chooses_bar_log_or_nothing(monkeypatch):
    """Progress is a bar on a terminal or in a notebook, log lines elsewhere, nothing when disabled."""
    from eomopt import progress

    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    assert progress.Progress(10, desc="x").mode == "log"
    assert progress.Progress(10, desc="x", enabled=False).mode == "off"
    monkeypatch.setattr(progress, "in_notebook", lambda: True)
    bar = progress.Progress(10, desc="x")
    assert bar.mode == "bar"
    bar.close()


def test_progress_estimate_uses_the_rate_so_far():
    """With a fake clock, the time left is the elapsed time per unit times the units left."""
    from eomopt import progress

    t = [0.0]
    p = progress.Progress(100, desc="d", unit="steps", enabled=True, interval_s=10.0, clock=lambda: t[0])
    p.mode = "log"
    records = []
    progress.log.addHandler(handler := logging.Handler())
    handler.emit = lambda r: records.append(r.getMessage())
    old = progress.log.level
    progress.log.setLevel(logging.INFO)
    try:
        for _ in range(25):
            t[0] += 1.0
            p.update(1)
    finally:
        progress.log.removeHandler(handler)
        progress.log.setLevel(old)
    assert records == ["d: 10/100 steps (10.0 %), 10 s elapsed, about 1 min 30 s left",
                       "d: 20/100 steps (20.0 %), 20 s elapsed, about 1 min 20 s left"]


def test_sigterm_handler_is_restored(monkeypatch):
    """main() installs its SIGTERM handler only while a command runs."""
    import signal

    before = signal.getsignal(signal.SIGTERM)
    assert main(["solve", "--list"]) == 0
    assert signal.getsignal(signal.SIGTERM) is before
    assert main_mod.EXIT_TERMINATED == 143
