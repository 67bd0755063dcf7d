"""The benchmark scripts run as documented (``--quick``, tiny sizes) and write their tables.

Timings are never asserted: only that the script exits cleanly and that its report has the
sections, columns and rows it promises.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "bench_exact.py"
SIZES = (6, 12)
COLUMNS = ["contender", "N", "cases timed", "best of", "µs / problem", "ratio", "max rel diff", "solved", "peak MB",
           "note"]
#: contenders each workload promises (per-case and batched peers in the same run).
CONTENDERS = {
    "l2": {"exact", "cvxpy+clarabel", "qpsolvers:daqp", "qpsolvers:piqp", "qpsolvers:proxqp", "daqp-api",
           "proxsuite-batch"},
    "l2-hill": {"exact", "cvxpy+clarabel", "qpsolvers:daqp", "qpsolvers:piqp", "qpsolvers:proxqp", "daqp-api",
                "proxsuite-batch"},
    "l1": {"exact", "cvxpy+clarabel", "qpsolvers:highs", "daqp-api", "scipy"},
    "nnls": {"exact", "cvxpy+clarabel", "qpsolvers:daqp", "qpsolvers:piqp", "qpsolvers:proxqp", "daqp-api", "scipy",
             "proxsuite-batch"},
    "search": {"exact", "eomopt-search"},
}


def _section(text: str, title: str) -> list[list[str]]:
    """The rows (cells) of the first table under ``## title``, header row included."""
    body = text.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in body.splitlines()
            if line.startswith("|") and not set(line) <= set("|-")]


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    """The Markdown report of one quick run on tiny sizes (all workloads, one repeat)."""
    out = tmp_path_factory.mktemp("bench") / "exact.md"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, str(SCRIPT), str(out), "--quick", "--sizes", ",".join(map(str, SIZES)),
                        "--repeats", "1", "--threads", "1"], capture_output=True, text=True, env=env, cwd=str(ROOT),
                       timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return out.read_text(encoding="utf-8")


def test_quick_report_has_its_provenance(quick_report):
    """The report names the script, the commit, the command and the machine's load."""
    assert quick_report.startswith("# Exact engine benchmark (issues 9 and 18)")
    assert "by `benchmarks/bench_exact.py` at commit" in quick_report
    assert "--quick" in quick_report and "Load average" in quick_report


@pytest.mark.parametrize("workload", sorted(CONTENDERS))
def test_quick_report_has_every_contender_at_every_size(quick_report, workload):
    """Each workload's table has the promised columns and one row per contender and N."""
    rows = _section(quick_report, workload)
    assert rows[0] == COLUMNS
    seen = {(r[0], int(r[1])) for r in rows[1:]}
    assert seen == {(c, n) for c in CONTENDERS[workload] for n in SIZES}


@pytest.mark.parametrize("workload", sorted(CONTENDERS))
def test_quick_report_exact_rows_are_measured(quick_report, workload):
    """The exact engine's rows carry a finite time, ratio 1 and every case solved."""
    for r in _section(quick_report, workload)[1:]:
        if r[0] == "exact":
            assert float(r[4]) > 0 and float(r[5]) == 1.0 and r[7] == "100.0%"


def test_quick_report_judges_each_target(quick_report):
    """The targets table has a row for each target of issues 9 and 18; at tiny N none is judged."""
    rows = _section(quick_report, "Targets")
    assert rows[0] == ["target", "figure", "verdict"]
    targets = [r[0] for r in rows[1:]]
    for pattern in (r"^l2 \(F ≥ 0\) ≤ 0\.3 ", r"^l2 with Hill bounds ≤ 2\.0 ", r"^63-subset search ≤ 5\.0 ",
                    r"proxsuite-batch", r"daqp-api", r"^peak memory", r"^first solve_batch after install \(cold\) ≤ 10 s",
                    r"^first search_batch after install \(cold\) ≤ 10 s"):
        assert any(re.search(pattern, t) for t in targets), pattern
    assert all(r[2].startswith("not judged") or r[2] in ("reported", "–") for r in rows[1:])


def test_quick_report_has_the_warm_compile_time(quick_report):
    """The compile-time table has a measured warm row (the cold one is skipped by --quick)."""
    rows = _section(quick_report, "Compile time of the engine (fresh processes)")
    warm = next(r for r in rows if r[0] == "warm (cached)")
    assert all(float(v) >= 0 for v in warm[1:])


def test_unknown_workload_is_refused(tmp_path):
    """An unknown workload name is a usage error (exit 2), before any work."""
    r = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "x.md"), "--workloads", "l3"],
                       capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=str(ROOT),
                       timeout=120)
    assert r.returncode == 2 and "l3" in r.stderr
    assert not (tmp_path / "x.md").exists()


@pytest.mark.parametrize("before, after, judged", [
    ((0.4, 0.5, 0.6), (1.5, 1.0, 0.7), True),     # both ends at or below the limit
    ((1.6, 0.5, 0.5), (0.2, 0.2, 0.2), False),    # loaded at the start
    ((0.2, 0.2, 0.2), (1.51, 0.2, 0.2), False),   # loaded at the end
    ((0.2, 0.2, 0.2), None, False),               # the run's end was never recorded
    ((float("nan"),) * 3, (0.1, 0.1, 0.1), False),  # no load average on this platform
])
def test_load_record_refuses_to_judge_on_a_loaded_machine(before, after, judged):
    """Targets are judged only when the 1-minute load was <= 1.5 before and after the run."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from machine import LOAD_LIMIT, LoadRecord

    rec = LoadRecord(before=before, after=after)
    assert LOAD_LIMIT == 1.5 and rec.judgeable is judged
    assert rec.verdict(True) == ("met" if judged else rec.verdict(False))
    assert rec.verdict(False) == ("**not met**" if judged else rec.verdict(True))
    assert judged or rec.verdict(True).startswith("not judged (load")
    assert "Load average" in rec.lines()[0] and ("targets judged" in rec.lines()[0]) is judged


def test_load_record_header_defers_to_per_run_judging():
    """With per-run judging the header states the two ends but defers the verdict to each run's window."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from machine import LoadRecord

    line = LoadRecord(before=(0.9, 0.9, 0.9), after=(1.6, 1.0, 1.0)).lines(per_run=True)[0]
    assert "1.60" in line and "not judged" not in line and "judged by the load of its own run" in line
