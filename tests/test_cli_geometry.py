"""The ``eomopt geometry`` and ``eomopt convert`` commands."""

import numpy as np
import pandas as pd
import pytest

from eomopt.cli.main import main
from eomopt.mechanics.paths import moment_arms, muscle_geometry, path_lengths
from eomopt.model import MUSCLES, load_problem
from eomopt.tables import GEOMETRY


@pytest.mark.parametrize("problem", ["kim2020", "upat-v1"])
def test_geometry_writes_lengths_moment_arms_and_wrap_state(tmp_path, capsys, problem):
    """One row per muscle with the declared columns; values equal path_lengths and moment_arms."""
    out = tmp_path / "g.csv"
    assert main(["geometry", "--problem", problem, "--orientation", "20,-10,5", "--output", str(out)]) == 0
    frame = pd.read_csv(out)
    assert list(frame.columns) == GEOMETRY.names and list(frame["muscle"]) == list(MUSCLES)
    model = load_problem(problem)
    np.testing.assert_allclose(frame["length_m"], path_lengths(model, (20, -10, 5)), rtol=1e-16)
    arms = moment_arms(model, (20, -10, 5))
    for k, axis in enumerate(("yaw", "pitch", "roll")):
        np.testing.assert_allclose(frame[f"moment_arm_{axis}_m"], arms[k], rtol=0, atol=1e-17)
    geo = muscle_geometry(model, (20, -10, 5))
    assert frame["wrapping"].tolist() == geo.wrapping.tolist()
    np.testing.assert_allclose(frame[["direction_x", "direction_y", "direction_z"]], geo.directions, rtol=0, atol=1e-15)
    assert "moment arms" in capsys.readouterr().out


def test_geometry_prints_one_line_per_muscle(capsys):
    """Without --output the table is printed: six muscle lines with the wrap state."""
    assert main(["geometry", "--problem", "upat-v4", "--orientation", "30,0,0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines[2:8]] == list(MUSCLES)
    assert lines[3].split()[5] == "no"  # MR runs straight in 30° adduction (insertion 1 mm off the sphere)


@pytest.mark.parametrize("argv, needle", [
    (["geometry", "--orientation", "1,2"], "--orientation expects 3 numbers"),
    (["geometry", "--problem", "nope"], "file not found; bundled problems"),
    (["convert", "no-such.osim", "--output", "x.toml"], "file not found"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, needle):
    """Bad arguments give exit code 2 and one line on stderr."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err
