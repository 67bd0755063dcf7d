"""Issue 19: the faults an adversarial run found, each reproduced as it was reported.

In-process (``main([...])`` with capsys) wherever the fault shows there, so the file is quick.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
import pytest

import eomopt
from eomopt.cli.main import build_parser, main
from eomopt.errors import InputError, ProblemError
from eomopt.files import MAX_INPUT_BYTES, MAX_TOML_DEPTH

ROOT = Path(__file__).resolve().parents[1]
KIM_TOML = (ROOT / "problems" / "kim2020.toml").read_text(encoding="utf-8")


def _one_line_error(capsys, *fragments) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    return err


# --- row 1: nesting and size limits ----------------------------------------------------------
def _nested(tmp_path, depth: int) -> Path:
    path = tmp_path / "d.toml"
    path.write_text("a = " + "[" * depth + "]" * depth + "\n" + KIM_TOML, encoding="utf-8")
    return path


def test_5000_deep_nesting_is_one_line_from_solve(tmp_path, capsys):
    """`solve --problem d.toml` with arrays nested 5000 deep: exit 2, one line naming the file and the limit."""
    path = _nested(tmp_path, 5000)
    assert main(["solve", "--problem", str(path), "--motion", "adduction"]) == 2
    _one_line_error(capsys, "d.toml", f"nested more than {MAX_TOML_DEPTH} deep")


def test_5000_deep_nesting_is_a_problem_error_from_load_problem(tmp_path):
    """eomopt.load_problem of the same file raises ProblemError naming the file (was a RecursionError)."""
    with pytest.raises(ProblemError, match=f"d.toml.*nested more than {MAX_TOML_DEPTH} deep"):
        eomopt.load_problem(_nested(tmp_path, 5000))


def test_nesting_at_the_limit_is_read(tmp_path):
    """An array nested exactly MAX_TOML_DEPTH deep is parsed (the limit is a limit, not an off-by-one)."""
    from eomopt.files import read_toml

    path = _nested(tmp_path, MAX_TOML_DEPTH)
    value = read_toml(path)["a"]
    for _ in range(MAX_TOML_DEPTH - 1):
        value = value[0]
    assert value == []


def test_nesting_inside_strings_and_comments_is_not_counted():
    """Brackets inside strings and comments do not count towards the depth."""
    from eomopt.files import toml_depth

    text = 'a = "[[[[[[[["\nb = \'{{{{{{\' # [[[[[[[[[[[\nc = """\n[[[[[[[[\n"""\nd = [[1]]\n'
    assert toml_depth(text) == 2


def test_oversized_input_file_is_refused(tmp_path, capsys):
    """A problem file larger than MAX_INPUT_BYTES: exit 2, one line stating the limit, before parsing."""
    path = tmp_path / "big.toml"
    with open(path, "wb") as fh:
        fh.write(KIM_TOML.encode())
        fh.seek(MAX_INPUT_BYTES + 10)
        fh.write(b"\n")
    assert main(["solve", "--problem", str(path), "--motion", "adduction"]) == 2
    _one_line_error(capsys, "big.toml", f"more than the {MAX_INPUT_BYTES:,}")


@pytest.mark.parametrize("kind", ["directory", "symlink loop"])
def test_directory_or_symlink_loop_named_for_what_it_is(tmp_path, capsys, kind):
    """A directory or a symbolic link loop given as a problem file is named as such (was 'file not found')."""
    path = tmp_path / "p.toml"
    if kind == "directory":
        path.mkdir()
    else:
        path.symlink_to(tmp_path / "q.toml")
        (tmp_path / "q.toml").symlink_to(path)
    assert main(["solve", "--problem", str(path), "--motion", "adduction"]) == 2
    _one_line_error(capsys, "p.toml", "a directory" if kind == "directory" else "symbolic link loop")


# --- rows 2 and 3: simulate bounds -------------------------------------------------------------
@pytest.mark.parametrize("argv, expected", [
    (["--duration", "1e308"], "--duration expects a number from 1e-06 to 10 (s)"),
    (["--angle", "1e6", "--duration", "0.01"], "--angle expects a number from 1e-06 to 360 (deg)"),
    (["--duration", "nan"], "from 1e-06 to 10"),
    (["--angle", "nan"], "from 1e-06 to 360"),
    (["--accel", "1e12"], "expected an angle ½ α t² from 1e-06 to 360 deg"),
])
def test_simulate_refuses_unbounded_work(capsys, argv, expected):
    """simulate refuses a duration or angle outside its stated range at once (was an OverflowError / hours of work)."""
    assert main(["simulate", "--motion", "adduction", "--no-progress", *argv]) == 2
    _one_line_error(capsys, expected)


def test_library_simulate_bounds_equal_the_cli_ones():
    """The CLI's copies of the simulate limits equal the library's (the CLI does not import it)."""
    from eomopt.analysis import simulate as lib
    from eomopt.cli import simulate as cli

    assert cli.ANGLE_RANGE_DEG == lib.ANGLE_RANGE_DEG and cli.DURATION_RANGE_S == lib.DURATION_RANGE_S
    assert cli.MAX_RHS_EVALUATIONS == lib.MAX_RHS_EVALUATIONS and cli.MAX_STEPS == lib.MAX_STEPS


@pytest.mark.parametrize("kwargs, expected", [
    ({"duration_s": 1e308}, "duration must be from 1e-06 to 10 s"),
    ({"angle_deg": 1e6, "duration_s": 0.01}, "angle must be from 1e-06 to 360 deg"),
])
def test_library_simulate_refuses_the_same(kim, kwargs, expected):
    """eomopt's simulate() refuses the same duration and angle as the command line, before any solve."""
    from eomopt.analysis.simulate import simulate

    with pytest.raises(InputError, match=expected):
        simulate(kim, motion="adduction", **kwargs)


def test_adaptive_integrator_stops_at_its_work_limit(kim, monkeypatch):
    """The adaptive integrator stops with an InputError after MAX_RHS_EVALUATIONS force solves (was unbounded)."""
    from eomopt.analysis import simulate as lib

    monkeypatch.setattr(lib, "MAX_RHS_EVALUATIONS", 5)
    with pytest.raises(InputError, match="used 5 force solves, its limit"):
        lib.simulate(kim, motion="adduction", duration_s=0.01, solver="clarabel")


# --- row 4: negative numbers and one-line argparse errors ---------------------------------------
def test_negative_orientation_is_a_value(capsys):
    """`solve --orientation -10,0,0` is accepted (argparse took it for an option)."""
    assert main(["solve", "--motion", "adduction", "--orientation", "-10,0,0", "--solver", "clarabel"]) == 0
    assert "(-10, 0, 0) deg" in capsys.readouterr().out


def _value_options():
    """(command, option) of every option of every sub-command that takes one value."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for name, p in sub.choices.items():
        for action in p._actions:
            if action.option_strings and action.nargs is None and not isinstance(
                    action, (argparse._StoreTrueAction, argparse._StoreFalseAction, argparse._CountAction,
                             argparse._HelpAction, argparse._VersionAction)):
                out.append((name, action.option_strings[-1]))
    return out


VALUE_OPTIONS = _value_options()


@pytest.mark.parametrize("command, option", VALUE_OPTIONS, ids=[f"{c} {o}" for c, o in VALUE_OPTIONS])
@pytest.mark.parametrize("value", ["-1", "-10,0,0", "-.5", "-1e-5", "-inf"])
def test_every_value_option_takes_a_leading_minus(command, option, value, capsys):
    """Every option that takes a value takes one with a leading minus sign (its own check may then refuse it)."""
    parser = build_parser([command])
    try:
        args = parser.parse_args([command, option, value])
    except SystemExit:
        err = capsys.readouterr().err
        assert "expected one argument" not in err, err
        assert err.count("\n") == 1, err
    else:
        dest = next(a.dest for a in parser._subparsers._group_actions[0].choices[command]._actions
                    if option in a.option_strings)
        got = getattr(args, dest)
        assert str(got).startswith("-") or (isinstance(got, (int, float)) and got < 0), got


@pytest.mark.parametrize("argv, fragment", [
    (["solve", "--motion", "adduction", "--torque", "1,2,3"], "not allowed with argument --motion"),
    (["solve", "--bogus"], "eomopt solve: error: unrecognized arguments: --bogus"),
    (["--bogus"], "eomopt: error: unrecognized arguments: --bogus"),
    (["solve", "--orientation"], "expected one argument"),
    (["simulate", "--steps", "x"], "invalid int value: 'x'"),
    (["simulate", "--method", "euler"], "invalid choice: 'euler'"),
    (["nosuchcommand"], "invalid choice: 'nosuchcommand'"),
    (["sweep"], "required"),
])
def test_every_argparse_error_is_one_line(argv, fragment, capsys):
    """argparse's own errors are one line on stderr with exit 2 (were the usage and 2 to 8 lines)."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    _one_line_error(capsys, "error:", fragment)


def test_no_command_is_one_line(capsys):
    """`eomopt` alone: exit 2, one line naming the commands."""
    assert main([]) == 2
    _one_line_error(capsys, "no command given", "solve")


# --- row 5: Hill bounds of an overstretched fibre -----------------------------------------------
@pytest.fixture()
def short_fibre(tmp_path) -> Path:
    path = tmp_path / "f.toml"
    text = KIM_TOML.replace("[muscles.LR]\n", "[muscles.LR]\noptimal_length = 0.001\n", 1)
    assert text != KIM_TOML
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("command", [
    ["solve", "--motion", "adduction", "--hill"],
    ["search", "--motion", "adduction", "--hill"],
    ["simulate", "--motion", "adduction", "--hill", "--duration", "0.01", "--steps", "2", "--no-progress"],
])
def test_short_optimal_length_named_by_every_command(short_fibre, command, capsys):
    """optimal_length = 0.001 mm with --hill: one line naming the file, LR and optimal_length, no numpy warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main([*command, "--problem", str(short_fibre)]) == 2
    _one_line_error(capsys, "f.toml, muscle LR, field 'optimal_length'")


def test_short_optimal_length_in_a_sweep_is_an_error_row_without_a_warning(short_fibre, tmp_path, capsys):
    """A sweep of that file gives honest error rows, exit 3, and no numpy RuntimeWarning."""
    spec = tmp_path / "s.toml"
    spec.write_text(f"""
[sweep]
name = "short-fibre"
task = "solve"
[axes]
problems = [{str(short_fibre)!r}]
motions = ["adduction"]
formulations = ["l2"]
solvers = "default"
hill = [true]
muscles = ["all"]
[axes.orientation]
mode = "listing"
yaw_deg = [-10, 0, 10]
pitch_deg = [0]
""", encoding="utf-8")
    out = tmp_path / "s.csv"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["sweep", str(spec), "--output", str(out), "--workers", "1", "--no-progress"]) == 3
    err = capsys.readouterr().err
    assert "RuntimeWarning" not in err and "overflow" not in err, err
    import pandas as pd

    frame = pd.read_csv(out)
    assert list(frame["status"]) == ["error"] * 3
    assert frame["message"].str.contains("muscle LR, field 'optimal_length'").all()


# --- row 6: two outputs on one path -------------------------------------------------------------
def test_output_and_sto_on_one_path_refused(tmp_path, capsys, monkeypatch):
    """`solve --output x.csv --sto x.csv` is refused before any work; nothing is written."""
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "--motion", "adduction", "--output", "x.csv", "--sto", "x.csv"]) == 2
    _one_line_error(capsys, "--output 'x.csv' and --sto 'x.csv' are the same file")
    assert list(tmp_path.iterdir()) == []


def test_output_and_sto_through_a_link_refused(tmp_path, capsys, monkeypatch):
    """Two spellings of one path (./x.csv and a symbolic link to it) are the same output."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.csv").write_text("keep\n")
    (tmp_path / "y.csv").symlink_to(tmp_path / "x.csv")
    assert main(["solve", "--motion", "adduction", "--output", "./x.csv", "--sto", "y.csv"]) == 2
    _one_line_error(capsys, "are the same file")
    assert (tmp_path / "x.csv").read_text() == "keep\n"


def test_simulate_sto_onto_its_history_csv_refused(tmp_path, capsys, monkeypatch):
    """`simulate --output d --sto d/<the history CSV's name>` is refused before any work."""
    monkeypatch.chdir(tmp_path)
    argv = ["simulate", "--motion", "adduction", "--output", "d", "--sto", "d/kim2020-adduction-all-l2.csv",
            "--duration", "0.01", "--steps", "2", "--no-progress"]
    assert main(argv) == 2
    _one_line_error(capsys, "are the same file")
    assert not (tmp_path / "d" / "kim2020-adduction-all-l2.csv").exists()


# --- rows 8 to 10 and the array API's smaller ones ----------------------------------------------
@pytest.fixture(scope="module")
def G0():
    return eomopt.moment_matrix(eomopt.load_problem("kim2020"), (0, 0, 0))


def test_complex_moment_arms_refused(G0):
    """solve_batch of a complex G raises InputError (the imaginary part was dropped with a warning only)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="complex"):
            eomopt.solve_batch(np.stack([G0, G0]).astype(complex), [0.0, 0.0, 1e-5])


def test_empty_batch_geometry_is_empty(kim):
    """batch_geometry of no orientation is an empty result (was an IndexError from scipy)."""
    geo = eomopt.batch_geometry(kim, np.empty((0, 3)))
    assert geo.G.shape == (0, 3, 6) and geo.lengths.shape == (0, 6)


def test_subnormal_torque_is_an_error_like_the_cli(G0, capsys):
    """solve_batch of a 5e-324 torque: status error with the reason (was optimal and certified)."""
    batch = eomopt.solve_batch(G0[None], [0.0, 0.0, 5e-324])
    assert list(batch.status) == ["error"] and not batch.certified.any()
    assert "outside the range of double precision" in batch.messages[0]
    assert np.isnan(batch.forces).all()


def test_cli_gives_the_same_status_for_a_subnormal_torque(capsys):
    """`solve --torque 0,0,5e-324 --solver exact` gives status error and exit 3 (no case succeeded)."""
    assert main(["solve", "--torque", "0,0,5e-324", "--solver", "exact"]) == 3
    captured = capsys.readouterr()
    assert " error " in captured.out and "no case succeeded" in captured.err


def test_threads_below_one_refused(G0):
    """solve_batch(threads=-1 / 0 / 1.5) raises InputError."""
    for threads in (-1, 0, 1.5, True):
        with pytest.raises(InputError, match="threads must be an integer >= 1"):
            eomopt.solve_batch(G0[None], [0.0, 0.0, 1e-5], threads=threads)


def test_moment_matrix_needs_three_angles(kim):
    """moment_matrix of a (yaw, pitch) pair is refused (roll was silently 0)."""
    with pytest.raises(InputError, match="3 Fick angles"):
        eomopt.moment_matrix(kim, (10, 5))


# --- smaller ones -------------------------------------------------------------------------------
def test_all_cases_failed_exits_3(capsys):
    """A solve whose every case is `error` (a torque of 1e308) exits 3 and says so on stderr."""
    assert main(["solve", "--torque", "1e308,0,0"]) == 3
    assert "no case succeeded (1 case: error 1); exit code 3" in capsys.readouterr().err


def test_geometry_prints_six_significant_digits(capsys):
    """`geometry --orientation 89.999,0,0` prints 89.999 (it printed 90.00)."""
    assert main(["geometry", "--orientation", "89.999,0,0"]) == 0
    assert "(89.999, 0, 0) deg" in capsys.readouterr().out


def test_nan_message_states_the_range(capsys):
    """A NaN given to a bounded option names the range allowed."""
    assert main(["simulate", "--motion", "adduction", "--duration", "nan"]) == 2
    _one_line_error(capsys, "--duration expects a finite number from 1e-06 to 10 (s), got nan")


def test_deeply_nested_sweep_spec_is_one_line(tmp_path, capsys):
    """A sweep spec nested 5000 deep: exit 2, one line naming the spec and the limit."""
    spec = tmp_path / "deep.toml"
    spec.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n", encoding="utf-8")
    assert main(["sweep", str(spec), "--output", str(tmp_path / "x.csv")]) == 2
    _one_line_error(capsys, "deep.toml", f"nested more than {MAX_TOML_DEPTH} deep")


def test_oversized_opensim_model_is_refused(tmp_path, monkeypatch):
    """An OpenSim model larger than the input limit is refused naming the file, before XML parsing."""
    from eomopt import files
    from eomopt.model.osim import read_osim

    path = tmp_path / "big.osim"
    path.write_bytes(b"<OpenSimDocument>" + b" " * 2000 + b"</OpenSimDocument>")
    monkeypatch.setattr(files, "MAX_INPUT_BYTES", 1000)
    monkeypatch.setattr(files.read_input_bytes, "__kwdefaults__", {"limit": 1000})
    with pytest.raises(ProblemError, match="big.osim.*more than the 1,000"):
        read_osim(path)
