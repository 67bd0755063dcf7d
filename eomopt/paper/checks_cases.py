r"""Checks of the paper's simulated cases (Section IV, Figs. 7–12) and of its Hill model.

Every check reads the simulations of :meth:`Anatomy.simulation` (10° in 0.1 s, eomopt's
assumed amplitude; geometry following the eye) and says which of its numbers depend on
that amplitude. Signs: + = counter-clockwise about the axis (docs/conventions.md), so the
paper's "0.86° clockwise about z" is z = −0.86°.
"""

from __future__ import annotations

import numpy as np

from eomopt.analysis.balance import offaxis_rotation
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.hill import optimal_lengths, passive_force_length
from eomopt.model.muscles import MUSCLES, parse_muscles, subset_label
from eomopt.model.paper_data import PAPER_CASES, SO_IR_RESIDUAL_Z_DEG
from eomopt.paper.checks_tables import eq9_readings
from eomopt.paper.rules import LITERAL_READING, RULE_LITERAL, RULE_NNLS, RULE_TWO_AXES, RULES, TwoAxes, two_axes_forces
from eomopt.paper.simulation import ZERO_DEG, kinetic_energy, muscle_work, offaxis, tensions_history
from eomopt.paper.text import num, pct, rotation_words, share, signed
from eomopt.paper.verdicts import FAILS, HOLDS, MARGINAL_FRACTION, PARTLY, UNTESTABLE, Finding, by_rule

#: The paper's two-muscle case.
SO_IR = "depression-SO+IR"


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


def rule_offaxis_static(anat, motion: str, pair: str) -> dict[str, np.ndarray]:
    """Static off-axis rotation (deg, x, y, z; 10° in 0.1 s) a pair leaves under each force rule (eomopt.paper.rules)."""
    sub = parse_muscles(pair)
    problem = force_problem(anat.model, motion=motion, muscles=sub)
    F = two_axes_forces(problem.G, problem.torque, sub)
    two = offaxis_rotation(problem.G @ F - problem.torque, problem.torque, anat.model.inertia)
    literal = eq9_readings(anat.model, motion, sub)[LITERAL_READING]["offaxis_deg"]
    return {RULE_NNLS: np.asarray(anat.search(motion).get(sub).offaxis_deg, dtype=float),
            RULE_TWO_AXES: np.asarray(two, dtype=float), RULE_LITERAL: np.asarray(literal, dtype=float)}


def so_ir_by_rule(anat) -> dict[str, np.ndarray]:
    """Off-axis rotation (deg, x, y, z) of depression by SO+IR under each rule: nnls and two axes simulated with the
    geometry following the eye, the literal Eq. 9 static (10° in 0.1 s)."""
    static = rule_offaxis_static(anat, "depression", "SO+IR")
    return {RULE_NNLS: offaxis(anat.simulation(SO_IR)), RULE_TWO_AXES: offaxis(anat.simulation(SO_IR, TwoAxes.name)),
            RULE_LITERAL: static[RULE_LITERAL]}


def _per_rule(verdicts: dict, words: dict) -> str:
    return "; ".join(f"{rule}: {verdicts[rule]} ({words[rule]})" for rule in RULES)


def so_ir_sign_check(anat) -> Finding:
    """Depression by SO+IR leaves a clockwise rotation about z (under each force rule)."""
    offs = so_ir_by_rule(anat)
    verdicts = {r: HOLDS if off[2] < -ZERO_DEG else FAILS for r, off in offs.items()}
    words = {r: f"{rotation_words(float(off[2]), 2, 4)}, {rotation_words(float(off[1]), 1, 4)}" for r, off in offs.items()}
    z = float(offs[RULE_NNLS][2])
    return Finding(by_rule(verdicts), rotation_words(z, 2) + f" (nnls; two axes {abs(offs[RULE_TWO_AXES][2]):.3f}°)",
                   "10° in 0.1 s, per force rule: " + _per_rule(verdicts, words)
                   + "; the sign does not depend on the amplitude",
                   values={"offaxis_deg": offs[RULE_NNLS].tolist(),
                           "by_rule": {r: off.tolist() for r, off in offs.items()}, "verdicts": verdicts})


def so_ir_size_check(anat) -> Finding:
    """0.86° clockwise about z: a size, so it depends on the amplitude the paper does not give (and on the rule)."""
    study = anat.amplitude()
    two = anat.amplitude(TwoAxes.name)
    literal_z = float(so_ir_by_rule(anat)[RULE_LITERAL][2])
    literal_root = abs(SO_IR_RESIDUAL_Z_DEG) / abs(literal_z / 10.0) if literal_z else float("inf")
    z10 = float(study.at(10.0)[2])
    z10_two = float(two.at(10.0)[2])
    paper_z = float(study.offaxis_at_paper_torque_deg[2])
    root = study.amplitude_for_paper_deg
    detail = (f"nnls: {abs(z10):.3f}° at eomopt's assumed 10° in 0.1 s ({abs(z10) / 10:.4f}° per degree); "
              f"{abs(SO_IR_RESIDUAL_Z_DEG):.2f}° follows at {root:.2f}° in 0.1 s (static slope: "
              f"{study.static_amplitude_for_paper_deg:.2f}°); two axes: {abs(z10_two):.3f}° at 10°, "
              f"{abs(SO_IR_RESIDUAL_Z_DEG):.2f}° at {two.amplitude_for_paper_deg:.2f}°; literal Eq. 9 (paper's units, "
              f"static): {abs(literal_z):.4f}° at 10°, {abs(SO_IR_RESIDUAL_Z_DEG):.2f}° only at {literal_root:.0f}°. "
              f"The paper's T_z = 4.8e-8 N·m belongs to adduction (Fig. 8): if depression used the same amplitude "
              f"(the paper does not say), it means {study.paper_torque_amplitude_deg:.3f}° in 0.1 s and "
              f"{abs(paper_z):.4f}° about z (nnls)")
    return Finding(UNTESTABLE, f"amplitude not given: 0.86° at {root:.1f}° (nnls), {two.amplitude_for_paper_deg:.1f}° "
                   f"(two axes); {abs(z10):.2f}° at 10°", detail,
                   values={"z_at_10deg": z10, "amplitude_for_paper_deg": root, "z_at_10deg_two_axes": z10_two,
                           "amplitude_for_paper_deg_two_axes": two.amplitude_for_paper_deg,
                           "amplitude_for_paper_deg_literal": literal_root,
                           "paper_torque_amplitude_deg": study.paper_torque_amplitude_deg})


def so_ir_y_check(anat) -> Finding:
    """Depression by SO+IR: "the y-directional torque has zero sum" (no rotation about y), under each force rule."""
    offs = so_ir_by_rule(anat)
    ratios = {r: abs(off[1]) / abs(off[2]) if off[2] != 0 else float("inf") for r, off in offs.items()}
    verdicts = {r: HOLDS if q < MARGINAL_FRACTION else FAILS for r, q in ratios.items()}
    words = {r: f"|y|/|z| = {ratios[r]:.4f}, {rotation_words(float(offs[r][1]), 1, 4)}" for r in RULES}
    study = anat.amplitude()
    return Finding(by_rule(verdicts), "; ".join(f"{r} {ratios[r]:.0%}" for r in RULES) + " y/z",
                   "y against z residual at 10° in 0.1 s, per force rule: " + _per_rule(verdicts, words)
                   + f". Under nnls only the static ratio (primary position, {study.static_yz_ratio:.3f}) does not "
                   f"depend on the amplitude; simulated with the geometry following the eye it falls from "
                   f"{study.yz_ratio[0]:.3f} at {study.amplitudes_deg[0]:g}° to {study.yz_ratio[-1]:.3f} at "
                   f"{study.amplitudes_deg[-1]:g}°. Solving the x and y rows exactly leaves y at round-off of the "
                   "geometry's drift",
                   values={"yz_ratio": float(ratios[RULE_NNLS]), "yz_ratio_by_rule": ratios, "verdicts": verdicts})


def two_muscle_one_axis_check(anat) -> Finding:
    """Section IV: with two muscles (elevation, depression) "some residual motion remains in one direction"."""
    parts, values, verdicts = [], {}, {}
    ratios = {r: {} for r in RULES}
    for motion, pair in (("elevation", "SR+IO"), ("depression", "SO+IR")):
        for rule, off_signed in rule_offaxis_static(anat, motion, pair).items():
            off = np.abs(off_signed)
            order = np.sort(off)[::-1]
            ratios[rule][motion] = float(order[1] / order[0]) if order[0] > 0 else 0.0
            parts.append(f"{motion} by {pair}, {rule}: " + ", ".join(
                rotation_words(float(off_signed[a]), a, 4) for a in np.argsort(-off) if off[a] > 0)
                + f" (second/first {ratios[rule][motion]:.1%})")
    for rule in RULES:
        one_axis = [q < MARGINAL_FRACTION for q in ratios[rule].values()]
        verdicts[rule] = HOLDS if all(one_axis) else (PARTLY if any(one_axis) else FAILS)
    values = dict(ratios[RULE_NNLS])
    values.update({"by_rule": ratios, "verdicts": verdicts})
    return Finding(by_rule(verdicts), "; ".join(f"{r}: {verdicts[r]}" for r in RULES),
                   "static residual at primary position, 10° in 0.1 s; the ratios do not depend on the "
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
    """Figs. 9a → 11a: adding MR changes the forces, "which would generate extra antagonistic internal loading".

    Compared under each simulated rule for SO+IR (nnls; two axes): under the two-axes rule SO
    and IR already carry nearly the three-muscle set's tensions, and the change is MR's alone.
    """
    three = anat.simulation("depression-SO+IR+MR", "pinv-augmented").history.iloc[0]
    c3, t3 = float(three["cocontraction_torque"]), float(three["tension_total_N"])
    verdicts, parts, values = {}, [], {"cocontraction_after": c3, "tension_after_N": t3}
    for rule, form in ((RULE_NNLS, "nnls"), (RULE_TWO_AXES, TwoAxes.name)):
        two = anat.simulation(SO_IR, form).history.iloc[0]
        c2, t2 = float(two["cocontraction_torque"]), float(two["tension_total_N"])
        change = ", ".join(f"{m} {two[f'tension_{m}_N'] * 1e3:.3f} → {three[f'tension_{m}_N'] * 1e3:.3f}"
                           for m in ("SO", "IR", "MR"))
        so_ir = max(abs(three[f"tension_{m}_N"] / two[f"tension_{m}_N"] - 1) for m in ("SO", "IR"))
        verdicts[rule] = HOLDS if c3 > c2 else FAILS
        parts.append(f"{rule}: tensions at the start (mN) {change}; total {t2 * 1e3:.3f} → {t3 * 1e3:.3f} mN; "
                     f"c_τ {c2:.3f} → {c3:.3f}; SO and IR change by at most {pct(so_ir)}")
        key = "" if rule == RULE_NNLS else "_two_axes"
        values.update({f"cocontraction_before{key}": c2, f"tension_before_N{key}": t2, f"so_ir_change{key}": so_ir})
    values["verdicts"] = verdicts
    detail = ("; ".join(parts) + ". Under the two-axes rule the 9a → 11a change nearly vanishes: SO and IR keep "
              "their tensions and only MR's is added; the ratios do not depend on the amplitude")
    return Finding(by_rule(verdicts), f"c_τ {values['cocontraction_before']:.3f} → {c3:.3f} (nnls), "
                   f"{values['cocontraction_before_two_axes']:.3f} → {c3:.3f} (two axes: SO, IR change "
                   f"{pct(values['so_ir_change_two_axes'])})", detail, values=values)


#: SEE-KID's relaxed muscle lengths L0 (mm), LR, MR, SR, IR, SO, IO: the SEE++ default model (Buchberger 2004;
#: problems/seekid.toml's header), which eomopt's model does not otherwise use.
SEEKID_L0_MM = (37.5, 31.92, 33.82, 35.6, 34.15, 30.55)
#: The UPAT OpenSim model whose optimal fibre and tendon slack lengths are one of the l_opt choices.
UPAT_PROBLEM = "upat-v1"
#: Relative changes of the primary-position l_opt tried.
L_OPT_SCALES = (0.9, 1.1)


def optimal_length_choices(model) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The l_opt choices of the Hill check: {name: (l_opt (m), tendon slack length (m))}, shape (6,) each.

    The paper names the Hill model but gives none of its lengths: eomopt's default is the
    path length at primary position (no tendon); the others are that ±10 %, SEE-KID's
    relaxed lengths L0 and the UPAT OpenSim model's optimal fibre and tendon slack lengths.
    """
    from eomopt.model.problem_file import load_problem

    primary = optimal_lengths(model)
    none = np.zeros(6)
    upat = load_problem(UPAT_PROBLEM)
    choices = {"primary-position length (eomopt's default)": (primary, none)}
    choices.update({f"primary-position length {k - 1:+.0%}": (k * primary, none) for k in L_OPT_SCALES})
    choices["SEE-KID's relaxed length L0"] = (np.asarray(SEEKID_L0_MM) * 1e-3, none)
    choices[f"UPAT ({UPAT_PROBLEM}) optimal fibre + tendon slack length"] = (
        np.array([m.optimal_length for m in upat.muscles]), np.array([m.tendon_slack_length or 0.0
                                                                      for m in upat.muscles]))
    return choices


def negligible_others_check(anat) -> Finding:
    """Figs. 7a, 9a, 11a: the muscles outside the set carry negligible force, under the paper's Hill model.

    The Thelen passive curve at the end of each simulated case, under each l_opt choice of
    :func:`optimal_length_choices` (normalised fibre length (l − l_s) / l_opt): the verdict
    is the common one, *not testable* when the choices disagree (the paper gives no lengths).
    """
    cases = []
    for case in PAPER_CASES:
        res = anat.simulation(case, "nnls")
        sub = list(parse_muscles(case.muscles))
        last = res.history.iloc[-1]
        lengths = np.array([last[f"length_{m}_m"] for m in MUSCLES])
        active = float(np.max([last[f"tension_{MUSCLES[i]}_N"] for i in sub]))
        cases.append((case, sub, lengths, active))
    per_choice, values, parts = {}, {}, []
    for name, (l_opt, slack) in optimal_length_choices(anat.model).items():
        worst, words = 0.0, []
        for case, sub, lengths, active in cases:
            stretch = (lengths - slack) / l_opt
            passive = anat.model.f0 * passive_force_length(stretch)
            others = [i for i in range(6) if i not in sub]
            top = max(others, key=lambda i: passive[i])
            ratio = float(passive[top] / active)
            worst = max(worst, ratio)
            words.append(f"{case.key.replace('-', ' by ')}: {MUSCLES[top]} {passive[top] * 1e3:.3f} mN "
                         f"(fibre at {stretch[top]:.3f} l_opt), {share(ratio)} of {active * 1e3:.3f} mN")
        per_choice[name] = worst
        values[name] = worst
        parts.append(f"l_opt = {name}: up to {share(worst)} ({'; '.join(words)})")
    verdicts = {k: HOLDS if v < MARGINAL_FRACTION else FAILS for k, v in per_choice.items()}
    verdict = verdicts[next(iter(verdicts))] if len(set(verdicts.values())) == 1 else UNTESTABLE
    default = next(iter(per_choice))
    short = (f"passive up to {share(per_choice[default])} of the active (l_opt = primary length); "
             + ", ".join(f"{k.split(' (')[0].replace('primary-position length ', '')} {share(v)}"
                         for k, v in list(per_choice.items())[1:]))
    detail = ("Thelen passive curve at the end of each simulated case, largest passive tension outside the set "
              "against the set's largest active tension, under each l_opt (the paper gives no Hill lengths): "
              + "; ".join(parts) + ". " + ("The verdict depends on l_opt: not testable without the paper's lengths"
                                          if verdict == UNTESTABLE else f"Every l_opt choice gives {verdict}")
              + "; passive tension grows exponentially with the stretch, active tension linearly with the amplitude")
    return Finding(verdict, short, detail, values={"worst_ratio_by_l_opt": values, "verdicts": verdicts})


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
