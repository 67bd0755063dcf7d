r"""Checks of the paper's tables and load-distribution equations (Tables 1, 3, 4; Eq. 6–9).

Muscle roles (Tables 1 and 3) are read from the moment column g_i of G at primary position:
the component about x, y, z is that muscle's effect on elevation (+x) / depression (−x),
extorsion (+y) / intorsion (−y), adduction (+z) / abduction (−z). Table 4's sets are
checked through the paper's own Eq. 9. Eq. 9 with a two-muscle set has seven equations
for six unknowns; its two readings are computed side by side:

* literal: F = B⁺ (T; α), B = (G; A), the least-squares solution of all seven rows, which
  adds squared torque errors (N·m)² to squared force leaks N²: the answer depends on the
  units, so it is computed in SI and in the paper's units (mm, mg: forces in mg·mm/s²,
  torques in mg·mm²/s², G in mm);
* reduced (eomopt's ``pinv-augmented``): [A] F = α exactly and G_S⁺ on the remaining rows.
"""

from __future__ import annotations

import numpy as np

from eomopt.analysis.balance import offaxis_rotation
from eomopt.formulations.closed_form import table4_active
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.model.muscles import MUSCLES, parse_muscles, subset_label
from eomopt.model.paper_data import PAPER_UNITS, TABLE1, TABLE3, THIRD_MUSCLE
from eomopt.paper.text import mN, pct, sci, signed
from eomopt.paper.verdicts import FAILS, HOLDS, MARGINAL_FRACTION, PARTLY, Finding

#: Motion → (axis index, sign) of its torque.
AXIS = {m: (int(np.flatnonzero(v)[0]), float(v[np.flatnonzero(v)[0]])) for m, v in MOTIONS.items()}
#: Relative residual under which G F = T counts as exact for the closed forms.
EXACT_RTOL = 1e-9


def motion_of(axis: int, sign: float) -> str:
    """The primitive motion of a signed axis."""
    return next(m for m, (a, s) in AXIS.items() if a == axis and s == np.sign(sign))


def column_text(g) -> str:
    """A moment column in mN·m/N."""
    return "(" + ", ".join(signed(v * 1e3) for v in g) + ") mN·m/N"


# --- Table 1 and Table 3: the moment columns ------------------------------------------------
def table1_check(muscle: str):
    """Table 1's row of ``muscle``: signs of the listed effects and their order of size."""
    effects = TABLE1[muscle]

    def check(anat) -> Finding:
        g = anat.G[:, MUSCLES.index(muscle)]
        main_axis, main_sign = AXIS[effects[0]]
        main = abs(float(g[main_axis]))
        fracs = np.abs(g) / main
        order = sorted(range(3), key=lambda a: -abs(g[a]))
        model_text = " > ".join(f"{motion_of(a, g[a])} {fracs[a]:.0%}" for a in order)
        values = {"column_Nm_per_N": g.tolist(), "fractions": fracs.tolist()}
        if np.sign(g[main_axis]) != main_sign:
            return Finding(FAILS, f"1st effect {effects[0]} has the wrong sign",
                           f"column {column_text(g)}: {model_text}", values=values)
        if len(effects) == 1:
            off = max(fracs[a] for a in range(3) if a != main_axis)
            verdict = HOLDS if off < MARGINAL_FRACTION else PARTLY
            return Finding(verdict, f"largest other component {off:.1%} of the main one",
                           f"column {column_text(g)}; off-axis components below {MARGINAL_FRACTION:.0%} of the "
                           f"main one count as none; model: {model_text}", values=values)
        signs = [np.sign(g[AXIS[e][0]]) == AXIS[e][1] for e in effects]
        order_ok = [motion_of(a, g[a]) for a in order] == list(effects)
        small = [e for e in effects[1:] if fracs[AXIS[e][0]] < MARGINAL_FRACTION]
        bad = [e for e, ok in zip(effects, signs) if not ok]
        parts = ([f"wrong sign for {', '.join(bad)}"] if bad else []) + ([] if order_ok else ["order differs"])
        verdict = HOLDS if not parts else PARTLY
        short = "signs and order as listed" if not parts else "; ".join(parts)
        return Finding(verdict, short, f"column {column_text(g)}: {model_text}"
                       + (f"; {', '.join(small)} below {MARGINAL_FRACTION:.0%} of the main component" if small else ""),
                       marginal=bool(small), values=values)
    return check


def table3_sign_check(muscle: str, rank: int):
    """Table 3's ``rank``-th effect (1 = 2nd, 2 = 3rd) of MR or LR: the sign of that component."""
    effect = TABLE3[muscle][rank]

    def check(anat) -> Finding:
        g = anat.G[:, MUSCLES.index(muscle)]
        axis, sign = AXIS[effect]
        comp = float(g[axis])
        frac = abs(comp) / abs(float(g[AXIS[TABLE3[muscle][0]][0]]))
        ok = np.sign(comp) == sign
        model = motion_of(axis, comp)
        return Finding(HOLDS if ok else FAILS, f"{'xyz'[axis]} component {frac:.1%} of the main one: {model}",
                       f"{'xyz'[axis]} component {signed(comp * 1e3, 4)} mN·m/N ({frac:.1%} of the main one): "
                       f"{model}", marginal=frac < MARGINAL_FRACTION,
                       values={"component_Nm_per_N": comp, "fraction": frac})
    return check


def third_muscle_check(motion: str):
    """Table 3 / Section IV: the pair of [21] plus the third muscle balances ``motion``, the pair does not."""
    pair, third = THIRD_MUSCLE[motion]
    triple = parse_muscles(pair + "+" + third)

    def check(anat) -> Finding:
        res = anat.search(motion)
        t, p = res.get(triple), res.get(pair)
        sol, _ = anat.eq9(motion, muscles=triple)
        label = subset_label(triple)
        values = {"triple_balanced": bool(t.balanced), "pair_balanced": bool(p.balanced),
                  "margin": float(t.margin) if t.balanced else float("nan")}
        forces = mN(sol.forces * anat.model.tension_scale, triple)
        if not t.balanced:
            return Finding(FAILS, f"{label} cannot balance {motion}",
                           f"{label} does not balance {motion} (certificate gap {sci(t.certificate_gap_Nm)} N·m, "
                           f"checked: {t.certificate_ok}); Eq. 9 tensions {forces}", values=values)
        if p.balanced or not t.minimal:
            return Finding(PARTLY, f"{label} balances, but {pair} already does" if p.balanced
                           else f"{label} balances but is not minimal",
                           f"Eq. 9 tensions {forces}", values=values)
        return Finding(HOLDS, f"{label} minimal (margin {t.margin:.3f}); {pair} does not balance",
                       f"{label} is a minimal set, torque margin {t.margin:.3f}; {pair} leaves "
                       f"{pct(np.linalg.norm(p.residual_Nm) / np.linalg.norm(res.torque))} of |T|; Eq. 9 tensions "
                       f"{forces}", values=values)
    return check


# --- Table 4 and Eq. 6 ------------------------------------------------------------------------
def table4_check(motion: str):
    """Table 4's set for ``motion`` through Eq. 9: three positive forces and G F = T."""
    def check(anat) -> Finding:
        sub = table4_active(motion)
        sol, problem = anat.eq9(motion)
        t = sol.forces * anat.model.tension_scale
        rel = float(np.linalg.norm(problem.G @ sol.forces - problem.torque) / np.linalg.norm(problem.torque))
        res = anat.search(motion)
        s = res.get(sub)
        minimal = res.minimal_sets()
        rank = next((k + 1 for k, m in enumerate(minimal) if m.subset == s.subset), None)
        role = (f"minimal set, rank {rank} of {len(minimal)} by l2 cost" if rank else
                ("balanced" if s.balanced else "not balanced"))
        values = {"tensions_N": t.tolist(), "residual_rel": rel, "margin": float(s.margin)}
        detail = (f"Eq. 9 tensions {mN(t, sub)}; |GF−T|/|T| = {rel:.1e}; search: {role}; cheapest minimal set "
                  f"{minimal[0].label if minimal else 'none'}")
        neg = [MUSCLES[i] for i in sub if t[i] <= 0]
        if rel <= EXACT_RTOL and not neg:
            return Finding(HOLDS, f"positive: {mN(t, sub, 2)}", detail, values=values)
        if rel <= EXACT_RTOL:
            return Finding(FAILS, f"{', '.join(neg)} must push ({mN(t, [MUSCLES.index(n) for n in neg], 2)})",
                           detail, values=values)
        return Finding(FAILS if neg else PARTLY, f"G F ≠ T ({rel:.1e})", detail, values=values)
    return check


def eq6_check(anat) -> Finding:
    """Eq. 6 alone (pseudo-inverse of all six columns, e = 0) gives some negative force."""
    solver = anat.solver("pinv")
    parts, worst, negatives = [], {}, 0
    for motion in MOTIONS:
        sol = solver.solve(force_problem(anat.model, motion=motion))
        t = sol.forces * anat.model.tension_scale
        neg = [i for i in range(6) if t[i] < 0]
        negatives += len(neg)
        worst[motion] = float(t.min())
        parts.append(f"{motion}: " + (", ".join(f"{MUSCLES[i]} {t[i] * 1e3:.3f}" for i in neg) + " mN"
                                      if neg else "all ≥ 0"))
    n_motions = sum(v < 0 for v in worst.values())
    verdict = HOLDS if n_motions else FAILS
    return Finding(verdict, f"negative forces in {n_motions} of 6 motions",
                   "G⁺T (all six muscles, e = 0) tensions below zero: " + "; ".join(parts),
                   values={"most_negative_N": worst, "n_negative": negatives})


# --- Eq. 9: the two readings ------------------------------------------------------------------
def literal_augmented(G, torque, A, alpha) -> np.ndarray:
    """F = B⁺ (T; α), B = (G; A), in whatever consistent units G, T and α are given."""
    B = np.vstack([G, A])
    return np.linalg.pinv(B) @ np.concatenate([torque, alpha])


def eq9_readings(model, motion="depression", muscles="SO,IR") -> dict[str, dict]:
    """Eq. 9 on a muscle set in its three readings: {reading: {forces_N, leak_N, residual_rel, offaxis_deg}}."""
    from eomopt.solvers.engine import ForceSolver

    problem = force_problem(model, motion=motion, muscles=muscles)
    G, T = problem.G, problem.torque
    A = np.eye(6)[~problem.active]  # one row e_iᵀ per switched-off muscle
    alpha = np.zeros(len(A))
    u = PAPER_UNITS
    f_units = u["force_N"]
    readings = {
        "literal B⁺, SI (N, N·m)": literal_augmented(G, T, A, alpha),
        "literal B⁺, the paper's units (mg·mm/s², mg·mm²/s²)": literal_augmented(
            G / u["length_m"], T / u["torque_Nm"], A, alpha) * f_units,
        "reduced: [A] F = α exactly (eomopt)": ForceSolver("pinv-augmented").solve(problem).forces,
    }
    out = {}
    for name, F in readings.items():
        r = G @ F - T
        out[name] = {"forces_N": F, "tensions_N": F * model.tension_scale,
                     "leak_N": float(np.max(np.abs((F * model.tension_scale)[~problem.active]))),
                     "residual_rel": float(np.linalg.norm(r) / np.linalg.norm(T)),
                     "offaxis_deg": offaxis_rotation(r, T, model.inertia)}
    return out


def eq9_check(anat) -> Finding:
    """[A] F = α switches the other muscles off: exactly for three-muscle sets; for SO+IR per reading."""
    from eomopt.formulations.closed_form import table4_matrix

    worst3 = 0.0
    for motion in MOTIONS:  # three-muscle sets: B square; literal and reduced agree
        sol, problem = anat.eq9(motion)
        A = table4_matrix(motion)
        lit = literal_augmented(problem.G, problem.torque, A, np.zeros(len(A)))
        worst3 = max(worst3, float(np.max(np.abs(lit - sol.forces)) / np.max(np.abs(sol.forces))))
    readings = eq9_readings(anat.model)
    lit_units = readings["literal B⁺, the paper's units (mg·mm/s², mg·mm²/s²)"]
    lit_si = readings["literal B⁺, SI (N, N·m)"]
    red = readings["reduced: [A] F = α exactly (eomopt)"]
    detail = (f"Table 4's three-muscle sets: literal and reduced agree to {worst3:.0e} (B square, invertible). "
              f"SO+IR (seven rows, six unknowns): literal in the paper's units lets the switched-off muscles carry "
              f"up to {lit_units['leak_N'] * 1e3:.3f} mN and leaves {pct(lit_units['residual_rel'], 3)} of |T| "
              f"({abs(lit_units['offaxis_deg'][2]):.4f}° about z); literal in SI leaks "
              f"{lit_si['leak_N'] * 1e3:.1e} mN and leaves {pct(lit_si['residual_rel'], 2)}; reduced leaks 0 and "
              f"leaves {pct(red['residual_rel'], 2)} ({abs(red['offaxis_deg'][2]):.3f}° about z)")
    values = {"three_muscle_agreement": worst3, "leak_paper_units_N": lit_units["leak_N"],
              "leak_si_N": lit_si["leak_N"], "residual_rel_paper_units": lit_units["residual_rel"],
              "residual_rel_reduced": red["residual_rel"]}
    if worst3 <= 1e-9 and lit_units["leak_N"] <= 1e-9 * np.max(np.abs(red["tensions_N"])):
        return Finding(HOLDS, "[A] F = α in every reading", detail, values=values)
    return Finding(PARTLY, f"exact for 3-muscle sets; SO+IR literal B⁺ (paper's units) leaks "
                           f"{lit_units['leak_N'] * 1e3:.3f} mN", detail, values=values)
