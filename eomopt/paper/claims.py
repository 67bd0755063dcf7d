"""The paper's claims, one per row, each with the rule that checks it (see eomopt.paper.verdicts).

Conditions of every check unless the rule says otherwise: the eye at primary position;
the target torque I α along the motion's axis with α = 2θ/t², θ = 10° (eomopt's assumption:
the paper gives only t = 0.1 s), no Hill bounds; balance means the search's test (relative
tolerance 1e-9, a checked Farkas certificate for every set that cannot).
"""

from __future__ import annotations

from eomopt.formulations.closed_form import table4_active
from eomopt.mechanics.motions import MOTIONS
from eomopt.model.muscles import subset_label
from eomopt.model.paper_data import TABLE1, TABLE3, THIRD_MUSCLE
from eomopt.paper import checks_cases as cases
from eomopt.paper import checks_count as count
from eomopt.paper import checks_loading as loading
from eomopt.paper import checks_tables as tables
from eomopt.paper.verdicts import AMPLITUDE_DEPENDS, AMPLITUDE_FREE, AMPLITUDE_SCALES, MARGINAL_FRACTION, Claim

_FRAC = f"{MARGINAL_FRACTION:.0%}"

TABLE1_GROUP = "Table 1: muscle roles (after Wright [20])"
TABLE3_GROUP = "Table 3: the paper's revised roles of MR and LR"
TABLE4_GROUP = "Table 4 and Eq. 6–9: the load-distribution algorithm"
CASES_GROUP = "Section IV: the simulated cases (Figs. 7–12), 10° in 0.1 s"
COUNT_GROUP = "How many muscles a motion needs"
LOADING_GROUP = "Internal loading, disturbance rejection, stability"

CLAIMS: list[Claim] = [
    # --- Table 1 -------------------------------------------------------------------------------
    *[Claim(f"t1-{m}", TABLE1_GROUP, f"{m}: " + ", ".join(TABLE1[m]) + (" only" if len(TABLE1[m]) == 1 else ""),
            "Table 1",
            f"holds: the moment column's signs match every listed effect and its components are in the listed order "
            f"(MR/LR: every other component below {_FRAC} of the main one); partly: 1st effect right, another sign or "
            f"the order differs; fails: 1st effect wrong; marginal: a listed component below {_FRAC} of the main one",
            tables.table1_check(m), counted=m not in TABLE3,
            note="revised by the paper itself in Table 3" if m in TABLE3 else "")
      for m in ("MR", "LR", "SR", "IR", "SO", "IO")],
    # --- Table 3 -------------------------------------------------------------------------------
    *[Claim(f"t3-{m}-{k}", TABLE3_GROUP, f"{m} {('2nd', '3rd')[k - 1]} effect: {TABLE3[m][k]}", "Table 3",
            f"the sign of the moment column's component about that axis; marginal below {_FRAC} of the main one",
            tables.table3_sign_check(m, k)) for m in ("MR", "LR") for k in (1, 2)],
    *[Claim(f"t3-third-{motion}", TABLE3_GROUP,
            f"{THIRD_MUSCLE[motion][1]} is the third muscle of {motion} ({THIRD_MUSCLE[motion][0]}+"
            f"{THIRD_MUSCLE[motion][1]})", "Section IV, Table 3",
            f"holds: {THIRD_MUSCLE[motion][0]}+{THIRD_MUSCLE[motion][1]} is a minimal balancing set and "
            f"{THIRD_MUSCLE[motion][0]} does not balance; partly: it balances but is not minimal or the pair already "
            "balances; fails: it does not balance", tables.third_muscle_check(motion))
      for motion in ("depression", "elevation", "intorsion", "extorsion")],
    # --- Table 4 and Eq. 6–9 -------------------------------------------------------------------
    *[Claim(f"t4-{m}", TABLE4_GROUP, f"{m} by {subset_label(table4_active(m))} (Eq. 9)", "Table 4, Appendix",
            "holds: Eq. 9 (Table 4's [A], reduced reading) gives three positive tensions and G F = T "
            "(|GF−T|/|T| ≤ 1e-9); fails: a tension is negative", tables.table4_check(m), amplitude=AMPLITUDE_SCALES)
      for m in MOTIONS],
    Claim("eq6", TABLE4_GROUP, "Eq. 6 alone (the pseudo-inverse) can give negative muscle forces, hence Eq. 7–9",
          "Section III.B", "holds: G⁺T over all six muscles has a negative tension for some primitive motion",
          tables.eq6_check, amplitude=AMPLITUDE_SCALES),
    Claim("eq9", TABLE4_GROUP, "Eq. 7–9 switch the muscles outside the set off ([A] F = α, α = 0)",
          "Section III.B, IV.A",
          "holds: the literal B⁺ of Eq. 9 gives [A] F = 0 (to 1e-9) for Table 4's sets and for SO+IR, in SI and in "
          "the paper's units; partly: only where (G; A) F = (T; α) is consistent", tables.eq9_check),
    # --- Section IV: the simulated cases --------------------------------------------------------
    Claim("sim-adduction", CASES_GROUP, "adduction by SR+MR+IR: three positive forces, no rotation about x or y",
          "Figs. 7–8, Eq. 11",
          "holds: Eq. 9 tensions > 0 all along the simulated motion and the nnls simulation leaves < 1e-4° off the "
          "axis; fails otherwise", cases.balanced_case_check("adduction-SR+MR+IR")),
    Claim("sim-so-ir-sign", CASES_GROUP, "depression by SO+IR alone leaves a clockwise rotation about z",
          "Section IV, Fig. 10", "holds: the z rotation is clockwise (< −1e-4°); under each force rule (nnls and two "
          "axes simulated, literal Eq. 9 static); depends on the force rule where they disagree",
          cases.so_ir_sign_check),
    Claim("sim-so-ir-size", CASES_GROUP, "that rotation is 0.86°", "Section IV",
          "a size: not testable without the amplitude, which the paper does not give; the amplitude at which "
          "0.86° follows is reported under each force rule", cases.so_ir_size_check, amplitude=AMPLITUDE_DEPENDS),
    Claim("sim-so-ir-y", CASES_GROUP, "depression by SO+IR: the y torque sum is zero (no rotation about y)",
          "Section IV, Fig. 10",
          f"holds: the y rotation is below {_FRAC} of the z rotation at 10° in 0.1 s, under each force rule (nnls, "
          "exact on the x and y rows, literal Eq. 9 in the paper's units); depends on the force rule where they "
          "disagree",
          cases.so_ir_y_check),
    Claim("sim-one-direction", CASES_GROUP, "with two muscles (elevation, depression) the residual motion remains "
          "in one direction", "Section IV",
          f"holds: for SR+IO (elevation) and SO+IR (depression) the second off-axis component is below {_FRAC} of "
          "the first; partly: for one of the two; under each force rule (static), depends on the force rule where "
          "they disagree", cases.two_muscle_one_axis_check),
    Claim("sim-so-ir-mr", CASES_GROUP, "adding MR cancels the residual: depression by SO+IR+MR", "Figs. 11–12, Eq. 13",
          "holds: Eq. 9 tensions > 0 all along and < 1e-4° off the axis", cases.balanced_case_check("depression-SO+IR+MR")),
    Claim("sim-extra-loading", CASES_GROUP, "from Fig. 9a to 11a the forces change, generating extra antagonistic "
          "internal loading", "Section IV",
          "holds: the torque co-contraction c_τ of SO+IR+MR (Eq. 9) exceeds that of SO+IR at the start, under nnls "
          "and under the two-axes rule; the size of the change is given for each",
          cases.force_change_check),
    Claim("sim-lengths", CASES_GROUP, "the muscle length changes of Figs. 7b, 9b, 11b", "Figs. 7b, 9b, 11b",
          "not testable: the paper shows curves without values; the model's length changes and each muscle's work "
          "are given", cases.lengths_check, amplitude=AMPLITUDE_SCALES),
    Claim("sim-others-negligible", CASES_GROUP, "the other muscles' forces are negligible, with the Hill model the "
          "paper says it employs", "Figs. 7a, 9a, 11a; Section III.C",
          f"holds: at the end of each case the passive (Thelen) tension of every muscle outside the set is below "
          f"{_FRAC} of the set's largest active tension, under every l_opt tried (primary-position length, ±10 %, "
          "SEE-KID's L0, UPAT's lengths); not testable when they disagree (the paper gives no Hill lengths)",
          cases.negligible_others_check,
          amplitude=AMPLITUDE_DEPENDS),
    # --- how many muscles -----------------------------------------------------------------------
    Claim("three", COUNT_GROUP, "every primitive motion needs three muscles", "Abstract, Section IV, Conclusion",
          "holds: the fewest muscles that balance each motion is 3 (no single muscle or pair, each refuted by a "
          "checked certificate); the closest pair's residual is the tolerance at which a pair would pass",
          count.three_check),
    Claim("clinical", COUNT_GROUP, "clinical view [21]: two muscles suffice for elevation, depression, ex- and "
          "intorsion", "Section II.B, Discussion", "holds: some pair balances one of these motions",
          count.clinical_check, counted=False, note="the paper rejects this view; the model agrees with the paper"),
    Claim("mixed", COUNT_GROUP, "mixed motions need at least three muscles", "Discussion",
          "holds: no single muscle or pair balances any sampled torque (gaze field, 2000 oblique directions) and "
          "no exception exists; partly: exceptions exist only on a set of measure zero",
          count.mixed_check),
    Claim("n-plus-1", COUNT_GROUP, "N + 1 = 4 one-way inputs are needed to make every output of N = 3 DOF",
          "Introduction", "holds: the smallest muscle sets whose moments make every torque have 4 muscles",
          count.n_plus_one_check),
    Claim("parallel", COUNT_GROUP, "with muscle axes parallel to the anatomical axes six muscles would be needed "
          "(two for the motion, four for internal loading)", "Section II.B, Discussion",
          "counterfactual G with each column on its first-effect axis; holds: making every torque then needs six "
          "muscles (the real geometry fewer) and a primitive motion needs two; partly: one of the two",
          count.parallel_check),
    # --- internal loading -----------------------------------------------------------------------
    Claim("load-elevation-x", LOADING_GROUP, "SR and IO (elevation) oppose along x: this keeps the eyeball from "
          "translation along the x-axis", "Section II.B, Fig. 4(a)",
          f"holds: their pulls' x components have opposite signs and the net x force is ≤ {_FRAC} of the total "
          "tension; partly: they oppose but more remains; fails: they pull the same way (nnls tensions of SR+IO)",
          loading.translation_check("elevation", "SR+IO", 0, forces_from="nnls")),
    Claim("load-adduction-z", LOADING_GROUP, "SR+MR+IR (adduction): internal loading keeps the eye from translating "
          "along z", "Section II.B, Fig. 4(c)", "as above, along z, Eq. 9 tensions",
          loading.translation_check("adduction", "SR+MR+IR", 2, forces_from="eq9")),
    Claim("load-depression-x", LOADING_GROUP, "SO+IR+MR (depression): the internal loading along x is completely "
          "cancelled", "Section IV, Fig. 12",
          "as above, along x, Eq. 9 tensions; the sentence is ambiguous (a force along x, or the torque components "
          "of Fig. 12's other plots): both readings are given, partly when they disagree",
          loading.translation_check("depression", "SO+IR+MR", 0, forces_from="eq9", torque_reading=True)),
    Claim("load-disturbance", LOADING_GROUP, "the antagonistic internal loading resists external disturbances in "
          "the other directions", "Introduction, Section II.B, IV.B, Conclusion",
          f"holds: every Table 4 set tolerates disturbance torques of {_FRAC} of |T| in every direction (torque "
          "margin) and its stiffness K = K_t + K_m (tensions, and the muscles' own k_i = 10 t_i / L_i) is positive "
          "definite; partly: one of the two; fails: neither",
          loading.disturbance_check, amplitude=AMPLITUDE_SCALES),
    Claim("load-stability", LOADING_GROUP, "the arrangement ensures stability in the other directions",
          "Abstract", "not testable in this model (no feedback law); the tension stiffness is given",
          loading.stability_check, amplitude=AMPLITUDE_SCALES),
]

GROUPS = list(dict.fromkeys(c.group for c in CLAIMS))


def claim(key: str) -> Claim:
    """The claim called ``key``."""
    for c in CLAIMS:
        if c.key == key:
            return c
    raise KeyError(f"no claim {key!r}")


__all__ = ["AMPLITUDE_FREE", "CLAIMS", "GROUPS", "claim"]
