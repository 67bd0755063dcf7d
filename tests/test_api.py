"""The commands as Python calls (eomopt.api): eomopt.sweep, eomopt.search, eomopt.simulate."""

import numpy as np
import pandas as pd
import pytest

import eomopt
from eomopt.cli.main import main
from eomopt.errors import InputError, SweepSpecError
from eomopt.tables import HISTORY, SEARCH

#: A solve sweep with str, bool, int and float columns and a failing-free mix of formulations.
SPEC = {
    "sweep": {"name": "api", "task": "solve"},
    "axes": {"problems": ["kim2020"], "motions": ["adduction", "elevation"], "formulations": ["l2", "nnls"],
             "muscles": ["all", "MR+SR+IR"], "hill": [False, True]},
    "run": {"chunk_size": 5},
}


def _toml(spec: dict) -> str:
    """The TOML text of a two-level spec dict (strings, booleans, numbers and lists of them)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    return "".join(f"[{section}]\n" + "".join(f"{k} = {value(v)}\n" for k, v in table.items())
                   for section, table in spec.items())


def test_sweep_returns_the_cli_csv_as_a_frame(tmp_path, capsys):
    """eomopt.sweep(dict) has exactly the columns, dtypes and values of the CSV 'eomopt sweep' writes."""
    path = tmp_path / "api.toml"
    path.write_text(_toml(SPEC), encoding="utf-8")
    out = tmp_path / "api.csv"
    assert main(["sweep", str(path), "--output", str(out), "--workers", "1", "--no-progress"]) == 0
    capsys.readouterr()
    csv = pd.read_csv(out, keep_default_na=False, na_values=[""])
    frame = eomopt.sweep(SPEC, workers=1)
    assert list(frame.columns) == list(csv.columns)
    assert len(frame) == len(csv) == 2 * 2 * 2 * 2
    declared = {c: d for c, d in zip(frame.columns, frame.dtypes)}
    kinds = {"problem": object, "certified": bool, "support_size": np.int64, "force_LR_N": np.float64}
    for column, kind in kinds.items():
        assert declared[column] == kind, column
    for column in frame.columns:  # same values; the CSV's own inference may differ only where a column is blank
        left, right = frame[column], csv[column]
        if frame[column].dtype == np.float64:
            assert np.array_equal(left.to_numpy(), right.to_numpy(dtype=float), equal_nan=True), column
        elif column not in ("message",):
            assert [str(v) for v in left] == [str(v) if not (isinstance(v, float) and np.isnan(v)) else ""
                                              for v in right], column
    assert (frame["solver"] == "exact").all()


def test_sweep_takes_a_file_and_a_bundled_name_the_same_way(tmp_path, monkeypatch):
    """A path and a SweepSpec give the same frame; an unknown name is a SweepSpecError listing the bundled ones."""
    path = tmp_path / "api.toml"
    path.write_text(_toml(SPEC), encoding="utf-8")
    a = eomopt.sweep(path, workers=1)
    b = eomopt.sweep(str(path), workers=1, output=tmp_path / "kept.csv")
    pd.testing.assert_frame_equal(a.drop(columns="message"), b.drop(columns="message"))
    assert (tmp_path / "kept.csv").is_file()
    with pytest.raises(SweepSpecError, match="gaze-field"):
        eomopt.sweep("no-such-sweep")
    with pytest.raises(InputError, match="expected a file"):
        eomopt.sweep(42)


def test_search_to_frame_is_the_cli_csv(tmp_path, capsys):
    """eomopt.search(motion=..., max_size=...) .to_frame() equals the CSV of 'eomopt search --output'."""
    out = tmp_path / "s.csv"
    assert main(["search", "--motion", "adduction,depression", "--max-size", "3", "--hill", "--output",
                 str(out)]) == 0
    capsys.readouterr()
    results = eomopt.search(motion="adduction,depression", max_size=3, hill=True)
    frame = results.to_frame()
    assert len(results) == 2 and [r.motion for r in results] == ["adduction", "depression"]
    assert list(frame.columns) == SEARCH.names and len(frame) == 2 * (6 + 15 + 20)
    csv = pd.read_csv(out, keep_default_na=False, na_values=[""])
    for column in ("muscles", "balanced", "minimal", "cost_l2_N2", "status"):
        if column in frame:
            assert [str(v) for v in frame[column]] == [str(v) for v in csv[column]], column
    assert eomopt.search(motion=["adduction"], max_size=3, hill=True)[0].to_frame().equals(
        frame[frame["motion"] == "adduction"].reset_index(drop=True))


def test_search_method_and_argument_errors():
    """method='lp' finds the exact engine's minimal sets; motion with torque is refused."""
    exact = eomopt.search(motion="depression", max_size=3)[0]
    lp = eomopt.search(motion="depression", max_size=3, method="lp")[0]
    assert [s.label for s in exact.minimal_sets()] == [s.label for s in lp.minimal_sets()]
    with pytest.raises(InputError, match="not both"):
        eomopt.search(motion="depression", torque=[0, 0, 1e-5])
    with pytest.raises(InputError, match="engine"):
        eomopt.search(motion="depression", method="simplex")


def test_simulate_takes_the_command_line_names():
    """eomopt.simulate(angle=, duration=, steps=) is the command's run; .to_frame() is its history CSV's table."""
    result = eomopt.simulate(motion="adduction", angle=5.0, duration=0.05, steps=4, start="5,0,0")
    frame = result.to_frame()
    assert list(frame.columns) == HISTORY.names and len(frame) == 5
    assert result.summary["duration_s"] == pytest.approx(0.05)
    assert frame["t_s"].iloc[-1] == pytest.approx(0.05)
    frame.iloc[0, 0] = -1.0  # a copy: the result is unchanged
    assert result.history.iloc[0, 0] != -1.0
