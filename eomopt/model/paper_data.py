"""The paper's own data, listed once: Kim, Imran & Yi, IEEE Access 8 (2020).

Everything eomopt takes from the paper besides its anatomy (Table 2, which lives in
``problems/kim2020.toml``): the muscle roles of Tables 1 and 3, the constraint matrices
of Table 4 (Appendix), the few numbers its text gives, and the three cases it simulates
(Section IV, Figs. 7–12). Facts from the paper with their place in it; nothing here is
computed. The published text lost every minus sign; where a sign matters it is restored
as described in docs/conventions.md and said so below.

What the paper does *not* give is stated here too, because eomopt must assume it: the
amplitude of the simulated motions (the paper says only "constant angular acceleration
for 0.1 second"; eomopt assumes 10°, :data:`eomopt.mechanics.motions.DEFAULT_ANGLE_DEG`)
and the signs of two sub-millimetre pulley heights (:data:`UNSIGNED_PULLEY_HEIGHTS_MM`).
"""

from __future__ import annotations

from dataclasses import dataclass

#: Table 1 (after Wright 2003, the paper's [20]): 1st, 2nd and 3rd effect of each muscle.
#: MR and LR have no 2nd or 3rd effect ("-"); the paper revises those two rows in Table 3.
TABLE1: dict[str, tuple[str, ...]] = {
    "MR": ("adduction",),
    "LR": ("abduction",),
    "SR": ("elevation", "intorsion", "adduction"),
    "IR": ("depression", "extorsion", "adduction"),
    "SO": ("intorsion", "depression", "abduction"),
    "IO": ("extorsion", "elevation", "abduction"),
}

#: Table 3: the paper's revised roles of MR and LR (1st, 2nd, 3rd effect); the other four
#: rows repeat Table 1.
TABLE3: dict[str, tuple[str, ...]] = {
    "MR": ("adduction", "depression", "intorsion"),
    "LR": ("abduction", "elevation", "extorsion"),
}

#: Table 4 (Appendix): [A] of Eq. 7 per primitive motion, columns in the paper's order
#: (SR, SO, LR, MR, IR, IO); every α is 0. Each row e_iᵀ switches muscle i off.
TABLE4_PAPER: dict[str, list[list[int]]] = {
    "elevation": [[0, 1, 0, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0]],
    "depression": [[1, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 0, 1]],
    "adduction": [[0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 0, 1]],
    "abduction": [[1, 0, 0, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0]],
    "extorsion": [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]],
    "intorsion": [[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]],
}

#: The third muscle Section IV and Table 3 add to the clinical two-muscle sets [21]:
#: motion → (clinical pair, added muscle). The text's sentence on elevation names SO and
#: IR as the partners of LR, which contradicts its own Tables 3 and 4 (SR and IO); the
#: tables' reading is used.
THIRD_MUSCLE: dict[str, tuple[str, str]] = {
    "depression": ("SO+IR", "MR"),
    "elevation": ("SR+IO", "LR"),
    "intorsion": ("SR+SO", "MR"),
    "extorsion": ("IR+IO", "LR"),
}

#: The clinical view the paper cites [21] and rejects: two muscles for these motions.
CLINICAL_TWO_MUSCLE_MOTIONS = ("elevation", "depression", "extorsion", "intorsion")

#: Section IV (after Eq. 12): depression by SO+IR alone "rotates clock wisely by 0.86
#: degrees about the z-axis"; signed (counter-clockwise positive, docs/conventions.md).
SO_IR_RESIDUAL_Z_DEG = -0.86

#: Section IV (Fig. 8, third plot): the adduction torque "T_z = 4.8 × 10⁴ mg.mm²/sec²".
ADDUCTION_TZ_MG_MM2_S2 = 4.8e4
#: One mg·mm²/s² in N·m (1e-6 kg × 1e-6 m² / s²).
MG_MM2_S2_IN_NM = 1e-12
#: The same torque in N·m.
ADDUCTION_TZ_NM = ADDUCTION_TZ_MG_MM2_S2 * MG_MM2_S2_IN_NM

#: Section IV.B: "Give constant angular acceleration for 0.1 second"; no amplitude given.
TRAJECTORY_DURATION_S = 0.1

#: The paper's units (Table 2 and the text): lengths in mm, masses in mg (torques in
#: mg·mm²/s²). One unit of force, length and torque in SI, for reading its equations
#: in its own units.
PAPER_UNITS = {"length_m": 1e-3, "force_N": 1e-9, "torque_Nm": 1e-12}

#: Table 2's pulley heights (mm) whose sign neither anatomy nor the paper settles; the
#: problem file kim2020.toml signs them LR −0.33, MR +0.14 (docs/conventions.md §1).
UNSIGNED_PULLEY_HEIGHTS_MM = {"LR": 0.33, "MR": 0.14}


@dataclass(frozen=True)
class PaperCase:
    """One simulated case of Section IV.

    Attributes:
        key: short identifier, e.g. ``depression-SO+IR``.
        motion: the primitive motion.
        muscles: the muscle set, as the paper names it (e.g. ``"SO,IR"``).
        figures: the figures that show it.
        equation: the equation of its torque sum.
        statement: what the paper says of it.
    """

    key: str
    motion: str
    muscles: str
    figures: str
    equation: str
    statement: str


#: The paper's simulated cases (Section IV.B), in the paper's order.
PAPER_CASES: tuple[PaperCase, ...] = (
    PaperCase("adduction-SR+MR+IR", "adduction", "SR,MR,IR", "Figs. 7–8", "Eq. 11",
              "three positive forces; the x and y torque sums are zero: no rotation about x or y"),
    PaperCase("depression-SO+IR", "depression", "SO,IR", "Figs. 9–10", "Eq. 12",
              "positive forces; y torque sum zero, z sum negative: 0.86° clockwise about z"),
    PaperCase("depression-SO+IR+MR", "depression", "SO,IR,MR", "Figs. 11–12", "Eq. 13",
              "adding MR cancels the residual: x, y and z balanced apart from the motion"),
)


def paper_case(key: str) -> PaperCase:
    """The simulated case called ``key`` (KeyError naming the known ones otherwise)."""
    for case in PAPER_CASES:
        if case.key == key:
            return case
    raise KeyError(f"no paper case {key!r}; known: {', '.join(c.key for c in PAPER_CASES)}")
