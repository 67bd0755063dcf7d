"""The fixation-tension study, Collins' band and verdicts, and reports/physiology.md."""

import numpy as np
import pandas as pd
import pytest

from eomopt.analysis import physiology as ph
from eomopt.cli.main import main
from eomopt.tables import SOLVE


def test_band_passes_through_collins_anchor_points():
    """The band is 8–12 g at its vertex (15° off-direction) and 35–45 g at 47.5° on-direction."""
    lo, hi = ph.band_g([-15.0, 47.5])
    assert np.allclose(lo, [8, 35]) and np.allclose(hi, [12, 45])


def test_on_direction_of_lr_and_mr():
    """LR's on-direction is abduction (negative yaw), MR's adduction; other muscles have no band."""
    assert ph.on_direction_deg("LR", 20) == -20 and ph.on_direction_deg("MR", 20) == 20
    with pytest.raises(ValueError):
        ph.on_direction_deg("SR", 0)


def _rows(lr, mr):
    yaws = np.arange(-50, 51, 5)
    return [{"problem": "p", "formulation": "f", "yaw_deg": float(y), "pitch_deg": 0.0,
             "tension_LR_N": float(a) * ph.GRAM_N, "tension_MR_N": float(b) * ph.GRAM_N}
            for y, a, b in zip(yaws, lr(yaws), mr(yaws))]


def test_verdicts_of_a_curve_inside_the_band():
    """A curve down the middle of the band is inside at every anchor point."""
    mid = lambda u: np.mean(ph.band_g(u), axis=0)  # noqa: E731
    rows = _rows(lambda y: mid(-y), lambda y: mid(y))
    assert {v.verdict for v in ph.verdicts(rows)} == {"inside"}


def test_verdicts_of_a_curve_that_misses():
    """A curve 10 g above the band misses the minimum by about 10 g minus the band's width (said in the verdict)."""
    high = lambda u: ph.band_g(u)[1] + 10  # noqa: E731
    out = ph.verdicts(_rows(lambda y: high(-y), lambda y: high(y)))
    minimum = [v for v in out if v.anchor == "minimum tension" and v.muscle == "LR"][0]
    assert minimum.verdict == "outside" and minimum.miss == "above by 10.0 g"


def test_fixation_study_rows_are_certified_solve_rows():
    """The study has 2 problems × 21 gazes × 2 formulations, every row a certified solve row of the hold load."""
    frame = SOLVE.validate(pd.DataFrame(ph.fixation_tension()))
    assert len(frame) == 84
    assert (frame["status"] == "optimal").all() and frame["certified"].all()
    assert set(frame["load"]) == {"hold"} and set(frame["motion"]) == {"hold"}
    assert sorted(set(frame["yaw_deg"])) == list(range(-50, 51, 5))


def test_lr_tension_grows_into_abduction():
    """Holding further into abduction needs more LR tension (tonic formulation, physiological model)."""
    frame = pd.DataFrame(ph.fixation_tension(problems=("upat-physiological",)))
    t = frame[frame["formulation"] == "physiological-tonic"].sort_values("yaw_deg")["tension_LR_N"].to_numpy()
    assert (np.diff(t[:10]) < 0).all()  # from −50° to −5° yaw LR's tension falls as the eye turns in


def test_cli_sweep_fixation_tension(tmp_path, capsys):
    """eomopt sweep fixation-tension writes the study's CSV with the solve columns."""
    out = tmp_path / "F.csv"
    assert main(["sweep", "fixation-tension", "--output", str(out)]) == 0
    frame = pd.read_csv(out, keep_default_na=False)
    assert list(frame.columns) == SOLVE.names and len(frame) == 84
    assert "fixation-tension: 84 rows" in capsys.readouterr().out


def test_cli_sweep_fixation_tension_refuses_engines(tmp_path):
    """The study takes no --resume (exit 2, one line)."""
    assert main(["sweep", "fixation-tension", "--output", str(tmp_path / "F.csv"), "--resume"]) == 2


def test_physiology_report(tmp_path):
    """physiology.md has the verdict table with the CSV's own numbers, its figures and files."""
    from eomopt.report.physiology import write_physiology_report

    summary, files, findings = write_physiology_report(tmp_path)
    text = (tmp_path / "physiology.md").read_text(encoding="utf-8")
    frame = pd.read_csv(tmp_path / "fixation-tension.csv")
    row = frame[(frame["problem"] == "upat-physiological") & (frame["formulation"] == "physiological-tonic")
                & (frame["yaw_deg"] == -30)]
    lr30 = float(row["tension_LR_N"].iloc[0]) / ph.GRAM_N
    assert f"| upat-physiological | physiological-tonic | LR | tension at u = +30° | {lr30:.1f} g |" in text
    for name in ("physiology-horizontal.png", "physiology-others.png", "physiology-field.png"):
        assert (tmp_path / name).stat().st_size > 10_000 and f"]({name})" in text
    assert "fitted" in text and "physiology.md" in summary and findings
