"""Figures of simulated motions (PNG), the paper's Figs. 7–12 on one page.

One figure per simulated case, eight panels:

* tensions of the muscles allowed to pull (mN; tension = λ F) — Figs. 7a, 9a, 11a;
* length change of every muscle since the start (mm) — Figs. 7b, 9b, 11b (as curves;
  :mod:`eomopt.report.globe` draws the paths themselves);
* rotation: angle about the motion axis and the signed off-axis rotation about x, y, z
  (deg; positive = counter-clockwise, as in docs/conventions.md);
* the residual torque G F − T, x, y and z (µN·m): what turns the eye off its axis;
* the x, y and z torque components of each pulling muscle, G_i F_i (µN·m), with their
  sum (grey) and the target (dashed) — Figs. 8, 10, 12 (Eq. 11–13);
* the net force the muscles put on the globe, x, y, z and its size (mN): what the orbit bears.

Muscles keep their colours of :data:`MUSCLE_COLORS` everywhere; the x, y, z components
use :data:`AXIS_COLORS`, none of which is a muscle's. Muscles outside the set are drawn
dotted in the length panel and have their own (dotted) legend entries.

The title names the anatomy (right eye), the motion, the set, the force rule, the
amplitude and whether Hill bounds and the orbital load were on. matplotlib is imported
inside the functions and used without pyplot: importing this module changes no global state.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from eomopt.files import save_figure
from eomopt.model.muscles import MUSCLES
from eomopt.report.globe import MUSCLE_COLORS

log = logging.getLogger(__name__)

__all__ = ["AXIS_COLORS", "MUSCLE_COLORS", "simulation_figure", "simulation_title"]

#: Colours of the x, y, z components: none of them is a muscle's colour (MUSCLE_COLORS).
AXIS_COLORS = {"x": "#bcbd22", "y": "#e377c2", "z": "#17becf"}


def _pulling(history, active) -> list[str]:
    """Muscles allowed to pull, or carrying force at some time."""
    names = [m for i, m in enumerate(MUSCLES) if active is None or active[i]]
    top = max(float(np.nanmax(np.abs(history[f"force_{m}_N"]))) for m in MUSCLES) or 1.0
    extra = [m for m in MUSCLES if m not in names and np.nanmax(np.abs(history[f"force_{m}_N"])) > 1e-6 * top]
    return names + extra


def simulation_title(summary: dict) -> str:
    """The figure title of a simulation summary: case, settings and outcome."""
    s = summary
    settings = [f"{s['formulation']}", f"Hill bounds {'on' if s.get('hill') else 'off'}",
                f"orbital load {'on' if s.get('orbital_load') else 'off'}"]
    if s.get("freeze_geometry"):
        settings.append("geometry frozen")
    return (f"{s['problem']} (right eye): {s['motion']} by {s['muscles']} — {s['target_angle_deg']:.3g}° in "
            f"{s['duration_s'] * 1e3:.4g} ms, {', '.join(settings)}\nfinal {s['final_angle_deg']:.3f}° about the "
            f"axis; off-axis {s['off_axis_words']}")


def _symmetric_small(ax, values, floor):
    """Do not blow rounding noise up to full scale: at least ±floor."""
    spread = float(np.nanmax(np.abs(values))) if np.size(values) else 0.0
    if spread < floor:
        ax.set_ylim(-floor, floor)


def simulation_figure(result, path, *, title: str | None = None) -> Path:
    """Write the eight-panel figure of one :class:`~eomopt.analysis.simulate.SimulationResult`.

    Args:
        result: the simulation result.
        path: PNG file to write (folders are created).
        title: figure title; default :func:`simulation_title` of the summary.

    Returns:
        The path written.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    h, s = result.history, result.summary
    t_ms = h["t_s"].to_numpy() * 1e3
    names = _pulling(h, getattr(result, "active", None))
    fig = Figure(figsize=(19, 9.5), layout="constrained")
    axes = fig.subplots(2, 4)
    (ax_f, ax_l, ax_r, ax_res), (ax_x, ax_y, ax_z, ax_n) = axes

    for m in names:
        ax_f.plot(t_ms, h[f"tension_{m}_N"] * 1e3, color=MUSCLE_COLORS[m], lw=2)
    ax_f.axhline(0, color="0.6", lw=0.8)
    ax_f.set(title="muscle tensions (Figs. 7a, 9a, 11a)", xlabel="time (ms)", ylabel="tension λ·F (mN)")

    for m in MUSCLES:
        on = m in names
        ax_l.plot(t_ms, h[f"dlength_{m}_m"] * 1e3, "-" if on else ":", color=MUSCLE_COLORS[m], lw=2 if on else 1.2)
    ax_l.axhline(0, color="0.6", lw=0.8)
    ax_l.set(title="muscle length change (Figs. 7b, 9b, 11b)", xlabel="time (ms)",
             ylabel="Δl since the start (mm); dotted: not pulling")

    ax_r.plot(t_ms, h["axis_angle_deg"], color="k", lw=2, label=f"about the {s['motion']} axis")
    ax_r.plot(t_ms, 0.5 * s["accel_rad_s2"] * h["t_s"] ** 2 * 180 / np.pi, "--", color="0.5", lw=1.2,
              label="target ½αt²")
    ax_r.set(title="rotation", xlabel="time (ms)", ylabel="angle about the motion axis (deg)")
    ax_off = ax_r.twinx()
    axis = np.asarray(s.get("axis", (0.0, 0.0, 0.0)), dtype=float)
    for k, a in enumerate("xyz"):
        if abs(abs(axis[k]) - 1.0) < 1e-12:
            continue  # the motion axis itself: nothing off-axis about it
        ax_off.plot(t_ms, h[f"off_axis_{a}_deg"], ":", color=AXIS_COLORS[a], lw=2,
                    label=f"off-axis about {a} (right scale)")
    ax_off.axhline(0, color="0.6", lw=0.8)
    _symmetric_small(ax_off, h[["off_axis_x_deg", "off_axis_y_deg", "off_axis_z_deg"]].to_numpy(), 0.01)
    ax_off.set_ylabel("off-axis rotation, + = counter-clockwise (deg)")
    lines = [ln for ln in ax_r.get_lines() + ax_off.get_lines() if not ln.get_label().startswith("_")]
    ax_r.legend(lines, [ln.get_label() for ln in lines], loc="upper center", bbox_to_anchor=(0.5, -0.13),
                ncol=2, fontsize=8, frameon=False)  # below the panel: the curves can be anywhere

    for a in "xyz":
        ax_res.plot(t_ms, h[f"residual_{a}_Nm"] * 1e6, color=AXIS_COLORS[a], lw=2, label=f"{a}")
    ax_res.axhline(0, color="0.6", lw=0.8)
    _symmetric_small(ax_res, h[["residual_x_Nm", "residual_y_Nm", "residual_z_Nm"]].to_numpy() * 1e6, 0.01)
    ax_res.set(title="residual torque G F − T", xlabel="time (ms)",
               ylabel="residual (µN·m)")
    ax_res.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8, frameon=False)

    for ax, a in zip((ax_x, ax_y, ax_z), "xyz"):
        for m in names:
            ax.plot(t_ms, h[f"torque_{m}_{a}_Nm"] * 1e6, color=MUSCLE_COLORS[m], lw=1.6, zorder=3)
        ax.plot(t_ms, h[f"delivered_{a}_Nm"] * 1e6, color="k", lw=3.2, alpha=0.45, zorder=2)
        ax.plot(t_ms, h[f"target_{a}_Nm"] * 1e6, "--", color="0.3", lw=1.4, zorder=4)
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set(title=f"torque about {a} (Figs. 8, 10, 12; Eq. 11–13)", xlabel="time (ms)",
               ylabel=f"T_{a} (µN·m)")

    for a in "xyz":
        ax_n.plot(t_ms, h[f"net_force_{a}_N"] * 1e3, color=AXIS_COLORS[a], lw=2, label=f"{a}")
    ax_n.plot(t_ms, h["net_force_N"] * 1e3, color="k", lw=1.4, label="|f|")
    ax_n.axhline(0, color="0.6", lw=0.8)
    ax_n.set(title="net force on the globe Σ t·u", xlabel="time (ms)", ylabel="force on the globe (mN; the orbit bears it)")
    ax_n.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4, fontsize=8, frameon=False)

    for ax in axes.flat:
        ax.grid(alpha=0.3)
    handles = [Line2D([], [], color=MUSCLE_COLORS[m], lw=2, label=m) for m in names]
    handles += [Line2D([], [], color=MUSCLE_COLORS[m], lw=1.2, ls=":", label=f"{m} (not pulling; length only)")
                for m in MUSCLES if m not in names]
    handles += [Line2D([], [], color="k", lw=3.2, alpha=0.45, label="sum G F (delivered)"),
                Line2D([], [], color="0.3", lw=1.4, ls="--", label="target T")]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 8), frameon=False, fontsize=10)
    fig.suptitle(title or simulation_title(s), fontsize=12)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, dpi=100)
    log.info("wrote %s", path)
    return path
