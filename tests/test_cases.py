"""Tests of eomopt.analysis.cases: solve rows with tensions, internal loading and the problem's source."""

from __future__ import annotations

import hashlib
import logging
import shutil

import numpy as np
import pandas as pd
import pytest

from eomopt.analysis.cases import solve_cases
from eomopt.model.muscles import MUSCLES
from eomopt.model.problem_file import DEFAULT_PROBLEM
from eomopt.tables import SOLVE


def test_rows_carry_tensions_lambda_times_f(kim):
    """tension_m_N = λ_m × force_m_N in the default moment strength mode."""
    frame = SOLVE.validate(pd.DataFrame(solve_cases(motion="adduction")))
    row = frame.iloc[0]
    for m, lam in zip(MUSCLES, kim.strengths):
        assert row[f"tension_{m}_N"] == pytest.approx(lam * row[f"force_{m}_N"], rel=1e-15, abs=1e-30)


def test_rows_record_the_problem_file_and_its_hash(tmp_path):
    """problem_path and problem_sha256 name the file solved and the SHA-256 of its bytes."""
    copy = tmp_path / "mine.toml"
    shutil.copy(DEFAULT_PROBLEM, copy)
    row = solve_cases(problem=str(copy), motion="adduction")[0]
    assert row["problem"] == "kim2020" and row["problem_path"] == str(copy)
    assert row["problem_sha256"] == hashlib.sha256(copy.read_bytes()).hexdigest()
    bundled = solve_cases(motion="adduction")[0]
    assert bundled["problem_path"] == "problems/kim2020.toml"


def test_a_huge_torque_is_optimal_but_flagged_above_f0(kim, caplog):
    """solve --torque 0,0,1: l2 is optimal, MR's tension (tens of N) exceeds F0, flagged and logged."""
    with caplog.at_level(logging.WARNING):
        row = solve_cases(torque="0,0,1")[0]
    assert row["status"] == "optimal"
    assert row["tension_MR_N"] > kim.f0[MUSCLES.index("MR")] and row["exceeds_f0"] is True
    assert "above F0" in caplog.text and "MR" in caplog.text


def test_default_torque_stays_below_f0():
    """The default 10° in 0.1 s torques need far less than F0: exceeds_f0 is False for every motion."""
    assert not any(r["exceeds_f0"] for r in solve_cases(motion="all"))


def test_net_force_columns_sum_the_pulls(kim):
    """net_force_N is the norm of its three components."""
    row = solve_cases(motion="depression")[0]
    vec = np.array([row[f"net_force_{a}_N"] for a in "xyz"])
    assert row["net_force_N"] == pytest.approx(np.linalg.norm(vec), rel=1e-14)
