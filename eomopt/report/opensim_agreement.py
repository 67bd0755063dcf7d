"""eomopt against OpenSim itself: lengths and moment arms of the UPAT models (``reports/opensim-agreement.md``).

For each bundled UPAT model (``upat-v1``, ``upat-v4``) and each wrap object OpenSim is
given — the published ``WrapEllipsoid`` with equal axes (``ellipsoid``), or a
``WrapSphere`` of the same radius (``sphere``, made by :func:`~eomopt.model.osim_edit.edit_osim`)
— eomopt reads the file (:func:`~eomopt.model.osim.read_osim`) and computes the path
lengths and the moment arms −∂l/∂q about the model's three coordinates on a grid of
orientations; OpenSim computes ``GeometryPath.getLength`` and ``computeMomentArm`` on the
same grid. The table gives the worst absolute difference per model, wrap and muscle.

OpenSim (``pip install opensim``) is optional at run time: when it imports, the
comparison is live; otherwise it is made against the stored reference that
``tools/opensim_reference.py`` wrote with OpenSim (``problems/opensim/reference/``, its
version in the header), and the report says which.

Call :func:`write_opensim_agreement` (``eomopt reproduce`` does) to write the Markdown
report, its CSV and its figure.
"""

from __future__ import annotations

import logging
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from eomopt.files import save_figure, write_csv, write_text_atomic
from eomopt.mechanics.paths import batch_geometry
from eomopt.model.muscles import MUSCLES
from eomopt.model.osim import OsimImport, read_osim
from eomopt.model.osim_edit import edit_osim
from eomopt.model.problem_file import PROBLEMS_DIR, resolve_problem
from eomopt.tables import OPENSIM_AGREEMENT, OPENSIM_REFERENCE

log = logging.getLogger(__name__)

#: The models and the wrap objects OpenSim is given.
MODELS = ("upat-v1", "upat-v4")
WRAPS = ("ellipsoid", "sphere")
#: The stored reference (OpenSim's numbers on GRID and LINES).
REFERENCE = PROBLEMS_DIR / "opensim" / "reference" / "upat-opensim.csv"

_ANGLES = np.arange(-30.0, 30.1, 10.0)
#: The comparison grid: Fick yaw and pitch −30…30° in 10° steps, roll −10, 0, 10° (147 orientations).
GRID_DEG = np.array([(y, p, r) for y in _ANGLES for p in _ANGLES for r in (-10.0, 0.0, 10.0)])
_LINE = np.arange(-30.0, 30.1, 2.5)
#: The figure's lines: horizontal gaze (yaw at pitch = roll = 0) and vertical gaze (pitch at yaw = roll = 0).
LINES_DEG = {"yaw": np.array([(a, 0.0, 0.0) for a in _LINE]), "pitch": np.array([(0.0, a, 0.0) for a in _LINE])}
_COLUMNS = ("length_m", "moment_arm_yaw_m", "moment_arm_pitch_m", "moment_arm_roll_m")


def opensim_version() -> str | None:
    """The installed OpenSim's version, or None when ``opensim`` does not import."""
    try:
        import opensim
    except Exception:  # ImportError, or a broken binary install
        return None
    return str(getattr(opensim, "__version__", "unknown"))


def prepare(model: str, wrap: str, folder, **edits) -> Path:
    """An OpenSim-4.6-loadable copy of a bundled UPAT file in ``folder`` (see :func:`edit_osim`).

    Args:
        model: ``upat-v1`` or ``upat-v4``.
        wrap: ``ellipsoid`` (the published wrap objects) or ``sphere`` (WrapSpheres).
        folder: where to write it.
        edits: further :func:`edit_osim` arguments (``radius``, ``move``).
    """
    src = resolve_problem(model)
    dst = Path(folder) / f"{model}-{wrap}.osim"
    return edit_osim(src, dst, for_opensim=True, sphere=wrap == "sphere", **edits)


def eomopt_geometry(imported: OsimImport, fick_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """eomopt's lengths (N, 6) and moment arms about the file's coordinates (N, 3, 6), in m.

    The coordinates are the Fick angles times their signs (:attr:`OsimImport.coordinate_signs`),
    so ∂l/∂q_k = s_k ∂l/∂(Fick angle k).
    """
    geo = batch_geometry(imported.model, np.asarray(fick_deg, dtype=float))
    return geo.lengths, geo.moment_arms * imported.coordinate_signs[None, :, None]


def opensim_geometry(path, imported: OsimImport, fick_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenSim's path lengths (N, 6) and ``computeMomentArm`` (N, 3, 6), in m, at Fick angles (deg).

    Args:
        path: an .osim file OpenSim can load (see :func:`prepare`).
        imported: eomopt's reading of the same model (muscle and coordinate names, signs).
        fick_deg: (N, 3) Fick yaw, pitch, roll (deg); each coordinate is set to
            angle / sign (rad).
    """
    import opensim

    opensim.Logger.setLevelString("error")  # no "[warning] Couldn't find file 'sclera.obj'" for the meshes
    model = opensim.Model(str(path))
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(name) for name, _ in imported.coordinates]
    muscles = [model.getMuscles().get(imported.muscle_names[m]).getGeometryPath() for m in MUSCLES]
    q = np.radians(np.asarray(fick_deg, dtype=float)) * imported.coordinate_signs[None, :]
    lengths = np.empty((len(q), 6))
    arms = np.empty((len(q), 3, 6))
    for n, row in enumerate(q):
        for c, v in zip(coords, row):
            c.setValue(state, float(v), False)
        model.assemble(state)
        model.realizePosition(state)
        for i, gp in enumerate(muscles):
            lengths[n, i] = gp.getLength(state)
            for k, c in enumerate(coords):
                arms[n, k, i] = gp.computeMomentArm(state, c)
    return lengths, arms


def _rows(model: str, wrap: str, fick_deg, lengths, arms) -> list[dict]:
    rows = []
    for n, (y, p, r) in enumerate(fick_deg):
        for i, m in enumerate(MUSCLES):
            rows.append({"model": model, "wrap": wrap, "yaw_deg": float(y), "pitch_deg": float(p),
                         "roll_deg": float(r), "muscle": m, "length_m": float(lengths[n, i]),
                         "moment_arm_yaw_m": float(arms[n, 0, i]), "moment_arm_pitch_m": float(arms[n, 1, i]),
                         "moment_arm_roll_m": float(arms[n, 2, i])})
    return rows


def _orientations(wrap: str) -> np.ndarray:
    """The grid, plus the figure's lines for the published (ellipsoid) files."""
    if wrap != "ellipsoid":
        return GRID_DEG
    rows = np.vstack([GRID_DEG, *LINES_DEG.values()])
    return np.unique(rows, axis=0)


def opensim_reference() -> pd.DataFrame:
    """OpenSim's numbers for every model and wrap on the grid (and lines): the opensim-reference table.

    Needs ``opensim``.
    """
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for model in MODELS:
            imported = read_osim(resolve_problem(model))
            for wrap in WRAPS:
                path = prepare(model, wrap, tmp)
                fick = _orientations(wrap)
                rows += _rows(model, wrap, fick, *opensim_geometry(path, imported, fick))
    return OPENSIM_REFERENCE.frame(rows)


def write_reference(path=REFERENCE) -> Path:
    """Write :func:`opensim_reference` to ``path`` with a provenance header (OpenSim version)."""
    import platform

    version = opensim_version()
    if version is None:
        raise RuntimeError("writing the OpenSim reference needs the opensim package (pip install opensim)")
    frame = opensim_reference()
    text = frame.to_csv(index=False, float_format="%.17g", lineterminator="\n")
    header = (f"# OpenSim {version} (pip package opensim), Python {platform.python_version()}: "
              "GeometryPath.getLength and computeMomentArm of the bundled UPAT models, published wrap "
              "objects (ellipsoid) and WrapSpheres of the same radius (sphere). Written by "
              "tools/opensim_reference.py; angles are the models' coordinates (= Fick yaw, pitch, roll) in deg.\n")
    return write_text_atomic(path, header + text)


def read_reference(path=REFERENCE) -> tuple[pd.DataFrame, str]:
    """The stored reference table and the OpenSim version its header names."""
    path = Path(path)
    with open(path, encoding="utf-8") as fh:
        header = fh.readline()
    version = header.split("OpenSim ", 1)[1].split(" ", 1)[0] if header.startswith("# OpenSim ") else "unknown"
    frame = pd.read_csv(path, comment="#")
    return OPENSIM_REFERENCE.validate(frame), version


def _ordered(frame: pd.DataFrame) -> pd.DataFrame:
    """Rows sorted by model, wrap and orientation, muscles in the order LR, MR, SR, IR, SO, IO."""
    order = frame["muscle"].map({m: i for i, m in enumerate(MUSCLES)})
    keys = ["model", "wrap", "yaw_deg", "pitch_deg", "roll_deg"]
    return frame.assign(_m=order).sort_values(keys + ["_m"], kind="stable").drop(columns="_m").reset_index(drop=True)


@dataclass(frozen=True)
class Agreement:
    """eomopt against OpenSim.

    Attributes:
        table: worst differences per model, wrap and muscle (the opensim-agreement table).
        opensim: OpenSim's numbers used (the opensim-reference table).
        eomopt: eomopt's numbers on the same rows (same columns).
        version: the OpenSim version.
        live: True when OpenSim ran now, False when the stored reference was used.
    """

    table: pd.DataFrame
    opensim: pd.DataFrame
    eomopt: pd.DataFrame
    version: str
    live: bool

    @property
    def source(self) -> str:
        return (f"OpenSim {self.version}, live" if self.live
                else f"OpenSim {self.version}, stored reference ({REFERENCE.parent.name}/{REFERENCE.name})")


def compute_agreement(live: bool | None = None) -> Agreement:
    """Compare eomopt with OpenSim on the grid for every model and wrap.

    Args:
        live: True: run OpenSim now (raises if it does not import); False: use the stored
            reference; None (default): live when ``opensim`` imports, else stored.
    """
    version = opensim_version()
    if live is None:
        live = version is not None
    if live:
        if version is None:
            raise RuntimeError("a live comparison needs the opensim package (pip install opensim)")
        ref = opensim_reference()
    else:
        ref, version = read_reference()
    ref = _ordered(ref)
    ours, rows = [], []
    for model in MODELS:
        imported = read_osim(resolve_problem(model))
        for wrap in WRAPS:
            sub = ref[(ref["model"] == model) & (ref["wrap"] == wrap)]
            if len(sub) == 0 or len(sub) % 6:
                raise RuntimeError(f"the OpenSim reference has no complete rows for {model} / {wrap}")
            fick = sub[["yaw_deg", "pitch_deg", "roll_deg"]].to_numpy()[::6]
            lengths, arms = eomopt_geometry(imported, fick)
            mine = pd.DataFrame(_rows(model, wrap, fick, lengths, arms))
            ours.append(mine)
            diff = np.abs(mine[list(_COLUMNS)].to_numpy() - sub[list(_COLUMNS)].to_numpy())
            for i, m in enumerate(MUSCLES):
                d = diff[i::6]
                rows.append({"model": model, "wrap": wrap, "muscle": m, "orientations": int(len(d)),
                             "max_length_diff_m": float(d[:, 0].max()), "max_moment_arm_diff_m": float(d[:, 1:].max()),
                             "opensim": f"{version} {'live' if live else 'stored'}"})
    return Agreement(OPENSIM_AGREEMENT.frame(rows), ref.reset_index(drop=True),
                     pd.concat(ours, ignore_index=True), version, bool(live))


def projection_change(model: str = "upat-v1") -> pd.DataFrame:
    """What OpenSim's WrapSphere path changes against the old projection of the insertion onto the sphere.

    Largest |Δ length| and |Δ moment arm| (m) per muscle on :data:`GRID_DEG` between
    ``wrap_mode = "sphere"`` (the insertion where it is) and ``wrap_mode = "insertion"``
    with the same wrap radius (the insertion projected radially onto the sphere).
    """
    m = read_osim(resolve_problem(model)).model
    old = m.replace(wrap_mode="insertion", muscles=tuple(mu.moved(wrap_centre=None) for mu in m.muscles))
    a, b = batch_geometry(m, GRID_DEG), batch_geometry(old, GRID_DEG)
    return pd.DataFrame({
        "muscle": list(MUSCLES),
        "insertion_radius_mm": np.linalg.norm(m.points("insertion"), axis=1) * 1e3,
        "max_length_diff_m": np.abs(a.lengths - b.lengths).max(axis=0),
        "max_moment_arm_diff_m": np.abs(a.moment_arms - b.moment_arms).max(axis=(0, 1)),
        "max_moment_arm_rel": (np.abs(a.moment_arms - b.moment_arms) / np.maximum(
            np.linalg.norm(a.moment_arms, axis=1, keepdims=True), 1e-300)).max(axis=(0, 1)),
    })


def agreement_figure(result: Agreement, path, *, model: str = "upat-v1", wrap: str = "ellipsoid") -> Path:
    """Moment arms against gaze angle, eomopt (lines) and OpenSim (dots), horizontal and vertical gaze."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from eomopt.report.figures import MUSCLE_COLORS

    fig = Figure(figsize=(11, 4.6), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    for ax, (coord, line) in zip(axes, LINES_DEG.items()):
        k = ("yaw", "pitch").index(coord)
        for frame, style in ((result.eomopt, "line"), (result.opensim, "dots")):
            sel = frame[(frame["model"] == model) & (frame["wrap"] == wrap)]
            for m in MUSCLES:
                rows = sel[sel["muscle"] == m].set_index(["yaw_deg", "pitch_deg", "roll_deg"])
                pts = rows.loc[[tuple(r) for r in line]]
                x = line[:, k]
                y = pts[f"moment_arm_{coord}_m"].to_numpy() * 1e3
                if style == "line":
                    ax.plot(x, y, color=MUSCLE_COLORS[m], lw=1.6, label=f"{m} eomopt")
                else:
                    ax.plot(x, y, "o", color=MUSCLE_COLORS[m], ms=3.5, mfc="none", label=f"{m} OpenSim")
        ax.axhline(0, color="0.7", lw=0.8)
        ax.set_xlabel(f"{coord} (deg; {'+ = adduction' if coord == 'yaw' else '+ = elevation'})")
        ax.set_ylabel(f"moment arm −∂l/∂{coord} (mm)")
        ax.set_title(f"{'horizontal' if coord == 'yaw' else 'vertical'} gaze, other angles 0")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, ncol=2, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.suptitle(f"{model} ({wrap} in OpenSim): eomopt (lines) and {result.source} (circles)", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, dpi=110)
    return path


#: Differences below this (m) are at the level of rounding and are reported as "< 1e-12"
#: (in the CSV as 1e-12), so that the report does not change with the machine's last digits.
RESOLUTION_M = 1e-12


def _fmt(v: float) -> str:
    return f"< {RESOLUTION_M:.0e}" if v < RESOLUTION_M else f"{v:.1e}"


def _stable(values: np.ndarray) -> np.ndarray:
    """Two significant digits, at least RESOLUTION_M."""
    v = np.maximum(np.asarray(values, dtype=float), RESOLUTION_M)
    return np.array([float(f"{x:.1e}") for x in v])


def write_opensim_agreement(out_dir="reports", *, live: bool | None = None) -> tuple[str, list[Path]]:
    """Write ``opensim-agreement.md``, ``opensim-agreement.csv`` and ``figures/opensim-moment-arms.png``.

    Args:
        out_dir: the reports folder.
        live: see :func:`compute_agreement` (default: live when OpenSim imports).

    Returns:
        (a one-paragraph summary in Markdown for REPORT.md, the files written).
    """
    out = Path(out_dir)
    result = compute_agreement(live)
    table = result.table.assign(max_length_diff_m=_stable(result.table["max_length_diff_m"]),
                                max_moment_arm_diff_m=_stable(result.table["max_moment_arm_diff_m"]))
    csv = write_csv(OPENSIM_AGREEMENT.validate(table), out / "opensim-agreement.csv")
    png = agreement_figure(result, out / "figures" / "opensim-moment-arms.png")
    t = result.table
    worst = {w: (t[t["wrap"] == w]["max_length_diff_m"].max(), t[t["wrap"] == w]["max_moment_arm_diff_m"].max())
             for w in WRAPS}
    wide = t.pivot_table(index=["model", "wrap"], columns="muscle", values=["max_length_diff_m",
                                                                          "max_moment_arm_diff_m"])
    lines = [
        "# eomopt against OpenSim: lengths and moment arms of the UPAT eye models", "",
        f"Compared with **{result.source}**"
        + ("" if result.live else " — `opensim` does not import here; install it (`pip install opensim`) for a "
           "live comparison") + ".", "",
        "eomopt reads each bundled OpenSim file itself (`eomopt.load_problem(\"upat-v1\")`, no OpenSim needed) and "
        "computes the path lengths and the moment arms −∂l/∂q about the model's coordinates (yaw = "
        "r_eye_add_abd, pitch = r_eye_sup_inf, roll = r_eye_inc_exc); OpenSim computes "
        "`GeometryPath.getLength` and `computeMomentArm` on the same file. Grid: yaw and pitch −30…30° in "
        f"10° steps, roll −10, 0, 10° ({len(GRID_DEG)} orientations; the published files also on the "
        "figure's lines, 2.5° steps). `ellipsoid`: OpenSim wraps over the published `WrapEllipsoid` with "
        "equal axes (12 mm); `sphere`: over a `WrapSphere` of the same radius. eomopt wraps over the "
        "sphere in both cases.", "",
        "| model | OpenSim wrap | | " + " | ".join(MUSCLES) + " |", "|---|---|---|" + "---|" * 6,
    ]
    for (model, wrap), row in wide.iterrows():
        lines.append(f"| {model} | {wrap} | max abs Δ length (m) | "
                     + " | ".join(_fmt(row[("max_length_diff_m", m)]) for m in MUSCLES) + " |")
        lines.append("| | | max abs Δ moment arm (m) | "
                     + " | ".join(_fmt(row[("max_moment_arm_diff_m", m)]) for m in MUSCLES) + " |")
    proj = projection_change()
    lines += [
        "", f"Worst over all muscles: with a `WrapSphere`, {_fmt(worst['sphere'][0])} m in length and "
        f"{_fmt(worst['sphere'][1])} m in moment arm; with the published `WrapEllipsoid`, "
        f"{_fmt(worst['ellipsoid'][0])} m and {_fmt(worst['ellipsoid'][1])} m — OpenSim's ellipsoid algorithm is "
        "itself only about that close to the exact path over a sphere.", "",
        f"![moment arms against gaze angle](figures/{png.name})", "",
        "## What OpenSim's sphere path changes against the old projection", "",
        "Before eomopt followed OpenSim's `WrapSphere`, it took an insertion off the sphere radially onto it. "
        "The UPAT insertions lie 0–1 mm outside their 12 mm sphere; on the same grid the difference between "
        "the two paths (upat-v1) is:", "",
        "| muscle | insertion radius (mm) | max abs Δ length (m) | max abs Δ moment arm (m) | max relative Δ moment arm |",
        "|---|---|---|---|---|",
        *(f"| {r.muscle} | {r.insertion_radius_mm:.3f} | {_fmt(r.max_length_diff_m)} | "
          f"{_fmt(r.max_moment_arm_diff_m)} | {r.max_moment_arm_rel:.1%} |" for r in proj.itertuples()),
        "", f"Table: [{csv.name}]({csv.name}).", "",
    ]
    md = write_text_atomic(out / "opensim-agreement.md", "\n".join(lines))
    summary = (f"eomopt's lengths and moment arms of the UPAT OpenSim models against {result.source}: worst "
               f"{_fmt(worst['sphere'][0])} m / {_fmt(worst['sphere'][1])} m with a WrapSphere, "
               f"{_fmt(worst['ellipsoid'][0])} m / {_fmt(worst['ellipsoid'][1])} m with the published "
               f"WrapEllipsoid: [opensim-agreement.md](opensim-agreement.md).")
    return summary, [md, csv, png]
