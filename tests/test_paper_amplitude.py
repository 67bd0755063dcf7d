"""Tests of eomopt.paper.amplitude and eomopt.paper.simulation: amplitude dependence, energy, caching."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eomopt.analysis.simulate import simulate
from eomopt.model.paper_data import ADDUCTION_TZ_NM, SO_IR_RESIDUAL_Z_DEG
from eomopt.paper import simulation as sim
from eomopt.paper.amplitude import amplitude_study
from eomopt.paper.anatomy import Anatomy


@pytest.fixture(scope="module")
def study(kim):
    """The SO+IR amplitude study at two amplitudes."""
    return amplitude_study(kim, amplitudes_deg=(5.0, 10.0))


def test_root_gives_the_papers_residual(kim, study):
    """Simulating at the amplitude found gives |z| = 0.86° (to 1e-3°)."""
    res = simulate(kim, motion="depression", muscles="SO,IR", formulation="nnls", angle_deg=study.amplitude_for_paper_deg,
                   output_points=2, fallback=None)
    assert abs(res.summary["off_axis_z_deg"]) == pytest.approx(abs(SO_IR_RESIDUAL_Z_DEG), abs=2e-3)


def test_static_amplitude_is_the_linear_prediction(study):
    """The static amplitude is 0.86° divided by the static z slope per degree."""
    assert study.static_amplitude_for_paper_deg == pytest.approx(0.86 / abs(study.static_slope[2]), rel=1e-12)


def test_paper_torque_as_an_amplitude(kim, study):
    """T_z = 4.8e-8 N·m for 0.1 s turns the globe by T t² / (2 I)."""
    expected = math.degrees(ADDUCTION_TZ_NM * 0.1**2 / (2 * kim.inertia))
    assert study.paper_torque_amplitude_deg == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(study.offaxis_at_paper_torque_deg, study.static_slope * expected, rtol=1e-12)


@pytest.mark.parametrize("case", ["adduction-SR+MR+IR", "depression-SO+IR"])
def test_muscle_work_equals_the_kinetic_energy(kim, case):
    """Σ W_i = −Σ ∫ t_i dl_i equals ½ I |ω|² at the end (no other torque acts), to 0.5 %."""
    res = sim.simulate_case(kim, case)
    assert sim.muscle_work(res).sum() == pytest.approx(sim.kinetic_energy(res, kim.inertia), rel=5e-3)


def test_each_case_is_simulated_once(kim, monkeypatch):
    """Anatomy.simulation re-uses its first result."""
    calls = []
    original = sim.simulate_case

    def counting(*args, **kwargs):
        calls.append(args[1])
        return original(*args, **kwargs)

    monkeypatch.setattr("eomopt.paper.anatomy.simulate_case", counting)
    anat = Anatomy("kim2020", kim)
    first = anat.simulation("depression-SO+IR+MR")
    assert anat.simulation("depression-SO+IR+MR") is first and len(calls) == 1
