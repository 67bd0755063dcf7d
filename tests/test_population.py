"""The bundled ``population`` sweep (issue 18.4): its spec, and the same bytes on every engine at a tiny size.

The full sweep (10^5 anatomies) is a benchmark (benchmarks/bench_studies.py --population);
here a copy with 3 perturbed samples runs on one local worker and on a dask cluster (the
same bytes for any worker count is tests/test_sweep_runner.py's), and the robustness table
(P(set balances) with Wilson intervals) reads it.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from eomopt.analysis.sweep import load_spec, run_sweep
from eomopt.analysis.sweep.spec import spec_from_dict

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "problems" / "sweeps" / "population.toml"


def test_population_spec_is_the_issue_s_study():
    """10^5 perturbed kim2020 anatomies (+ the nominal), σ = 0.5 mm, six motions, the 63-subset search, summary rows."""
    data = tomllib.loads(SPEC.read_text())
    assert data["axes"]["problems"] == ["kim2020"] and data["axes"]["motions"] == "all"
    assert data["perturbation"]["samples"] == 100_000 and data["perturbation"]["sigma_mm"] == 0.5
    assert data["search"]["max_size"] == 6 and data["search"]["rows"] == "summary"
    spec = load_spec("population")
    assert spec.task == "search" and spec.n_cases == (100_000 + 1) * 6


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A 3-sample copy of the population spec, run on one local worker: (spec, CSV bytes)."""
    data = tomllib.loads(SPEC.read_text())
    data["perturbation"]["samples"] = 3
    data["run"]["chunk_size"] = 12
    spec = spec_from_dict(data, file=str(SPEC), base=SPEC.parent)
    out = tmp_path_factory.mktemp("population") / "one.csv"
    run_sweep(spec, out, engine="local", workers=1, progress=False)
    return spec, out.read_bytes()


def test_dask_scheduler_gives_the_same_bytes(tiny, tmp_path):
    """The sweep on a dask cluster reached through --scheduler's address writes the local CSV byte for byte."""
    import distributed

    spec, data = tiny
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        out = tmp_path / "dask.csv"
        run_sweep(spec, out, engine="dask", scheduler=cluster.scheduler_address, progress=False)
    assert out.read_bytes() == data


def test_population_rows_feed_the_robustness_table(tiny, tmp_path):
    """One summary row per (sample, motion); the robustness table's P and Wilson bounds follow from its counts."""
    from eomopt.report.studies import read_sweep, robustness_table, wilson_interval

    _, data = tiny
    path = tmp_path / "p.csv"
    path.write_bytes(data)
    frame = read_sweep(path)
    assert len(frame) == 4 * 6 and sorted(set(frame["sample"])) == [0, 1, 2, 3]
    table = robustness_table(frame)
    assert len(table) and set(table["motion"]) <= set(frame["motion"])
    row = table.iloc[0]
    assert row["p_balanced"] == row["balanced"] / row["n"]
    assert (row["ci_low"], row["ci_high"]) == wilson_interval(row["balanced"], row["n"])


def test_population_report_has_the_table_4_probabilities_and_figure(tiny, tmp_path):
    """The robustness report generator turns the population CSV into P(Table 4's set balances) [95 % CI] and a figure."""
    from eomopt.report.studies import robustness_report

    _, data = tiny
    path = tmp_path / "population.csv"
    path.write_bytes(data)
    body, files = robustness_report(path, tmp_path / "figures", stem="population")
    assert "P(Table 4 set balances) [95% CI]" in body and "3 perturbed anatomies" in body
    assert {f.name for f in files} == {"population-probabilities.csv", "population.png"}
    assert all(f.stat().st_size > 0 for f in files)


def test_population_table4_probabilities_from_the_sweep(tiny, tmp_path):
    """P(Table 4's set balances) per motion from the population's own summary rows: six motions, n = 3 samples."""
    from eomopt.report.studies import paper_set, population_table

    _, data = tiny
    path = tmp_path / "population.csv"
    path.write_bytes(data)
    table = population_table(path)
    assert len(table) == 6 and (table["n"] + table["excluded"] == 3).all()
    for _, r in table.iterrows():
        assert r["table4_set"] == paper_set(r["motion"]) and 0 <= r["balanced"] <= r["n"]


def test_interrupted_population_resumes_to_the_same_bytes(tiny, tmp_path, monkeypatch):
    """Stopped after its first chunk (like Ctrl-C), the population resumes from its columnar checkpoint
    into the uninterrupted run's bytes, recomputing only the missing chunk."""
    from eomopt.analysis.sweep import runner

    spec, data = tiny
    out = tmp_path / "p.csv"
    real, calls = runner.run_chunk, []

    def stop_after_one(payload, chunk, cases):
        if calls:
            raise KeyboardInterrupt
        calls.append(chunk)
        return real(payload, chunk, cases)

    monkeypatch.setattr(runner, "run_chunk", stop_after_one)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, workers=1, progress=False)
    assert not out.exists() and len(list(out.with_name("p.csv.ckpt").glob("chunk-*.npz"))) == 1
    monkeypatch.setattr(runner, "run_chunk", real)
    run = run_sweep(spec, out, resume=True, workers=1, progress=False)
    assert (run.chunks_resumed, run.chunks_run) == (1, 1) and out.read_bytes() == data
