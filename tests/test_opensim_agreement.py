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


def test_projection_change_is_measured_against_opensims_numbers():
    """The old radial projection misses OpenSim's stored WrapSphere lengths by projection_change's figures
    (to 1e-9 m), most for the off-sphere insertions (MR, IR, SR), by over 0.1 mm for MR."""
    from eomopt.mechanics.paths import batch_geometry
    from eomopt.model.osim import read_osim
    from eomopt.model.problem_file import resolve_problem

    ref, _ = read_reference()
    sphere = ref[(ref["model"] == "upat-v1") & (ref["wrap"] == "sphere")]
    angles = sphere[["yaw_deg", "pitch_deg", "roll_deg"]].drop_duplicates().to_numpy(dtype=float)
    m = read_osim(resolve_problem("upat-v1")).model
    old = m.replace(wrap_mode="insertion", muscles=tuple(mu.moved(wrap_centre=None) for mu in m.muscles))
    lengths = batch_geometry(old, angles).lengths  # (N, 6) m, the old projection
    change = projection_change().set_index("muscle")
    miss = {}
    for i, muscle in enumerate(["LR", "MR", "SR", "IR", "SO", "IO"]):
        opensim = sphere[sphere["muscle"] == muscle].set_index(["yaw_deg", "pitch_deg", "roll_deg"])["length_m"]
        got = opensim.loc[[tuple(a) for a in angles]].to_numpy()
        miss[muscle] = float(np.abs(lengths[:, i] - got).max())
        assert miss[muscle] == pytest.approx(change.loc[muscle, "max_length_diff_m"], abs=1e-9)  # same grid
    assert set(sorted(miss, key=miss.get)[-3:]) == {"MR", "IR", "SR"}
    assert miss["MR"] > 1e-4
