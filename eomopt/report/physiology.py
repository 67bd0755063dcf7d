"""``reports/physiology.md``: fixation tensions of the physiological model against measured human eyes.

Written by :func:`write_physiology_report` (a step of ``eomopt reproduce``): the
fixation-tension study along the horizontal meridian (:mod:`eomopt.analysis.physiology`),
with LR and MR drawn over Collins' measured band and a verdict table of his anchor points;
the vertical recti and obliques as predictions; the vertical meridian; a 2-D field of total
tension and net force on the globe (N). matplotlib is used without pyplot.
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


def _table(header, rows) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
           ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


def _text(horizontal, vertical, field, verdicts, fitted_a0, files) -> tuple[str, tuple[str, ...]]:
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
    text, findings = _text(horizontal, vertical, field, verdicts, fitted, files)
    report = write_text_atomic(out / "physiology.md", text)
    log.info("physiology report in %.1f s", time.perf_counter() - start)
    summary = ("Fixation tensions of the physiological model (hold load, muscle force–length curves, activations "
               "minimised) against Collins' measured human tensions, with a verdict table, the vertical meridian "
               "and a 2-D field: [physiology.md](physiology.md) (study: [fixation-tension.csv](fixation-tension.csv)).")
    return summary, [report, *files.values()], findings
