"""Every command-line error names the input at fault, in one line, with exit code 2."""

from __future__ import annotations

import pytest

from eomopt.cli.main import main

#: (argv, the option named, a fragment of what was expected)
BAD = [
    (["solve", "--formulation", ""], "--formulation ''", "no formulation given"),
    (["solve", "--formulation", " , "], "--formulation ' , '", "no formulation given"),
    (["solve", "--formulation", "l2,,l1"], "--formulation 'l2,,l1'", "formulation 2 of 3 is empty"),
    (["solve", "--formulation", "l2, l2"], "--formulation 'l2, l2'", "'l2' is listed twice"),
    (["solve", "--formulation", "l2,lasso"], "--formulation 'l2,lasso'", "unknown formulation 'lasso'"),
    (["solve", "--solver", " "], "--solver", "no solver given"),
    (["solve", "--solver", "gurobi-9"], "--solver 'gurobi-9'", "unknown or uninstalled solver"),
    (["solve", "--motion", ""], "--motion ''", "no motion given"),
    (["solve", "--motion", "adduction,adduction"], "--motion", "listed twice"),
    (["solve", "--motion", "sideways"], "--motion 'sideways'", "unknown motion"),
    (["solve", "--muscles", ""], "--muscles ''", "no muscle given"),
    (["solve", "--muscles", "MR,MR"], "--muscles 'MR,MR'", "twice"),
    (["solve", "--muscles", "MR,XX"], "--muscles 'MR,XX'", "unknown muscle 'XX'"),
    (["solve", "--problem", ""], "--problem ''", "no problem given"),
    (["solve", "--problem", "kim2021"], "--problem 'kim2021'", "file not found; bundled problems"),
    (["solve", "--magnitude", "nan"], "--magnitude", "finite number"),
    (["solve", "--magnitude", "0"], "--magnitude", "positive number"),
    (["solve", "--rho", "-1"], "--rho", "number >= 0"),
    (["solve", "--max-muscles", "0"], "--max-muscles", "from 1 to 6"),
    (["solve", "--weights", "1,2,3"], "--weights", "6 numbers"),
    (["solve", "--weights", "1,1,1,1,1,nan"], "--weights", "finite number"),
    (["solve", "--weights", "1,1,1,1,1,nan"], "--weights", "finite number > 0"),
    (["solve", "--weights", "1,1,1,1,1,-1"], "--weights", "positive number"),
    (["simulate", "--motion", "adduction", "--duration", "nan"], "--duration", "finite number from 1e-06 to 10 (s)"),
    (["simulate", "--motion", "adduction", "--angle", "-5"], "--angle", "from 1e-06 to 360 (deg), got -5.0"),
    (["solve", "--orientation", "1,2"], "--orientation", "3 numbers"),
    (["solve", "--torque", "1,2"], "--torque", "3 finite numbers"),
    (["search", "--max-size", "7"], "--max-size", "from 1 to 6"),
    (["search", "--rtol", "0"], "--rtol", "positive number"),
    (["search", "--motion", " "], "--motion ' '", "no motion given"),
    (["simulate", "--motion", "adduction", "--formulation", ""], "--formulation ''", "no formulation given"),
    (["simulate", "--motion", "adduction", "--formulation", "lasso"], "--formulation 'lasso'", "unknown formulation"),
    (["simulate", "--motion", "adduction", "--solver", ""], "--solver ''", "no solver given"),
    (["simulate", "--motion", "up"], "--motion 'up'", "unknown motion"),
    (["simulate", "--motion", "adduction", "--steps", "0"], "--steps", "from 1 to 100000"),
    (["simulate", "--motion", "adduction", "--duration", "inf"], "--duration", "finite number"),
    (["simulate", "--motion", "adduction", "--angle", "0"], "--angle", "from 1e-06 to 360 (deg)"),
    (["simulate", "--motion", "adduction", "--start", "1,2"], "--start", "3 numbers"),
    (["simulate", "--torque-axis", "0,0,0"], "--torque-axis", "not all zero"),
    (["simulate", "--motion", "adduction", "--muscles", ","], "--muscles ','", "no muscle given"),
    (["sweep", "example", "--output", ""], "--output ''", "no file name given"),
    (["sweep", "example", "--output", "x.csv", "--workers", "0"], "--workers", "integer >= 1"),
    (["sweep", "no-such-spec", "--output", "x.csv"], "no-such-spec", "sweep spec not found; bundled specs"),
    (["paper", "--problem", ","], "--problem ','", "no problem given"),
    (["paper", "--problem", "kim2020,kim2020"], "--problem 'kim2020,kim2020'", "listed twice"),
    (["reproduce", "--skip", ","], "--skip ','", "no step given"),
    (["reproduce", "--skip", "paper,figures"], "--skip 'paper,figures'", "unknown step 'figures'"),
    (["reproduce", "--workers", "0"], "--workers", "integer >= 1"),
]


@pytest.mark.parametrize("argv, names, expected", BAD, ids=[" ".join(a) or "(empty)" for a, _, _ in BAD])
def test_error_names_the_input_at_fault(argv, names, expected, tmp_path, monkeypatch, capsys):
    """A bad argument gives exit 2 and one line naming the option (and its value) and what was expected."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert names in err and expected in err, err
    assert "schema" not in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_empty_formulation_no_longer_blames_the_table_schema(capsys):
    """`solve --formulation ""` says that no formulation was given (it said 'solve table does not match its schema')."""
    assert main(["solve", "--formulation", ""]) == 2
    assert capsys.readouterr().err == "eomopt solve: error: --formulation '': no formulation given\n"
