"""simulate: a run that would take hours is refused at once, with the limit stated in --help."""

from __future__ import annotations

import pytest

from eomopt.analysis.simulate import MAX_STEPS, simulate
from eomopt.cli.main import build_parser, main
from eomopt.errors import InputError


def test_steps_beyond_the_cap_are_refused_at_once(capsys, monkeypatch):
    """`simulate --steps 10000000` exits 2 before any simulation starts, naming --steps and the cap."""
    import eomopt.analysis.simulate

    def never(*args, **kwargs):
        raise AssertionError("the simulation started: 4e7 solves would take hours")

    monkeypatch.setattr(eomopt.analysis.simulate, "simulate", never)
    assert main(["simulate", "--motion", "adduction", "--steps", "10000000"]) == 2
    err = capsys.readouterr().err
    assert f"--steps expects an integer from 1 to {MAX_STEPS}, got 10000000" in err


def test_library_refuses_steps_and_max_step_beyond_the_cap(kim):
    """The library refuses n_steps > MAX_STEPS and duration / max_step > MAX_STEPS before any solve."""
    with pytest.raises(InputError, match=f"at most {MAX_STEPS}"):
        simulate(kim, motion="adduction", n_steps=MAX_STEPS + 1)
    with pytest.raises(InputError, match=f"more than {MAX_STEPS}"):
        simulate(kim, motion="adduction", max_step=1e-9)
    with pytest.raises(InputError, match="output_points"):
        simulate(kim, motion="adduction", output_points=10**7)


def test_help_states_the_cap_and_the_cost():
    """`simulate --help` states the step cap and the cost of a step."""
    parser = build_parser(["simulate"])
    sub = next(a for a in parser._actions if a.dest == "command").choices["simulate"]
    text = " ".join(sub.format_help().split())
    assert f"at most {MAX_STEPS:,}" in text and "4 solves" in text and "estimate of the time left" in text


def test_long_fixed_step_run_reports_progress(kim, caplog, monkeypatch):
    """A fixed-step run reports progress in steps (log lines off a terminal)."""
    import logging
    import sys

    from eomopt import progress
    from eomopt.analysis import simulate as simulate_mod

    monkeypatch.setattr(progress, "LOG_INTERVAL_S", 0.0)
    monkeypatch.setattr(simulate_mod, "PROGRESS_DELAY_S", 0.0)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    with caplog.at_level(logging.INFO, logger="eomopt.progress"):
        simulate(kim, motion="adduction", n_steps=20, formulation="pinv", progress=True)
    lines = [r.getMessage() for r in caplog.records if r.name == "eomopt.progress"]
    assert lines and lines[-1].startswith("simulate adduction: 20/20 steps (100.0 %)")
