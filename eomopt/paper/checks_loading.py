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
* the rotational stiffness of a stated model, K = K_t + K_m: K_t the tensions' own
  (constant tensions, eomopt.mechanics.loading) and K_m the muscles' intrinsic stiffness
  k_i = c t_i / L_i (:func:`intrinsic_stiffness`, c = :data:`INTRINSIC_FACTOR`, with the
  smallest c that makes K positive definite as its sensitivity), compared with the orbit's
  passive stiffness k_p = 2.225e-3 N·m/rad (docs/conventions.md §5); off equilibrium the
  torque Jacobian also has an antisymmetric part ½|J − Jᵀ| (≈ ½|T|) that no stiffness
  model removes.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

from eomopt.formulations.closed_form import table4_active
from eomopt.mechanics.loading import internal_loading, tension_stiffness, torque_jacobian
from eomopt.mechanics.motions import MOTIONS
from eomopt.mechanics.orbit import DEFAULT_STIFFNESS_NM_PER_RAD as ORBITAL_STIFFNESS_NM_PER_RAD
from eomopt.mechanics.paths import muscle_geometry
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


#: Words for the sign of a net-force component along x, y, z (docs/conventions.md: +x temporal, +y anterior,
#: +z superior).
DIRECTION_WORDS = (("nasally", "temporally"), ("backwards", "forwards"), ("downwards", "upwards"))


def direction_words(force, *, share: float = 0.2) -> str:
    """``backwards and nasally``: the directions of the components of a force above ``share`` of its size."""
    f = np.asarray(force, dtype=float)
    size = float(np.linalg.norm(f))
    order = np.argsort(-np.abs(f))
    words = [DIRECTION_WORDS[a][int(f[a] > 0)] for a in order if size > 0 and abs(f[a]) >= share * size]
    return " and ".join(words) or "nowhere"


def _opposing_axes(b_by_axis: dict, sub) -> list[str]:
    """``y (SR −0.785, IO +0.393 mN)`` for each axis along which the set's pulls oppose."""
    return [f"{'xyz'[a]} (" + ", ".join(f"{MUSCLES[i]} {signed(b['components_N'][i] * 1e3)}" for i in sub) + " mN)"
            for a, b in b_by_axis.items() if b["oppose"]]


def translation_check(motion: str, muscles: str, axis: int, *, forces_from: str, torque_reading: bool = False):
    """The set's pulls keep the globe from translating along ``axis`` (see the module docstring).

    With ``torque_reading`` the paper's sentence is ambiguous between a force along the axis
    and the torque components of its figure (Fig. 12's second and third plots); both are
    given, and the verdict is *holds only partly* when they disagree.
    """
    sub = parse_muscles(muscles)
    name = "xyz"[axis]

    def check(anat) -> Finding:
        if forces_from == "eq9":
            sol, problem = anat.eq9(motion, muscles=sub)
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
        others = {a: axis_balance(anat.model, forces, a, sub) for a in range(3) if a != axis}
        elsewhere = _opposing_axes(others, sub)
        detail = (f"{how} tensions; pulls along {name} (mN): {comps}; net {name} {signed(b['net_N'] * 1e3)} mN = "
                  f"{pct(b['net_fraction'])} of the total tension {load.tension_total_N * 1e3:.3f} mN; net force "
                  f"{vector_mN(load.net_force_N)}, |f| = {pct(np.linalg.norm(load.net_force_N) / load.tension_total_N)}"
                  " of the total tension (the orbit bears it)"
                  + (f"; the pulls oppose along {' and '.join(elsewhere)}" if elsewhere else
                     "; they oppose along no axis"))
        values = {"net_fraction": b["net_fraction"], "oppose": b["oppose"],
                  "net_force_N": load.net_force_N.tolist(),
                  "oppose_axes": [a for a, o in others.items() if o["oppose"]],
                  "components_by_axis": {"xyz"[a]: {MUSCLES[i]: float(bb["components_N"][i]) for i in sub}
                                         for a, bb in {axis: b, **others}.items()}}
        if not b["oppose"]:
            verdict = FAILS
            short = f"all pull the same way along {name} (net {pct(b['net_fraction'])})" + (
                f"; they oppose along {' and '.join(e.split(' (')[0] for e in elsewhere)}" if elsewhere else "")
        elif b["net_fraction"] <= MARGINAL_FRACTION:
            verdict, short = HOLDS, f"oppose along {name}; net {pct(b['net_fraction'])} of Σt"
        else:
            verdict, short = PARTLY, f"oppose along {name}, net {pct(b['net_fraction'])} of Σt remains"
        if torque_reading:
            torque = sol.torque_achieved
            rest = [a for a in range(3) if abs(problem.torque[a]) == 0]
            residual = max(abs(float(torque[a])) for a in rest) / float(np.linalg.norm(problem.torque))
            cancels = residual <= 1e-9
            values.update({"torque_reading_residual": residual, "force_reading": verdict})
            detail += (f". The sentence is ambiguous: read as the torque components of Fig. 12's other plots "
                       f"({' and '.join('xyz'[a] for a in rest)}), they {'cancel' if cancels else 'do not cancel'} "
                       f"(largest {residual:.1e} of |T|); read as a force along {name}, {verdict} (above)")
            if cancels and verdict != HOLDS:
                return Finding(PARTLY, f"ambiguous: torque components cancel; force along {name}: {short}",
                               detail, values=values)
        return Finding(verdict, short, detail, values=values)
    return check


def set_stiffness(anat, motion: str) -> tuple[np.ndarray, float]:
    """Eigenvalues of K (N·m/rad) of Table 4's set with its Eq. 9 forces, and the set's torque margin."""
    sol, _ = anat.eq9(motion)
    K = tension_stiffness(anat.model, sol.forces)
    s = anat.search(motion).get(table4_active(motion))
    return np.linalg.eigvalsh(K), float(s.margin) if s.balanced else 0.0


#: The stated model of the muscles' own stiffness: k_i = c t_i / L_i (N/m) with c = 10, a crude
#: short-range stiffness of an active muscle (tension t_i, path length L_i); the report gives the
#: smallest c at which each set's stiffness becomes positive definite, so the verdict's
#: sensitivity to c is explicit.
INTRINSIC_FACTOR = 10.0


def intrinsic_stiffness(model, forces, factor: float = INTRINSIC_FACTOR) -> np.ndarray:
    r"""Rotational stiffness of the muscles' own stiffness k_i = c t_i / L_i at primary position (N·m/rad).

    A rotation δ changes the length of muscle i by −r_i·δ (r_i its moment arm vector, m, the
    column of G divided by the tension scale) and its tension by −k_i r_i·δ, so the torque
    changes by −Σ k_i r_i r_iᵀ δ: K_m = c Σ (t_i / L_i) r_i r_iᵀ, positive semi-definite.
    Pushing (negative) tensions add nothing. Shape (3, 3).
    """
    geo = muscle_geometry(model)
    t = np.clip(np.asarray(forces, dtype=float) * model.tension_scale, 0.0, None)
    arms = geo.G / model.tension_scale
    return factor * (arms * (t / geo.lengths)) @ arms.T


def stiffness_model(anat, motion: str, factor: float = INTRINSIC_FACTOR) -> dict:
    """Table 4's set with its Eq. 9 forces: tension stiffness, the muscles' own, their sum, the antisymmetric part.

    Returns eigenvalues (N·m/rad) of K_t (tensions only), of K_t + K_m (the stated model),
    ``factor_for_definite``: the smallest c ≥ 0 with K_t + c Σ (t_i/L_i) r_i r_iᵀ positive
    definite (NaN when the muscles' own stiffness cannot make it so), and ``antisymmetric``
    = ½‖J − Jᵀ‖₂, the part of the torque Jacobian off equilibrium that no potential gives.
    """
    sol, _ = anat.eq9(motion)
    J = torque_jacobian(anat.model, sol.forces)
    K = 0.5 * (J + J.T)
    unit = intrinsic_stiffness(anat.model, sol.forces, 1.0)
    ev_t = np.linalg.eigvalsh(K)
    ev_total = np.linalg.eigvalsh(K + factor * unit)
    unit_ev = np.linalg.eigvalsh(unit)
    if unit_ev.min() > 1e-12 * max(unit_ev.max(), 1e-300):
        mu = eigh(K, unit, eigvals_only=True)
        c_star = max(0.0, float(-mu.min()))
    else:
        c_star = 0.0 if ev_t.min() > 0 else float("nan")
    return {"tension": ev_t, "total": ev_total, "factor_for_definite": c_star,
            "antisymmetric": float(np.linalg.norm(0.5 * (J - J.T), 2))}


def disturbance_check(anat) -> Finding:
    """Internal loading "resists external disturbance exerted in other motion directions"."""
    parts, margins, definite, definite_t, biggest, c_star, antisym = [], {}, [], [], 0.0, {}, 0.0
    for motion in MOTIONS:
        ev, m = set_stiffness(anat, motion)
        st = stiffness_model(anat, motion)
        margins[motion] = m
        definite_t.append(bool(ev.min() > 0))
        definite.append(bool(st["total"].min() > 0))
        c_star[motion] = st["factor_for_definite"]
        antisym = max(antisym, st["antisymmetric"])
        biggest = max(biggest, float(np.max(np.abs(ev))))
        label = subset_label(table4_active(motion))
        balances = anat.search(motion).get(table4_active(motion)).balanced
        parts.append(f"{motion} {label}: " + (f"margin {m:.3f}" if balances else "does not balance (margin 0)")
                     + f", K_t eigenvalues ({', '.join(signed(v * 1e6, 2) for v in ev)}), with the muscles' own "
                     f"stiffness ({', '.join(signed(v * 1e6, 2) for v in st['total'])}) µN·m/rad, positive "
                     + (f"definite from c = {c_star[motion]:.1f}" if np.isfinite(c_star[motion]) else
                        "definite for no c (a muscle must push)"))
    ratio = biggest / ORBITAL_STIFFNESS_NM_PER_RAD
    robust = all(m >= MARGINAL_FRACTION for m in margins.values())
    n_def = sum(definite)
    detail = (f"stiffness model: K = K_t + K_m, K_t the tensions' (constant tensions), K_m the muscles' own with "
              f"k_i = c t_i / L_i, c = {INTRINSIC_FACTOR:g}; Table 4's sets with their Eq. 9 tensions at 10° in "
              "0.1 s: " + "; ".join(parts)
              + f". With c = {INTRINSIC_FACTOR:g}, K is positive definite for {n_def} of 6 sets "
              f"({', '.join(m for m, d in zip(MOTIONS, definite) if d) or 'none'}); with constant tensions only "
              f"(c = 0) for {sum(definite_t)}. Off equilibrium the torque Jacobian also has an antisymmetric part "
              f"½|J − Jᵀ| up to {antisym * 1e6:.1f} µN·m/rad, comparable to these eigenvalues. "
              f"|K_t| ≤ {biggest * 1e6:.1f} µN·m/rad = {pct(ratio, 2)} of the orbit's passive stiffness "
              f"k_p = {ORBITAL_STIFFNESS_NM_PER_RAD * 1e3:.3f} mN·m/rad (K scales with the amplitude, margins do "
              "not); all six muscles together tolerate any disturbance (margin ∞)")
    values = {"margins": margins, "max_abs_stiffness_Nm_per_rad": biggest, "stiffness_over_orbit": ratio,
              "positive_definite": definite, "positive_definite_tension_only": definite_t,
              "factor_for_definite": c_star, "antisymmetric_Nm_per_rad": antisym,
              "intrinsic_factor": INTRINSIC_FACTOR}
    small = min(margins, key=margins.get)
    if robust and all(definite):
        return Finding(HOLDS, "margins ≥ 5 % and K positive definite", detail, values=values)
    if robust or all(definite):
        return Finding(PARTLY, f"smallest margin {margins[small]:.3f} ({small}); K definite: {all(definite)}",
                       detail, values=values)
    weakest = (f"{small}'s set does not balance" if margins[small] == 0 else f"margin {margins[small]:.3f} ({small})")
    return Finding(FAILS, f"{weakest}; K (c = {INTRINSIC_FACTOR:g}) definite for {n_def} of 6 sets", detail,
                   values=values)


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
                   "tension_abs_total_N": float(np.sum(np.abs(load.tensions_N))),
                   "net_over_abs_total": float(np.linalg.norm(load.net_force_N) / np.sum(np.abs(load.tensions_N))),
                   "cocontraction_torque": load.cocontraction_torque,
                   "cocontraction_force": load.cocontraction_force,
                   "stiffness_min_Nm_per_rad": float(ev.min()), "stiffness_max_Nm_per_rad": float(ev.max()),
                   "margin": float(s.margin) if s.balanced else float("nan"),
                   "negative": bool(np.any(load.tensions_N < 0))}
            row.update({f"net_force_{a}_N": float(v) for a, v in zip("xyz", load.net_force_N)})
            rows.append(PAPER_LOADING.check_row(row))
    return rows
