"""Tests of eomopt.model.paper_data: the paper's tables and numbers, listed once."""

from __future__ import annotations

import pytest

from eomopt.formulations.closed_form import TABLE4_PAPER as CLOSED_FORM_TABLE4
from eomopt.formulations.closed_form import table4_active
from eomopt.mechanics.motions import MOTIONS
from eomopt.model.muscles import PAPER_ORDER, parse_muscles, subset_label
from eomopt.model.paper_data import (
    ADDUCTION_TZ_MG_MM2_S2,
    ADDUCTION_TZ_NM,
    PAPER_CASES,
    TABLE1,
    TABLE3,
    TABLE4_PAPER,
    THIRD_MUSCLE,
    paper_case,
)

#: Table 4's active sets as docs/conventions.md reads them (paper order SR, SO, LR, MR, IR, IO).
ACTIVE = {"elevation": {"SR", "LR", "IO"}, "depression": {"SO", "MR", "IR"}, "adduction": {"SR", "MR", "IR"},
          "abduction": {"SO", "LR", "IO"}, "extorsion": {"MR", "IR", "IO"}, "intorsion": {"SR", "SO", "LR"}}


def test_closed_forms_use_the_one_table4():
    """formulations.closed_form imports Table 4 from paper_data, not a copy."""
    assert CLOSED_FORM_TABLE4 is TABLE4_PAPER


@pytest.mark.parametrize("motion", list(MOTIONS))
def test_table4_keeps_the_documented_muscles(motion):
    """The muscles no row of [A] switches off are those of docs/conventions.md."""
    off = {PAPER_ORDER[row.index(1)] for row in TABLE4_PAPER[motion]}
    assert set(PAPER_ORDER) - off == ACTIVE[motion]
    assert set(subset_label(table4_active(motion)).split("+")) == ACTIVE[motion]


def test_table3_keeps_the_first_effects_of_table1():
    """Table 3 revises only the 2nd and 3rd effects of MR and LR."""
    for m, effects in TABLE3.items():
        assert effects[0] == TABLE1[m][0] and len(effects) == 3 and len(TABLE1[m]) == 1


def test_adduction_torque_in_si():
    """4.8e4 mg·mm²/s² is 4.8e-8 N·m (1 mg = 1e-6 kg, 1 mm² = 1e-6 m²)."""
    assert ADDUCTION_TZ_NM == pytest.approx(ADDUCTION_TZ_MG_MM2_S2 * 1e-6 * 1e-6, rel=1e-15)


def test_cases_and_third_muscles_parse():
    """Every simulated case and third-muscle set names known muscles; keys are unique."""
    assert len({c.key for c in PAPER_CASES}) == len(PAPER_CASES)
    for c in PAPER_CASES:
        assert c.motion in MOTIONS and parse_muscles(c.muscles)
    for pair, third in THIRD_MUSCLE.values():
        assert len(parse_muscles(pair + "+" + third)) == 3


def test_unknown_case_names_the_known_ones():
    """paper_case raises KeyError listing the known keys."""
    with pytest.raises(KeyError, match="depression-SO\\+IR"):
        paper_case("nope")
