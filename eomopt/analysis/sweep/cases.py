"""Expanding a sweep spec into its ordered list of cases.

A :class:`Case` is a tuple of positions into the spec's axes; its :func:`case_keys` are
the values written in the key columns. The order is fixed by the spec alone (see
:mod:`eomopt.analysis.sweep.spec`): the same spec always gives the same list, whatever
runs it, so a case's ordinal identifies it across processes, machines and resumed runs.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

from eomopt.tables import CASE_KEYS  # noqa: F401 - the key columns of a case, re-exported


class Case(NamedTuple):
    """Positions of one case in the spec's axes (``sample`` is the sample number itself)."""

    index: int
    problem: int
    sample: int
    target: int
    magnitude: int
    load: int
    orientation: int
    hill: int
    muscles: int
    pair: int


def expand(spec) -> list[Case]:
    """Every case of a spec, in sweep order (``index`` = position in the list)."""
    solving = spec.task in ("solve", "simulate")
    axes = (
        range(len(spec.problems)),
        spec.samples,
        range(len(spec.target_labels())),
        range(len(spec.magnitudes_Nm)),
        range(len(spec.loads)),
        range(len(spec.orientation.angles())),
        range(len(spec.hill)),
        range(len(spec.muscles)) if solving else (0,),
        range(len(spec.pairs)) if solving else (0,),
    )
    return [Case(i, *combo) for i, combo in enumerate(itertools.product(*axes))]


def chunks(cases: list[Case], size: int) -> list[list[Case]]:
    """Consecutive runs of ``size`` cases (the last may be shorter)."""
    return [cases[i:i + size] for i in range(0, len(cases), size)]


def case_keys(spec, case: Case, *, magnitude_Nm: float) -> dict:
    """Key-column values of a case.

    Args:
        spec: the SweepSpec.
        case: the case.
        magnitude_Nm: the torque magnitude actually used (N·m): the axis value, or the
            model's default I·α (or the norm of the torque vector) when the axis is unset.
    """
    yaw, pitch, roll = spec.orientation.angles()[case.orientation]
    keys = {
        "problem": spec.problem_names[case.problem],
        "sample": int(case.sample),
        "motion": spec.target_labels()[case.target],
        "magnitude_Nm": float(magnitude_Nm),
        "load": spec.loads[case.load],
        "yaw_deg": float(yaw),
        "pitch_deg": float(pitch),
        "roll_deg": float(roll),
        "hill": bool(spec.hill[case.hill]),
    }
    if spec.task in ("solve", "simulate"):
        formulation, solver = spec.pairs[case.pair]
        keys.update(muscles=spec.muscles[case.muscles], formulation=formulation, solver=solver)
    return keys
