"""``reports/physiology.md``: fixation tensions of the physiological model against measured human eyes.

Written by :func:`write_physiology_report` (a step of ``eomopt reproduce``): the
fixation-tension study along the horizontal meridian (:mod:`eomopt.analysis.physiology`),
with LR and MR drawn over Collins' measured band and a verdict table of his anchor points;
the vertical recti and obliques as predictions; the vertical meridian; a 2-D field of total
tension and net force on the globe (N); main-sequence saccades under the orbital load against
Collins' saccadic tension increments; the paper's questions (Table 4's sets, minimal sets,
internal loading, rotational stiffness) under the physiological load beside the inertial one.
matplotlib is used without pyplot.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
import pandas as pd

from eomopt.analysis import physiology as ph
from eomopt.files import save_figure, write_csv, write_text_atomic
from eomopt.formulations.physiology_defaults import TONIC_ACTIVATION, TONIC_TARGET_N
from eomopt.mechanics.orbit import DEFAULT_STIFFNESS_NM_PER_RAD, G_PER_DEG_NM_PER_RAD, OrbitalTissue
from eomopt.model.muscles import MUSCLES
from eomopt.report.globe import MUSCLE_COLORS
from eomopt.tables import SOLVE

log = logging.getLogger(__name__)

G = ph.GRAM_N
_STYLE = {"physiological": "--", "physiological-tonic": "-"}


def _frame(rows) -> pd.DataFrame:
    return SOLVE.validate(pd.DataFrame(rows))


def horizontal_figure(frame: pd.DataFrame, path: Path) -> Path:
    """LR and MR tension (g) against yaw over Collins' band, one panel per problem."""
    from matplotlib.figure import Figure

    problems = list(dict.fromkeys(frame["problem"]))
    fig = Figure(figsize=(6.2 * len(problems), 4.8), layout="constrained")
    axes = fig.subplots(1, len(problems), squeeze=False)[0]
    yaw = np.linspace(-50, 50, 201)
    for ax, problem in zip(axes, problems):
        for m in ("LR", "MR"):
            lo, hi = ph.band_g(ph.on_direction_deg(m, yaw))
            ax.fill_between(yaw, lo, hi, color=MUSCLE_COLORS[m], alpha=0.18, lw=0,
                            label=f"{m}: Collins et al. 1975 band")
            for form, grp in frame[frame["problem"] == problem].groupby("formulation", sort=False):
                grp = grp.sort_values("yaw_deg")
                ax.plot(grp["yaw_deg"], grp[f"tension_{m}_N"] / G, _STYLE.get(form, ":"), color=MUSCLE_COLORS[m],
                        marker="o", ms=3, lw=1.8, label=f"{m}: {form}")
        ax.set_title(f"{problem}: tension holding gaze (hold load)")
        ax.set_xlabel("horizontal gaze, yaw (deg; + = adduction, right eye)")
        ax.set_ylabel("tension (g)")
        ax.set_xlim(-50, 50)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper center")
    return save_figure(fig, path, dpi=110)


def others_figure(horizontal: pd.DataFrame, vertical: pd.DataFrame, path: Path) -> Path:
    """SR, IR, SO, IO (predictions, no human data) along both meridians (physiological model)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 4.6), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, frame, axis, label in ((axes[0], horizontal, "yaw_deg", "yaw (deg; + = adduction)"),
                                   (axes[1], vertical, "pitch_deg", "pitch (deg; + = elevation)")):
        for form, grp in frame.groupby("formulation", sort=False):
            grp = grp.sort_values(axis)
            for m in MUSCLES:
                ax.plot(grp[axis], grp[f"tension_{m}_N"] / G, _STYLE.get(form, ":"), color=MUSCLE_COLORS[m],
                        lw=1.6, label=f"{m} {form}" if form == "physiological-tonic" or m in ("SR",) else None)
        ax.set_xlabel(label)
        ax.set_ylabel("tension (g)")
        ax.grid(alpha=0.3)
    axes[0].set_title("horizontal meridian, all six muscles")
    axes[1].set_title("vertical meridian (predictions: no human data)")
    axes[1].legend(fontsize=7, ncol=2)
    return save_figure(fig, path, dpi=110)


def field_figure(field: pd.DataFrame, path: Path) -> Path:
    """Total tension and net force on the globe (N) over the 2-D field, physiological-tonic."""
    from matplotlib.figure import Figure

    sub = field[field["formulation"] == "physiological-tonic"]
    fig = Figure(figsize=(11, 4.6), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, col, title in ((axes[0], "tension_total_N", "total tension Σ t_i (N)"),
                           (axes[1], "net_force_N", "net force on the globe |Σ t_i u_i| (N)")):
        grid = sub.pivot_table(index="pitch_deg", columns="yaw_deg", values=col)
        im = ax.imshow(grid.to_numpy(), origin="lower", cmap="viridis",
                       extent=(grid.columns.min() - 5, grid.columns.max() + 5, grid.index.min() - 5,
                               grid.index.max() + 5))
        fig.colorbar(im, ax=ax, shrink=0.85)
        ax.set_title(f"{title}, hold load")
        ax.set_xlabel("yaw (deg; + = adduction)")
        ax.set_ylabel("pitch (deg; + = elevation)")
    return save_figure(fig, path, dpi=110)


def saccade_figure(traces, path: Path) -> Path:
    """Agonist (LR) and antagonist (MR) tension (g) during each saccade, with their fixation level and Collins'
    saccadic band (fixation + 15–25 g) for the agonist."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0 * len(traces), 4.4), layout="constrained")
    axes = fig.subplots(1, len(traces), squeeze=False)[0]
    lo, hi = ph.COLLINS_SACCADE_INCREMENT_G
    for ax, tr in zip(axes, traces):
        t = tr.t_s * 1e3
        ag, an = tr.agonist, tr.antagonist
        ax.fill_between(t, tr.hold_N[:, ag] / G + lo, tr.hold_N[:, ag] / G + hi, color=MUSCLE_COLORS[MUSCLES[ag]],
                        alpha=0.18, lw=0, label=f"{MUSCLES[ag]} fixation + 15–25 g (Collins et al. 1975)")
        for i in (ag, an):
            m = MUSCLES[i]
            ax.plot(t, tr.tension_N[:, i] / G, "-", color=MUSCLE_COLORS[m], lw=1.8, marker="o", ms=2.5,
                    label=f"{m} during the saccade")
            ax.plot(t, tr.hold_N[:, i] / G, "--", color=MUSCLE_COLORS[m], lw=1.2, label=f"{m} holding the same gaze")
        ax2 = ax.twinx()
        ax2.plot(t, tr.velocity_deg_s, ":", color="0.4", lw=1.2)
        ax2.set_ylabel("eye velocity (°/s, dotted)")
        ax.set_title(f"{tr.amplitude_deg:.0f}° {tr.direction} saccade ({t[-1]:.0f} ms)")
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("tension (g)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    return save_figure(fig, path, dpi=110)


def _saccade_section(traces, kv_needed, tissue, files) -> tuple[list[str], str]:
    lo, hi = ph.COLLINS_SACCADE_INCREMENT_G
    rows = []
    for tr, kv in zip(traces, kv_needed):
        inc = tr.increment_g(tr.agonist)
        moving = tr.velocity_deg_s >= 0.5 * tr.velocity_deg_s.max()
        anta = tr.increment_g(tr.antagonist)
        k = tr.at_peak_velocity()
        verdict = "inside" if lo <= inc[k] <= hi else ("above" if inc[k] > hi else "below")
        rows.append([f"{tr.amplitude_deg:.0f}°", f"{tr.velocity_deg_s.max():.0f} °/s, {tr.t_s[-1] * 1e3:.1f} ms",
                     f"{inc[k]:.1f} g", f"{inc[moving].mean():.1f} g", f"{lo:.0f}–{hi:.0f} g",
                     f"{verdict}" + ("" if verdict == "inside" else f" ({inc[k] / (0.5 * (lo + hi)):.1f}× the middle)"),
                     f"{anta.min():+.1f} g (at {tr.t_s[int(np.argmin(anta))] * 1e3:.0f} ms), max {anta.max():+.1f} g",
                     "none" if not np.isfinite(kv) else f"{kv:.3g} N·m·s/rad ({kv / tissue.viscosity:.2f} × k_v)"])
    ok = [np.isfinite(k) for k in kv_needed]
    kv_text = ", ".join(f"{k:.2g}" for k in kv_needed)
    lines = [
        "## Saccades: the agonist's tension against Collins' increments", "",
        f"![tensions during saccades]({files['saccades'].name})", "",
        "*Horizontal saccades from primary gaze into abduction (LR agonist, MR antagonist) under the orbital load "
        "(T = I φ'' + k_p θ + k_c |θ|² θ + k_v ω), physiological-tonic, Hill curves on; solid: during the saccade, "
        "dashed: holding the same gaze; band: the agonist's fixation level + 15–25 g (Collins, O'Meara & Scott "
        "1975); dotted: eye velocity.*", "",
        "Profile (eomopt.mechanics.saccade): peak velocity from the main sequence of horizontal saccades (213, 352 and "
        "455 °/s at 5°, 15° and 30°, Hopf et al. 2018; 502 °/s saturation from 40°, Collewijn et al. 1988), "
        "interpolated linearly; velocity shape (4 s (1 − s))^1.25 (peak/mean 1.60), so that a 10° saccade lasts "
        f"{traces[1].t_s[-1] * 1e3:.0f} ms (45–60 ms measured). With all six muscles the set balances every "
        "target, so the simulated eye follows the profile exactly (`eomopt simulate --profile saccade --load "
        "orbital`); the tensions here are solved along the profile at "
        f"{len(traces[0].t_s)} instants per saccade. The orbit's viscosity is UPAT's k_v = "
        f"{tissue.viscosity:.3g} N·m·s/rad.", "",
        *_table(["amplitude", "peak velocity, duration", "agonist increment at peak velocity",
                 "mean increment (velocity > half its peak)", "measured (Collins)", "verdict",
                 "antagonist's course (vs its fixation level)", "k_v giving 20 g at peak velocity"], rows), "",
        "What this says:", "",
        "- With the published k_v the model's agonist runs well above Collins' 15–25 g: the orbit's viscous torque "
        "k_v ω at 200–400 °/s is several times the elastic one, and the agonist carries almost all of it. "
        f"The k_v that would give 20 g at peak velocity is {kv_text} N·m·s/rad for the 5°, 10° and 20° "
        f"saccades ({', '.join(f'{k / tissue.viscosity:.2f}' for k in kv_needed)} × UPAT's), so no single "
        "k_v matches all three: the measured increment hardly depends on amplitude, while the model's "
        "grows with peak velocity." if all(ok) else
        "- With the published k_v the model's agonist runs outside Collins' 15–25 g; no k_v in [0, UPAT's] "
        "gives 20 g at peak velocity for every amplitude.",
        "- The model's increment follows the velocity's bell, where the measured one rises about isometrically "
        "and stays up while the eye moves (the pulse of innervation); a static, rigid-tendon muscle with no "
        "force–velocity relation and no activation dynamics (UPAT's 5 ms time constants are not used here) "
        "cannot show that shape. The parameter that matters is the orbit's viscosity (and the muscles' own "
        "viscosity, absent here); neither is fitted.",
        "- The antagonist relaxes below its fixation level while the eye moves and recovers at the end; the brief "
        "antagonist peak at onset that Collins recorded does not appear (the profile starts with zero "
        "acceleration and the model has no activation dynamics).", "",
    ]
    k10 = traces[1].increment_g(traces[1].agonist)[traces[1].at_peak_velocity()]
    finding = (f"Saccades (main sequence, orbital load): the agonist runs {k10:.0f} g above its fixation level at the "
               f"10° saccade's peak velocity, against Collins' 15–25 g; the orbit's k_v would have to be "
               f"{min(kv_needed) / tissue.viscosity:.2f}–{max(kv_needed) / tissue.viscosity:.2f} × UPAT's to give "
               "20 g." if all(ok) else "")
    return lines, finding


def _opensim_section() -> tuple[list[str], str]:
    """eomopt's ``physiological`` against OpenSim's StaticOptimization (stored reference) on upat-v4."""
    from eomopt.analysis import physiology_opensim as po

    ref, provenance = po.read_reference()
    a = po.agreement(ref)
    rows = []
    for (yaw, pitch), grp in a.groupby(["yaw_deg", "pitch_deg"], sort=True):
        k = grp["tension_N_opensim"].idxmax()
        ag = grp.loc[k]
        others = grp.drop(index=k)
        j = others["tension_diff_N"].abs().idxmax()
        rows.append([f"{yaw:+.0f}°, {pitch:+.0f}°", ag["muscle"], f"{ag['tension_N_eomopt'] / G:.2f} g",
                     f"{ag['tension_N_opensim'] / G:.2f} g", f"{100 * ag['tension_rel_diff']:+.1f} %",
                     f"{ag['activation_eomopt']:.3f} / {ag['activation_opensim']:.3f}",
                     f"{others.loc[j, 'muscle']} {others.loc[j, 'tension_diff_N'] / G:+.2f} g"])
    ecc = a[(a["yaw_deg"] != 0) | (a["pitch_deg"] != 0)]
    ag = ecc.loc[ecc.groupby(["yaw_deg", "pitch_deg"])["tension_N_opensim"].idxmax()]
    near = ag[(ag["yaw_deg"].abs() <= 20) & (ag["pitch_deg"].abs() <= 20)]
    worst_near = float(near["tension_rel_diff"].abs().max())
    worst = float(ag["tension_rel_diff"].abs().max())
    lines = [
        "## Against OpenSim's static optimisation", "",
        "The `physiological` formulation (min Σ a², exact engine) against OpenSim's `StaticOptimization` with "
        "`use_muscle_physiology` and activation exponent 2 on UPAT v4 (upat-v4: its own orbital force, "
        "k_p = 2.225e-3 N·m/rad, so these tensions are lower than the physiological model's), holding each gaze. "
        "The same problem but for the muscles: OpenSim uses the file's Millard 2012 curves (rigid tendon) and keeps "
        f"every activation at or above {po.A_MIN}, eomopt the Thelen 2003 curves with a_min = {po.A_MIN}. "
        f"OpenSim's numbers are the stored reference (`problems/opensim/reference/upat-static-optimization.csv`: "
        f"{provenance.split(':')[0]}; `tools/opensim_static_optimization.py` rewrites it, and a test re-runs "
        "OpenSim where it is installed).", "",
        *_table(["gaze (yaw, pitch)", "agonist", "eomopt", "OpenSim", "difference", "activation eomopt / OpenSim",
                 "largest other difference"], rows), "",
        f"Agreement: the agonist's tension within {100 * worst_near:.1f} % up to 20° from primary "
        f"({100 * worst:.0f} % at 30°); the small antagonist and vertical tensions differ by up to "
        f"{a['tension_diff_N'].abs().max() / G:.1f} g. The activations differ more than the tensions (OpenSim's "
        "Millard active force–length curve is lower at these lengths, so it needs more activation for the same "
        "tension): the difference is the muscle curves, not the optimisation.", "",
    ]
    finding = (f"Against OpenSim's StaticOptimization (use_muscle_physiology, UPAT v4, holding gaze): eomopt's "
               f"`physiological` agrees on the agonist's tension within {100 * worst_near:.1f} % up to 20° "
               f"({100 * worst:.0f} % at 30°); the rest is the difference between the Thelen and Millard curves.")
    return lines, finding


def _fmt_range(pair, scale=1e3) -> str:
    lo, hi = pair
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return "—"
    return f"{lo * scale:+.3g} … {hi * scale:+.3g}"


def _paper_section(q) -> list[str]:
    from eomopt.mechanics.motions import MOTIONS

    field = q["field"]
    n = len(field["gazes"])
    def fewest(m, load):
        f = field[m][load]["fewest"]
        if not (f > 0).any():
            return "none balances"
        lo, hi = int(f[f > 0].min()), int(f[f > 0].max())
        return (f"{lo}" if lo == hi else f"{lo}–{hi}") + ("" if (f > 0).all() else f" ({int((f == 0).sum())} gazes: none)")

    frows = [[m, f"{int(field[m]['inertial']['table4_balanced'].sum())} of {n}",
              f"{int(field[m]['orbital']['table4_balanced'].sum())} of {n}", fewest(m, "inertial"),
              fewest(m, "orbital")] for m in MOTIONS]
    n_in = sum(int(field[m]["inertial"]["table4_balanced"].sum()) for m in MOTIONS)
    n_orb = sum(int(field[m]["orbital"]["table4_balanced"].sum()) for m in MOTIONS)
    sizes = {int(v) for m in MOTIONS for load in ("inertial", "orbital") for v in field[m][load]["fewest"]}
    n_hold = sum(r["table4_balances"] for r in q["holds"])
    inertial_T = q.get("inertial_torque_Nm", float("nan"))
    hold_T = max(r["torque_Nm"] for r in q["holds"])
    stable = [r for r in q["stiffness"] if np.isfinite(r["muscles"][0])]
    indefinite = all(r["tension"][0] < 0 < r["tension"][1] for r in q["stiffness"])
    own_max = max(r["own"][1] for r in stable)
    orbit_min = min(r["orbit"][0] for r in stable)
    hrows = [[f"{r['yaw_deg']:+.0f}°, {r['pitch_deg']:+.0f}°", f"{r['torque_Nm']:.3g} N·m", str(r["fewest"]),
              ", ".join(r["minimal_sets"]) or "none", f"{r['table4_set']} ({r['towards']})",
              "yes" if r["table4_balances"] else "no"] for r in q["holds"]]
    lrows = [[r["case"], f"{r['tension_total_N']:.4g}" if "tension_total_N" in r else "—",
              f"{r['net_force_N']:.4g}" if "net_force_N" in r else "—",
              f"{r['cocontraction_torque']:.3f}" if "cocontraction_torque" in r else "—"] for r in q["loading"]]
    srows = [[r["case"], _fmt_range(r["tension"]), _fmt_range(r["own"]), _fmt_range(r["muscles"]),
              _fmt_range(r["orbit"]),
              "yes" if np.isfinite(r["muscles"][0]) and r["muscles"][0] + r["orbit"][0] > 0 else
              ("—" if not np.isfinite(r["muscles"][0]) else "no")] for r in q["stiffness"]]
    return [
        "## The paper's questions under the physiological load", "",
        "The same model (upat-physiological), the paper's questions asked again with the orbit's load beside the "
        "inertial one. Sets and fields: forces F ≥ 0 without Hill bounds (the paper's setting), exact engine, every "
        "answer checked; the orbital load adds the orbit's elastic torque at the gaze (the eye at rest there) to the "
        "motion's I α.", "",
        "**Table 4's sets over the gaze field** (±40°, 10° steps, Listing): at how many gazes each motion's Table 4 "
        "set balances the motion's target, and the fewest muscles that balance it.", "",
        *_table(["motion", "Table 4's set balances: inertial", "orbital", "fewest muscles: inertial", "orbital"],
                frows), "",
        "**Holding an eccentric gaze** (the hold load, T = k_p θ + k_c |θ|² θ): the minimal sets (cheapest l2 cost "
        "first) and whether Table 4's set of the motion towards that gaze holds it.", "",
        *_table(["gaze (yaw, pitch)", "|T|", "fewest", "minimal sets", "Table 4's set", "balances"], hrows), "",
        "**Internal loading**: total tension, net force on the globe (N) and the share of the muscle moments that "
        "cancel (co-contraction), holding gaze with the tonic model against the paper's inertial case (Table 4's "
        "set, l2 forces, primary gaze; '—' where that set cannot make the torque on this model).", "",
        *_table(["case", "Σ t (N)", "|net force| (N)", "co-contraction (torque)"], lrows), "",
        "**Rotational stiffness** (eigenvalue range, mN·m/rad): the tensions' geometric stiffness at fixed tension "
        "(the paper's kind), the muscles' own stiffness (∂tension/∂length along the force–length curves at fixed "
        "activation), their sum, and the orbit's ∂²E/∂θ². 'stable' = the smallest eigenvalue of muscles + orbit "
        "is positive (a lower bound: the sum of the smallest eigenvalues).", "",
        *_table(["case", "tension (fixed t)", "muscles' own", "muscles (fixed a)", "orbit", "stable"], srows), "",
        f"What changes and what survives: holding 20° needs |T| = {hold_T:.3g} N·m, {hold_T / inertial_T:.0f} times "
        f"the paper's inertial torque ({inertial_T:.3g} N·m), along the gaze's eccentricity, so away from primary "
        "the orbital target is mostly the holding torque, not the motion's. Summed over the six motions, Table 4's "
        f"sets balance their target at {n_in} field gazes under the inertial load and at {n_orb} under the orbital "
        f"one; {n_hold} of {len(q['holds'])} holds are balanced by Table 4's set of the motion towards that gaze. "
        "The fewest muscles that balance a target are "
        + (f"{sizes.pop()} at every gaze under both loads (this survives)" if len(sizes) == 1 else
           f"{', '.join(map(str, sorted(sizes)))} across the field") + ". "
        + ("The tensions' geometric stiffness is indefinite in every case; " if indefinite else
           "The tensions' geometric stiffness is not always indefinite; ")
        + f"the muscles' own stiffness is positive but at most {own_max * 1e3:.2g} mN·m/rad, while the orbit's is "
        f"at least {orbit_min * 1e3:.3g} mN·m/rad: the held eye is stable because of the orbit, not because of "
        "the internal loading.", "",
    ]


def _table(header, rows) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
           ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


def _text(horizontal, vertical, field, verdicts, fitted_a0, files, extra=()) -> tuple[str, tuple[str, ...]]:
    from eomopt.model.problem_file import load_problem

    model = load_problem("upat-physiological")
    tissue = OrbitalTissue.of(model)
    n_in = sum(v.verdict == "inside" for v in verdicts)
    n_out = sum(v.verdict == "outside" for v in verdicts)
    main = [v for v in verdicts if v.problem == "upat-physiological" and v.formulation == "physiological-tonic"]
    main_in = sum(v.verdict == "inside" for v in main)
    main_out = sum(v.verdict == "outside" for v in main)
    primary = horizontal[(horizontal["yaw_deg"] == 0) & (horizontal["problem"] == "upat-physiological")]
    def at(problem, form, yaw, col):
        r = horizontal[(horizontal["problem"] == problem) & (horizontal["formulation"] == form)
                       & (horizontal["yaw_deg"] == yaw)]
        return float(r[col].iloc[0])
    lr_plain = at("upat-physiological", "physiological", 0, "tension_LR_N") / G
    ten = at("upat-physiological", "physiological-tonic", -10, "tension_LR_N")
    inertial_T = 1.506e-5
    hold10 = float(np.hypot.reduce(tissue.elastic([0, 0, np.radians(10)])))
    certified = bool(pd.concat([horizontal, vertical, field])["certified"].all())
    statuses = pd.concat([horizontal, vertical, field])["status"].value_counts().to_dict()
    tonic = field[field["formulation"] == "physiological-tonic"]
    lines = [
        "# Forces a physiologist would recognise", "",
        "Generated by `eomopt reproduce` (eomopt.report.physiology); do not edit by hand. "
        "Sources and the model's parameters: [docs/physiology.md](../docs/physiology.md) in the repository.", "",
        "Every other tension eomopt reports answers the paper's inertial torque alone (10° in 0.1 s, "
        f"|T| ≈ {inertial_T:.2g} N·m). Here the muscles hold gaze against the orbit (the `hold` load, "
        "T = k_p θ + k_c |θ|² θ), the muscles have their force–length curves (tension = F0 (a f_L + f_PE), rigid "
        "tendon) and the forces minimise activations. At 10° from primary the orbit's elastic torque of this "
        f"model is {hold10:.3g} N·m, {hold10 / inertial_T:.0f} times the paper's inertial torque.", "",
        "## The model and its parameters", "",
        "`upat-physiological` (problems/upat-physiological.toml): the UPAT OpenSim eye model v4 (Filip, Stanev & "
        "Moustakas 2018; after Iskander et al. 2018) for geometry, F0, optimal fibre and tendon slack lengths, "
        "the orbit's cubic stiffness and viscosity, and the orbital stiffness measured in awake humans.", "",
        *_table(["parameter", "value", "source", "role"], [
            ["orbital stiffness k_p", f"{tissue.stiffness:.4g} N·m/rad ({tissue.stiffness / G_PER_DEG_NM_PER_RAD:.3f} "
             "g/deg at r = 12 mm)", "Collins, Carlson, Scott & Jampolsky 1981 (nasal 1.05, temporal 0.94 g/deg; mean)",
             "measured, not fitted"],
            ["UPAT's own k_p (shown as upat-v4)", f"{DEFAULT_STIFFNESS_NM_PER_RAD:.4g} N·m/rad "
             f"({DEFAULT_STIFFNESS_NM_PER_RAD / G_PER_DEG_NM_PER_RAD:.2f} g/deg)", "UPAT .osim", "about a third of "
             "the measured stiffness (Simonsz et al. 1986: 0.52–1.26 g/deg)"],
            ["cubic stiffness k_c", f"{tissue.cubic:.4g} N·m/rad³", "UPAT v4 .osim", "taken as is"],
            ["viscosity k_v", f"{tissue.viscosity:.4g} N·m·s/rad", "UPAT v4 .osim", "not used by the hold load"],
            ["F0 (LR, MR, SR, IR, SO, IO)", ", ".join(f"{f / G:.1f}" for f in model.f0) + " g", "UPAT .osim "
             "(after Iskander et al. 2018)", "taken as is"],
            ["tonic activation a_0", f"{TONIC_ACTIVATION:.5f} (re-fitted now: {fitted_a0:.5f})",
             f"**calibrated**: LR tension at primary gaze = {TONIC_TARGET_N / G:.0f} g (the middle of the 10–14 g a "
             "parabola through Collins et al. 1975's minimum and maximum gives at 0°)", "the one calibrated "
             "parameter; LR at primary is therefore not judged"],
        ]), "",
        "Formulations: `physiological` minimises Σ a_i² (OpenSim's static optimisation with muscle physiology), "
        "solved on the exact engine; `physiological-tonic` minimises Σ (a_i − a_0)², solved by Clarabel (its "
        "optimum lies inside the activation box, which the exact engine's formulations cannot express). "
        f"Every solve is checked by eomopt's own residual, bound and duality-gap checks: statuses {statuses}, "
        f"{'all' if certified else 'not all'} certified.", "",
        "## Horizontal meridian: LR and MR against Collins' measurements", "",
        f"![LR and MR tension against gaze]({files['horizontal'].name})", "",
        "*LR and MR tension holding gaze from 50° abduction to 50° adduction (Listing), both formulations, "
        "with Collins, O'Meara & Scott 1975's band (minimum 8–12 g about 15° into the off-direction, about 40 g "
        "at 45–50° in the on-direction, a parabola; the band's construction is in eomopt.analysis.physiology). "
        "Left: the physiological model; right: UPAT's own orbital stiffness.*", "",
        f"Verdicts, point by point (u = gaze angle in the muscle's on-direction): {n_in} inside, {n_out} outside "
        f"over both problems and formulations; on the physiological model with the tonic formulation {main_in} "
        f"inside, {main_out} outside.", "",
        *_table(["problem", "formulation", "muscle", "anchor point", "model", "measured", "verdict"],
                [[v.problem, v.formulation, v.muscle, v.anchor, v.model, v.measured,
                  v.verdict + (f" ({v.miss})" if v.miss else "")] for v in verdicts]), "",
        "What the misses say:", "",
        f"- Minimising Σ a² alone recruits no antagonist: LR pulls {lr_plain:.1f} g at primary gaze, where Collins "
        "measured 10–15 g; the plain formulation misses every off-direction anchor point. The tonic level a_0 "
        "gives the primary-position co-contraction, by construction for LR (fitted) and as a prediction for MR.",
        "- Off-direction, the tonic model's antagonist gives up its activation roughly linearly with the load and "
        "reaches a_min = 0 about 25–30° off-direction, so its minimum is near 0 g, not 8–12 g. In the measured eye "
        "the relaxed, stretched antagonist keeps pulling: the Thelen passive curve used here (f_PE = 0 up to "
        "optimal fibre length, about 4 % of F0 at 1.2 l_opt) has almost no passive force at these stretches, and "
        "the muscle's own passive stretch is not otherwise in the model. A stiffer passive curve, or a tonic "
        "floor a_min > 0, is the parameter that would lift this minimum; neither is fitted here.",
        "- On-direction, with the measured orbital stiffness the agonist pulls more than the band beyond about 30° "
        "(the cubic term of UPAT, 3.45e-3 N·m/rad³, adds about 40 % at 50°), and with UPAT's stiffness (a third of "
        "the measured one) it pulls less everywhere but at the extreme. The measured stiffness includes the "
        "passive muscles' share, so adding it to the orbit and also stretching the muscles would count some of it "
        "twice; the model keeps the measured value and says where it lands.", "",
        "## Vertical recti and obliques (predictions)", "",
        f"![the other muscles]({files['others'].name})", "",
        "*All six tensions along the horizontal and the vertical meridian on the physiological model (solid: "
        "physiological-tonic, dashed: physiological). No measured in-vivo tensions of the vertical recti or "
        "obliques were found: these are predictions.*", "",
        "## A 2-D field of total tension and net force", "",
        f"![total tension and net force]({files['field'].name})", "",
        "*Gaze ±40° (Listing), physiological-tonic, hold load: total tension Σ t_i and the net force the "
        "muscles put on the globe (borne by the orbit), in newtons.*", "",
        f"Over the field the total tension runs from {tonic['tension_total_N'].min():.3f} to "
        f"{tonic['tension_total_N'].max():.3f} N and the net force on the globe from "
        f"{tonic['net_force_N'].min():.3f} to {tonic['net_force_N'].max():.3f} N "
        f"(at primary: {float(primary[primary['formulation'] == 'physiological-tonic']['tension_total_N'].iloc[0]):.3f} "
        "N total). Table 4's sets under the inertial load pull about 1 mN: the fixation tensions are two to three "
        "orders of magnitude larger.", "",
        *extra,
        "## Files", "",
        *[f"- [{p.name}]({p.name})" for p in files.values()], "",
    ]
    findings = (
        f"Physiological forces ([physiology.md](physiology.md)): holding gaze against the orbit "
        f"(measured stiffness {tissue.stiffness / G_PER_DEG_NM_PER_RAD:.2f} g/deg), LR pulls "
        f"{ten / G:.0f} g at 10° abduction, ~{ten * 1e3:.0f} mN against the paper's ~1 mN; against Collins' measured "
        f"fixation band the tonic model (a_0 fitted to LR at primary) is inside at {main_in} of "
        f"{main_in + main_out} anchor points and misses the off-direction minimum (near 0 g, measured 8–12 g) and "
        "the extreme on-direction tension (above 40 g); min Σ a² alone recruits no antagonist (LR 0 g at primary).",
    )
    return "\n".join(lines) + "\n", findings


def write_physiology_report(out) -> tuple[str, list[Path], tuple[str, ...]]:
    """Write physiology.md, its CSVs and figures into ``out``; return (summary for REPORT.md, files, findings)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    horizontal = _frame(ph.fixation_tension())
    vertical = _frame(ph.vertical_meridian())
    field = _frame(ph.gaze_field())
    verdicts = ph.verdicts(horizontal.to_dict("records"))
    fitted = ph.calibrate_tonic()
    files = {
        "csv": write_csv(horizontal, out / "fixation-tension.csv"),
        "vertical_csv": write_csv(vertical, out / "physiology-vertical.csv"),
        "field_csv": write_csv(field, out / "physiology-field.csv"),
        "horizontal": horizontal_figure(horizontal, out / "physiology-horizontal.png"),
        "others": others_figure(horizontal[horizontal["problem"] == "upat-physiological"], vertical,
                                out / "physiology-others.png"),
        "field": field_figure(field, out / "physiology-field.png"),
    }
    traces = [ph.saccade_trace(a) for a in ph.SACCADE_AMPLITUDES_DEG]
    kv_needed = [ph.viscosity_for_increment(a) for a in ph.SACCADE_AMPLITUDES_DEG]
    files["saccades"] = saccade_figure(traces, out / "physiology-saccades.png")
    from eomopt.model.problem_file import load_problem

    tissue = OrbitalTissue.of(load_problem("upat-physiological"))
    saccade_lines, saccade_finding = _saccade_section(traces, kv_needed, tissue, files)
    questions = ph.paper_questions()
    paper_lines = _paper_section(questions)
    opensim_lines, opensim_finding = _opensim_section()
    text, findings = _text(horizontal, vertical, field, verdicts, fitted, files,
                           extra=(*opensim_lines, *saccade_lines, *paper_lines))
    findings = (*findings, opensim_finding)
    if saccade_finding:
        findings = (*findings, saccade_finding)
    field = questions["field"]
    n_in = sum(int(v["inertial"]["table4_balanced"].sum()) for k, v in field.items() if k != "gazes")
    n_orb = sum(int(v["orbital"]["table4_balanced"].sum()) for k, v in field.items() if k != "gazes")
    findings = (*findings, f"The paper's questions under the orbit's load ([physiology.md](physiology.md)): Table "
                f"4's sets balance their motion at {n_orb} of {6 * len(field['gazes'])} (motion, gaze) cases of the "
                f"±40° field against {n_in} under the inertial load, and hold "
                f"{sum(r['table4_balances'] for r in questions['holds'])} of the {len(questions['holds'])} 20° gazes "
                "(the set of the motion towards the gaze); the held eye's stability comes from the orbit's "
                "stiffness, not from the tensions' (indefinite) stiffness.")
    report = write_text_atomic(out / "physiology.md", text)
    log.info("physiology report in %.1f s", time.perf_counter() - start)
    summary = ("Fixation tensions of the physiological model (hold load, muscle force–length curves, activations "
               "minimised) against Collins' measured human tensions, with a verdict table, the vertical meridian "
               "and a 2-D field: [physiology.md](physiology.md) (study: [fixation-tension.csv](fixation-tension.csv)).")
    return summary, [report, *files.values()], findings
