r"""Fixation tensions under the physiological load, and Collins' measured band to judge them.

The study (``eomopt sweep fixation-tension``): every muscle's tension holding gaze (the
``hold`` load, :mod:`eomopt.mechanics.orbit`) along the horizontal meridian from 50°
abduction to 50° adduction in 5° steps (Listing's law), on the physiological model(s), by
the two physiological formulations (:mod:`eomopt.formulations.physiological`):
``physiological`` (min Σ a², on the exact engine) and ``physiological-tonic``
(min Σ (a − a_0)², Clarabel), both certified by eomopt's checks. Rows are solve rows
(:data:`eomopt.tables.SOLVE`).

Collins' band. Collins, O'Meara & Scott (1975, J Physiol 245:351) measured the horizontal
recti's tension during fixation in four patients: a parabola in horizontal eye position
with its minimum, 8–12 g, about 15° into the muscle's off-direction, and about 40 g at
extreme gaze (45–50°) in its on-direction. With u the gaze angle in the muscle's
on-direction (deg; u = −yaw for LR, +yaw for MR of a right eye), eomopt reads that as the
band between two parabolas with their vertex at u = −15°,

.. math::  t_{lo}(u) = 8 + 27 \left(\frac{u + 15}{62.5}\right)^2, \qquad
           t_{hi}(u) = 12 + 33 \left(\frac{u + 15}{62.5}\right)^2 \quad (g),

which pass through 35 g and 45 g ("about 40 g") at u = 47.5°, and give 9.6–13.9 g at
primary, 14–20 g at u = 15° and 22–29 g at u = 30° (the parabola's own reading of the
anchor points; the band off-direction beyond about 30° is the parabola's extrapolation).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from eomopt.formulations import get_formulation
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.orientation import Orientation
from eomopt.model.muscles import MUSCLES
from eomopt.solvers.engine import ForceSolver

log = logging.getLogger(__name__)

#: Gram-force (N).
GRAM_N = 9.80665e-3
#: The horizontal meridian of the study (yaw, deg; positive = adduction).
HORIZONTAL_DEG = tuple(range(-50, 51, 5))
#: The vertical meridian (pitch, deg; positive = elevation).
VERTICAL_DEG = tuple(range(-40, 41, 5))
#: The 2-D field (yaw and pitch, deg).
FIELD_DEG = tuple(range(-40, 41, 10))
#: The physiological model and UPAT's own (its orbital stiffness is a third of the measured one).
FIXATION_PROBLEMS = ("upat-physiological", "upat-v4")
#: (formulation, solver): the exact engine where it takes the program, else Clarabel.
FIXATION_FORMULATIONS = (("physiological", "exact"), ("physiological-tonic", "clarabel"))

#: Collins et al. 1975: the minimum (g), where (u, deg), and the on-direction maximum (g) at u (deg).
COLLINS_MIN_G = (8.0, 12.0)
COLLINS_MIN_AT_DEG = -15.0
COLLINS_MAX_G = (35.0, 40.0, 45.0)
COLLINS_MAX_AT_DEG = 47.5


def band_g(u_deg) -> tuple[np.ndarray, np.ndarray]:
    """Collins' band (lower, upper) in g at on-direction angle u (deg) (module docstring)."""
    s = ((np.asarray(u_deg, dtype=float) - COLLINS_MIN_AT_DEG) / (COLLINS_MAX_AT_DEG - COLLINS_MIN_AT_DEG)) ** 2
    return (COLLINS_MIN_G[0] + (COLLINS_MAX_G[0] - COLLINS_MIN_G[0]) * s,
            COLLINS_MIN_G[1] + (COLLINS_MAX_G[2] - COLLINS_MIN_G[1]) * s)


def on_direction_deg(muscle: str, yaw_deg):
    """u: the gaze angle in the muscle's on-direction (deg): −yaw for LR (abduction), +yaw for MR."""
    if muscle not in ("LR", "MR"):
        raise ValueError(f"Collins' band is for LR and MR, not {muscle}")
    return -np.asarray(yaw_deg, dtype=float) if muscle == "LR" else np.asarray(yaw_deg, dtype=float)


def hold_rows(problem: str, gazes, formulations=FIXATION_FORMULATIONS) -> list[dict]:
    """Solve rows (:data:`eomopt.tables.SOLVE`) of the hold load at each (yaw, pitch) gaze (deg, Listing),
    with Hill bounds, for each (formulation, solver); solvers built once."""
    from eomopt.analysis.cases import case_row
    from eomopt.model.problem_file import load_problem, resolve_problem
    from eomopt.model.source import file_source

    path = resolve_problem(problem)
    model = load_problem(path)
    source = file_source(path)
    solvers = [ForceSolver(get_formulation(f), s) for f, s in formulations]
    rows = []
    for yaw, pitch in gazes:
        fp = force_problem(model, load="hold", orientation=Orientation.listing(yaw, pitch), hill=True)
        for fs in solvers:
            rows.append(case_row(model.name, fp, fs.solve(fp), hill=True, muscles=None, model=model, source=source))
    return rows


def fixation_tension(problems=FIXATION_PROBLEMS, formulations=FIXATION_FORMULATIONS) -> list[dict]:
    """The ``fixation-tension`` study: the horizontal meridian (module docstring)."""
    return [row for p in problems for row in hold_rows(p, [(y, 0) for y in HORIZONTAL_DEG], formulations)]


def vertical_meridian(problem="upat-physiological", formulations=FIXATION_FORMULATIONS) -> list[dict]:
    """Hold rows along the vertical meridian (pitch −40…40°, yaw 0)."""
    return hold_rows(problem, [(0, p) for p in VERTICAL_DEG], formulations)


def gaze_field(problem="upat-physiological", formulations=FIXATION_FORMULATIONS) -> list[dict]:
    """Hold rows on the 2-D field of gazes (yaw, pitch in ±40°, 10° steps)."""
    return hold_rows(problem, [(y, p) for p in FIELD_DEG for y in FIELD_DEG], formulations)


def calibrate_tonic(problem="upat-physiological", target_N=None, *, muscle="LR") -> float:
    """The tonic activation a_0 at which ``physiological-tonic`` makes ``muscle`` pull ``target_N`` at
    primary gaze under the hold load (default: the calibration target of
    :mod:`eomopt.formulations.physiology_defaults`); Brent's method on a_0 in [0, 0.5]."""
    from scipy.optimize import brentq

    from eomopt.formulations.physiology_defaults import TONIC_TARGET_N
    from eomopt.model.problem_file import load_problem

    target = TONIC_TARGET_N if target_N is None else float(target_N)
    fp = force_problem(load_problem(problem), load="hold", hill=True)
    i = MUSCLES.index(muscle)

    def miss(a0):
        sol = ForceSolver(get_formulation("physiological-tonic", a0=a0), "clarabel", rtol=1e-9).solve(fp)
        return float(sol.forces[i]) - target

    return float(brentq(miss, 0.0, 0.5, xtol=1e-10))


@dataclass(frozen=True)
class Verdict:
    """One anchor point of Collins' data against the model.

    Attributes:
        problem, formulation, muscle: the case.
        anchor: what is compared.
        model: the model's number (text, with unit).
        measured: the measured number or band (text, with unit).
        verdict: ``inside``, ``outside`` or ``fitted`` (a calibration target, not judged).
        miss: by how much it misses (text), empty when inside.
    """

    problem: str
    formulation: str
    muscle: str
    anchor: str
    model: str
    measured: str
    verdict: str
    miss: str = ""


def _judge(value, lo, hi, unit="g") -> tuple[str, str]:
    if lo <= value <= hi:
        return "inside", ""
    d = lo - value if value < lo else value - hi
    return "outside", f"{'below' if value < lo else 'above'} by {d:.1f} {unit}"


def verdicts(rows) -> list[Verdict]:
    """Collins' anchor points for LR and MR of every (problem, formulation) of fixation rows."""
    from eomopt.formulations.physiology_defaults import TONIC_TARGET_N

    import pandas as pd

    frame = pd.DataFrame(rows)
    frame = frame[frame["pitch_deg"] == 0]
    out = []
    for (problem, form), grp in frame.groupby(["problem", "formulation"], sort=False):
        grp = grp.sort_values("yaw_deg")
        yaw = grp["yaw_deg"].to_numpy()
        for m in ("LR", "MR"):
            u = on_direction_deg(m, yaw)
            t = grp[f"tension_{m}_N"].to_numpy() / GRAM_N
            k = int(np.argmin(t))
            v = lambda *a: out.append(Verdict(problem, form, m, *a))  # noqa: E731
            verdict, miss = _judge(t[k], *COLLINS_MIN_G)
            v("minimum tension", f"{t[k]:.1f} g", "8–12 g", verdict, miss)
            where = u[k]
            flat = np.sum(t <= t[k] + 0.05)  # a flat minimum (e.g. 0 g over a range) has no single place
            verdict, miss = _judge(where, -25.0, -5.0, "°")
            v("where the minimum is (u < 0: off-direction)",
              f"u = {where:+.0f}°" + (f" ({flat} points within 0.05 g)" if flat > 1 else ""),
              "about 15° off-direction (u = −25…−5°)", verdict, miss)
            for at, band in ((0.0, None), (15.0, None), (30.0, None), (45.0, None), (50.0, None)):
                j = int(np.flatnonzero(np.isclose(u, at))[0])
                lo, hi = band_g(at)
                fitted = (m == "LR" and at == 0.0 and form == "physiological-tonic" and problem == "upat-physiological")
                if fitted:
                    out.append(Verdict(problem, form, m, "tension at primary (u = 0°)", f"{t[j]:.1f} g",
                                       f"calibration target {TONIC_TARGET_N / GRAM_N:.0f} g", "fitted"))
                    continue
                verdict, miss = _judge(t[j], lo, hi)
                v(f"tension at u = {at:+.0f}°", f"{t[j]:.1f} g", f"{lo:.1f}–{hi:.1f} g (band)", verdict, miss)
            lo, hi = band_g(u)
            inside = int(np.sum((t >= lo) & (t <= hi)))
            c = np.polyfit(u, t, 2)
            resid = t - np.polyval(c, u)
            r2 = 1.0 - float(resid @ resid) / float(((t - t.mean()) ** 2).sum())
            verdict = "inside" if c[0] > 0 and r2 >= 0.95 else "outside"
            v("shape: a parabola (quadratic fit, R² >= 0.95, opening upwards)", f"R² = {r2:.3f}, curvature "
              f"{c[0] * 1e3:+.2f} mg/deg²", "a parabola", verdict, "" if verdict == "inside" else "not parabolic")
            out.append(Verdict(problem, form, m, "points inside the band (−50…50°)", f"{inside} of {len(t)}",
                               "all", "inside" if inside == len(t) else "outside",
                               "" if inside == len(t) else f"{len(t) - inside} outside"))
    return out
