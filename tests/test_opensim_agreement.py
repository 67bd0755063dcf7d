"""The OpenSim agreement report (eomopt.report.opensim_agreement), live and from the stored reference."""

import numpy as np
import pandas as pd
import pytest

from eomopt.report.opensim_agreement import (
    GRID_DEG,
    compute_agreement,
    projection_change,
    read_reference,
    write_opensim_agreement,
)
from eomopt.tables import OPENSIM_AGREEMENT, OPENSIM_REFERENCE


def test_stored_reference_is_complete_and_names_its_opensim():
    """The committed reference has every model, wrap, orientation and muscle, and names the OpenSim version."""
    ref, version = read_reference()
    assert list(ref.columns) == OPENSIM_REFERENCE.names and version.startswith("4.")
    for wrap, n in (("sphere", len(GRID_DEG)), ("ellipsoid", len(GRID_DEG))):
        for model in ("upat-v1", "upat-v4"):
            sub = ref[(ref["model"] == model) & (ref["wrap"] == wrap)]
            assert len(sub) >= 6 * n and set(sub["muscle"]) == {"LR", "MR", "SR", "IR", "SO", "IO"}


@pytest.mark.parametrize("live", [False, True])
def test_agreement_meets_the_targets(live):
    """Against OpenSim (stored or live): sphere rows ≤ 1e-9 m, published ellipsoid rows ≤ 1e-5 m."""
    result = compute_agreement(live)
    t = result.table
    assert list(t.columns) == OPENSIM_AGREEMENT.names and len(t) == 24 and result.live is live
    sphere, ellipsoid = t[t["wrap"] == "sphere"], t[t["wrap"] == "ellipsoid"]
    assert (sphere[["max_length_diff_m", "max_moment_arm_diff_m"]].to_numpy() <= 1e-9).all()
    assert (ellipsoid[["max_length_diff_m", "max_moment_arm_diff_m"]].to_numpy() <= 1e-5).all()
    assert ("live" if live else "stored reference") in result.source


def test_report_says_which_opensim_it_compared_with(tmp_path):
    """write_opensim_agreement writes the Markdown, the CSV and the figure and names its source."""
    summary, files = write_opensim_agreement(tmp_path, live=False)
    md, csv, png = files
    text = md.read_text()
    assert "stored reference" in text and "stored reference" in summary and png.stat().st_size > 10_000
    frame = pd.read_csv(csv)
    assert list(frame.columns) == OPENSIM_AGREEMENT.names and (frame["max_length_diff_m"] >= 1e-12).all()
    assert "| upat-v1 | sphere | max abs Δ length (m) |" in text


def test_projection_change_matches_the_off_sphere_insertions():
    """The old projection differs most for the muscles whose insertions are furthest off the sphere (MR, IR, SR)."""
    change = projection_change()
    worst = change.sort_values("max_moment_arm_diff_m", ascending=False)["muscle"].tolist()[:3]
    assert set(worst) == {"MR", "IR", "SR"}
    assert change.loc[change["muscle"] == "MR", "max_length_diff_m"].item() == pytest.approx(2.7e-4, rel=0.05)
    assert np.all(change["max_length_diff_m"] > 0)
