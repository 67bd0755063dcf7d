r"""Checks of the paper's simulated cases (Section IV, Figs. 7–12) and of its Hill model.

Every check reads the simulations of :meth:`Anatomy.simulation` (10° in 0.1 s, eomopt's
assumed amplitude; geometry following the eye) and says which of its numbers depend on
that amplitude. Signs: + = counter-clockwise about the axis (docs/conventions.md), so the
paper's "0.86° clockwise about z" is z = −0.86°.
"""

from __future__ import annotations

import numpy as np

from eomopt.mechanics.hill import optimal_lengths, passive_force_length
from eomopt.model.muscles import MUSCLES, parse_muscles, subset_label
from eomopt.model.paper_data import PAPER_CASES, SO_IR_RESIDUAL_Z_DEG
from eomopt.paper.simulation import ZERO_DEG, kinetic_energy, muscle_work, offaxis, tensions_history
from eomopt.paper.text import num, pct, rotation_words, signed
from eomopt.paper.verdicts import FAILS, HOLDS, MARGINAL_FRACTION, PARTLY, UNTESTABLE, Finding


def _min_tension(result, active) -> float:
    """Smallest tension of the set's muscles over the history (N)."""
    return float(np.min(tensions_history(result)[:, active]))


def balanced_case_check(case_key: str):
    """A three-muscle case of the paper: positive Eq. 9 forces all along, no rotation off the axis."""
    case = next(c for c in PAPER_CASES if c.key == case_key)
    sub = list(parse_muscles(case.muscles))

    def check(anat) -> Finding:
        nn = anat.simulation(case, "nnls")
        pa = anat.simulation(case, "pinv-augmented")
        off = offaxis(nn)
        worst = _min_tension(pa, sub)
        top = float(np.max(np.abs(tensions_history(pa)[:, sub])))
        positive = worst >= -1e-9 * top
        balanced = float(np.linalg.norm(off)) < ZERO_DEG
        values = {"offaxis_deg": off.tolist(), "min_tension_eq9_N": worst}
        detail = (f"nnls (F ≥ 0): off-axis {np.linalg.norm(off):.2g}° ({nn.summary['off_axis_words']}); "
                  f"Eq. 9 (pinv-augmented): smallest tension over the motion {worst * 1e3:.4f} mN, final "
                  f"{', '.join(f'{MUSCLES[i]} {tensions_history(pa)[-1, i] * 1e3:.3f}' for i in sub)} mN")
        if balanced and positive:
            return Finding(HOLDS, f"balanced, Eq. 9 forces > 0 (min {worst * 1e3:.3f} mN)", detail, values=values)
        if not positive:
            neg = [MUSCLES[i] for i in sub if np.min(tensions_history(pa)[:, i]) < 0]
            return Finding(FAILS, f"Eq. 9 needs {', '.join(neg)} to push; with F ≥ 0: "
                           f"{np.linalg.norm(off):.3f}° off-axis", detail, values=values)
        return Finding(FAILS, f"{np.linalg.norm(off):.3f}° off-axis", detail, values=values)
    return check


def so_ir_sign_check(anat) -> Finding:
    """Depression by SO+IR leaves a clockwise rotation about z."""
    off = offaxis(anat.simulation("depression-SO+IR"))
    z = float(off[2])
    verdict = HOLDS if z < -ZERO_DEG else FAILS
    return Finding(verdict, rotation_words(z, 2), f"simulated, 10° in 0.1 s: {rotation_words(z, 2)} and "
                   f"{rotation_words(float(off[1]), 1)}; the sign does not depend on the amplitude",
                   values={"offaxis_deg": off.tolist()})


def so_ir_size_check(anat) -> Finding:
    """0.86° clockwise about z: a size, so it depends on the amplitude the paper does not give."""
    study = anat.amplitude()
    z10 = float(study.at(10.0)[2])
    paper_z = float(study.offaxis_at_paper_torque_deg[2])
    root = study.amplitude_for_paper_deg
    detail = (f"{abs(z10):.3f}° at eomopt's assumed 10° in 0.1 s ({abs(z10) / 10:.4f}° per degree); "
              f"{abs(SO_IR_RESIDUAL_Z_DEG):.2f}° follows at {root:.2f}° in 0.1 s (static slope: "
              f"{study.static_amplitude_for_paper_deg:.2f}°); the paper's own T_z = 4.8e-8 N·m means "
              f"{study.paper_torque_amplitude_deg:.3f}° in 0.1 s and {abs(paper_z):.4f}° about z")
    return Finding(UNTESTABLE, f"amplitude not given: 0.86° at {root:.1f}°; {abs(z10):.2f}° at 10°", detail,
                   values={"z_at_10deg": z10, "amplitude_for_paper_deg": root,
                           "paper_torque_amplitude_deg": study.paper_torque_amplitude_deg})


def so_ir_y_check(anat) -> Finding:
    """Depression by SO+IR: "the y-directional torque has zero sum" (no rotation about y)."""
    off = offaxis(anat.simulation("depression-SO+IR"))
    ratio = abs(off[1]) / abs(off[2]) if off[2] != 0 else float("inf")
    verdict = HOLDS if ratio < MARGINAL_FRACTION else FAILS
    return Finding(verdict, f"y residual {ratio:.0%} of the z residual",
                   f"{rotation_words(float(off[1]), 1)} against {rotation_words(float(off[2]), 2)} at 10° in "
                   f"0.1 s; the ratio |y|/|z| = {ratio:.3f} does not depend on the amplitude (it is "
                   f"{anat.amplitude().yz_ratio.min():.3f}–{anat.amplitude().yz_ratio.max():.3f} over 1–20°)",
                   values={"yz_ratio": float(ratio)})


def two_muscle_one_axis_check(anat) -> Finding:
    """Section IV: with two muscles (elevation, depression) "some residual motion remains in one direction"."""
    parts, one_axis, values = [], [], {}
    for motion, pair in (("elevation", "SR+IO"), ("depression", "SO+IR")):
        s = anat.search(motion).get(pair)
        off = np.abs(s.offaxis_deg)
        order = np.sort(off)[::-1]
        ratio = float(order[1] / order[0]) if order[0] > 0 else 0.0
        one_axis.append(ratio < MARGINAL_FRACTION)
        values[motion] = ratio
        parts.append(f"{motion} by {pair}: residual rotation " + ", ".join(
            rotation_words(float(s.offaxis_deg[a]), a) for a in np.argsort(-off) if off[a] > 0)
            + f" (second/first {ratio:.0%})")
    verdict = HOLDS if all(one_axis) else (PARTLY if any(one_axis) else FAILS)
    return Finding(verdict, "; ".join(f"{m} 2nd/1st {v:.0%}" for m, v in values.items()),
                   "static nnls residual at primary position, 10° in 0.1 s; the ratios do not depend on the "
                   "amplitude: " + "; ".join(parts), values=values)


def lengths_check(anat) -> Finding:
    """Figs. 7b, 9b, 11b: the muscle length changes (the paper shows no values)."""
    parts, values = [], {}
    for case in PAPER_CASES:
        res = anat.simulation(case, "nnls")
        sub = list(parse_muscles(case.muscles))
        last = res.history.iloc[-1]
        dl = np.array([last[f"dlength_{m}_m"] for m in MUSCLES])
        work = muscle_work(res)
        energy = kinetic_energy(res, anat.model.inertia)
        values[case.key] = {"dlength_m": dl.tolist(), "work_J": work.tolist(), "kinetic_energy_J": energy}
        braking = [MUSCLES[i] for i in sub if work[i] < 0]
        parts.append(f"{case.key.replace('-', ' by ')}: Δl " + ", ".join(
            f"{MUSCLES[i]} {signed(dl[i] * 1e3, 2)}" for i in sub) + " mm (others "
            + ", ".join(f"{MUSCLES[i]} {signed(dl[i] * 1e3, 2)}" for i in range(6) if i not in sub) + " mm); work "
            + ", ".join(f"{MUSCLES[i]} {signed(work[i] * 1e9, 2)}" for i in sub) + " nJ (Σ = "
            + f"{work.sum() * 1e9:.2f} nJ, ½Iω² = {energy * 1e9:.2f} nJ)"
            + (f"; {', '.join(braking)} pulls while stretched (negative work: it brakes)" if braking else ""))
    return Finding(UNTESTABLE, "no values in the paper; model's Δl in the CSV", "; ".join(parts), values=values)


def force_change_check(anat) -> Finding:
    """Figs. 9a → 11a: adding MR changes the forces, "which would generate extra antagonistic internal loading"."""
    two = anat.simulation("depression-SO+IR", "nnls").history.iloc[0]
    three = anat.simulation("depression-SO+IR+MR", "pinv-augmented").history.iloc[0]
    c2, c3 = float(two["cocontraction_torque"]), float(three["cocontraction_torque"])
    t2, t3 = float(two["tension_total_N"]), float(three["tension_total_N"])
    change = ", ".join(f"{m} {two[f'tension_{m}_N'] * 1e3:.3f} → {three[f'tension_{m}_N'] * 1e3:.3f}"
                       for m in ("SO", "IR", "MR"))
    detail = (f"tensions at the start (mN): {change}; total {t2 * 1e3:.3f} → {t3 * 1e3:.3f} mN; torque "
              f"co-contraction c_τ {c2:.3f} → {c3:.3f}; the ratios do not depend on the amplitude")
    verdict = HOLDS if c3 > c2 else FAILS
    return Finding(verdict, f"c_τ {c2:.3f} → {c3:.3f}, total tension {pct(t3 / t2 - 1)}", detail,
                   values={"cocontraction_before": c2, "cocontraction_after": c3, "tension_before_N": t2,
                           "tension_after_N": t3})


def negligible_others_check(anat) -> Finding:
    """Figs. 7a, 9a, 11a: the muscles outside the set carry negligible force, under the paper's Hill model."""
    l_opt = optimal_lengths(anat.model)
    parts, worst, values = [], 0.0, {}
    for case in PAPER_CASES:
        res = anat.simulation(case, "nnls")
        sub = list(parse_muscles(case.muscles))
        last = res.history.iloc[-1]
        lengths = np.array([last[f"length_{m}_m"] for m in MUSCLES])
        passive = anat.model.f0 * passive_force_length(lengths / l_opt)
        active = float(np.max([last[f"tension_{MUSCLES[i]}_N"] for i in sub]))
        others = [i for i in range(6) if i not in sub]
        top = max(others, key=lambda i: passive[i])
        ratio = float(passive[top] / active)
        worst = max(worst, ratio)
        values[case.key] = {"passive_N": passive.tolist(), "active_max_N": active}
        parts.append(f"{case.key.replace('-', ' by ')}: largest passive tension outside the set {MUSCLES[top]} "
                     f"{passive[top] * 1e3:.3f} mN (stretched {pct(lengths[top] / l_opt[top] - 1)}), "
                     f"{ratio:.0%} of the largest active tension {active * 1e3:.3f} mN")
    verdict = HOLDS if worst < MARGINAL_FRACTION else FAILS
    return Finding(verdict, f"passive tension up to {worst:.0%} of the active", "Thelen passive curve at the end "
                   "of each simulated case, l_opt = path length at primary position (eomopt's assumption): "
                   + "; ".join(parts) + "; passive tension grows exponentially with the stretch, active tension "
                   "linearly with the amplitude", values=values)


def cases_table(anat) -> list[dict]:
    """One row per simulated case and force rule: the numbers of the report's simulation table."""
    rows = []
    for case in PAPER_CASES:
        for formulation in ("nnls", "pinv-augmented"):
            res = anat.simulation(case, formulation)
            s = res.summary
            t = tensions_history(res)[-1]
            rows.append({"anatomy": anat.label, "case": case.key, "figures": case.figures, "formulation": formulation,
                         "final_angle_deg": s["final_angle_deg"], "axis": s["axis"],
                         "off_axis_x_deg": s["off_axis_x_deg"],
                         "off_axis_y_deg": s["off_axis_y_deg"], "off_axis_z_deg": s["off_axis_z_deg"],
                         "off_axis_words": s["off_axis_words"],
                         "tensions": ", ".join(f"{m} {num(t[i] * 1e3)}" for i, m in enumerate(MUSCLES)
                                               if i in parse_muscles(case.muscles)),
                         "muscles": subset_label(parse_muscles(case.muscles)),
                         "statuses": ", ".join(f"{k} ×{v}" for k, v in s["statuses"].items())})
    return rows
