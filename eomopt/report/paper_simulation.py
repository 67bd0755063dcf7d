"""The simulated cases of Kim, Imran & Yi (2020), section IV, for the paper report.

:func:`simulation_section` simulates the paper's three cases — adduction by SR+MR+IR
(Figs. 7–8, Eq. 11), depression by SO+IR (Figs. 9–10, Eq. 12) and depression by
SO+IR+MR (Figs. 11–12, Eq. 13) — 10° from rest in 0.1 s at constant angular acceleration,
with the geometry following the eye, and returns a Markdown section with the residual
(off-axis) rotation each set leaves and an honest verdict on each of the paper's claims.
The criteria are declared in the section itself, before the results.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

import numpy as np

from eomopt.analysis.simulate import SimulationResult, describe_rotation, simulate
from eomopt.errors import EomoptError
from eomopt.formulations.problem import force_problem
from eomopt.model.muscles import MUSCLES
from eomopt.solvers.engine import ForceSolver

log = logging.getLogger(__name__)

#: The paper's simulated cases: (key, motion, muscle set, figures, what the paper says).
PAPER_CASES = (
    ("adduction-SR+MR+IR", "adduction", "SR,MR,IR", "Figs. 7–8, Eq. 11",
     "balanced: the x and y torque sums are zero, no residual rotation"),
    ("depression-SO+IR", "depression", "SO,IR", "Figs. 9–10, Eq. 12",
     "y torque sum zero, z sum negative: the eye rotates 0.86° clockwise about z"),
    ("depression-SO+IR+MR", "depression", "SO,IR,MR", "Figs. 11–12, Eq. 13",
     "balanced: adding MR cancels the residual, no residual rotation"),
)

#: The paper's residual rotation for depression by SO+IR: 0.86° clockwise about z (signed: −0.86°).
PAPER_SO_IR_Z_DEG = -0.86
#: Off-axis rotation counted as zero (deg): far above what integration (~1e-9 rad) and nnls's
#: tie-break (relative residual ~1e-8, i.e. ~1e-7° here) leave, far below the paper's 0.01°.
ZERO_DEG = 1e-4
#: Relative tolerance on the size of the SO+IR residual.
SIZE_RTOL = 0.10
#: Largest |y| residual (deg) counted as the paper's "y sum zero": half the last digit it gives.
Y_ZERO_DEG = 0.005

ANGLE_DEG, DURATION_S = 10.0, 0.1
FORMULATIONS = ("nnls", "pinv-augmented")
#: History rows per simulated case (every 2 ms): the figures need no more.
OUTPUT_POINTS = 51


def _models(models) -> list:
    from eomopt.model.problem_file import load_problem

    items = list(models.values()) if isinstance(models, dict) else list(models)
    return [load_problem(m) if isinstance(m, (str, Path)) else m for m in items]


def _forces_text(result: SimulationResult) -> str:
    f = result.summary["final_forces_N"]
    top = max(abs(v) for v in f.values()) or 1.0
    return ", ".join(f"{m} {f[m] * 1e3:.3f}" for m in MUSCLES if abs(f[m]) > 1e-6 * top)


def _fmt(x: float) -> str:
    return f"{x:+.3f}" if abs(x) >= 5e-4 else ("0" if abs(x) < ZERO_DEG else f"{x:+.1e}")


def _static_prediction(model, motion, muscles) -> np.ndarray:
    """Off-axis rotation (deg) predicted by the residual at primary position: θ = r t² / (2 I).

    r = G F − T of a static nnls solve; its component along the motion axis is removed
    (it changes the angle reached, not the off-axis rotation).
    """
    problem = force_problem(model, motion=motion, muscles=muscles,
                            magnitude=model.inertia * 2 * math.radians(ANGLE_DEG) / DURATION_S**2)
    sol = ForceSolver("nnls").solve(problem)
    r = sol.torque_achieved - sol.torque_target
    axis = problem.torque / np.linalg.norm(problem.torque)
    r_off = r - (r @ axis) * axis
    return np.degrees(r_off * DURATION_S**2 / (2 * model.inertia))


def _all_positive(result: SimulationResult) -> bool:
    """Every force of the history is >= 0 (to 1e-9 of the largest)."""
    f = result.history[[f"force_{m}_N" for m in MUSCLES]].to_numpy()
    return bool(np.all(f >= -1e-9 * max(float(np.max(np.abs(f))), 1e-300)))


def _verdicts(model_name, case_key, res: SimulationResult, paper_res) -> list[tuple[str, str, str, str]]:
    """(claim, model, ours, verdict) rows for one case (nnls result, pinv-augmented result or None)."""
    s = res.summary
    off = np.array([s["off_axis_x_deg"], s["off_axis_y_deg"], s["off_axis_z_deg"]])
    rows = []
    if case_key == "depression-SO+IR":
        z, y = off[2], off[1]
        rows.append(("residual is clockwise about z (sign)", model_name, f"z {_fmt(z)}°",
                     "holds" if z < -ZERO_DEG else "fails"))
        rel = abs(abs(z) - abs(PAPER_SO_IR_Z_DEG)) / abs(PAPER_SO_IR_Z_DEG)
        rows.append((f"its size is {abs(PAPER_SO_IR_Z_DEG):.2f}° (±{SIZE_RTOL:.0%})", model_name,
                     f"{abs(z):.3f}° ({(abs(z) / abs(PAPER_SO_IR_Z_DEG) - 1):+.0%})",
                     "holds" if rel <= SIZE_RTOL else "fails"))
        rows.append((f"no residual about y (within ±{Y_ZERO_DEG}°)", model_name, f"y {_fmt(y)}°",
                     "holds" if abs(y) < Y_ZERO_DEG else "fails"))
    else:
        balanced = s["off_axis_deg"] < ZERO_DEG
        rows.append((f"{case_key.replace('-', ' by ')} with forces ≥ 0 leaves no residual rotation "
                     f"(< {ZERO_DEG:g}°)", model_name,
                     f"{s['off_axis_deg']:.3g}° ({s['off_axis_words']})", "holds" if balanced else "fails"))
        if paper_res is not None:
            positive = _all_positive(paper_res)
            rows.append(("the paper's Eq. 9 gives positive forces for it", model_name,
                         _forces_text(paper_res) + " mN", "holds" if positive else "fails"))
    return rows


def simulation_section(models, *, figure_dir=None, link_base=None, heading_level: int = 2) -> str:
    """Markdown section: the paper's simulated cases on each model, residual rotations, verdicts.

    Args:
        models: ``{name: EyeModel}``, or a list of EyeModels (or bundled problem names).
        figure_dir: if given, one PNG per simulated case (nnls) is written there and linked.
        link_base: folder the links are made relative to (the report's folder); default as written.
        heading_level: Markdown level of the section heading.

    Returns:
        The Markdown text (a heading, the setup, a results table, the prediction check,
        the claims with verdicts).
    """
    models = _models(models)
    h = "#" * heading_level
    alpha = 2 * math.radians(ANGLE_DEG) / DURATION_S**2
    out = [
        f"{h} Dynamic simulation (paper section IV, Figs. 7–12)",
        "",
        f"Each case turns the eye from rest at primary position by {ANGLE_DEG:g}° in {DURATION_S:g} s at constant "
        f"angular acceleration α = {alpha:.2f} rad/s² about the motion axis (the paper's trajectory). At every "
        "step the moment matrix G and the path lengths are recomputed at the current orientation, the forces are "
        "re-solved for T = I α a, and I dω/dt = G F is integrated with the orientation as a quaternion "
        "(scipy solve_ivp RK45, rtol 1e-9, atol 1e-12; final angles accurate to ~1e-9 rad). The eye moves under "
        "the torque the set actually delivers, G F. Two force rules: **nnls** (F ≥ 0 minimising |G F − T|: "
        "a set that cannot balance T leaves the residual G F − T, which turns the eye off the axis) and the "
        "paper's own load distribution **pinv-augmented** (Eq. 9, excluded muscles switched off by [A]; it may "
        "return negative forces, which no muscle can make). Off-axis rotations are the components of the final "
        "rotation vector orthogonal to the motion axis, signed: + = counter-clockwise about that axis "
        "(docs/conventions.md), so the paper's \"0.86° clockwise about z\" is z = −0.86°.",
        "",
        f"Verdict criteria, fixed before the runs: \"no residual\" means an off-axis rotation below {ZERO_DEG:g}° "
        f"with all forces ≥ 0 (nnls); for SO+IR the sign must be clockwise about z, the size within "
        f"±{SIZE_RTOL:.0%} of 0.86°, and \"y sum zero\" means |y| < {Y_ZERO_DEG}° (half the paper's last digit).",
        "",
        "| model | case | paper | force rule | final angle about axis (°) | off-axis x (°) | y (°) | z (°) | "
        "residual rotation | forces at 0.1 s (mN) | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    claims, predictions, figures, readings = [], [], [], []
    for model in models:
        for key, motion, muscles, figs, _ in PAPER_CASES:
            results = {}
            for formulation in FORMULATIONS:
                try:
                    res = results[formulation] = simulate(
                        model, motion=motion, muscles=muscles, formulation=formulation, angle_deg=ANGLE_DEG,
                        duration_s=DURATION_S, fallback=None, output_points=OUTPUT_POINTS)
                except EomoptError as exc:
                    out.append(f"| {model.name} | {key} | {figs} | {formulation} | error: {exc} | | | | | | |")
                    continue
                s = res.summary
                statuses = ", ".join(f"{k} ×{v}" for k, v in s["statuses"].items())
                out.append(
                    f"| {model.name} | {key.replace('-', ' by ')} | {figs} | {formulation} | "
                    f"{s['final_angle_deg']:.4f} | {_fmt(s['off_axis_x_deg'])} | {_fmt(s['off_axis_y_deg'])} | "
                    f"{_fmt(s['off_axis_z_deg'])} | {s['off_axis_words']} | {_forces_text(res)} | {statuses} |"
                )
                if formulation == "nnls" and figure_dir is not None:
                    from eomopt.report.figures import simulation_figure

                    path = simulation_figure(res, Path(figure_dir) / f"{res.label}.png")
                    figures.append((f"{model.name}: {key.replace('-', ' by ')}", path))
            if "nnls" in results:
                claims += _verdicts(model.name, key, results["nnls"], results.get("pinv-augmented"))
            if key == "depression-SO+IR" and "nnls" in results:
                rs = results["nnls"].summary
                readings.append(
                    f"- {model.name}: SO+IR depression reaches {rs['final_angle_deg']:.3f}° and leaves "
                    f"{rs['off_axis_words']}; the paper reports 0.86° clockwise about z and nothing about y."
                )
            if key == "depression-SO+IR":
                pred = _static_prediction(model, motion, muscles)
                try:
                    frozen = simulate(model, motion=motion, muscles=muscles, formulation="nnls",
                                      freeze_geometry=True, output_points=2).summary
                    frozen_text = f"y {_fmt(frozen['off_axis_y_deg'])}°, z {_fmt(frozen['off_axis_z_deg'])}°"
                except EomoptError as exc:
                    frozen_text = f"error: {exc}"
                predictions.append(
                    f"| {model.name} | y {_fmt(pred[1])}°, z {_fmt(pred[2])}° ({describe_rotation(pred)}) | "
                    f"{frozen_text} |"
                )
    out += [
        "",
        "Depression by SO+IR: the residual predicted from a static nnls solve at primary position, "
        "θ = r t² / (2 I) with r = G F − T, against the simulation with G frozen at primary position "
        "(they must agree) — the difference from the table above is what the changing geometry adds.",
        "",
        "| model | predicted from the residual | simulated, geometry frozen |",
        "|---|---|---|",
        *predictions,
        "",
        "Claims of the paper (nnls forces; pinv-augmented gives the same forces wherever they are all ≥ 0):",
        "",
        "| claim | model | ours | verdict |",
        "|---|---|---|---|",
        *[f"| {c} | {m} | {o} | **{v}** |" for c, m, o, v in claims],
    ]
    n_hold = sum(v == "holds" for *_, v in claims)
    out += ["", f"{n_hold} of {len(claims)} checks hold."]
    if readings:
        out += ["", *readings]
    if figures:
        out += ["", "Figures (forces, length changes, rotation, per-muscle torque components about x, y, z with "
                "their sum, as in Figs. 7–12):", ""]
        for label, path in figures:
            link = Path(os.path.relpath(path, link_base)) if link_base is not None else path
            out.append(f"- {label}: ![{label}]({link.as_posix()})")
    return "\n".join(out) + "\n"
