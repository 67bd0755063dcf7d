"""The ``eomopt solve`` command."""

import pandas as pd
import pytest

from eomopt.cli.main import main
from eomopt.tables import SOLVE_COLUMNS


def test_solve_all_motions_writes_one_row_per_case(tmp_path, capsys):
    """--motion all with two formulations writes 12 rows with the declared columns."""
    out = tmp_path / "forces.csv"
    assert main(["solve", "--motion", "all", "--formulation", "l2,pinv-augmented", "--output", str(out)]) == 0
    frame = pd.read_csv(out)
    assert len(frame) == 12 and list(frame.columns) == SOLVE_COLUMNS
    assert "adduction" in capsys.readouterr().out


def test_solve_torque_with_orientation_and_hill(tmp_path):
    """A torque vector at an eccentric orientation with Hill bounds is solved."""
    out = tmp_path / "t.csv"
    assert main(["solve", "--torque", "0,0,1.5e-5", "--orientation", "10,5,0", "--hill", "--output", str(out)]) == 0
    row = pd.read_csv(out).iloc[0]
    assert row["status"] == "optimal" and row["yaw_deg"] == pytest.approx(10) and bool(row["hill"])


def test_solve_with_qpsolvers_backend(capsys):
    """A qpsolvers backend is named as qpsolvers:<name>."""
    assert main(["solve", "--motion", "elevation", "--solver", "qpsolvers:daqp"]) == 0
    assert "qpsolvers:daqp" in capsys.readouterr().out


def test_list_shows_formulations_and_solvers(capsys):
    """--list names the formulations and installed solvers, the exact engine among them."""
    assert main(["solve", "--list"]) == 0
    out = capsys.readouterr().out
    assert "fewest-muscles" in out and "clarabel" in out and "exact" in out.split("solvers:")[1].split(", ")


def test_solve_with_the_exact_engine(tmp_path):
    """--solver exact solves every convex formulation, certified, and is the default (nnls included)."""
    out = tmp_path / "exact.csv"
    assert main(["solve", "--motion", "depression", "--orientation", "10,5,0", "--hill", "--solver", "exact",
                 "--formulation", "l2,activation,elastic,l1,nnls", "--output", str(out)]) == 0
    frame = pd.read_csv(out)
    assert (frame["solver"] == "exact").all() and (frame["status"] == "optimal").all() and frame["certified"].all()
    default = tmp_path / "default.csv"
    assert main(["solve", "--motion", "depression", "--formulation", "l2,nnls,cardinality,fewest-muscles",
                 "--output", str(default)]) == 0
    frame = pd.read_csv(default)
    assert (frame["solver"] == "exact").all() and frame["certified"].all()


def test_exact_engine_refuses_closed_forms_by_name(capsys):
    """--solver exact with pinv is a one-line error naming the usable solvers (exit 2)."""
    assert main(["solve", "--motion", "depression", "--solver", "exact", "--formulation", "pinv"]) == 2
    err = capsys.readouterr().err
    assert "exact" in err and "use one of" in err


@pytest.mark.parametrize("argv,needle", [
    (["solve", "--motion", "sideways"], "unknown motion"),
    (["solve", "--solver", "nosuch"], "installed"),
    (["solve", "--formulation", "l3"], "unknown formulation"),
    (["solve", "--muscles", "MR,XX"], "unknown muscle"),
    (["solve", "--orientation", "1,2"], "YAW,PITCH,ROLL"),
    (["solve", "--torque", "1,2"], "TX,TY,TZ"),
    (["solve", "--problem", "no/such/file.toml"], "file not found"),
    (["solve", "--formulation", "cardinality", "--solver", "clarabel"], "use one of"),
    (["solve", "--weights", "1,2"], "6 numbers"),
    (["solve", "--torque", "0,0,1e-5", "--formulation", "pinv-augmented"], "needs a primitive motion"),
    (["solve", "--formulation", "l1", "--weights", "1,1,1,1,1,0"], "--weights expects a positive number"),
])
def test_bad_input_is_one_line_and_exit_code_2(argv, needle, capsys):
    """Bad input gives exit code 2 and a one-line message, no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_bad_problem_file_names_file_and_field(tmp_path, capsys):
    """A malformed problem file is reported with its path and the field."""
    from eomopt.model import DEFAULT_PROBLEM

    bad = tmp_path / "bad.toml"
    bad.write_text(DEFAULT_PROBLEM.read_text().replace("mass = 7.5", "mass = -7.5"))
    assert main(["solve", "--problem", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "mass" in err


def test_weights_and_null_vector_reach_the_formulations(tmp_path):
    """--weights steers l1 away from a heavy MR; --null-vector changes pinv forces, not torque."""
    out = tmp_path / "w.csv"
    assert main(["solve", "--motion", "adduction", "--formulation", "l1,pinv", "--weights", "1,1000,1,1,1,1",
                 "--null-vector", "0,0,0,0,0,1e-3", "--output", str(out)]) == 0
    l1, pinv = pd.read_csv(out).itertuples()
    assert l1.force_MR_N == pytest.approx(0, abs=1e-12)
    assert pinv.residual_rel < 1e-10 and pinv.force_IO_N > 1e-4
