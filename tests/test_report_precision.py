"""Committed reports are byte-stable across machines: reproduce writes its CSV floats with 10 significant digits."""

from __future__ import annotations

import re

import pandas as pd
from conftest import write_spec

from eomopt.files import REPORT_PRECISION, float_precision, write_csv

SPEC = """\
[sweep]
name = "tiny-robustness"
task = "search"
[axes]
problems = ["kim2020"]
motions = ["adduction"]
[perturbation]
samples = 2
sigma_mm = 0.5
seed = 3
include_nominal = true
[search]
max_size = 3
rows = "summary"
"""


def _max_digits(path) -> int:
    """Most significant digits of any float written in a CSV file."""
    digits = 0
    for token in re.findall(r"-?\d+\.\d+(?:e[-+]?\d+)?|-?\d+e[-+]?\d+", path.read_text()):
        mantissa = re.split(r"e", token)[0].lstrip("-").replace(".", "").lstrip("0")
        digits = max(digits, len(mantissa.rstrip("0")) if "." in token else len(mantissa))
    return digits


def test_reproduce_writes_report_csvs_with_ten_digits(tmp_path):
    """The study CSV of reproduce() carries at most 10 significant digits; a plain run_sweep keeps 17."""
    from eomopt.analysis.sweep import load_spec, run_sweep
    from eomopt.tools.reproduce import Study, reproduce

    spec = write_spec(tmp_path, SPEC, "tiny.toml")
    result = reproduce(tmp_path / "reports", skip=["paper", "simulations", "opensim", "physiology"],
                       studies=[Study("Tiny", spec, spec, "robustness")])
    csvs = [p for p in result.files if p.suffix == ".csv" and ".timing" not in p.name]
    assert csvs and all(_max_digits(p) <= REPORT_PRECISION for p in csvs), [(p.name, _max_digits(p)) for p in csvs]
    plain = run_sweep(load_spec(spec), tmp_path / "plain.csv", workers=1, progress=False)
    assert _max_digits(plain.output) > REPORT_PRECISION


def test_float_precision_block_sets_the_default_and_restores_it(tmp_path):
    """Inside `with float_precision(10)` write_csv writes 10 digits; outside, 17 again."""
    frame = pd.DataFrame({"x": [1 / 3]})
    with float_precision(REPORT_PRECISION):
        write_csv(frame, tmp_path / "a.csv")
    write_csv(frame, tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_text() == "x\n0.3333333333\n"
    assert (tmp_path / "b.csv").read_text() == "x\n0.33333333333333331\n"
