r"""Checks of the paper's internal-loading claims (its title; Sections II.B, IV; Conclusion).

Translational claims ("keeps the eyeball from translation along the x-axis", Fig. 4) are
checked on the net force f = Σ t_i u_i the muscles put on the globe
(:mod:`eomopt.mechanics.loading`): along an axis k the pulls *oppose* when their
components t_i u_ik have both signs, and the set "keeps the globe from translating"
along k when, besides, the net component |f_k| is at most :data:`MARGINAL_FRACTION` of
the total tension Σ t_i. (In the model the globe's centre is held by the orbit, the
paper's Assumption 1, so f is what the orbit must bear.)

Disturbance rejection is quantified two ways, both from the set's own forces:

* the torque margin m of the set (eomopt.analysis.search): the set can still balance
  T + d for every disturbance torque |d| ≤ m |T| by re-solving its tensions; all six
  muscles have m = ∞ (their moments positively span R³);
* the tension-induced rotational stiffness K (eomopt.mechanics.loading), compared with
  the orbit's passive stiffness k_p = 2.225e-3 N·m/rad (docs/conventions.md §5).
"""

from __future__ import annotations

import numpy as np

from eomopt.analysis.simulate import ORBITAL_STIFFNESS_NM_PER_RAD
from eomopt.formulations.closed_form import table4_active
from eomopt.mechanics.loading import internal_loading, tension_stiffness
from eomopt.mechanics.motions import MOTIONS
from eomopt.model.muscles import MUSCLES, parse_muscles, subset_label
from eomopt.paper.text import pct, signed, vector_mN
from eomopt.paper.verdicts import FAILS, HOLDS, MARGINAL_FRACTION, PARTLY, UNTESTABLE, Finding
from eomopt.tables import PAPER_LOADING


def axis_balance(model, forces, axis: int, subset) -> dict:
    """The pulls of a set along one axis: components (N), whether they oppose, |f_k| / Σ t."""
    load = internal_loading(model, forces)
    comps = load.tensions_N * load.directions[:, axis]
    idx = list(subset)
    nonzero = [comps[i] for i in idx if abs(comps[i]) > 1e-12 * load.tension_total_N]
    oppose = bool(nonzero) and min(nonzero) < 0 < max(nonzero)
    return {"components_N": comps, "oppose": oppose, "net_N": float(np.sum(comps)),
            "net_fraction": abs(float(np.sum(comps))) / load.tension_total_N, "loading": load}


def translation_check(motion: str, muscles: str, axis: int, *, forces_from: str):
    """The set's pulls keep the globe from translating along ``axis`` (see the module docstring)."""
    sub = parse_muscles(muscles)
    name = "xyz"[axis]

    def check(anat) -> Finding:
        if forces_from == "eq9":
            sol, _ = anat.eq9(motion, muscles=sub)
            forces, how = sol.forces, "Eq. 9"
        else:
            forces, how = anat.search(motion).get(sub).forces, "nnls"
        b = axis_balance(anat.model, forces, axis, sub)
        load = b["loading"]
        pushing = [MUSCLES[i] for i in sub if load.tensions_N[i] < 0]
        if pushing:
            return Finding(FAILS, f"{how} needs {', '.join(pushing)} to push: no physical loading",
                           f"{how} tensions {', '.join(f'{MUSCLES[i]} {signed(load.tensions_N[i] * 1e3)}' for i in sub)}"
                           " mN: a muscle would have to push, so there is no internal loading to judge",
                           values={"pushing": pushing})
        comps = ", ".join(f"{MUSCLES[i]} {signed(b['components_N'][i] * 1e3)}" for i in sub)
        detail = (f"{how} tensions; pulls along {name} (mN): {comps}; net {name} {signed(b['net_N'] * 1e3)} mN = "
                  f"{pct(b['net_fraction'])} of the total tension {load.tension_total_N * 1e3:.3f} mN; net force "
                  f"{vector_mN(load.net_force_N)}, |f| = {pct(np.linalg.norm(load.net_force_N) / load.tension_total_N)}"
                  " of the total tension (the orbit bears it)")
        values = {"net_fraction": b["net_fraction"], "oppose": b["oppose"],
                  "net_force_N": load.net_force_N.tolist()}
        if not b["oppose"]:
            return Finding(FAILS, f"all pull the same way along {name} (net {pct(b['net_fraction'])})",
                           detail, values=values)
        if b["net_fraction"] <= MARGINAL_FRACTION:
            return Finding(HOLDS, f"oppose along {name}; net {pct(b['net_fraction'])} of Σt", detail, values=values)
        return Finding(PARTLY, f"oppose along {name}, net {pct(b['net_fraction'])} of Σt remains", detail,
                       values=values)
    return check


def set_stiffness(anat, motion: str) -> tuple[np.ndarray, float]:
    """Eigenvalues of K (N·m/rad) of Table 4's set with its Eq. 9 forces, and the set's torque margin."""
    sol, _ = anat.eq9(motion)
    K = tension_stiffness(anat.model, sol.forces)
    s = anat.search(motion).get(table4_active(motion))
    return np.linalg.eigvalsh(K), float(s.margin) if s.balanced else 0.0


def disturbance_check(anat) -> Finding:
    """Internal loading "resists external disturbance exerted in other motion directions"."""
    parts, margins, definite, biggest = [], {}, [], 0.0
    for motion in MOTIONS:
        ev, m = set_stiffness(anat, motion)
        margins[motion] = m
        definite.append(bool(ev.min() > 0))
        biggest = max(biggest, float(np.max(np.abs(ev))))
        label = subset_label(table4_active(motion))
        balances = anat.search(motion).get(table4_active(motion)).balanced
        parts.append(f"{motion} {label}: " + (f"margin {m:.3f}" if balances else "does not balance (margin 0)")
                     + f", K eigenvalues ({', '.join(signed(v * 1e6, 2) for v in ev)}) µN·m/rad")
    ratio = biggest / ORBITAL_STIFFNESS_NM_PER_RAD
    robust = all(m >= MARGINAL_FRACTION for m in margins.values())
    detail = ("Table 4's sets with their Eq. 9 tensions at 10° in 0.1 s: " + "; ".join(parts)
              + f". |K| ≤ {biggest * 1e6:.1f} µN·m/rad = {pct(ratio, 2)} of the orbit's passive stiffness "
              f"k_p = {ORBITAL_STIFFNESS_NM_PER_RAD * 1e3:.3f} mN·m/rad (K scales with the amplitude, margins do "
              "not); all six muscles together tolerate any disturbance (margin ∞)")
    values = {"margins": margins, "max_abs_stiffness_Nm_per_rad": biggest, "stiffness_over_orbit": ratio,
              "positive_definite": definite}
    small = min(margins, key=margins.get)
    if robust and all(definite):
        return Finding(HOLDS, "margins ≥ 5 % and K positive definite", detail, values=values)
    if robust or all(definite):
        return Finding(PARTLY, f"smallest margin {margins[small]:.3f} ({small}); K definite: {all(definite)}",
                       detail, values=values)
    weakest = (f"{small}'s set does not balance" if margins[small] == 0 else f"margin {margins[small]:.3f} ({small})")
    return Finding(FAILS, f"{weakest}; K indefinite, ≤ {pct(ratio, 2)} of k_p", detail, values=values)


def stability_check(anat) -> Finding:
    """Abstract: the arrangement "ensure[s] stability in other directions by providing antagonistic internal loading"."""
    ev = np.concatenate([set_stiffness(anat, m)[0] for m in MOTIONS])
    return Finding(UNTESTABLE, "no control law in the paper; tension stiffness indefinite",
                   "stability of a motion needs a feedback law (how the forces answer a deviation), which the paper "
                   "does not give; its algorithm and eomopt's simulation are feed-forward. What the tensions "
                   f"alone give: stiffness eigenvalues from {signed(ev.min() * 1e6, 2)} to {signed(ev.max() * 1e6, 2)} "
                   "µN·m/rad over Table 4's sets (negative = destabilising), against the orbit's "
                   f"{ORBITAL_STIFFNESS_NM_PER_RAD * 1e6:.0f} µN·m/rad",
                   values={"min_eigenvalue": float(ev.min()), "max_eigenvalue": float(ev.max())})


def loading_rows(anat) -> list[dict]:
    """Internal loading of Table 4's set and of the cheapest minimal set of each motion.

    Rows follow :data:`eomopt.tables.PAPER_LOADING`.
    """
    rows = []
    for motion in MOTIONS:
        res = anat.search(motion)
        sol, _ = anat.eq9(motion)
        minimal = res.minimal_sets()
        sets = [("Table 4 (Eq. 9)", table4_active(motion), sol.forces)]
        if minimal:
            sets.append(("cheapest minimal (l2)", minimal[0].subset, minimal[0].forces))
        for role, subset, forces in sets:
            load = internal_loading(anat.model, forces)
            ev = np.linalg.eigvalsh(tension_stiffness(anat.model, forces))
            s = res.get(subset)
            row = {"anatomy": anat.label, "motion": motion, "set": subset_label(subset), "role": role,
                   "tension_total_N": load.tension_total_N,
                   "net_over_total": float(np.linalg.norm(load.net_force_N) / load.tension_total_N),
                   "cocontraction_torque": load.cocontraction_torque,
                   "cocontraction_force": load.cocontraction_force,
                   "stiffness_min_Nm_per_rad": float(ev.min()), "stiffness_max_Nm_per_rad": float(ev.max()),
                   "margin": float(s.margin) if s.balanced else float("nan"),
                   "negative": bool(np.any(load.tensions_N < 0))}
            row.update({f"net_force_{a}_N": float(v) for a, v in zip("xyz", load.net_force_N)})
            rows.append(PAPER_LOADING.check_row(row))
    return rows
