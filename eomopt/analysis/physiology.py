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
from eomopt.mechanics.loading import tensions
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
            for at in (0.0, 15.0, 30.0, 45.0, 50.0):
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


# --- saccades --------------------------------------------------------------------------
#: The saccades of the study: horizontal, from primary, amplitude (deg).
SACCADE_AMPLITUDES_DEG = (5.0, 10.0, 20.0)
#: Time points per saccade (ends included).
SACCADE_POINTS = 21
#: Collins, O'Meara & Scott 1975: the agonist runs 15–25 g above its fixation level while the eye moves.
COLLINS_SACCADE_INCREMENT_G = (15.0, 25.0)


@dataclass(frozen=True)
class SaccadeTrace:
    """Tensions along a horizontal saccade under the orbital load, and at fixation of the same gazes.

    Attributes:
        amplitude_deg, direction: the saccade (``abduction``: LR is the agonist, MR the antagonist).
        t_s, angle_deg, velocity_deg_s: the profile (:mod:`eomopt.mechanics.saccade`) at each point.
        tension_N: (n, 6) tensions during the saccade (load ``orbital``).
        hold_N: (n, 6) tensions holding each gaze (load ``hold``): the fixation level.
        statuses: the solves' statuses; certified: all certified.
    """

    amplitude_deg: float
    direction: str
    t_s: np.ndarray
    angle_deg: np.ndarray
    velocity_deg_s: np.ndarray
    tension_N: np.ndarray
    hold_N: np.ndarray
    statuses: tuple[str, ...]
    certified: bool

    @property
    def agonist(self) -> int:
        return MUSCLES.index("LR" if self.direction == "abduction" else "MR")

    @property
    def antagonist(self) -> int:
        return MUSCLES.index("MR" if self.direction == "abduction" else "LR")

    def increment_g(self, muscle: int) -> np.ndarray:
        """Tension over its fixation level at the same gaze (g), per point."""
        return (self.tension_N[:, muscle] - self.hold_N[:, muscle]) / GRAM_N

    def at_peak_velocity(self) -> int:
        return int(np.argmax(self.velocity_deg_s))


def _saccade_problems(model, tissue, prof, t, sign, hill=True):
    angle = float(prof.angle(t))
    vel = float(prof.velocity(t))
    acc = float(prof.acceleration(t))
    yaw = np.degrees(sign * angle)
    orient = Orientation.listing(yaw, 0.0)
    axis = np.array([0.0, 0.0, sign])
    moving = force_problem(model, torque=model.inertia * acc * axis, load="orbital", orientation=orient,
                           angular_velocity=vel * axis, hill=hill, tissue=tissue)
    hold = force_problem(model, load="hold", orientation=orient, hill=hill, tissue=tissue)
    return moving, hold


def saccade_trace(amplitude_deg, *, problem="upat-physiological", direction="abduction", points=SACCADE_POINTS,
                  formulation=("physiological-tonic", "clarabel"), tissue=None, solver=None) -> SaccadeTrace:
    """A main-sequence saccade of ``amplitude_deg`` from primary, solved at ``points`` instants (inverse
    dynamics: with all six muscles the set balances every target, so the simulated eye follows the
    profile exactly, :func:`eomopt.analysis.simulate.simulate` with ``profile="saccade"``)."""
    from eomopt.mechanics.orbit import OrbitalTissue
    from eomopt.mechanics.saccade import saccade_profile
    from eomopt.model.problem_file import load_problem

    if direction not in ("abduction", "adduction"):
        raise ValueError(f"direction must be abduction or adduction, got {direction!r}")
    model = load_problem(problem) if isinstance(problem, str) else problem
    tissue = OrbitalTissue.of(model) if tissue is None else tissue
    fs = solver or ForceSolver(get_formulation(formulation[0]), formulation[1])
    prof = saccade_profile(amplitude_deg)
    ts = np.linspace(0.0, prof.duration, int(points))
    sign = -1.0 if direction == "abduction" else 1.0  # +yaw = adduction of a right eye
    moving, holding, statuses, certified = [], [], [], True
    for t in ts:
        mp, hp = _saccade_problems(model, tissue, prof, t, sign)
        sm, sh = fs.solve(mp), fs.solve(hp)
        moving.append(tensions(model, sm.forces))
        holding.append(tensions(model, sh.forces))
        statuses += [sm.status, sh.status]
        certified = certified and bool(sm.certified) and bool(sh.certified)
    return SaccadeTrace(float(amplitude_deg), direction, ts, np.degrees(prof.angle(ts)), np.degrees(prof.velocity(ts)),
                        np.array(moving), np.array(holding), tuple(statuses), certified)


def viscosity_for_increment(amplitude_deg, target_g=20.0, *, problem="upat-physiological",
                            formulation=("physiological-tonic", "clarabel"), hi=None) -> float:
    """The orbital viscosity k_v (N·m·s/rad) at which the agonist's tension at the saccade's peak velocity is
    ``target_g`` above its fixation level (Brent's method on k_v in [0, hi], default hi = the model's k_v); NaN
    if no k_v in the range does."""
    from scipy.optimize import brentq

    from eomopt.mechanics.orbit import OrbitalTissue
    from eomopt.mechanics.saccade import saccade_profile
    from eomopt.model.problem_file import load_problem

    model = load_problem(problem) if isinstance(problem, str) else problem
    base = OrbitalTissue.of(model)
    hi = base.viscosity if hi is None else hi
    fs = ForceSolver(get_formulation(formulation[0]), formulation[1], rtol=1e-9)
    prof = saccade_profile(amplitude_deg)
    t_peak = 0.5 * prof.duration
    hold = tensions(model, fs.solve(_saccade_problems(model, base, prof, t_peak, -1.0)[1]).forces)[0]

    def miss(kv):
        tissue = OrbitalTissue(base.stiffness, base.cubic, kv)
        lr = tensions(model, fs.solve(_saccade_problems(model, tissue, prof, t_peak, -1.0)[0]).forces)[0]
        return (lr - hold) / GRAM_N - target_g

    lo_val, hi_val = miss(0.0), miss(hi)
    if not (np.isfinite(lo_val) and np.isfinite(hi_val)) or lo_val > 0 or hi_val < 0:
        return float("nan")
    return float(brentq(miss, 0.0, hi, xtol=1e-8))


# --- the paper's questions under the physiological load (issue 16, item 6) ---------------------
#: Start gazes (yaw, pitch, deg; Listing) of the motions and holds compared.
PAPER_GAZES = ((0.0, 0.0), (-20.0, 0.0), (20.0, 0.0), (0.0, 20.0), (0.0, -20.0))


def _listing_rotations(gazes):
    return [Orientation.listing(y, p) for y, p in gazes]


def table4_under_loads(problem="upat-physiological", gazes=FIELD_DEG) -> dict:
    """Where Table 4's set of each primitive motion balances its target (F >= 0, no Hill bounds, the paper's
    setting) on the 2-D gaze field, under the inertial and the orbital load (the eye at rest at the gaze:
    T = I α a + k_p θ + k_c |θ|² θ); also the fewest muscles that balance the target, per load. One batched
    exact-engine search per (motion, load) over all the field's gazes.

    Returns {motion: {load: {"table4_balanced": (n,) bool, "fewest": (n,) int (0: none)}}, "gazes": [(yaw, pitch)]}.
    """
    from eomopt.analysis.search_exact import INDEX, SIZES, search_many
    from eomopt.formulations.closed_form import table4_active
    from eomopt.mechanics.motions import MOTIONS, motion_torque
    from eomopt.mechanics.orbit import OrbitalTissue
    from eomopt.mechanics.paths import batch_geometry
    from eomopt.model.problem_file import load_problem

    model = load_problem(problem) if isinstance(problem, str) else problem
    tissue = OrbitalTissue.of(model)
    pairs = [(float(y), float(p)) for p in gazes for y in gazes] if np.ndim(gazes[0]) == 0 else list(gazes)
    orients = _listing_rotations(pairs)
    geo = batch_geometry(model, orients)
    elastic = np.stack([tissue.elastic(o.rotvec) for o in orients])
    sizes = np.asarray(SIZES)
    out: dict = {"gazes": pairs}
    for motion in MOTIONS:
        inertial = np.broadcast_to(motion_torque(model, motion), elastic.shape)
        col = INDEX[tuple(table4_active(motion))]
        out[motion] = {}
        for load, T in (("inertial", inertial), ("orbital", inertial + elastic)):
            batch = search_many(geo.G, np.ascontiguousarray(T), inertia=model.inertia)
            bal = np.asarray(batch.balanced, dtype=bool)
            fewest = np.where(bal.any(axis=1), np.where(bal, sizes[None, :], 99).min(axis=1), 0)
            out[motion][load] = {"table4_balanced": bal[:, col].copy(), "fewest": fewest}
    return out


def hold_sets(problem="upat-physiological", gazes=PAPER_GAZES[1:]) -> list[dict]:
    """Holding each eccentric gaze (the hold load, F >= 0): the fewest muscles, the minimal sets (cheapest first)
    and whether Table 4's set of the motion towards that gaze balances it."""
    from eomopt.analysis.search import search_subsets
    from eomopt.formulations.closed_form import table4_active
    from eomopt.model.muscles import subset_label
    from eomopt.model.problem_file import load_problem

    model = load_problem(problem) if isinstance(problem, str) else problem
    towards = {(-1, 0): "abduction", (1, 0): "adduction", (0, 1): "elevation", (0, -1): "depression"}
    rows = []
    for yaw, pitch in gazes:
        result = search_subsets(model, orientation=Orientation.listing(yaw, pitch), load="hold")
        motion = towards[(int(np.sign(yaw)), int(np.sign(pitch)))]
        t4 = subset_label(table4_active(motion))
        by_label = {s.label: s for s in result.subsets}
        rows.append({"yaw_deg": yaw, "pitch_deg": pitch, "towards": motion, "fewest": result.min_size() or 0,
                     "minimal_sets": [s.label for s in result.minimal_sets()], "table4_set": t4,
                     "table4_balances": bool(by_label[t4].balanced),
                     "torque_Nm": float(np.hypot.reduce(result.torque))})
    return rows


def fixed_activation_torque(model, orientation, activations) -> np.ndarray:
    """τ = G t (N·m) with each muscle's tension t = F0 (a f_L(l) + f_PE(l)) from the curves at that orientation's
    lengths, the activations a held fixed (the Hill bounds: t = lower + a (upper − lower))."""
    from eomopt.mechanics.hill import hill_bounds
    from eomopt.mechanics.paths import muscle_geometry

    geom = muscle_geometry(model, orientation)
    b = hill_bounds(model, lengths=geom.lengths)
    return geom.G @ (b.lower + np.asarray(activations, dtype=float) * (b.upper - b.lower))


def rotational_stiffness(model, orientation, forces, activations, *, step=1e-4) -> dict:
    """Eigenvalue ranges (N·m/rad) of the rotational stiffness holding ``forces`` at ``orientation``:

    * ``tension``: K_t = −sym ∂τ/∂δ at fixed tensions (the moment arms turning; the paper's kind);
    * ``muscles``: at fixed activations, the tensions following the force–length curves: K_t plus
      the muscles' own stiffness ∂tension/∂length (central differences of :func:`fixed_activation_torque`);
    * ``own``: the muscles' own part, ``muscles`` − K_t;
    * ``orbit``: the orbit's k_p I + k_c (|θ|² I + 2 θ θᵀ) at the gaze (:mod:`eomopt.mechanics.orbit`).
    """
    from scipy.spatial.transform import Rotation

    from eomopt.mechanics.loading import tension_stiffness

    rot = orientation.rotation
    J = np.empty((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = step
        plus = fixed_activation_torque(model, Orientation(Rotation.from_rotvec(e) * rot), activations)
        minus = fixed_activation_torque(model, Orientation(Rotation.from_rotvec(-e) * rot), activations)
        J[:, k] = -(plus - minus) / (2 * step)
    K_all = 0.5 * (J + J.T)
    K_t = tension_stiffness(model, forces, orientation)
    ev = lambda K: tuple(float(v) for v in np.linalg.eigvalsh(K)[[0, -1]])  # noqa: E731
    return {"tension": ev(K_t), "muscles": ev(K_all), "own": ev(K_all - K_t),
            "orbit": rotational_stiffness_orbit(model, orientation)}


def orbit_stiffness_matrix(model, orientation) -> np.ndarray:
    """∂²E/∂θ² = k_p I + k_c (|θ|² I + 2 θ θᵀ) (N·m/rad) of the orbit at the gaze (:mod:`eomopt.mechanics.orbit`)."""
    from eomopt.mechanics.orbit import OrbitalTissue

    tissue = OrbitalTissue.of(model)
    th = orientation.rotvec
    return tissue.stiffness * np.eye(3) + tissue.cubic * (float(th @ th) * np.eye(3) + 2 * np.outer(th, th))


def rotational_stiffness_orbit(model, orientation) -> tuple[float, float]:
    """(smallest, largest) eigenvalue (N·m/rad) of :func:`orbit_stiffness_matrix`."""
    ev = np.linalg.eigvalsh(orbit_stiffness_matrix(model, orientation))
    return float(ev[0]), float(ev[-1])


def paper_questions(problem="upat-physiological") -> dict:
    """Everything the report's 'paper's questions' section shows (see its functions)."""
    from eomopt.formulations.closed_form import table4_active
    from eomopt.mechanics.loading import internal_loading, tension_stiffness
    from eomopt.mechanics.motions import MOTIONS
    from eomopt.model.problem_file import load_problem

    model = load_problem(problem)
    field = table4_under_loads(model)
    holds = hold_sets(model)
    tonic = ForceSolver(get_formulation("physiological-tonic"), "clarabel")
    plain = ForceSolver(get_formulation("l2"), "exact")
    loading, stiffness = [], []
    for yaw, pitch in PAPER_GAZES:
        o = Orientation.listing(yaw, pitch)
        fp = force_problem(model, load="hold", orientation=o, hill=True)
        sol = tonic.solve(fp)
        a = get_formulation("physiological-tonic").activations(fp, sol.forces)
        il = internal_loading(model, sol.forces, orientation=o)
        loading.append({"case": f"hold {yaw:+.0f}°, {pitch:+.0f}° (physiological-tonic)", **il.row()})
        stiffness.append({"case": f"hold {yaw:+.0f}°, {pitch:+.0f}°", **rotational_stiffness(model, o, sol.forces, a)})
    for motion in MOTIONS:  # the paper's: Table 4's set, l2 forces, inertial load at primary
        fp = force_problem(model, motion=motion, muscles=table4_active(motion))
        sol = plain.solve(fp)
        if not np.all(np.isfinite(sol.forces)):
            loading.append({"case": f"{motion}, Table 4's set, inertial (l2): {sol.status}"})
            continue
        il = internal_loading(model, sol.forces)
        loading.append({"case": f"{motion}, Table 4's set, inertial (l2)", **il.row()})
        ev = np.linalg.eigvalsh(tension_stiffness(model, sol.forces))
        stiffness.append({"case": f"{motion}, Table 4's set, inertial (l2)", "tension": (float(ev[0]), float(ev[-1])),
                          "muscles": (np.nan, np.nan), "own": (np.nan, np.nan),
                          "orbit": rotational_stiffness_orbit(model, Orientation.primary())})
    from eomopt.mechanics.motions import default_magnitude

    return {"field": field, "holds": holds, "loading": loading, "stiffness": stiffness,
            "inertial_torque_Nm": float(default_magnitude(model))}
