"""benchmarks/machine.py and bench_studies.py's tables: when a target may be judged (issue 18 item 5), per
timed run, and where the time of a missed target went."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_studies  # noqa: E402
import machine  # noqa: E402


def test_wait_for_quiet_waits_until_the_load_falls_below_the_limit():
    """The wait polls the load until it is below the limit and says how long it waited."""
    loads = iter([2.0, 1.4, 0.9, 0.5])
    now = [0.0]
    got = machine.wait_for_quiet(1.0, timeout_s=60, poll_s=5, load=lambda: next(loads), clock=lambda: now[0],
                                 sleep=lambda s: now.__setitem__(0, now[0] + s))
    assert got.reached and got.waited_s == 10.0 and got.load_then == 0.9
    assert "waited 10 s for load < 1" in got.text()


def test_wait_for_quiet_gives_up_at_its_timeout_and_says_so():
    """A load that stays high ends the wait at the timeout, reported as timed out."""
    now = [0.0]
    got = machine.wait_for_quiet(1.0, timeout_s=12, poll_s=5, load=lambda: 3.0, clock=lambda: now[0],
                                 sleep=lambda s: now.__setitem__(0, now[0] + s))
    assert not got.reached and got.waited_s == 15.0 and "timed out" in got.text()


def test_outside_runnable_leaves_out_the_benchmark_s_own_process_tree():
    """Runnable threads of the root, its children and grandchildren are not counted; the others' are."""
    tasks = {1: (0, 1), 100: (1, 2), 101: (100, 3), 102: (101, 1), 200: (1, 2), 201: (200, 1)}
    assert machine.outside_runnable(100, tasks) == 1 + 2 + 1
    assert machine.outside_runnable(200, tasks) == 1 + 2 + 3 + 1


def _window(before, samples):
    outside = machine.OutsideLoad()
    outside.samples = list(samples)
    return machine.Window(before=before, after=before, outside=outside)


@pytest.mark.parametrize("before, samples, judged", [(0.8, [0, 1, 2, 1], True), (1.6, [0, 0], False),
                                                     (0.5, [2, 2, 1], False), (0.5, [], False)])
def test_a_run_is_judged_only_on_a_quiet_machine_with_quiet_neighbours(before, samples, judged):
    """Judged when the load before was <= 1.5 and the others' mean runnable threads during it <= 1.5."""
    w = _window(before, samples)
    assert w.judgeable is judged
    assert w.verdict(True) == ("met" if judged else f"not judged ({w.why_not()})")
    assert w.verdict(False) == ("**not met**" if judged else f"not judged ({w.why_not()})")


def test_outside_load_samples_while_the_block_runs():
    """The sampler thread takes samples during the block and stops with it."""
    import time

    with machine.OutsideLoad(interval_s=0.01) as o:
        time.sleep(0.1)
    n = len(o.samples)
    time.sleep(0.05)
    assert n >= 2 and len(o.samples) == n and o.mean >= 0


def test_targets_are_judged_by_the_window_of_their_fastest_run():
    """Each target takes its fastest run and that run's window: a quiet fast run is judged, a loaded one not."""
    quiet, loaded = _window(0.4, [0, 0, 1]), _window(2.5, [3, 3])
    runs = {"robustness": [(4.0, quiet, {}), (2.5, quiet, {})], "gaze-field-61": [(2.0, loaded, {})],
            "population": [(70.0, quiet, {"search: compiled search_batch": 20.0, "rows": 5.0})]}
    table = "\n".join(bench_studies.targets(runs, peak_mb=900.0))
    assert "| robustness ≤ 3 s | 2.5 (0.83× the target) |" in table and "| met |" in table
    assert "| gaze-field-61 ≤ 3 s | 2.0 (0.67× the target) |" in table
    assert "not judged (load before 2.50 > 1.5)" in table
    assert "| population ≤ 60 s | 70.0 (1.17× the target) |" in table and "**not met**" in table
    assert "| reproduce ≤ 30 s | not run |" in table and "| population ≤ 2048 MB | 900 MB" in table


def test_a_missed_target_says_where_its_time_went():
    """A target over its limit gets its run's phases, largest first, with their share of the wall time."""
    runs = {"population": [(80.0, _window(0.4, [0]), {"rows": 8.0, "search: compiled search_batch": 40.0})],
            "robustness": [(2.0, _window(0.4, [0]), {"rows": 1.0})]}
    text = "\n".join(bench_studies.where_the_time_goes(runs))
    assert "### population: 80.0 s, 20.0 s over its 60 s target" in text and "robustness" not in text
    assert text.index("search: compiled search_batch | 40.00 | 50%") < text.index("| rows | 8.00 | 10%")
    assert bench_studies.where_the_time_goes({"robustness": runs["robustness"]}) == []


def test_logged_phases_and_step_times_are_read_back(tmp_path):
    """The population's phases come from its -v log line, reproduce's from its report's step line (its total is not a step)."""
    line = 'INFO x: sweep population: time by phase (s; summed) {"anatomies": 1.5, "rows": 2.0}\n'
    assert bench_studies._logged_phases("noise\n" + line) == {"anatomies": 1.5, "rows": 2.0}
    report = tmp_path / "REPORT.md"
    report.write_text("x\nWall time per step: The paper's claims 12 s, Robustness 7 s; total 19 s\n", encoding="utf-8")
    assert bench_studies._step_times(report) == {"The paper's claims": 12.0, "Robustness": 7.0}
