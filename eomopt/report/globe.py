"""Pictures of the globe and the six muscle paths (right eye), like the paper's Figs. 7b, 9b, 11b.

Each muscle is drawn as the model sees it: origin → pulley (straight, fixed to the orbit),
pulley → tangent point (straight), tangent point → insertion along the great circle of its
wrapping sphere (the arc), with the insertion turning with the globe. Views, all in the
orbit frame of docs/conventions.md (+x temporal, +y anterior, +z superior, right eye):

* top view: from above (+z), anterior up, temporal to the right;
* side view: from the temporal side (+x), anterior to the right, superior up;
* 3-D view: from above, in front and temporal.

:func:`globe_figure` draws one row of the three views per orientation (e.g. at rest and
at the end of a simulated motion), each row titled with its orientation as a rotation
vector (angle × unit axis in degrees, + = counter-clockwise: the convention the reports'
text uses for off-axis rotations), never in Fick angles. matplotlib is imported inside the functions and used
without pyplot, so importing this module changes no global state.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from eomopt.files import save_figure
from eomopt.mechanics.orientation import as_orientation
from eomopt.mechanics.paths import muscle_geometry
from eomopt.model.muscles import MUSCLES

log = logging.getLogger(__name__)

#: One colour per muscle, the same in every figure of eomopt.
MUSCLE_COLORS = {
    "LR": "#1f77b4", "MR": "#ff7f0e", "SR": "#2ca02c", "IR": "#d62728", "SO": "#9467bd", "IO": "#8c564b",
}
#: (horizontal, vertical) axis of each 2-D view and its title.
VIEWS = {
    "top": ((0, 1), "top view (from above): anterior ↑, temporal →"),
    "side": ((1, 2), "side view (from the temporal side): anterior →, up ↑"),
}
_LABELS = {0: "x (mm, + temporal)", 1: "y (mm, + anterior)", 2: "z (mm, + superior)"}


def _arc(start: np.ndarray, end: np.ndarray, centre=None, n: int = 40) -> np.ndarray:
    """Points on the great circle from ``start`` to ``end`` about ``centre`` (default the origin)."""
    c = np.zeros(3) if centre is None else np.asarray(centre, dtype=float)
    start, end = start - c, end - c
    a, b = np.linalg.norm(start), np.linalg.norm(end)
    ua, ub = start / a, end / b
    omega = np.arccos(np.clip(ua @ ub, -1.0, 1.0))
    s = np.linspace(0.0, 1.0, n)
    if omega < 1e-9:
        return c + np.outer(1 - s, start) + np.outer(s, end)
    w1 = np.sin((1 - s) * omega) / np.sin(omega)
    w2 = np.sin(s * omega) / np.sin(omega)
    return c + (np.outer(w1, ua) + np.outer(w2, ub)) * ((1 - s) * a + s * b)[:, None]


def muscle_paths(model, orientation=None) -> dict[str, dict[str, np.ndarray]]:
    """Path of each muscle at an orientation (m): ``{name: {origin, pulley, tangent, insertion, polyline}}``.

    ``polyline`` runs origin → via points → pulley → tangent point → (arc about the wrap
    sphere's centre) → insertion, shape (k, 3). With ``arc_starts`` (where the arc meets the
    insertion's side) the arc ends there and a straight piece reaches the insertion.
    """
    rot = as_orientation(orientation).rotation
    geom = muscle_geometry(model, rot)
    starts = getattr(geom, "arc_starts", None)
    centres = rot.apply(model.wrap_centres) if hasattr(model, "wrap_centres") else np.zeros((6, 3))
    out = {}
    for i, m in enumerate(model.muscles):
        E, p = geom.tangent_points[i], geom.insertions[i]
        S = p if starts is None else np.asarray(starts[i])
        vias = np.asarray(getattr(m, "via_points", np.zeros((0, 3))), dtype=float).reshape(-1, 3)
        pieces = [m.origin[None, :], vias, m.pulley[None, :], E[None, :]]
        if geom.wrapping[i]:
            pieces.append(_arc(E, S, centres[i])[1:])
            if np.linalg.norm(S - p) > 1e-12:
                pieces.append(p[None, :])
        else:
            pieces.append(p[None, :])
        out[m.name] = {"origin": m.origin, "pulley": m.pulley, "tangent": E, "insertion": p,
                       "wrapping": bool(geom.wrapping[i]), "polyline": np.vstack(pieces)}
    return out


def _limits(model, paths, rot, dims) -> list[tuple[float, float]]:
    """Axis limits (mm) holding every path point and the gaze arrow, with a margin."""
    mm = 1e3
    pts = np.vstack([d["polyline"] for d in paths.values()] + [rot.apply([0.0, 1.0, 0.0]) * model.radius * 1.75,
                                                               np.full(3, model.radius), -np.full(3, model.radius)])
    out = []
    for k in dims:
        lo, hi = pts[:, k].min() * mm, pts[:, k].max() * mm
        pad = 0.04 * (hi - lo)
        out.append((lo - pad, hi + pad))
    return out


def _draw_2d(ax, model, paths, rot, view: str, highlight, reference=None):
    from matplotlib.patches import Circle

    (h, v), title = VIEWS[view]
    mm = 1e3
    ax.add_patch(Circle((0, 0), model.radius * mm, facecolor="#f2f2f2", edgecolor="0.35", lw=1.2, zorder=1))
    gaze = rot.apply([0.0, 1.0, 0.0]) * model.radius * mm
    ax.annotate("", xy=(1.45 * gaze[h], 1.45 * gaze[v]), xytext=(0, 0),
                arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.4}, zorder=6)
    ax.text(1.6 * gaze[h], 1.6 * gaze[v], "gaze", fontsize=8, ha="center", va="center", zorder=6)
    for name in MUSCLES:
        d = paths[name]
        on = highlight is None or name in highlight
        color = MUSCLE_COLORS[name]
        if reference is not None and on:
            ref = reference[name]["polyline"] * mm
            ax.plot(ref[:, h], ref[:, v], ":", color=color, lw=1.3, zorder=3)
        line = d["polyline"] * mm
        ax.plot(line[:, h], line[:, v], "-", color=color, lw=2.4 if on else 1.0, alpha=1.0 if on else 0.45,
                zorder=4 if on else 3)
        for key, marker, face in (("origin", "s", color), ("pulley", "^", color), ("tangent", "o", "white"),
                                  ("insertion", "o", color)):
            pt = d[key] * mm
            ax.plot(pt[h], pt[v], marker, ms=5.5 if on else 4, mfc=face, mec=color, mew=1.3,
                    alpha=1.0 if on else 0.5, zorder=5)
    (x0, x1), (y0, y1) = _limits(model, paths, rot, (h, v))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(_LABELS[h], fontsize=8)
    ax.set_ylabel(_LABELS[v], fontsize=8)
    ax.set_aspect("equal")
    ax.grid(alpha=0.25)
    ax.tick_params(labelsize=7)


def _draw_3d(ax, model, paths, rot, highlight):
    mm = 1e3
    u, w = np.mgrid[0:2 * np.pi:30j, 0:np.pi:16j]
    r = model.radius * mm
    ax.plot_wireframe(r * np.cos(u) * np.sin(w), r * np.sin(u) * np.sin(w), r * np.cos(w), color="0.75",
                      lw=0.4)
    gaze = rot.apply([0.0, 1.0, 0.0]) * r * 1.45
    ax.plot([0, gaze[0]], [0, gaze[1]], [0, gaze[2]], "k-", lw=1.4)
    ax.text(*(gaze * 1.08), "gaze", fontsize=8)
    for name in MUSCLES:
        d = paths[name]
        on = highlight is None or name in highlight
        line = d["polyline"] * mm
        ax.plot(line[:, 0], line[:, 1], line[:, 2], "-", color=MUSCLE_COLORS[name], lw=2.2 if on else 0.9,
                alpha=1.0 if on else 0.45)
        ins = d["insertion"] * mm
        ax.scatter(*ins, color=MUSCLE_COLORS[name], s=14)
    ax.set_xlabel("x (temporal)", fontsize=8)
    ax.set_ylabel("y (anterior)", fontsize=8)
    ax.set_zlabel("z (superior)", fontsize=8)
    ax.set_box_aspect((1, 1.4, 0.9))
    ax.view_init(elev=24, azim=-35)
    ax.set_title("3-D view (from above, in front, temporal)", fontsize=9)
    ax.tick_params(labelsize=6)


def globe_figure(model, orientations: dict, path, *, highlight=None, title: str | None = None) -> Path:
    """Top, side and 3-D views of the globe and its muscles, one row per orientation.

    Args:
        model: the eye model.
        orientations: ``{row label: orientation}`` (Orientation, Rotation or Fick angles, deg).
        path: PNG file to write (folders are created).
        highlight: muscles drawn thick (e.g. the simulated set); the others thin. None: all thick.
        title: figure title (default names the anatomy and says "right eye").

    Returns:
        The path written.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    rows = list(orientations.items())
    fig = Figure(figsize=(15, 5.0 * len(rows) + 1.0), layout="constrained")
    subfigs = np.atleast_1d(fig.subfigures(len(rows), 1))
    reference = None
    for r, ((label, orientation), sub) in enumerate(zip(rows, subfigs)):
        o = as_orientation(orientation)
        paths = muscle_paths(model, o)
        rv = np.degrees(o.rotation.as_rotvec())
        sub.suptitle(f"{label}: rotation vector (x, y, z) = ({rv[0]:+.3f}°, {rv[1]:+.3f}°, {rv[2]:+.3f}°)"
                     + (f" (dotted: {rows[0][0]})" if reference is not None else ""), fontsize=10)
        for c, view in enumerate(("top", "side")):
            _draw_2d(sub.add_subplot(1, 3, c + 1), model, paths, o.rotation, view, highlight, reference)
        _draw_3d(sub.add_subplot(1, 3, 3, projection="3d"), model, paths, o.rotation, highlight)
        if r == 0:
            reference = paths
    handles = [Line2D([], [], color=MUSCLE_COLORS[m], lw=2.4, label=m) for m in MUSCLES]
    handles += [Line2D([], [], ls="", marker=mk, mfc=fc, mec="0.2", color="0.2", label=lab)
                for mk, fc, lab in (("s", "0.2", "origin"), ("^", "0.2", "pulley (SO: trochlea)"),
                                    ("o", "white", "tangent point (leaves the globe)"), ("o", "0.2", "insertion"))]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False, fontsize=9)
    if title is None:
        title = f"{model.name}, right eye: muscle paths (origin → pulley → tangent point → arc → insertion)"
    fig.suptitle(title, fontsize=12)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, dpi=100)
    log.info("wrote %s", path)
    return path
