"""Figures of simulated motions (matplotlib, Agg backend, PNG).

One figure per simulated case, six panels, the paper's Figs. 7–12 in one page:

* forces of the muscles allowed to pull (mN) — Figs. 7a, 9a, 11a;
* length change of every muscle since the start (mm) — Figs. 7b, 9b, 11b (as curves);
* rotation: angle about the motion axis and the signed off-axis rotation about x, y, z
  (deg; positive = counter-clockwise, as in docs/conventions.md);
* the x, y and z torque components of each pulling muscle, G_i F_i (µN·m), with their
  sum (black) and the target (dashed) — Figs. 8, 10, 12 (Eq. 11–13).

Data are SI in the history table; the figures show mN, mm, µN·m and degrees, as labelled.
"""

from __future__ import annotations

import logging
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from eomopt.model.muscles import MUSCLES  # noqa: E402

log = logging.getLogger(__name__)

#: One colour per muscle, the same in every figure.
MUSCLE_COLORS = {
    "LR": "#1f77b4", "MR": "#ff7f0e", "SR": "#2ca02c", "IR": "#d62728", "SO": "#9467bd", "IO": "#8c564b",
}


def _pulling(history, active) -> list[str]:
    """Muscles allowed to pull, or carrying force at some time."""
    names = [m for i, m in enumerate(MUSCLES) if active is None or active[i]]
    top = max(float(np.nanmax(np.abs(history[f"force_{m}_N"]))) for m in MUSCLES) or 1.0
    extra = [m for m in MUSCLES if m not in names and np.nanmax(np.abs(history[f"force_{m}_N"])) > 1e-6 * top]
    return names + extra


def simulation_figure(result, path, *, title: str | None = None) -> Path:
    """Write the six-panel figure of one :class:`~eomopt.analysis.simulate.SimulationResult`.

    Args:
        result: the simulation result.
        path: PNG file to write (folders are created).
        title: figure title; default names the problem, motion, muscle set and formulation.

    Returns:
        The path written.
    """
    h, s = result.history, result.summary
    t_ms = h["t_s"].to_numpy() * 1e3
    names = _pulling(h, getattr(result, "active", None))
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5), constrained_layout=True)
    (ax_f, ax_l, ax_r), torque_axes = axes

    for m in names:
        ax_f.plot(t_ms, h[f"force_{m}_N"] * 1e3, color=MUSCLE_COLORS[m], lw=2, label=m)
    ax_f.set(title="muscle forces", xlabel="time (ms)", ylabel="force F (mN)")
    ax_f.legend(loc="best", fontsize=9)

    for m in MUSCLES:
        style = "-" if m in names else ":"
        ax_l.plot(t_ms, h[f"dlength_{m}_m"] * 1e3, style, color=MUSCLE_COLORS[m], lw=2 if m in names else 1.2,
                  label=m if m in names else f"{m} (not pulling)")
    ax_l.axhline(0, color="0.6", lw=0.8)
    ax_l.set(title="muscle length change", xlabel="time (ms)", ylabel="length change Δl (mm)")
    ax_l.legend(loc="best", fontsize=8, ncol=2)

    ax_r.plot(t_ms, h["axis_angle_deg"], color="k", lw=2, label=f"about the {s['motion']} axis")
    ax_r.plot(t_ms, 0.5 * s["accel_rad_s2"] * h["t_s"] ** 2 * 180 / np.pi, "--", color="0.5", lw=1.2,
              label="target ½αt²")
    ax_r.set(title="rotation", xlabel="time (ms)", ylabel="angle about the motion axis (deg)")
    ax_off = ax_r.twinx()
    axis = np.asarray(s.get("axis", (0.0, 0.0, 0.0)), dtype=float)
    for k, (a, color) in enumerate(zip("xyz", ("tab:blue", "tab:green", "tab:red"))):
        if abs(abs(axis[k]) - 1.0) < 1e-12:
            continue  # the motion axis itself: nothing off-axis about it
        ax_off.plot(t_ms, h[f"off_axis_{a}_deg"], ":", color=color, lw=2,
                    label=f"off-axis about {a} (right scale)")
    ax_off.axhline(0, color="0.6", lw=0.8)
    spread = float(np.nanmax(np.abs(h[["off_axis_x_deg", "off_axis_y_deg", "off_axis_z_deg"]].to_numpy())))
    if spread < 0.01:  # numerically zero: do not blow rounding noise up to full scale
        ax_off.set_ylim(-0.01, 0.01)
    ax_off.set_ylabel("off-axis rotation, + = counter-clockwise (deg)")
    lines = [ln for ln in ax_r.get_lines() + ax_off.get_lines() if not ln.get_label().startswith("_")]
    ax_r.legend(lines, [ln.get_label() for ln in lines], loc="upper center", bbox_to_anchor=(0.5, -0.16),
                ncol=2, fontsize=8, frameon=False)  # below the panel: the curves can be anywhere

    for ax, a in zip(torque_axes, "xyz"):
        for m in names:
            ax.plot(t_ms, h[f"torque_{m}_{a}_Nm"] * 1e6, color=MUSCLE_COLORS[m], lw=1.6, label=m, zorder=3)
        ax.plot(t_ms, h[f"delivered_{a}_Nm"] * 1e6, color="k", lw=3.2, alpha=0.55, label="sum G F", zorder=2)
        ax.plot(t_ms, h[f"target_{a}_Nm"] * 1e6, "--", color="0.45", lw=1.4, label="target")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set(title=f"torque about {a} (Eq. 11–13)", xlabel="time (ms)", ylabel=f"torque T_{a} (µN·m)")
        ax.legend(loc="best", fontsize=8, ncol=2)

    for ax in axes.flat:
        ax.grid(alpha=0.3)
    if title is None:
        title = (f"{s['problem']}: {s['motion']} by {s['muscles']} ({s['formulation']}), "
                 f"{s['target_angle_deg']:.3g}° in {s['duration_s'] * 1e3:.4g} ms — final "
                 f"{s['final_angle_deg']:.3f}° about the axis, off-axis {s['off_axis_words']}")
    fig.suptitle(title, fontsize=12)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    log.info("wrote %s", path)
    return path


def simulation_figures(results, folder) -> list[Path]:
    """One PNG per result in ``folder``, named after each result's label."""
    folder = Path(folder)
    return [simulation_figure(r, folder / f"{r.label}.png") for r in results]
