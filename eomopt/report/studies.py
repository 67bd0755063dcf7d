"""Tables and figures of the bundled sweep studies (problems/sweeps/*.toml).

* Gaze field (search task, ``rows = "summary"``): heat maps over (yaw, pitch) of the best
  minimal set of each motion (lowest l2 cost), with the paper's Table 4 set marked where it
  is best (hatched) and where it balances (dot), and of the best set's margin, with the
  boundaries between best sets drawn; a short Markdown table per motion and the full table
  as CSV. :func:`gaze_field_report`.
* Anatomical robustness (search task on perturbed anatomies): for each problem, motion
  and minimal set, the probability that the set balances the motion over the perturbed
  samples, with a 95 % Wilson interval (:func:`scipy.stats.binomtest`); a short table of
  the paper's set and the most robust set per motion, the full table as CSV, and a plot
  that marks the paper's set. :func:`robustness_report`. For the population sweep (10⁵
  anatomies, summary rows read in pieces): P(the paper's Table 4 set balances) per motion
  with its interval, a small table and a figure. :func:`population_report`.
* Formulation comparison (solve task, every formulation × installed solver): success
  rate, median and worst solve time, worst recomputed residual and bound violation,
  deviation from the reference solver's forces, support size; a short table per
  formulation and the full benchmark-style table as CSV, stating tolerances and solver
  settings. :func:`formulation_report`.

Every function reads the sweep's CSV (and its ``.timing.csv`` sidecar where times are
needed) and returns Markdown; figures are PNG files drawn with matplotlib's object API
(imported inside the functions; importing this module changes no global state). Axes are
those of the right eye (docs/conventions.md): gaze yaw + = adduction (towards the nose),
pitch + = up; the maps are drawn in those angles, not as seen by an observer facing the eye.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from eomopt.analysis.proportions import CONFIDENCE, proportion_text, wilson_interval
from eomopt.files import save_figure
from eomopt.formulations.closed_form import table4_active
from eomopt.mechanics.motions import MOTIONS
from eomopt.model.muscles import subset_label
from eomopt.tables import FORCE_COLUMNS

log = logging.getLogger(__name__)

#: Reference solver of each formulation kind in the formulation comparison.
REFERENCE_SOLVER = {"qp": "clarabel", "lp": "clarabel", "miqp": "scip", "milp": "highs", "closed-form": "numpy"}
#: Gaze-map axis labels (right eye).
YAW_LABEL = "gaze yaw (deg; + = adduction, towards the nose)"
PITCH_LABEL = "gaze pitch (deg; + = up)"


def paper_set(motion: str) -> str:
    """The paper's Table 4 set of a primitive motion (canonical label), '' for other targets."""
    return subset_label(table4_active(motion)) if motion in MOTIONS else ""


def read_sweep(path) -> pd.DataFrame:
    """Read a sweep CSV: empty fields are NaN in numeric columns and '' in text columns."""
    frame = pd.read_csv(path, keep_default_na=False, na_values=[""])
    for col in frame.columns:
        if frame[col].dtype == object:
            frame[col] = frame[col].fillna("")
    return frame


def _md_table(frame: pd.DataFrame) -> str:
    """A GitHub Markdown table of a DataFrame (values already formatted as text)."""
    cols = list(frame.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for _, row in frame.iterrows():
        lines.append("| " + " | ".join(str(row[c]) for c in cols) + " |")
    return "\n".join(lines)


def _motions_in(frame) -> list[str]:
    present = list(dict.fromkeys(frame["motion"]))
    return [m for m in MOTIONS if m in present] + [m for m in present if m not in MOTIONS]


# --- gaze field -----------------------------------------------------------------------------
def _grid(sub: pd.DataFrame, value: str):
    yaws = np.sort(sub["yaw_deg"].unique())
    pitches = np.sort(sub["pitch_deg"].unique())
    table = sub.pivot_table(index="pitch_deg", columns="yaw_deg", values=value, aggfunc="first")
    table = table.reindex(index=pitches, columns=yaws)
    return yaws, pitches, table



#: tab10, then shades of tab20b, tab20c, Set1 and Dark2 each ≥ 0.25 (RGB) from every colour before it.
_PALETTE = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
    "#393b79", "#9c9ede", "#b5cf6b", "#e7cb94", "#d6616b", "#c6dbef", "#74c476", "#ffff33", "#1b9e77", "#e7298a",
)
#: Number of distinct colours of :func:`set_palette`.
PALETTE_SIZE = len(_PALETTE)


def set_palette(n: int) -> list[str]:
    """``n`` distinct colours for the best-set map: tab10's ten hues, then ten more distinct shades.

    (Resampling tab20 evenly gave two sets a dark and a light shade of one hue.) Every two
    of the first :data:`PALETTE_SIZE` colours differ by ≥ 0.25 in RGB (tests check it);
    beyond that the colours repeat.
    """
    return [_PALETTE[i % len(_PALETTE)] for i in range(max(n, 1))]


def _label_gaze_axes(ax, motion: str, what: str = ""):
    """Title and gaze-angle labels of one heat-map panel (``what``: what the colours show, if not the best set)."""
    head = f"{motion}: {what}" if what else motion
    ax.set_title(f"{head} (Table 4: {paper_set(motion)})" if paper_set(motion) else head, fontsize=10)
    ax.set_xlabel(YAW_LABEL, fontsize=8)
    ax.set_ylabel(PITCH_LABEL, fontsize=8)


def _hide_unused(axes, used: int):
    """Switch off the panels of a grid beyond the first ``used``."""
    for ax in list(axes.flat)[used:]:
        ax.axis("off")

def _boundaries(ax, codes: np.ndarray, yaws, pitches, **style):
    """Draw the cell edges between neighbouring gazes with different best sets."""
    dy = (yaws[1] - yaws[0]) if len(yaws) > 1 else 1.0
    dp = (pitches[1] - pitches[0]) if len(pitches) > 1 else 1.0
    for i in range(codes.shape[0]):
        for j in range(codes.shape[1]):
            if j + 1 < codes.shape[1] and codes[i, j] != codes[i, j + 1]:
                x = yaws[j] + dy / 2
                ax.plot([x, x], [pitches[i] - dp / 2, pitches[i] + dp / 2], **style)
            if i + 1 < codes.shape[0] and codes[i, j] != codes[i + 1, j]:
                y = pitches[i] + dp / 2
                ax.plot([yaws[j] - dy / 2, yaws[j] + dy / 2], [y, y], **style)


def _paper_marks(ax, sub: pd.DataFrame, motion: str, yaws, pitches):
    """Hatch the gazes where Table 4's set is the best set; dot those where it balances but is not best."""
    from matplotlib.patches import Rectangle

    target = paper_set(motion)
    if not target:
        return
    dy = (yaws[1] - yaws[0]) if len(yaws) > 1 else 1.0
    dp = (pitches[1] - pitches[0]) if len(pitches) > 1 else 1.0
    for _, row in sub.iterrows():
        balanced = target in str(row["balanced_sets"]).split(";")
        if row["best_set"] == target:
            ax.add_patch(Rectangle((row["yaw_deg"] - dy / 2, row["pitch_deg"] - dp / 2), dy, dp, fill=False,
                                   hatch="///", edgecolor="k", lw=0))
        elif balanced:
            ax.plot(row["yaw_deg"], row["pitch_deg"], "o", ms=2.2, color="k")


def _extent(yaws, pitches):
    dy = (yaws[1] - yaws[0]) if len(yaws) > 1 else 1.0
    dp = (pitches[1] - pitches[0]) if len(pitches) > 1 else 1.0
    return [yaws[0] - dy / 2, yaws[-1] + dy / 2, pitches[0] - dp / 2, pitches[-1] + dp / 2]


def gaze_field_figures(frame: pd.DataFrame, folder, *, stem: str = "gaze-field") -> list[Path]:
    """Heat maps of the best set and of its margin, one PNG each per problem.

    Args:
        frame: the gaze-field sweep table (search task, summary rows).
        folder: where to write ``{stem}-{problem}-best-set.png`` and ``…-margin.png``.
        stem: file name prefix.
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for problem, pframe in frame.groupby("problem", sort=False):
        motions = _motions_in(pframe)
        ncols = min(3, len(motions))
        nrows = int(np.ceil(len(motions) / ncols))
        # best set: one categorical colour per set, shared by every panel
        sets = sorted(s for s in pframe["best_set"].unique() if s)
        codes = {s: i for i, s in enumerate(sets)}
        cmap = ListedColormap(set_palette(len(sets))).with_extremes(bad="white")
        norm = BoundaryNorm(np.arange(-0.5, max(len(sets), 1) + 0.5), cmap.N)
        fig = Figure(figsize=(4.8 * ncols, 4.9 * nrows + 1.8), layout="constrained")
        fig.get_layout_engine().set(h_pad=0.12, hspace=0.04)
        axes = np.atleast_2d(fig.subplots(nrows, ncols, squeeze=False))
        grids = {}
        for ax, motion in zip(axes.flat, motions):
            sub = pframe[pframe["motion"] == motion].copy()
            sub["code"] = [codes.get(s, np.nan) for s in sub["best_set"]]
            yaws, pitches, table = _grid(sub, "code")
            grids[motion] = (yaws, pitches, table.to_numpy(dtype=float))
            ax.imshow(np.ma.masked_invalid(grids[motion][2]), origin="lower", cmap=cmap, norm=norm,
                      extent=_extent(yaws, pitches), aspect="equal", interpolation="nearest")
            _paper_marks(ax, sub, motion, yaws, pitches)
            _label_gaze_axes(ax, motion)
        _hide_unused(axes, len(motions))
        handles = [Patch(color=cmap(codes[s]), label=s) for s in sets]
        handles += [Patch(facecolor="white", edgecolor="k", hatch="///", label="Table 4's set is the best set"),
                    Line2D([], [], ls="", marker="o", ms=3, color="k", label="Table 4's set balances (not best)")]
        fig.legend(handles=handles, loc="outside lower center", ncol=min(6, len(handles)), frameon=False,
                   title="best minimal set (lowest l2 cost); white: no set balances", fontsize=9)
        fig.suptitle(f"{problem}, right eye: best minimal muscle set over the gaze field (Listing's law)")
        path = folder / f"{stem}-{problem}-best-set.png"
        save_figure(fig, path, dpi=100)
        paths.append(path)

        fig = Figure(figsize=(4.8 * ncols, 4.3 * nrows + 0.8), layout="constrained")
        axes = np.atleast_2d(fig.subplots(nrows, ncols, squeeze=False))
        finite = pframe["best_margin"].replace([np.inf, -np.inf], np.nan)
        vmax = float(np.nanmax(finite)) if finite.notna().any() else 1.0
        image = None
        for ax, motion in zip(axes.flat, motions):
            sub = pframe[pframe["motion"] == motion]
            yaws, pitches, table = _grid(sub, "best_margin")
            image = ax.imshow(table.to_numpy(dtype=float), origin="lower", cmap="viridis", vmin=0, vmax=vmax,
                              extent=_extent(yaws, pitches), aspect="equal", interpolation="nearest")
            _boundaries(ax, grids[motion][2], yaws, pitches, color="w", lw=1.6)
            _label_gaze_axes(ax, motion, "margin of the best set")
        _hide_unused(axes, len(motions))
        if image is not None:
            fig.colorbar(image, ax=axes, shrink=0.8,
                         label="margin of the best set (distance of T to the boundary of its cone / |T|)")
        fig.suptitle(f"{problem}, right eye: balance margin of the best minimal set (white lines: where the best "
                     "set changes)")
        path = folder / f"{stem}-{problem}-margin.png"
        save_figure(fig, path, dpi=100)
        paths.append(path)
    return paths


def gaze_field_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Per (problem, motion, best set): share of the field where it is best and its margins."""
    rows = []
    for (problem, motion), sub in frame.groupby(["problem", "motion"], sort=False):
        n = len(sub)
        for best, grp in sub.groupby("best_set"):
            rows.append({
                "problem": problem, "motion": motion, "best set": best or "(none balances)",
                "share of field [95% CI]": proportion_text(len(grp), n, percent=True), "gazes": len(grp),
                "margin min": f"{grp['best_margin'].min():.3g}", "margin median": f"{grp['best_margin'].median():.3g}",
                "l2 cost median (mN²)": f"{grp['best_cost_l2'].median() * 1e6:.3g}",
            })
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    order = {m: i for i, m in enumerate(MOTIONS)}
    out["_m"] = out["motion"].map(order)
    out["_g"] = -out["gazes"]
    return out.sort_values(["problem", "_m", "_g", "best set"]).drop(columns=["_m", "_g"])


def gaze_field_summary(frame: pd.DataFrame) -> pd.DataFrame:
    """Per (problem, motion): where the paper's Table 4 set is best and balances, and the most common best set."""
    rows = []
    for (problem, motion), sub in frame.groupby(["problem", "motion"], sort=False):
        target = paper_set(motion)
        n = len(sub)
        counts = sub["best_set"].replace("", "(none balances)").value_counts()
        best_k = int((sub["best_set"] == target).sum()) if target else 0
        bal_k = int(sub["balanced_sets"].map(lambda s: target in str(s).split(";")).sum()) if target else 0
        rows.append({"problem": problem, "motion": motion, "Table 4 set": target or "—",
                     "Table 4 set best at [95% CI]": proportion_text(best_k, n, percent=True) if target else "—",
                     "Table 4 set balances at [95% CI]": proportion_text(bal_k, n, percent=True) if target else "—",
                     "most common best set [95% CI]": f"{counts.index[0]} "
                                                      f"({proportion_text(int(counts.iloc[0]), n, percent=True)})",
                     "best sets": len(counts), "gazes": n})
    return pd.DataFrame(rows)


def gaze_field_report(csv, folder, *, stem="gaze-field", link=lambda p: p.name) -> tuple[str, list[Path]]:
    """Markdown section, figures and the full table (CSV) of the gaze-field study."""
    from eomopt.files import write_csv

    frame = read_sweep(csv)
    figures = gaze_field_figures(frame, folder, stem=stem)
    table_csv = write_csv(gaze_field_table(frame), Path(folder) / f"{stem}-best-sets.csv")
    yaws, pitches = np.sort(frame["yaw_deg"].unique()), np.sort(frame["pitch_deg"].unique())
    n_fail = int((frame["status"] != "ok").sum())
    lines = [
        f"Gaze yaw {yaws[0]:g}…{yaws[-1]:g}° and pitch {pitches[0]:g}…{pitches[-1]:g}° "
        f"({len(yaws)}×{len(pitches)} gazes, Listing's-law torsion, right eye), {frame['motion'].nunique()} motions, "
        f"{len(frame)} searches ({n_fail} with a failed subset). *Best set*: the minimal balancing set with the "
        "lowest l2 cost ‖F‖²; *margin*: distance of the target torque from the boundary of the set's cone of "
        "torques, relative to |T| (eomopt.analysis.search). Shares of the field carry a "
        f"{CONFIDENCE:.0%} Wilson interval, treating the {len(yaws) * len(pitches)} grid gazes as a sample of the "
        "field (the grid is regular, not random: the interval is a guide to what the grid's resolution can "
        "tell). Where each set is best, with its margins and costs: "
        f"[{table_csv.name}]({link(table_csv)}).",
        "",
        _md_table(gaze_field_summary(frame)),
        "",
    ]
    captions = {"best-set": "Best minimal set at each gaze (colour); hatched where it is the paper's Table 4 set, a "
                            "dot where Table 4's set balances without being the cheapest. Right eye; axes are gaze "
                            "angles (yaw + = adduction, pitch + = up).",
                "margin": "Torque margin of the best set at each gaze (the set the best-set map shows there, "
                          "not Table 4's, whose set each panel title names for reference); white lines separate "
                          "regions with different best sets. A margin near 0 means a small error of the torque or "
                          "the geometry breaks the set."}
    for p in figures:
        kind = "best-set" if p.stem.endswith("best-set") else "margin"
        lines += [f"![{p.stem}]({link(p)})", "", f"*{captions[kind]}*", ""]
    return "\n".join(lines), [table_csv, *figures]


def gaze_field_findings(frame: pd.DataFrame) -> list[str]:
    """One sentence per problem: where the paper's sets are best and balance over the field."""
    out = []
    for problem, sub in gaze_field_summary(frame).groupby("problem", sort=False):
        parts = [f"{r['motion']} {r['Table 4 set']} best at {r['Table 4 set best at [95% CI]']}, balances at "
                 f"{r['Table 4 set balances at [95% CI]']}" for _, r in sub.iterrows()]
        out.append(f"{problem}: " + "; ".join(parts))
    return out


# --- robustness ------------------------------------------------------------------------------
def robustness_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Probability that each minimal set balances each motion over the perturbed anatomies.

    Sets listed: every set that is minimal for the nominal anatomy (sample 0) or for at
    least one perturbed sample, and the paper's Table 4 set of the motion always (with its
    count, possibly 0, and the interval of that count: a zero is "at most the upper
    bound", not "never"). Samples whose perturbed anatomy is invalid, or whose
    search failed, are excluded from n and counted in ``excluded``.

    Returns:
        One row per (problem, motion, set): ``n``, ``balanced`` (count), ``p_balanced``,
        ``ci_low``, ``ci_high``, ``p_minimal``, ``nominal_minimal``, ``excluded``.
    """
    rows = []
    for (problem, motion), sub in frame.groupby(["problem", "motion"], sort=False):
        nominal = sub[sub["sample"] == 0]
        nominal_sets = set(nominal["minimal_sets"].iloc[0].split(";")) - {""} if len(nominal) else set()
        perturbed = sub[sub["sample"] > 0]
        valid = perturbed[perturbed["status"] == "ok"]
        n = len(valid)
        balanced = [set(s.split(";")) - {""} for s in valid["balanced_sets"]]
        minimal = [set(s.split(";")) - {""} for s in valid["minimal_sets"]]
        candidates = nominal_sets.union(*minimal) if minimal else set(nominal_sets)
        if paper_set(motion):
            candidates.add(paper_set(motion))
        for s in candidates:
            k = sum(s in b for b in balanced)
            lo, hi = wilson_interval(k, n)
            rows.append({
                "problem": problem, "motion": motion, "set": s, "n": n, "balanced": k,
                "p_balanced": k / n if n else float("nan"), "ci_low": lo, "ci_high": hi,
                "p_minimal": sum(s in m for m in minimal) / n if n else float("nan"),
                "nominal_minimal": s in nominal_sets, "excluded": len(perturbed) - n,
            })
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    order = {m: i for i, m in enumerate(MOTIONS)}
    out["_m"] = out["motion"].map(order)
    return out.sort_values(["problem", "_m", "p_balanced", "set"], ascending=[True, True, False, True]) \
        .drop(columns="_m").reset_index(drop=True)


def robustness_figure(table: pd.DataFrame, path, *, min_p: float = 0.0, sigma_mm: float | None = None) -> Path:
    """One panel per motion: P(set balances) with its Wilson interval, one colour per problem.

    The paper's Table 4 set of each motion is labelled "(Table 4)" and drawn with a black edge.
    """
    import matplotlib
    from matplotlib.figure import Figure

    motions = [m for m in MOTIONS if m in set(table["motion"])]
    problems = list(dict.fromkeys(table["problem"]))
    colors = {p: matplotlib.colormaps["tab10"](i) for i, p in enumerate(problems)}
    fig = Figure(figsize=(16, 10.5), layout="constrained")
    axes = fig.subplots(2, 3, squeeze=False)
    for ax, motion in zip(axes.flat, motions):
        target = paper_set(motion)
        sub = table[(table["motion"] == motion) & ((table["p_balanced"] >= min_p) | table["nominal_minimal"]
                                                   | (table["set"] == target))]
        sets = sorted(sub["set"].unique(), key=lambda s: -sub.loc[sub["set"] == s, "p_balanced"].max())
        y = np.arange(len(sets))
        h = 0.8 / max(len(problems), 1)
        for j, problem in enumerate(problems):
            ps = sub[sub["problem"] == problem].set_index("set")
            vals = np.array([ps["p_balanced"].get(s, np.nan) for s in sets], dtype=float)
            lo = np.array([ps["ci_low"].get(s, np.nan) for s in sets], dtype=float)
            hi = np.array([ps["ci_high"].get(s, np.nan) for s in sets], dtype=float)
            yy = y + (j - (len(problems) - 1) / 2) * h
            ax.barh(yy, vals, height=h, color=colors[problem],
                    xerr=np.vstack([vals - lo, hi - vals]), capsize=2, label=problem, error_kw={"elinewidth": 0.8},
                    edgecolor=["k" if s == target else "none" for s in sets], linewidth=1.2)
            # a zero bar has no width: mark it (and its interval stays drawn); an absent set says so
            for v, u, yk in zip(vals, hi, yy):
                if np.isnan(v):
                    ax.text(0.005, yk, "– not minimal in any sample", va="center", fontsize=6, color="0.35")
                elif v == 0:
                    ax.plot([0], [yk], marker="D", ms=3.5, color=colors[problem], mec="k", mew=0.6, zorder=4,
                            clip_on=False)
                    ax.text(u + 0.01, yk, f"0 (≤ {u:.2f})", va="center", fontsize=7, color="0.15")
        ax.set_yticks(y, [f"{s} (Table 4)" if s == target else s for s in sets], fontsize=8)
        for tick, s in zip(ax.get_yticklabels(), sets):
            if s == target:
                tick.set_fontweight("bold")
        ax.invert_yaxis()
        ax.set_xlim(0, 1.02)
        ax.set_xlabel(f"P(set balances the motion), {CONFIDENCE:.0%} Wilson interval", fontsize=9)
        ax.set_title(motion)
    for ax in list(axes.flat)[len(motions):]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(problems), title="anatomy", frameon=False)
    n = int(table["n"].max()) if len(table) else 0
    sigma = f"σ = {sigma_mm:g} mm on every origin, pulley and insertion coordinate, " if sigma_mm is not None else ""
    fig.suptitle(f"Robustness of the minimal muscle sets to anatomical noise\n({sigma}n = {n} valid samples per "
                 "anatomy; bold, black edge: the paper's Table 4 set; ◆ 0 (≤ upper bound): balances in no sample)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, dpi=100)
    return path


def robustness_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per (problem, motion): P(balances) of the paper's Table 4 set and of the most robust nominal minimal set."""
    rows = []
    for (problem, motion), sub in table.groupby(["problem", "motion"], sort=False):
        target = paper_set(motion)
        paper = sub[sub["set"] == target]
        nominal = sub[sub["nominal_minimal"]].sort_values(["p_balanced", "set"], ascending=[False, True])
        n = int(sub["n"].max())
        ci = lambda r: proportion_text(int(r["balanced"]), int(r["n"]))  # noqa: E731
        rows.append({
            "problem": problem, "motion": motion, "Table 4 set": target,
            "P(Table 4 set balances) [95% CI]": (ci(paper.iloc[0]) + (" (minimal in no sample)"
                                                                     if paper.iloc[0]["p_minimal"] == 0 else ""))
            if len(paper) else "—",
            "Table 4 set minimal for the nominal anatomy": "yes" if len(paper) and paper.iloc[0]["nominal_minimal"]
            else "no",
            "most robust nominal minimal set": (f"{nominal.iloc[0]['set']}: {ci(nominal.iloc[0])}" if len(nominal)
                                                else "none"),
            "n": n, "excluded": int(sub["excluded"].max())})
    return pd.DataFrame(rows)


def robustness_report(csv, folder, *, stem="robustness", link=lambda p: p.name) -> tuple[str, list[Path]]:
    """Markdown section, table CSV and figure of the robustness study."""
    frame = read_sweep(csv)
    table = robustness_table(frame)
    folder = Path(folder)
    from eomopt.files import write_csv

    table_csv = write_csv(table, folder / f"{stem}-probabilities.csv")
    sigma = frame.loc[frame["sample"] > 0, "sigma_mm"]
    sigma_mm = float(sigma.iloc[0]) if len(sigma) else 0.0
    figure = robustness_figure(table, folder / f"{stem}.png", sigma_mm=sigma_mm)
    n_samples = int(frame["sample"].max())
    excluded = frame[(frame["sample"] > 0) & (frame["status"] != "ok")]
    lines = [
        f"{n_samples} perturbed anatomies per problem (σ = {sigma_mm:g} mm on every origin, pulley and insertion "
        "coordinate, seeded), six motions at primary position. For each set: the probability that it still "
        f"balances the motion, with a {CONFIDENCE:.0%} Wilson interval (n = valid samples). {len(excluded)} sample "
        "searches were excluded (perturbed anatomy invalid, e.g. a pulley moved inside the globe, or a failed "
        "subset). Below, the paper's Table 4 set and the most robust of the nominal anatomy's minimal sets; every "
        f"set that is minimal for the nominal anatomy or some sample: [{table_csv.name}]({link(table_csv)}).",
        "",
        _md_table(robustness_summary(table)),
        "",
        f"![{figure.stem}]({link(figure)})",
        "",
        f"*P(set balances the motion) over the perturbed anatomies, {CONFIDENCE:.0%} Wilson intervals, one colour per "
        "anatomy; the paper's Table 4 set in bold with a black edge. Sets shown: the nominal minimal sets and "
        "Table 4's (in every panel, also where it balances in no sample). A set that balances in no sample is "
        "drawn as a diamond at 0 labelled with its upper bound; \"not minimal in any sample\" marks a set listed "
        "for another anatomy only.*",
    ]
    return "\n".join(lines), [table_csv, figure]


def robustness_findings(table: pd.DataFrame) -> list[str]:
    """One sentence per problem: how often the paper's Table 4 sets balance under anatomical noise."""
    out = []
    for problem, sub in robustness_summary(table).groupby("problem", sort=False):
        out.append(f"{problem}: " + "; ".join(f"{r['motion']} {r['Table 4 set']} {r['P(Table 4 set balances) [95% CI]']}"
                                              for _, r in sub.iterrows()))
    return out


# --- population (the 10^5-anatomy robustness sweep) --------------------------------------------
#: Columns of a population sweep its report reads (the summary rows are read in pieces of this many).
_POPULATION_COLUMNS = ["problem", "sample", "motion", "status", "balanced_sets", "sigma_mm"]
_POPULATION_PIECE = 200_000


def population_table(csv) -> pd.DataFrame:
    """P(the paper's Table 4 set balances the motion) per (problem, motion) of a population sweep.

    Reads only the columns it needs, in pieces of ``_POPULATION_PIECE`` rows (a 10^5-anatomy
    sweep is 600 006 rows): n = perturbed samples whose search is ``ok`` (sample > 0),
    ``balanced`` = how many of them list Table 4's set in ``balanced_sets``, with its
    Wilson interval; ``excluded`` = perturbed samples not ``ok`` (an invalid perturbed
    anatomy, a failed subset); ``nominal_balances``: Table 4's set balances the nominal
    anatomy (sample 0).

    Returns:
        One row per (problem, motion) with a Table 4 set, motions in their usual order:
        ``problem, motion, table4_set, n, balanced, p_balanced, ci_low, ci_high, excluded,
        nominal_balances, sigma_mm``.
    """
    acc: dict = {}
    for piece in pd.read_csv(csv, usecols=_POPULATION_COLUMNS, keep_default_na=False, na_values=[""],
                             dtype={"balanced_sets": str, "status": str, "motion": str, "problem": str},
                             chunksize=_POPULATION_PIECE):
        piece["balanced_sets"] = piece["balanced_sets"].fillna("")
        for (problem, motion), sub in piece.groupby(["problem", "motion"], sort=False):
            target = paper_set(motion)
            if not target:
                continue
            has = (";" + sub["balanced_sets"] + ";").str.contains(f";{target};", regex=False)
            perturbed = (sub["sample"] > 0).to_numpy()
            ok = (sub["status"] == "ok").to_numpy()
            a = acc.setdefault((problem, motion), {"n": 0, "balanced": 0, "excluded": 0, "nominal_balances": None,
                                                   "sigma_mm": float("nan")})
            a["n"] += int((perturbed & ok).sum())
            a["balanced"] += int((perturbed & ok & has.to_numpy()).sum())
            a["excluded"] += int((perturbed & ~ok).sum())
            nominal = (~perturbed) & ok
            if nominal.any():
                a["nominal_balances"] = bool(has.to_numpy()[nominal][0])
            if perturbed.any():
                a["sigma_mm"] = float(sub["sigma_mm"].to_numpy()[perturbed][0])
    rows = []
    order = {m: i for i, m in enumerate(MOTIONS)}
    for (problem, motion), a in sorted(acc.items(), key=lambda kv: (kv[0][0], order.get(kv[0][1], 99))):
        lo, hi = wilson_interval(a["balanced"], a["n"])
        rows.append({"problem": problem, "motion": motion, "table4_set": paper_set(motion), "n": a["n"],
                     "balanced": a["balanced"], "p_balanced": a["balanced"] / a["n"] if a["n"] else float("nan"),
                     "ci_low": lo, "ci_high": hi, "excluded": a["excluded"],
                     "nominal_balances": a["nominal_balances"], "sigma_mm": a["sigma_mm"]})
    return pd.DataFrame(rows, columns=["problem", "motion", "table4_set", "n", "balanced", "p_balanced", "ci_low",
                                       "ci_high", "excluded", "nominal_balances", "sigma_mm"])


def population_figure(table: pd.DataFrame, path) -> Path:
    """P(Table 4's set balances) per motion with its Wilson interval, one colour per problem."""
    import matplotlib
    from matplotlib.figure import Figure

    motions = list(dict.fromkeys(table["motion"]))
    problems = list(dict.fromkeys(table["problem"]))
    fig = Figure(figsize=(9, 4.8), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(motions))
    w = 0.8 / max(len(problems), 1)
    for j, problem in enumerate(problems):
        sub = table[table["problem"] == problem].set_index("motion").reindex(motions)
        p = sub["p_balanced"].to_numpy(dtype=float)
        err = np.vstack([p - sub["ci_low"].to_numpy(dtype=float), sub["ci_high"].to_numpy(dtype=float) - p])
        xx = x + (j - (len(problems) - 1) / 2) * w
        ax.bar(xx, p, width=w, yerr=err, capsize=3, color=matplotlib.colormaps["tab10"](j), label=problem)
        for xk, (_, r) in zip(xx, sub.iterrows()):
            if np.isfinite(r["p_balanced"]):
                ax.text(xk, min(r["ci_high"] + 0.02, 1.04), f"{int(r['balanced'])}/{int(r['n'])}", ha="center",
                        fontsize=7, rotation=90 if len(problems) > 1 else 0, va="bottom")
    ax.set_xticks(x, [f"{m}\n{paper_set(m)}" for m in motions], fontsize=8)
    ax.set_ylim(0, 1.12)
    ax.set_ylabel(f"P(Table 4's set balances), {CONFIDENCE:.0%} Wilson interval")
    n = int(table["n"].max()) if len(table) else 0
    sigma = table["sigma_mm"].dropna()
    ax.set_title(f"Population: Table 4's sets under anatomical noise (σ = "
                 f"{float(sigma.iloc[0]) if len(sigma) else float('nan'):g} mm, n = {n} valid samples per motion)",
                 fontsize=10)
    if len(problems) > 1:
        ax.legend(title="anatomy", frameon=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path, dpi=100)
    return path


def population_report(csv, folder, *, stem: str = "population", link=lambda p: p.name, link_csv: bool = True):
    """Markdown paragraph, table CSV and figure of P(Table 4's set balances) in a population sweep,
    or None when ``csv`` does not exist (the population is run by ``eomopt reproduce --full`` and
    ``benchmarks/bench_studies.py --population`` only).

    Args:
        csv: the population sweep's CSV.
        folder: where the table and the figure go.
        stem: their file names' stem.
        link: path -> link text of the Markdown.
        link_csv: link the sweep's CSV (False: name it only, e.g. a temporary file).

    Returns:
        (markdown, [table_csv, figure]) or None.
    """
    csv = Path(csv)
    if not csv.exists():
        return None
    from eomopt.files import write_csv

    table = population_table(csv)
    folder = Path(folder)
    table_csv = write_csv(table, folder / f"{stem}-table4.csv")
    figure = population_figure(table, folder / f"{stem}-table4.png")
    shown = table.assign(**{
        "P(Table 4 set balances) [95% CI]": [proportion_text(int(k), int(n)) for k, n in zip(table["balanced"],
                                                                                         table["n"])],
        "balances the nominal anatomy": ["yes" if v else ("no" if v is not None and v == v else "—")
                                         for v in table["nominal_balances"]]})
    shown = shown[["problem", "motion", "table4_set", "P(Table 4 set balances) [95% CI]", "n", "excluded",
                   "balances the nominal anatomy"]].rename(columns={"table4_set": "Table 4 set"})
    n = int(table["n"].max()) if len(table) else 0
    lines = [
        f"Population ({f'[{csv.name}]({link(csv)})' if link_csv else f'`{csv.name}`'}): the probability that the paper's Table 4 set still balances each "
        f"motion over {n} valid perturbed anatomies, with its {CONFIDENCE:.0%} Wilson interval; the counts: "
        f"[{table_csv.name}]({link(table_csv)}).",
        "",
        _md_table(shown),
        "",
        f"![{figure.stem}]({link(figure)})",
        "",
        f"*P(Table 4's set balances the motion) over the population, {CONFIDENCE:.0%} Wilson intervals; above each "
        "bar the count k/n of valid perturbed samples where it balances.*",
    ]
    return "\n".join(lines), [table_csv, figure]


def population_findings(table: pd.DataFrame) -> list[str]:
    """One sentence per problem: P(Table 4's set balances) per motion over the population."""
    def one(r) -> str:
        return f"{r['motion']} {r['table4_set']} {proportion_text(int(r['balanced']), int(r['n']))}"

    return [f"{problem}: " + "; ".join(one(r) for _, r in sub.iterrows())
            for problem, sub in table.groupby("problem", sort=False)]


# --- formulation comparison ---------------------------------------------------------------
#: Case key of a solve-sweep row (one torque target with its bounds and muscle set).
CASE_KEYS = ["problem", "sample", "motion", "magnitude_Nm", "yaw_deg", "pitch_deg", "roll_deg", "hill", "muscles"]
#: Statuses that settle a case with eomopt's own proof: optimal (recomputed residual, bounds and duality
#: gap) or infeasible (a Farkas certificate).
SETTLED = ("optimal", "infeasible")


def reference_solver(frame: pd.DataFrame, formulation: str, kind: str) -> str:
    """The reference of a formulation in the comparison: the exact engine where it ran on the formulation,
    else the kind's solver (:data:`REFERENCE_SOLVER`)."""
    ran = frame.loc[frame["formulation"] == formulation, "solver"]
    return "exact" if (ran == "exact").any() else REFERENCE_SOLVER[kind]


def formulation_table(frame: pd.DataFrame, timing: pd.DataFrame | None = None) -> pd.DataFrame:
    """Benchmark-style summary per (formulation, solver) (numbers, not text).

    Columns: ``cases``, ``success_rate`` (the case settled by eomopt's own checks within the
    sweep's rtol: status ``optimal``, recomputed residual, bounds and duality gap, or
    ``infeasible``, a Farkas certificate; a solver's word is never taken),
    ``median_time_ms`` / ``worst_time_ms`` (solver call, from the timing sidecar, over the
    cases where the solver did not raise), ``worst_residual_rel`` (|G F − T| / |T| over the
    optimal cases), ``worst_bound_violation_N``, ``reference`` (the exact engine where it
    ran on the formulation, else :data:`REFERENCE_SOLVER`, see :func:`reference_solver`),
    ``compared`` (cases the reference also ran and settled), ``status_agreement`` (share of those
    where the status is the reference's), ``max_deviation`` (max over the cases both solved of
    max_i |F_i − F_ref,i| / max_i |F_ref,i|), ``median_support``, ``failures``.
    """
    from eomopt.formulations import get_formulation

    keys = CASE_KEYS
    frame = frame.copy()
    if timing is not None:
        frame = frame.merge(timing[keys + ["formulation", "solver", "solve_time_s"]],
                            on=keys + ["formulation", "solver"], how="left", validate="one_to_one")
    rows = []
    for (formulation, solver), sub in frame.groupby(["formulation", "solver"], sort=False):
        kind = get_formulation(formulation).kind
        ok = sub[sub["status"] == "optimal"]
        settled = sub[sub["status"].isin(SETTLED)]
        ref_solver = reference_solver(frame, formulation, kind)
        ref_all = frame[(frame["formulation"] == formulation) & (frame["solver"] == ref_solver)]
        ref = ref_all[ref_all["status"] == "optimal"]
        deviation, agreement, compared = float("nan"), float("nan"), 0
        if solver == ref_solver:
            deviation, agreement, compared = 0.0, 1.0, len(sub)
        elif len(ref_all):
            paired = sub[keys + ["status"]].merge(ref_all[keys + ["status"]], on=keys, suffixes=("", "_ref"))
            paired = paired[paired["status_ref"].isin(SETTLED)]  # where the reference settled the case
            compared = len(paired)
            if compared:
                agreement = float((paired["status"] == paired["status_ref"]).mean())
            if len(ref) and len(ok):
                both = ok.merge(ref[keys + FORCE_COLUMNS], on=keys, suffixes=("", "_ref"))
                if len(both):
                    f = both[FORCE_COLUMNS].to_numpy()
                    fr = both[[c + "_ref" for c in FORCE_COLUMNS]].to_numpy()
                    scale = np.max(np.abs(fr), axis=1)
                    deviation = float(np.max(np.max(np.abs(f - fr), axis=1) / np.where(scale > 0, scale, 1.0)))
        # a solver that raised never ran: its zero time would flatter it
        ran = sub[sub["status"] != "error"]
        times = ran["solve_time_s"] if "solve_time_s" in ran else pd.Series(dtype=float)
        rows.append({
            "formulation": formulation, "kind": kind, "solver": solver, "cases": len(sub),
            "success_rate": len(settled) / len(sub) if len(sub) else float("nan"),
            "median_time_ms": float(times.median() * 1e3) if times.notna().any() else float("nan"),
            "worst_time_ms": float(times.max() * 1e3) if times.notna().any() else float("nan"),
            "worst_residual_rel": float(ok["residual_rel"].max()) if len(ok) else float("nan"),
            "worst_bound_violation_N": float(ok["bound_violation_N"].max()) if len(ok) else float("nan"),
            "reference": ref_solver, "compared": compared, "status_agreement": agreement,
            "max_deviation": deviation,
            "median_support": float(ok["support_size"].median()) if len(ok) else float("nan"),
            "failures": ", ".join(f"{k} {v}" for k, v in sub.loc[~sub["status"].isin(SETTLED), "status"]
                                  .value_counts().sort_index().items()),
        })
    return pd.DataFrame(rows)


def _g(v, fmt=".2g"):
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)


def formulation_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per formulation: how many solvers succeed everywhere, the fastest of them, and the failures."""
    rows = []
    for formulation, sub in table.groupby("formulation", sort=False):
        full = sub[sub["success_rate"] == 1.0]
        fastest = full.sort_values("median_time_ms").iloc[0] if len(full) else None
        failing = sub[sub["success_rate"] < 1.0]
        others = sub[sub["solver"] != sub["reference"]]
        disagree = others[others["status_agreement"] < 1.0]
        rows.append({
            "formulation": formulation, "kind": sub["kind"].iloc[0], "solvers": len(sub),
            "solvers with 100 % success": len(full),
            "fastest of those (median ms)": (f"{fastest['solver']} ({_g(fastest['median_time_ms'], '.3g')})"
                                             if fastest is not None else "—"),
            "worst ‖GF−T‖/‖T‖ of those": _g(full["worst_residual_rel"].max()) if len(full) else "—",
            "max deviation vs the reference": (f"{_g(others['max_deviation'].max())} ({sub['reference'].iloc[0]})"
                                               if len(others) else "—"),
            "status differs from the reference": ", ".join(
                f"{r['solver']} {100 * (1 - r['status_agreement']):.0f} %" for _, r in disagree.iterrows()) or "none",
            "below 100 %": ", ".join(f"{r['solver']} {100 * r['success_rate']:.1f} % ({r['failures']})"
                                     for _, r in failing.iterrows()) or "none"})
    return pd.DataFrame(rows)


def _values(frame: pd.DataFrame, column: str) -> str:
    values = list(dict.fromkeys(frame[column]))
    return ", ".join(f"{v:g}" if isinstance(v, (float, np.floating)) else str(v) for v in values)


def _describe_cases(frame: pd.DataFrame) -> str:
    """The cases of a solve sweep in words: motions × gazes × hill × muscle sets."""
    gazes = frame[["yaw_deg", "pitch_deg"]].drop_duplicates()
    yaws, pitches = np.sort(gazes["yaw_deg"].unique()), np.sort(gazes["pitch_deg"].unique())
    if len(gazes) == 1:
        where = f"gaze ({yaws[0]:g}°, {pitches[0]:g}°)"
    else:
        where = f"{len(yaws)}×{len(pitches)} gazes from {yaws[0]:g}° to {yaws[-1]:g}°"
    motions = _motions_in(frame)
    hill = sorted({bool(h) for h in frame["hill"]})
    n = frame.groupby(CASE_KEYS).ngroups
    return (f"{n} cases: {len(motions)} motion{'s' if len(motions) > 1 else ''} ({', '.join(motions)}) × {where} "
            f"(Listing's law, problem {_values(frame, 'problem')}) × Hill bounds "
            f"{' / '.join('on' if h else 'off' for h in hill)} × muscles {' / '.join(dict.fromkeys(frame['muscles']))}")


def formulation_report(csv, *, timing_csv=None, rtol: float = 1e-6, table_csv=None,
                       exact_csv=None, exact_timing_csv=None) -> tuple[str, pd.DataFrame]:
    """Markdown of the formulation comparison: settings, a short table per formulation, the full table as CSV.

    Args:
        csv: the sweep's table (every formulation × solver); timing_csv: its timing sidecar.
        rtol: the sweep's tolerance (stated in the text).
        table_csv: where to write the full benchmark table (CSV); None: not written, the full
            table is then shown in the Markdown.
        exact_csv, exact_timing_csv: a second sweep, of the exact engine (and the closed forms) on
            more cases (the quick study, ``formulation-comparison-exact-quick.toml``); its rows join
            the first's (a case both ran is counted once, from the first).
    """
    from eomopt.files import write_csv
    from eomopt.solvers.registry import solver_versions
    from eomopt.solvers.settings import settings_table

    def timing_of(path):
        return pd.read_csv(path) if path is not None and Path(path).exists() else None

    frame = read_sweep(csv)
    timing = timing_of(timing_csv)
    exact = read_sweep(exact_csv) if exact_csv is not None else None
    parts = [frame]
    if exact is not None:
        ident = CASE_KEYS + ["formulation", "solver"]
        seen = pd.MultiIndex.from_frame(frame[ident])
        extra = exact[~pd.MultiIndex.from_frame(exact[ident]).isin(seen)]
        frame = pd.concat([frame, extra], ignore_index=True)
        extra_timing = timing_of(exact_timing_csv)
        if timing is not None and extra_timing is not None:
            keep = ~pd.MultiIndex.from_frame(extra_timing[ident]).isin(seen)
            timing = pd.concat([timing, extra_timing[keep]], ignore_index=True)
        elif timing is not None:
            timing = None  # times of only some rows would mislead
    table = formulation_table(frame, timing)
    versions = solver_versions()
    view = pd.DataFrame({
        "formulation": table["formulation"], "solver": table["solver"],
        "version": [versions.get(s, "") for s in table["solver"]],
        "cases": table["cases"],
        "success (%)": (table["success_rate"] * 100).map(lambda v: f"{v:.1f}"),
        "median time (ms)": table["median_time_ms"].map(lambda v: _g(v, ".3g")),
        "worst time (ms)": table["worst_time_ms"].map(lambda v: _g(v, ".3g")),
        "worst ‖GF−T‖/‖T‖": table["worst_residual_rel"].map(_g),
        "worst bound violation (N)": table["worst_bound_violation_N"].map(_g),
        "status as the reference (%)": [f"{100 * a:.1f}" if s != r and np.isfinite(a) else ("reference" if s == r
                                                                                            else "—")
                                        for a, r, s in zip(table["status_agreement"], table["reference"],
                                                           table["solver"])],
        "max deviation vs reference": [f"{_g(d)} ({r})" if s != r else "reference"
                                       for d, r, s in zip(table["max_deviation"], table["reference"], table["solver"])],
        "median support": table["median_support"].map(lambda v: _g(v, ".0f")),
        "failures": table["failures"],
    })
    settings = "; ".join(f"{k}: {v}" for k, v in settings_table())
    if table_csv is not None:
        table_csv = write_csv(view, table_csv)
    lines = [f"Every formulation × every installed solver that accepts it on {_describe_cases(parts[0])}."]
    if exact is not None:
        forms = ", ".join(f"`{f}`" for f in dict.fromkeys(exact["formulation"]))
        lines[0] += (f" The exact engine (with the closed forms) also on every case of the quick field, "
                     f"{_describe_cases(exact)}, formulations {forms}. The general solvers run on the cases that "
                     "discriminate them (feasible, at the Hill bounds, infeasible), not on the whole field: their "
                     "agreement with the exact engine is measured there, case by case.")
    lines += [
        "",
        f"* **Success** = the case settled by eomopt's own checks: status `optimal` (eomopt recomputes G F from "
        f"the returned forces and requires ‖G F − T‖ ≤ {rtol:g}·‖T‖ for the exact-torque formulations, a bound "
        f"violation ≤ {rtol:g} × the force scale and a certified duality gap) or `infeasible` (a Farkas "
        "certificate: no admissible forces reach T); a solver's own claim is not trusted. Closed forms (`pinv`, "
        "`pinv-augmented`) ignore F ≥ 0 and have no infeasibility, so their failures are `bounds_violated` or "
        "`torque_not_met` by design. `error` rows are solvers that raised (e.g. a solver that cannot take the "
        "problem class).",
        "* **Time**: the solver call only (`solve_time_s` of the timing sidecar; cvxpy parameter update "
        "included, problem build excluded: each (formulation, solver) is built once per worker).",
        "* **Worst residual / bound violation** over the optimal cases. **Reference** = the exact engine where "
        "it takes the formulation, else Clarabel for QP/LP, SCIP for the MIQP, HiGHS for the MILP. **Status as "
        "the reference** = share of the cases the reference settled where the solver's status is the "
        "reference's (e.g. `not_converged` where the engine proves `infeasible` differs); **max deviation** = max "
        "over the cases both solved of max_i |F_i − F_ref,i| / max_i |F_ref,i|. `l1`, `nnls`, `cardinality` and "
        "`fewest-muscles` can have several optimal F, so a deviation there is not necessarily an error.",
        f"* **Solver settings** (one table for cvxpy and qpsolvers alike): {settings}. Others: solver defaults.",
        "* **Reproducibility**: every solver here returns the same bits run after run except ProxQP, whose "
        "forces differ in the last digits between runs for about 1 % of its cases (the table's numbers do "
        "not change at the precision shown).",
        "",
    ]
    if table_csv is not None:
        lines += [f"Per formulation (every formulation × solver, with times, residuals and deviations: "
                  f"[{Path(table_csv).name}]({Path(table_csv).name})):", "", _md_table(formulation_summary(table))]
    else:
        lines.append(_md_table(view))
    return "\n".join(lines), table


def formulation_findings(table: pd.DataFrame) -> list[str]:
    """One sentence: which (formulation, solver) pairs failed some case."""
    bad = table[(table["success_rate"] < 1.0) & ~table["kind"].eq("closed-form")]
    closed = table[table["kind"].eq("closed-form")]
    text = (f"{int((table['success_rate'] == 1.0).sum())} of {len(table)} formulation × solver pairs pass eomopt's "
            "own checks on every case; " + (", ".join(f"{r['formulation']}/{r['solver']} "
                                                       f"{100 * r['success_rate']:.1f} %" for _, r in bad.iterrows())
                                            or "no optimiser fails") + "; the paper's closed forms "
            + ", ".join(f"{r['formulation']} {100 * r['success_rate']:.1f} %" for _, r in closed.iterrows())
            + " (they ignore F ≥ 0)")
    return [text]
