"""Tests of eomopt.paper.sensitivity: the four pulley-sign choices and what they decide."""

from __future__ import annotations

import numpy as np
import pytest

from eomopt.mechanics.paths import moment_matrix
from eomopt.model.muscles import MUSCLES
from eomopt.paper.sensitivity import column_label, consequences, flip_pulley_z, sign_variants
from eomopt.paper.verdicts import FAILS, HOLDS, Claim, Finding


def test_flip_negates_only_the_named_heights(kim):
    """flip_pulley_z negates the z of the named pulleys and leaves everything else as it was."""
    flipped = flip_pulley_z(kim, ("LR", "MR"))
    for a, b in zip(kim.muscles, flipped.muscles):
        sign = -1.0 if a.name in ("LR", "MR") else 1.0
        np.testing.assert_array_equal(b.pulley, a.pulley * np.array([1, 1, sign]))
        np.testing.assert_array_equal(b.insertion, a.insertion)
        np.testing.assert_array_equal(b.origin, a.origin)


def test_four_variants_cover_every_sign_combination(kim):
    """The variants have the four (LR z, MR z) sign pairs, as given first, and share one amplitude study."""
    variants = sign_variants(kim)
    signs = {(np.sign(v.pulley_z_mm("LR")), np.sign(v.pulley_z_mm("MR"))) for v in variants}
    assert len(variants) == 4 and signs == {(a, b) for a in (1, -1) for b in (1, -1)}
    assert variants[0].as_given and variants[0].model is kim
    assert all(v.amplitude_from is variants[0] for v in variants[1:])
    assert "(as given, tuned)" in column_label(variants[0]) and "as given" not in column_label(variants[1])
    consistent = [v for v in variants if v.pulley_z_mm("LR") < 0 and v.pulley_z_mm("MR") < 0]
    assert len(consistent) == 1 and "anatomy-consistent" in column_label(consistent[0])


def test_flipping_mr_reverses_its_small_components(kim):
    """MR's x and y moment components change sign with its pulley height; its z (adduction) does not."""
    g = moment_matrix(kim)[:, MUSCLES.index("MR")]
    h = moment_matrix(flip_pulley_z(kim, ("MR",)))[:, MUSCLES.index("MR")]
    assert np.sign(g[0]) == -np.sign(h[0]) and np.sign(g[1]) == -np.sign(h[1])
    assert h[2] == pytest.approx(g[2], rel=1e-3)


def test_consequences_find_decided_and_exclusive_claims():
    """Claims whose verdict changes are 'decided'; two that hold in disjoint variants are exclusive."""
    claims = [Claim(k, "g", k, "", "", None) for k in ("a", "b", "c")]
    H, F = Finding(HOLDS, ""), Finding(FAILS, "")
    findings = {"a": [H, H, F, F], "b": [F, F, H, H], "c": [H, H, H, H]}
    cq = consequences(claims, findings, [0, 1, 2, 3], ["v0", "v1", "v2", "v3"])
    assert cq.decided == {"a": ["v0", "v1"], "b": ["v2", "v3"]}
    assert cq.exclusive == [("a", "b")]
    assert cq.holds == {"v0": 2, "v1": 2, "v2": 2, "v3": 2}


def test_variants_integrate_a_case_once_per_set_of_pulling_muscles(kim):
    """SO+IR (neither LR nor MR) is integrated once for the four variants, SO+IR+MR once per MR sign; each
    variant's history is that of its own integration."""
    import pandas as pd

    from eomopt.paper.simulation import simulate_case

    variants = sign_variants(kim)
    how = {case: [v.simulation(case).summary["trajectory"] for v in variants]
           for case in ("depression-SO+IR", "depression-SO+IR+MR")}
    assert sum(t == "integrated" for t in how["depression-SO+IR"]) == 1
    assert sum(t == "integrated" for t in how["depression-SO+IR+MR"]) == 2
    last = variants[-1]  # LR and MR flipped: SO+IR+MR taken from the MR-flipped variant
    assert how["depression-SO+IR+MR"][-1].startswith("taken from")
    fresh = simulate_case(last.model, "depression-SO+IR+MR")
    pd.testing.assert_frame_equal(last.simulation("depression-SO+IR+MR").history, fresh.history, check_exact=True)
