r"""Checks of how many muscles a motion needs (Sections II.B, III.B, IV, Discussion).

The torque a muscle set S can make with F ≥ 0 is the convex cone of its moment columns.
The exact tests are the search's (balance LP and checked Farkas certificates). For the
many torques of the gaze field and of oblique directions the distance from T to the cone
of every single muscle and every pair is computed in closed form (:func:`small_cone_distance`):
for one column g the distance to the ray {a g, a ≥ 0}; for two, the projection onto their
plane when it falls inside the sector (both coefficients ≥ 0), else the nearer ray. A set
*balances within a tolerance ε* when that distance is ≤ ε |T|; exact balance is ε = 1e-9.

A set positively spans R³ (makes every torque) when its columns span R³ and some strictly
positive combination of them is zero (:func:`positively_spans`, an LP).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from scipy.optimize import linprog

from eomopt.analysis.proportions import proportion_text, wilson_interval
from eomopt.mechanics.motions import MOTIONS
from eomopt.mechanics.orientation import Orientation
from eomopt.mechanics.paths import muscle_geometry
from eomopt.model.muscles import MUSCLES, subset_label
from eomopt.model.paper_data import CLINICAL_TWO_MUSCLE_MOTIONS, TABLE1
from eomopt.paper.checks_tables import AXIS
from eomopt.paper.text import pct
from eomopt.paper.verdicts import FAILS, HOLDS, PARTLY, Finding

#: Subsets of one or two muscles, in canonical order.
SMALL_SETS = [s for k in (1, 2) for s in combinations(range(6), k)]
#: Relative distance under which a set counts as balancing exactly.
EXACT = 1e-9
#: Gaze field of the mixed-motion check: Listing's law, ±30° in 10° steps (7 × 7 gazes).
GAZE_DEG = tuple(range(-30, 31, 10))
#: Number of torque directions (a Fibonacci sphere) of the oblique-torque check.
N_DIRECTIONS = 2000
#: Tolerances at which the share of torque directions balanced by ≤ 2 muscles is reported.
TOLERANCES = (1e-3, 1e-2, 5e-2)


def small_cone_distance(G: np.ndarray, torques: np.ndarray) -> np.ndarray:
    """Distance from each torque to the cone of each 1- and 2-muscle set, relative to |T|.

    Args:
        G: moment matrix (N·m per unit F), shape (3, 6).
        torques: targets, shape (n, 3) (any non-zero norm).

    Returns:
        shape (n, len(SMALL_SETS)), the rows of :data:`SMALL_SETS` in order.
    """
    T = np.asarray(torques, dtype=float).reshape(-1, 3)
    tn = np.linalg.norm(T, axis=1)
    U = G / np.linalg.norm(G, axis=0)
    proj = T @ U  # (n, 6): T·û_i
    perp = np.linalg.norm(T[:, None, :] - proj[:, :, None] * U.T[None, :, :], axis=2)  # |T − (T·û)û|, no cancellation
    ray = np.where(proj > 0, perp, tn[:, None])  # (n, 6)
    out = np.empty((len(T), len(SMALL_SETS)))
    for k, s in enumerate(SMALL_SETS):
        if len(s) == 1:
            out[:, k] = ray[:, s[0]]
            continue
        i, j = s
        A = U[:, [i, j]]
        gram = A.T @ A
        if abs(np.linalg.det(gram)) < 1e-14:
            out[:, k] = np.minimum(ray[:, i], ray[:, j])
            continue
        c = np.linalg.solve(gram, A.T @ T.T).T  # (n, 2)
        inside = np.all(c >= 0, axis=1)
        plane = np.linalg.norm(T - c @ A.T, axis=1)
        out[:, k] = np.where(inside, plane, np.minimum(ray[:, i], ray[:, j]))
    return out / tn[:, None]


def fibonacci_directions(n: int = N_DIRECTIONS) -> np.ndarray:
    """n nearly uniform unit vectors on the sphere (golden-angle spiral), shape (n, 3)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def positively_spans(G_S: np.ndarray) -> bool:
    """The columns make every torque: rank 3 and G_S c = 0 for some c ≥ 1 (an LP, HiGHS)."""
    if G_S.shape[1] < 4 or np.linalg.matrix_rank(G_S, tol=1e-10 * np.abs(G_S).max()) < 3:
        return False
    scaled = G_S / np.linalg.norm(G_S, axis=0)
    res = linprog(np.zeros(G_S.shape[1]), A_eq=scaled, b_eq=np.zeros(3), bounds=[(1.0, None)] * G_S.shape[1],
                  method="highs")
    return bool(res.status == 0)


def smallest_spanning_sets(G: np.ndarray) -> tuple[int | None, list[str]]:
    """Fewest muscles that make every torque, and those sets."""
    for k in range(4, 7):
        sets = [subset_label(s) for s in combinations(range(6), k) if positively_spans(G[:, list(s)])]
        if sets:
            return k, sets
    return None, []


# --- checks ---------------------------------------------------------------------------------
def best_pairs(anat) -> dict[str, dict]:
    """Per motion the pair whose nnls forces leave the least residual, and its numbers."""
    out = {}
    for m in MOTIONS:
        res = anat.search(m)
        best = min((s for s in res.subsets if s.size == 2), key=lambda s: float(np.linalg.norm(s.residual_Nm)))
        rel = float(np.linalg.norm(best.residual_Nm) / np.linalg.norm(res.torque))
        out[m] = {"pair": best.label, "residual_rel": rel, "offaxis_deg": best.offaxis_total_deg,
                  "certificate_ok": bool(best.certificate_ok), "fewest": res.min_size()}
    return out


def three_check(anat) -> Finding:
    """Every primitive motion needs three muscles: no single muscle or pair balances it."""
    pairs = best_pairs(anat)
    sizes = {m: v["fewest"] for m, v in pairs.items()}
    certified = all(s.certificate_ok for m in MOTIONS for s in anat.search(m).subsets if s.size <= 2)
    closest = max(pairs.values(), key=lambda v: -v["residual_rel"])
    detail = ("fewest muscles: " + ", ".join(f"{m} {k}" for m, k in sizes.items())
              + f"; every pair's certificate checked: {certified}; closest pair per motion (nnls residual, "
              "off-axis after 10° in 0.1 s): " + "; ".join(
                  f"{m} {v['pair']} {pct(v['residual_rel'])} of |T|, {v['offaxis_deg']:.2f}°"
                  for m, v in pairs.items())
              + f". At a torque tolerance of {pct(closest['residual_rel'])} of |T| {closest['pair']} would pass")
    values = {m: v for m, v in pairs.items()}
    if all(k == 3 for k in sizes.values()):
        return Finding(HOLDS, f"3 for every motion; closest pair leaves {pct(closest['residual_rel'], 2)}",
                       detail, values=values)
    if all(k is not None and k >= 3 for k in sizes.values()):
        return Finding(PARTLY, "some motion needs more than 3", detail, values=values)
    return Finding(FAILS, "some motion balanced by fewer than 3", detail, values=values)


def clinical_check(anat) -> Finding:
    """The clinical view [21]: two muscles suffice for elevation, depression, ex- and intorsion."""
    pairs = best_pairs(anat)
    balanced = {m: [s.label for s in anat.search(m).subsets if s.size == 2 and s.balanced]
                for m in CLINICAL_TWO_MUSCLE_MOTIONS}
    detail = "; ".join(f"{m}: " + (", ".join(v) + " balance" if v else
                                   f"no pair balances, the closest ({pairs[m]['pair']}) leaves "
                                   f"{pct(pairs[m]['residual_rel'])} of |T|") for m, v in balanced.items())
    if any(balanced.values()):
        return Finding(HOLDS, "a pair balances", detail)
    return Finding(FAILS, "no pair balances (as the paper says)", detail)


def mixed_check(anat) -> Finding:
    """Discussion: "at least three muscles" for mixed motions, on the gaze field and for oblique torques."""
    axes = np.array(list(MOTIONS.values()))
    field_min, where = np.inf, ""
    for yaw in GAZE_DEG:
        for pitch in GAZE_DEG:
            G = muscle_geometry(anat.model, Orientation.listing(yaw, pitch)).G
            d = small_cone_distance(G, axes)
            k = np.unravel_index(np.argmin(d), d.shape)
            if d[k] < field_min:
                field_min = float(d[k])
                where = f"{list(MOTIONS)[k[0]]} at gaze ({yaw}°, {pitch}°) by {subset_label(SMALL_SETS[k[1]])}"
    dirs = fibonacci_directions()
    d = small_cone_distance(anat.G, dirs).min(axis=1)
    counts = {tol: int(np.sum(d <= tol)) for tol in TOLERANCES}
    shares = {tol: k / len(d) for tol, k in counts.items()}
    cis = {tol: wilson_interval(k, len(d)) for tol, k in counts.items()}
    exact = int(np.sum(d <= EXACT))
    ptext = lambda k: proportion_text(k, len(d), percent=True, digits=1)  # noqa: E731
    g = anat.G[:, MUSCLES.index("MR")]
    detail = (f"gaze field (Listing, {GAZE_DEG[0]}…{GAZE_DEG[-1]}° in {GAZE_DEG[1] - GAZE_DEG[0]}° steps, six "
              f"primitive torques): no single muscle or pair balances any, the closest leaves {pct(field_min, 2)} "
              f"of |T| ({where}); {len(dirs)} torque directions at primary position: {exact} balanced exactly by "
              f"≤ 2 muscles ({ptext(exact)}); within a tolerance of "
              + ", ".join(f"{pct(t, 1)}: {ptext(k)}" for t, k in counts.items())
              + " of the directions (95 % Wilson intervals, the Fibonacci directions taken as a sample of the "
              "sphere). Exceptions of measure zero exist: T along one muscle's moment (e.g. MR's, "
              f"({', '.join(f'{v / np.linalg.norm(g):+.3f}' for v in g)}), a mixed adduction with x and y parts) "
              "needs that muscle alone, and T in the sector of a pair needs two")
    values = {"field_min_rel": field_min, "exact_directions": exact, "directions": len(d),
              **{f"share_within_{t:g}": v for t, v in shares.items()},
              **{f"share_within_{t:g}_ci": list(c) for t, c in cis.items()}}
    return Finding(PARTLY, f"every sampled torque needs 3; one muscle suffices along its own moment; "
                           f"{ptext(counts[1e-2])} within 1 %", detail,
                   values=values)


def n_plus_one_check(anat) -> Finding:
    """Introduction: a cable-driven N-DOF system needs at least N + 1 = 4 inputs to make every output."""
    k, sets = smallest_spanning_sets(anat.G)
    detail = (f"smallest sets whose moments make every torque (positive spanning): {k} muscles ("
              + ", ".join(sets[:6]) + (f", … {len(sets) - 6} more" if len(sets) > 6 else "") + ")")
    return Finding(HOLDS if k == 4 else FAILS, f"{k} muscles make every torque", detail,
                   values={"fewest_spanning": k, "n_sets": len(sets)})


def parallel_check(anat) -> Finding:
    """Section II.B: with muscle axes parallel to the anatomical axes six muscles would be needed."""
    G = anat.G
    par = np.zeros_like(G)
    for i, m in enumerate(MUSCLES):
        axis, sign = AXIS[TABLE1[m][0]]
        par[axis, i] = sign * np.linalg.norm(G[:, i])
    axes = np.array(list(MOTIONS.values()))
    d = small_cone_distance(par, axes)
    singles = [min((subset_label(SMALL_SETS[k]) for k in range(6) if d[j, k] <= EXACT), default="none")
               for j in range(6)]
    k_par, _ = smallest_spanning_sets(par)
    k_real, _ = smallest_spanning_sets(G)
    detail = ("each moment column turned onto its Table 1 first-effect axis (same size): every primitive motion "
              "is then balanced by one muscle (" + ", ".join(f"{m} {s}" for m, s in zip(MOTIONS, singles))
              + f") with nothing off-axis to cancel; making every torque needs {k_par} muscles with parallel "
              f"axes against {k_real} in the real geometry")
    one_each = all(s != "none" for s in singles)
    six = k_par == 6 and k_par > k_real
    detail += (". The paper's count (six muscles with parallel axes) is what making every torque needs: "
               + ("reproduced" if six else "not reproduced")
               + "; its split (two for the motion, four for the internal loading) is not: "
               + ("one muscle makes each primitive motion and there is no off-axis part to load against"
                  if one_each else "some motion needs more than one"))
    if six and one_each:
        verdict, short = PARTLY, (f"every torque needs {k_par} with parallel axes (vs {k_real} real), as the paper "
                                  "says; but 1 muscle per motion, not 2")
    elif six:
        verdict, short = HOLDS, f"every torque: {k_par} vs {k_real} real; a motion needs more than one"
    elif not one_each:
        verdict, short = PARTLY, f"a motion needs more than one muscle, but every torque: {k_par} vs {k_real} real"
    else:
        verdict, short = FAILS, f"1 muscle per motion with parallel axes; every torque: {k_par} vs {k_real} real"
    return Finding(verdict, short, detail, values={"parallel_spanning": k_par, "real_spanning": k_real,
                                                   "one_muscle_each": one_each})
