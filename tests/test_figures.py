"""Tests of eomopt.report.figures and eomopt.report.globe: paths, PNGs, no global matplotlib state."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from eomopt.analysis.simulate import simulate
from eomopt.mechanics.paths import muscle_geometry
from eomopt.report.figures import simulation_figure, simulation_title
from eomopt.report.globe import globe_figure, muscle_paths

PNG = b"\x89PNG\r\n\x1a\n"


def test_importing_the_figure_modules_leaves_matplotlib_alone():
    """Importing the report modules does not import matplotlib (so it cannot change its backend)."""
    code = ("import sys, eomopt.report.figures, eomopt.report.globe, eomopt.report.studies, eomopt.tools.reproduce; "
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


@pytest.mark.parametrize("orientation", [None, (15.0, -10.0, 3.0)])
def test_paths_run_origin_to_insertion_over_the_sphere(kim, orientation):
    """Each polyline starts at the origin, ends at the insertion, and its arc lies on the wrap sphere."""
    paths = muscle_paths(kim, orientation)
    geom = muscle_geometry(kim, orientation)
    for i, m in enumerate(kim.muscles):
        line = paths[m.name]["polyline"]
        np.testing.assert_allclose(line[0], m.origin)
        np.testing.assert_allclose(line[-1], geom.insertions[i], atol=1e-15)
        if geom.wrapping[i]:
            k = int(np.flatnonzero(np.all(np.isclose(line, geom.tangent_points[i]), axis=1))[0])
            np.testing.assert_allclose(np.linalg.norm(line[k:], axis=1), geom.radii[i], rtol=1e-9)


def test_globe_figure_is_a_png(kim, tmp_path):
    """globe_figure writes a PNG with one row per orientation."""
    path = globe_figure(kim, {"rest": None, "up": (0.0, 10.0, 0.0)}, tmp_path / "g.png", highlight={"SR", "IO"})
    assert path.read_bytes()[:8] == PNG and path.stat().st_size > 50_000


def test_simulation_title_states_the_settings(kim):
    """The title names Hill bounds and the orbital load as they were."""
    res = simulate(kim, motion="adduction", muscles="SR,MR,IR", hill=True, orbital_load=True, output_points=2)
    title = simulation_title(res.summary)
    assert "Hill bounds on" in title and "orbital load on" in title and "right eye" in title


def test_simulation_figure_is_a_png(kim, tmp_path):
    """simulation_figure writes a non-trivial PNG."""
    res = simulate(kim, motion="depression", muscles="SO,IR", formulation="nnls", output_points=11)
    path = simulation_figure(res, tmp_path / "case.png")
    assert path.read_bytes()[:8] == PNG and path.stat().st_size > 50_000
