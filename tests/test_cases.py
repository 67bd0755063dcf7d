"""Tests of eomopt.analysis.cases: solve rows with tensions, internal loading, the problem's source, and one row
per (case, formulation) whatever fails."""

from __future__ import annotations

import hashlib
import logging
import shutil

import numpy as np
import pandas as pd
import pytest

from eomopt.analysis.cases import formulation_params, solve_cases
from eomopt.cli.main import main
from eomopt.errors import FormulationError, InputError
from eomopt.formulations import formulation_names
from eomopt.model.muscles import MUSCLES
from eomopt.model.problem_file import DEFAULT_PROBLEM
from eomopt.solvers.engine import ForceSolver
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


def test_each_formulation_failure_is_its_own_row(tmp_path, monkeypatch):
    """One formulation failing mid-batch (here: fewest-muscles raising an eomopt error) is its own row."""
    real = ForceSolver.solve_many

    def flaky(self, problems):
        if self.formulation.name == "fewest-muscles":
            raise InputError("at least one muscle must be active")
        return real(self, problems)

    monkeypatch.setattr(ForceSolver, "solve_many", flaky)
    rows = solve_cases(torque=[0.0, 0.0, 0.0], formulations="l2,fewest-muscles")
    assert [(r["formulation"], r["status"]) for r in rows] == [("l2", "optimal"), ("fewest-muscles", "error")]
    assert "at least one muscle" in rows[1]["message"] and np.isnan(rows[1]["force_LR_N"])


def test_zero_torque_solve_command_writes_a_row_per_formulation(tmp_path):
    """`solve --formulation l2,fewest-muscles --torque 0,0,0` writes both rows: zero forces, empty support."""
    out = tmp_path / "zero.csv"
    assert main(["solve", "--formulation", "l2,fewest-muscles", "--torque", "0,0,0", "--output", str(out)]) == 0
    frame = pd.read_csv(out, keep_default_na=False)
    assert list(frame["status"]) == ["optimal", "optimal"] and (frame["support"] == "").all()
    assert (frame[[c for c in SOLVE.names if c.startswith("force_")]] == 0).all().all()


def test_every_formulation_answers_a_zero_torque(tmp_path):
    """Zero torque through the command for every formulation (pinv-augmented with a set): exact zeros."""
    names = [f for f in formulation_names() if f != "physiological-tonic"]  # the tonic level co-contracts at T = 0
    rows = solve_cases(torque=[0.0, 0.0, 0.0], muscles="MR,SR,IR", formulations=names)
    assert len(rows) == len(names)
    for r in rows:
        assert r["status"] == "optimal" and r["residual_rel"] == 0.0 and r["support"] == "", r


def test_bad_input_is_refused_before_any_solve(monkeypatch):
    """pinv-augmented on a bare torque is refused up front, even after a formulation that works."""
    calls = []
    monkeypatch.setattr(ForceSolver, "solve", lambda self, p: calls.append(1))
    monkeypatch.setattr(ForceSolver, "solve_many", lambda self, ps: calls.append(1))
    with pytest.raises(FormulationError, match="needs a primitive motion"):
        solve_cases(torque=[1e-5, 0, 0], formulations="l2,pinv-augmented")
    assert calls == []


def test_empty_formulation_name_is_a_clear_error():
    """--formulation '' names the option and what it expects."""
    with pytest.raises(InputError, match="--formulation: give formulation names"):
        solve_cases(motion="adduction", formulations="")


def test_settings_go_to_the_formulations_that_declare_them():
    """weights reach l1, rho elastic, k cardinality, the null vector the pseudo-inverses; others get none."""
    given = dict(weights=[1] * 6, rho=0.5, max_muscles=2, null_vector=[0] * 6)
    assert formulation_params("l1", **given) == {"weights": [1] * 6}
    assert formulation_params("elastic", **given) == {"rho": 0.5}
    assert formulation_params("cardinality", **given) == {"k": 2}
    assert formulation_params("pinv-augmented", **given) == {"null_vector": [0] * 6}
    assert formulation_params("l2", **given) == {}


def test_rows_record_the_fick_angles_as_given():
    """The row's yaw, pitch, roll are the ones asked for, also near gimbal lock (89.9°)."""
    rows = solve_cases(motion="adduction", orientation="12.5,89.9,-33.3", formulations="l2")
    assert (rows[0]["yaw_deg"], rows[0]["pitch_deg"], rows[0]["roll_deg"]) == (12.5, 89.9, -33.3)
