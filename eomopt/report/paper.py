r"""``eomopt paper``: the paper's claims checked against the model, as a Markdown report.

Kim, Imran & Yi (2020) make claims about which muscles produce each primitive motion
(Tables 1, 3, 4 and the worked examples of Section IV). This module evaluates every claim
on each anatomy and writes one row per claim with the model's numbers and a verdict:

* **holds**: every part of the claim is what the model computes;
* **holds only partly**: the main part holds, a secondary part does not (the row says which);
* **fails**: the main part of the claim is contradicted.

The rules for each claim are fixed in :data:`CLAIMS` (and printed in the report); no
tolerance is tuned to the outcome. Conditions of every check: the eye at primary
position, the target torque I α along the motion's axis with α = 2θ/t² for θ = 10°,
t = 0.1 s (the paper's constant-acceleration trajectory), no Hill bounds unless stated,
and the balance tolerance of :mod:`eomopt.analysis.search` (1e-9 relative).

Sensitivity. The two sub-millimetre pulley heights the paper's data cannot sign (LR
pulley z, MR pulley z) are flipped one at a time and together; a claim whose verdict
changes under a flip is reported as *fragile*.

Extra sections. The report is a list of sections (functions of the loaded anatomies that
return Markdown); :func:`paper_report` appends the simulation section of
``eomopt.report.paper_simulation.simulation_section(models)`` when that module exists.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import importlib.util
import logging
import math
import platform
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eomopt import __version__
from eomopt.analysis.search import DEFAULT_RTOL, SearchResult, search_subsets
from eomopt.errors import InputError
from eomopt.files import write_text_atomic
from eomopt.formulations.closed_form import table4_active
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import DEFAULT_ANGLE_DEG, DEFAULT_DURATION_S, MOTIONS, default_magnitude
from eomopt.model.eye import EyeModel
from eomopt.model.muscles import MUSCLES, parse_muscles, subset_label
from eomopt.model.problem_file import PROBLEMS_DIR, load_problem, problem_hash, resolve_problem
from eomopt.solvers.engine import ForceSolver
from eomopt.solvers.registry import solver_versions

logger = logging.getLogger(__name__)

#: The bundled anatomies the report covers by default.
DEFAULT_PROBLEMS = ("kim2020", "seekid", "volkmann")
#: Default output file of ``eomopt paper``.
DEFAULT_OUTPUT = Path("reports") / "paper-claims.md"

HOLDS, PARTLY, FAILS = "holds", "holds only partly", "fails"

#: Motion → (axis index, sign) of its torque.
_AXIS = {m: (int(np.flatnonzero(v)[0]), float(v[np.flatnonzero(v)[0]])) for m, v in MOTIONS.items()}
_EFFECT = {  # clinical effect name → motion name
    "Adduction": "adduction", "Abduction": "abduction", "Elevation": "elevation", "Depression": "depression",
    "Intorsion": "intorsion", "Extorsion": "extorsion",
}
#: Table 1 of the paper (clinical roles, after Wright 2003): 1st, 2nd, 3rd effect.
TABLE1 = {
    "MR": ("adduction",), "LR": ("abduction",),
    "SR": ("elevation", "intorsion", "adduction"), "IR": ("depression", "extorsion", "adduction"),
    "SO": ("intorsion", "depression", "abduction"), "IO": ("extorsion", "elevation", "abduction"),
}
#: Table 3 of the paper: the modified roles of MR and LR (2nd and 3rd effects).
TABLE3 = {"MR": ("adduction", "depression", "intorsion"), "LR": ("abduction", "elevation", "extorsion")}
#: Off-axis components of MR and LR below this fraction of their main component count as
#: "no 2nd/3rd effect" (Table 1's "-"), a threshold fixed before looking at the data.
PURE_FRACTION = 0.10
#: Relative residual under which G F = T counts as exact for the closed-form checks.
EXACT_RTOL = 1e-9
#: The paper's depression example: off-axis rotation of SO+IR after 0.1 s (deg), clockwise about z.
PAPER_DEPRESSION_OFFAXIS_DEG = 0.86


# --- per-anatomy computations ---------------------------------------------------------
@dataclass
class Anatomy:
    """One model and the computations the claims share (computed lazily, cached).

    Args:
        label: name shown in the report (``kim2020``, ``kim2020, LR z flipped``).
        model: the eye model.
        hill: apply Hill bounds in the searches.
    """

    label: str
    model: EyeModel
    hill: bool = False
    _searches: dict = field(default_factory=dict, repr=False)
    _pinv: ForceSolver = field(default=None, repr=False)

    @property
    def G(self) -> np.ndarray:
        """Moment matrix at primary position (N·m per unit F)."""
        return self.search("elevation").G

    def search(self, motion: str) -> SearchResult:
        """The full subset search for a motion (cached)."""
        if motion not in self._searches:
            self._searches[motion] = search_subsets(self.model, motion=motion, hill=self.hill)
        return self._searches[motion]

    def pinv_augmented(self, motion: str, muscles=None):
        """The paper's Eq. 9 on Table 4's set (or on ``muscles``): (Solution, ForceProblem)."""
        if self._pinv is None:
            self._pinv = ForceSolver("pinv-augmented")
        problem = force_problem(self.model, motion=motion, muscles=muscles)
        return self._pinv.solve(problem), problem


@dataclass(frozen=True)
class Finding:
    """The model's answer to one claim on one anatomy."""

    verdict: str
    detail: str


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and the rule that checks it.

    Attributes:
        key: short identifier (used for the sensitivity table).
        group: report section (``Table 1``, ``Table 4``, ``Text``, ...).
        text: the claim as the paper makes it.
        rule: how the verdict is decided.
        check: function of an :class:`Anatomy` returning a :class:`Finding`.
    """

    key: str
    group: str
    text: str
    rule: str
    check: Callable[[Anatomy], Finding]


# --- formatting helpers ---------------------------------------------------------------
def _mN(forces, subset=None) -> str:
    idx = range(len(MUSCLES)) if subset is None else subset
    return ", ".join(f"{MUSCLES[i]} {forces[i] * 1e3:.4f}" for i in idx) + " mN"


def _deg(theta: float) -> str:
    return f"{theta:+.3f}°"


def _rot_words(theta: float, axis: int) -> str:
    """'counter-clockwise' / 'clockwise' about an axis for a signed angle."""
    name = "xyz"[axis]
    return f"{abs(theta):.3f}° {'counter-clockwise' if theta > 0 else 'clockwise'} about {name}"


def _set_list(sets, limit=None) -> str:
    labels = [s.label if hasattr(s, "label") else s for s in sets]
    if limit is not None and len(labels) > limit:
        labels = labels[:limit] + [f"… ({len(labels) - limit} more)"]
    return ", ".join(labels) if labels else "none"


# --- Table 1 and Table 3 --------------------------------------------------------------
def _column_effects(G: np.ndarray, muscle: str) -> list[tuple[str, float]]:
    """The effects of one moment column, largest first: [(motion, |component| N·m per unit F)]."""
    g = G[:, MUSCLES.index(muscle)]
    out = []
    for axis in range(3):
        sign = 1.0 if g[axis] >= 0 else -1.0
        motion = next(m for m, (a, s) in _AXIS.items() if a == axis and s == sign)
        out.append((motion, abs(float(g[axis]))))
    return sorted(out, key=lambda e: -e[1])


def _table1_check(muscle: str) -> Callable[[Anatomy], Finding]:
    def check(anat: Anatomy) -> Finding:
        G = anat.G
        g = G[:, MUSCLES.index(muscle)]
        effects = TABLE1[muscle]
        col = "(" + ", ".join(f"{v * 1e3:+.3f}" for v in g) + ") mN·m/N"
        model_order = _column_effects(G, muscle)
        order_text = " > ".join(f"{m} {v * 1e3:.3f}" for m, v in model_order)
        signs = []
        for e in effects:
            axis, sign = _AXIS[e]
            signs.append(np.sign(g[axis]) == sign)
        if not signs[0]:
            return Finding(FAILS, f"column {col}; 1st effect {effects[0]} has the wrong sign; model: {order_text}")
        if len(effects) == 1:
            main = abs(g[_AXIS[effects[0]][0]])
            off = max(abs(g[a]) for a in range(3) if a != _AXIS[effects[0]][0])
            frac = off / main
            verdict = HOLDS if frac < PURE_FRACTION else PARTLY
            return Finding(verdict, f"column {col}; largest off-axis component {frac:.1%} of the main one "
                                    f"(threshold {PURE_FRACTION:.0%}); model: {order_text}")
        order_ok = [m for m, _ in model_order] == list(effects)
        bad = [e for e, ok in zip(effects, signs) if not ok]
        if not bad and order_ok:
            return Finding(HOLDS, f"column {col}; signs and order as Table 1: {order_text}")
        parts = []
        if bad:
            parts.append("wrong sign for " + ", ".join(bad))
        if not order_ok:
            parts.append("order differs")
        return Finding(PARTLY, f"column {col}; {'; '.join(parts)}; model: {order_text}")
    return check


def _table3_column_check(muscle: str, rank: int) -> Callable[[Anatomy], Finding]:
    effect = TABLE3[muscle][rank]

    def check(anat: Anatomy) -> Finding:
        g = anat.G[:, MUSCLES.index(muscle)]
        axis, sign = _AXIS[effect]
        main_axis = _AXIS[TABLE3[muscle][0]][0]
        comp = float(g[axis])
        frac = abs(comp) / abs(float(g[main_axis]))
        ok = np.sign(comp) == sign
        model_effect = next(m for m, (a, s) in _AXIS.items() if a == axis and s == np.sign(comp))
        return Finding(HOLDS if ok else FAILS,
                       f"{'xyz'[axis]} component {comp * 1e3:+.4f} mN·m/N ({frac:.1%} of the main one): "
                       f"{model_effect}")
    return check


def _completes_check(motion: str, muscles: str, baseline: str | None = None) -> Callable[[Anatomy], Finding]:
    """The set ``muscles`` balances ``motion`` (and, when given, ``baseline`` ⊂ it does not)."""
    sub = parse_muscles(muscles)

    def check(anat: Anatomy) -> Finding:
        res = anat.search(motion).get(sub)
        sol, _ = anat.pinv_augmented(motion, muscles=sub)
        forces = _mN(sol.forces, sub)
        if res.balanced:
            status = "minimal" if res.minimal else "balanced, not minimal"
            text = f"{subset_label(sub)} {status}, margin {res.margin:.3f}; Eq. 9 forces {forces}"
            if baseline is not None:
                base = anat.search(motion).get(parse_muscles(baseline))
                if base.balanced:
                    return Finding(PARTLY, text + f"; but {baseline} alone already balances")
            return Finding(HOLDS, text)
        return Finding(FAILS, f"{subset_label(sub)} cannot balance {motion} (certificate gap "
                              f"{res.certificate_gap_Nm:.3e} N·m); Eq. 9 forces {forces}; residual "
                              f"{np.linalg.norm(res.residual_Nm):.3e} N·m leaves {res.offaxis_total_deg:.3f}° off-axis")
    return check


# --- Table 4 --------------------------------------------------------------------------
def _table4_check(motion: str) -> Callable[[Anatomy], Finding]:
    def check(anat: Anatomy) -> Finding:
        sub = table4_active(motion)
        sol, problem = anat.pinv_augmented(motion)
        f = sol.forces
        rel = float(np.linalg.norm(problem.G @ f - problem.torque) / np.linalg.norm(problem.torque))
        positive = bool(np.all(f[list(sub)] > 0))
        exact = rel <= EXACT_RTOL
        res = anat.search(motion).get(sub)
        role = "a minimal set" if res.minimal else ("balanced" if res.balanced else "not balanced")
        cheapest = anat.search(motion).minimal_sets()
        rank = next((k + 1 for k, s in enumerate(cheapest) if s.subset == res.subset), None)
        rank_text = f", rank {rank} of {len(cheapest)} minimal sets by l2 cost" if rank else ""
        detail = (f"Eq. 9 forces {_mN(f, sub)}; |GF−T|/|T| = {rel:.1e}; search: {role}{rank_text}; "
                  f"l2-cheapest minimal set {cheapest[0].label if cheapest else 'none'}")
        if positive and exact:
            return Finding(HOLDS, detail)
        if exact:
            neg = ", ".join(MUSCLES[i] for i in sub if f[i] <= 0)
            return Finding(FAILS, f"needs {neg} to push; " + detail)
        return Finding(PARTLY if positive else FAILS, detail)
    return check


# --- the text's claims ------------------------------------------------------------------
def _adduction_check(anat: Anatomy) -> Finding:
    sub = parse_muscles("SR,MR,IR")
    sol, problem = anat.pinv_augmented("adduction", muscles=sub)
    f = sol.forces
    achieved = problem.G @ f
    tn = np.linalg.norm(problem.torque)
    xy = float(np.max(np.abs(achieved[:2]))) / tn
    positive = bool(np.all(f[list(sub)] > 0))
    detail = (f"Eq. 9 forces {_mN(f, sub)}; torque x, y = {achieved[0]:+.2e}, {achieved[1]:+.2e} N·m "
              f"({xy:.1e} of |T|), z = {achieved[2]:.4e} N·m")
    if positive and xy <= EXACT_RTOL:
        return Finding(HOLDS, detail)
    if xy <= EXACT_RTOL:
        return Finding(FAILS, "x, y balanced only with a pushing muscle: " + detail)
    return Finding(FAILS, detail)


def _depression_two_check(anat: Anatomy) -> Finding:
    res = anat.search("depression").get("SO+IR")
    sol, problem = anat.pinv_augmented("depression", muscles="SO,IR")
    r_pa = problem.G @ sol.forces - problem.torque
    from eomopt.analysis.search import offaxis_rotation

    off_pa = offaxis_rotation(r_pa, problem.torque, anat.model.inertia)
    off = res.offaxis_deg
    z, y = float(off[2]), float(off[1])
    parts = [
        f"nnls on SO+IR: residual ({', '.join(f'{v:+.2e}' for v in res.residual_Nm)}) N·m → "
        f"{_rot_words(z, 2)}, {_rot_words(y, 1)} after {DEFAULT_DURATION_S:g} s",
        f"Eq. 9 on SO+IR: {_rot_words(float(off_pa[2]), 2)}, {_rot_words(float(off_pa[1]), 1)}",
        f"per degree of depression: {abs(z) / DEFAULT_ANGLE_DEG:.4f}° about z",
        f"balanced: {res.balanced} (certificate gap {res.certificate_gap_Nm:.2e} N·m)",
    ]
    detail = "; ".join(parts)
    if res.balanced or z >= 0:
        return Finding(FAILS, detail)
    y_zero = abs(y) <= 0.1 * abs(z)
    close = abs(abs(z) - PAPER_DEPRESSION_OFFAXIS_DEG) <= 0.1 * PAPER_DEPRESSION_OFFAXIS_DEG
    if y_zero and close:
        return Finding(HOLDS, detail)
    missing = []
    if not close:
        missing.append(f"{abs(z):.2f}° not 0.86° (±10%)")
    if not y_zero:
        missing.append("the y torque is not balanced")
    return Finding(PARTLY, "clockwise about z as the paper says, but " + " and ".join(missing) + "; " + detail)


def _three_check(anat: Anatomy) -> Finding:
    sizes = {m: anat.search(m).min_size() for m in MOTIONS}
    pairs = []
    for m in MOTIONS:
        res = anat.search(m)
        best = min((s for s in res.subsets if s.size == 2), key=lambda s: float(np.linalg.norm(s.residual_Nm)))
        rel = float(np.linalg.norm(best.residual_Nm) / np.linalg.norm(res.torque))
        pairs.append(f"{m} {best.label} ({rel:.1%} of |T| left, {best.offaxis_total_deg:.2f}° off-axis)")
    detail = ("fewest muscles: " + ", ".join(f"{m} {k}" for m, k in sizes.items())
              + "; closest pair (least nnls residual): " + "; ".join(pairs))
    if all(k == 3 for k in sizes.values()):
        return Finding(HOLDS, detail)
    if all(k is not None and k >= 3 for k in sizes.values()):
        return Finding(PARTLY, detail)
    return Finding(FAILS, detail)


def _two_clinical_check(anat: Anatomy) -> Finding:
    motions = ("elevation", "depression", "extorsion", "intorsion")
    balanced_pairs = {m: [s.label for s in anat.search(m).subsets if s.size == 2 and s.balanced] for m in motions}
    certified = all(s.certificate_ok for m in motions for s in anat.search(m).subsets if s.size == 2)
    parts = []
    for m, v in balanced_pairs.items():
        if v:
            parts.append(f"{m}: {', '.join(v)} balance")
            continue
        res = anat.search(m)
        best = min((s for s in res.subsets if s.size == 2), key=lambda s: float(np.linalg.norm(s.residual_Nm)))
        rel = float(np.linalg.norm(best.residual_Nm) / np.linalg.norm(res.torque))
        parts.append(f"{m}: no pair balances, the closest ({best.label}) leaves {rel:.1%} of |T|")
    detail = "; ".join(parts)
    detail += f"; every pair's certificate checked: {certified}"
    if any(balanced_pairs.values()):
        return Finding(HOLDS, detail)
    return Finding(FAILS, detail)


CLAIMS: list[Claim] = [
    *[Claim(f"t1-{m}", "Table 1", f"{m}: " + ", ".join(TABLE1[m]) + (" only" if len(TABLE1[m]) == 1 else ""),
            "holds: signs of the moment column match every listed effect and |components| are in the "
            "listed order (MR/LR: off-axis < 10% of the main component); partly: 1st effect right, "
            "another sign or the order differs; fails: 1st effect wrong",
            _table1_check(m)) for m in ("MR", "LR", "SR", "IR", "SO", "IO")],
    *[Claim(f"t3-{m}-{k}", "Table 3", f"{m} {('2nd', '3rd')[k - 1]} effect: {TABLE3[m][k]}",
            "column reading: the sign of the moment column's component about that axis",
            _table3_column_check(m, k)) for m in ("MR", "LR") for k in (1, 2)],
    Claim("t3-MR-dep", "Table 3", "MR is the third muscle of depression (SO+IR+MR)",
          "holds: SO+IR+MR balances depression and SO+IR does not", _completes_check("depression", "SO+IR+MR", "SO+IR")),
    Claim("t3-LR-ele", "Table 3", "LR is the third muscle of elevation (SR+IO+LR)",
          "holds: SR+IO+LR balances elevation and SR+IO does not", _completes_check("elevation", "SR+IO+LR", "SR+IO")),
    Claim("t3-MR-int", "Table 3", "MR is the third muscle of intorsion (SR+SO+MR; text and Table 3)",
          "holds: SR+SO+MR balances intorsion and SR+SO does not", _completes_check("intorsion", "SR+SO+MR", "SR+SO")),
    Claim("t3-LR-ext", "Table 3", "LR is the third muscle of extorsion (IR+IO+LR; text and Table 3)",
          "holds: IR+IO+LR balances extorsion and IR+IO does not", _completes_check("extorsion", "IR+IO+LR", "IR+IO")),
    *[Claim(f"t4-{m}", "Table 4", f"{m} by {subset_label(table4_active(m))} (Eq. 9)",
            "holds: Eq. 9 (pinv-augmented) gives three positive forces and G F = T (|GF−T|/|T| ≤ 1e-9); "
            "fails: a force is negative", _table4_check(m)) for m in MOTIONS],
    Claim("text-add", "Text", "adduction by SR+MR+IR with zero x and y torque (Fig. 7, 8)",
          "holds: Eq. 9 forces positive and x, y torques zero (≤ 1e-9 |T|)", _adduction_check),
    Claim("text-dep2", "Text", "depression by SO+IR alone: y balanced, residual about z, 0.86° clockwise after 0.1 s",
          "holds: SO+IR unbalanced, clockwise z rotation within 10% of 0.86° and |y rotation| ≤ 10% of it; "
          "partly: clockwise but the size or the y balance differs; fails: not clockwise or balanced",
          _depression_two_check),
    Claim("text-dep3", "Text", "adding MR removes the residual: depression by SO+IR+MR",
          "holds: SO+IR+MR balances depression with positive forces", _completes_check("depression", "SO+IR+MR")),
    Claim("text-three", "Text", "every primitive motion needs three muscles",
          "holds: the fewest muscles that balance each motion is 3 (no single muscle or pair does)", _three_check),
    Claim("text-clinical", "Text", "clinical view [21]: two muscles suffice for elevation, depression, ex- and intorsion",
          "holds: some pair balances one of these motions", _two_clinical_check),
]


# --- sections --------------------------------------------------------------------------
def _cell(f: Finding) -> str:
    return f"**{f.verdict}**: {f.detail}"


def _evaluate(anatomies: Sequence[Anatomy]) -> dict[str, list[Finding]]:
    out = {}
    for claim in CLAIMS:
        findings = []
        for anat in anatomies:
            try:
                findings.append(claim.check(anat))
            except Exception as exc:  # a failed check is reported, never hidden
                logger.warning("claim %s on %s raised %s", claim.key, anat.label, exc)
                findings.append(Finding("not evaluated", f"{type(exc).__name__}: {exc}"))
        out[claim.key] = findings
    return out


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _claims_section(anatomies, findings) -> str:
    names = [a.label for a in anatomies]
    lines = ["## Claims, one per row", ""]
    for group in dict.fromkeys(c.group for c in CLAIMS):
        lines += [f"### {group}", "", "| claim | rule | " + " | ".join(names) + " |",
                  "|---|---|" + "---|" * len(names)]
        for c in (c for c in CLAIMS if c.group == group):
            cells = [_md_escape(_cell(f)) for f in findings[c.key]]
            lines.append(f"| {_md_escape(c.text)} | {_md_escape(c.rule)} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _summary_section(anatomies, findings, fragile) -> str:
    names = [a.label for a in anatomies]
    lines = ["## Summary of verdicts", "",
             "| claim | " + " | ".join(names) + " | sensitivity to the pulley heights (anatomy (flips that change the verdict)) |",
             "|---|" + "---|" * len(names) + "---|"]
    for c in CLAIMS:
        verdicts = [f.verdict for f in findings[c.key]]
        lines.append(f"| {_md_escape(c.group + ': ' + c.text)} | " + " | ".join(verdicts)
                     + f" | {fragile.get(c.key, '')} |")
    counts = {v: sum(f.verdict == v for fs in findings.values() for f in fs) for v in (HOLDS, PARTLY, FAILS)}
    lines += ["", f"Over {len(CLAIMS)} claims × {len(anatomies)} anatomies: {counts[HOLDS]} hold, "
                  f"{counts[PARTLY]} hold only partly, {counts[FAILS]} fail.", ""]
    return "\n".join(lines)


def _moment_section(anatomies) -> str:
    lines = ["## Moment matrices at primary position", "",
             "Columns of G in mN·m per N (λ-scaled, Eq. 5); +x elevation, +y extorsion, +z adduction.", ""]
    for anat in anatomies:
        G = anat.G
        lines += [f"**{anat.label}**", "", "| axis | " + " | ".join(MUSCLES) + " |", "|---|" + "---|" * 6]
        for k, axis in enumerate("xyz"):
            lines.append(f"| {axis} | " + " | ".join(f"{v * 1e3:+.3f}" for v in G[k]) + " |")
        lines.append("")
    return "\n".join(lines)


def _minimal_section(anatomies) -> str:
    names = [a.label for a in anatomies]
    lines = ["## Minimal muscle sets found by the search", "",
             "Every non-empty subset of the six muscles was tested (63 per motion); a set is minimal when it "
             "balances the motion (G F = T with F ≥ 0 on the set) and no proper subset does. Sets are ranked "
             "by their l2 cost ‖F‖²; in parentheses the torque margin (distance of T from the boundary of the "
             "set's cone, relative to |T|) and the moment-arm margin (the largest relative error of every "
             "moment column that the set tolerates; it governs robustness to geometry and orientation). Every unbalanced set carries a Farkas certificate that was checked.",
             "", "| motion | Table 4 | " + " | ".join(names) + " | minimal in all |",
             "|---|---|" + "---|" * len(names) + "---|"]
    for m in MOTIONS:
        per = []
        common = None
        for anat in anatomies:
            sets = anat.search(m).minimal_sets()
            per.append(", ".join(f"{s.label} ({s.margin:.3f}, {s.margin_arms:.3f})" for s in sets) or "none")
            labels = {s.label for s in sets}
            common = labels if common is None else common & labels
        order = [s.label for s in anatomies[0].search(m).minimal_sets() if s.label in (common or set())]
        lines.append(f"| {m} | {subset_label(table4_active(m))} | " + " | ".join(per) + f" | {_set_list(order)} |")
    robust = []
    for m in MOTIONS:
        best = max((s.margin_arms for a in anatomies for s in a.search(m).minimal_sets()), default=float("nan"))
        robust.append(f"{m} {best:.3f}")
    change = max(_column_change_per_degree(a.model) for a in anatomies)
    lines += ["", "Most robust minimal set per motion (largest moment-arm margin over the anatomies): "
              + ", ".join(robust) + f". A margin of 0.01 means that some 1% change of the moment columns breaks "
              f"the set; turning the eye by 1° (yaw, pitch or roll) changes a column by up to {change:.1%} here."]
    unsettled = [(a.label, m, s.label, s.status) for a in anatomies for m in MOTIONS
                 for s in a.search(m).subsets if s.status != "ok"]
    lines += ["", "Unsettled subsets (solver failures or unverified certificates): "
              + (", ".join(f"{a}/{m}/{s} ({st})" for a, m, s, st in unsettled) if unsettled else "none") + "."]
    # Hill bounds at primary position
    same = []
    for anat in anatomies:
        hill = Anatomy(anat.label, anat.model, hill=True)
        diff = []
        for m in MOTIONS:
            with_hill = {s.label for s in hill.search(m).minimal_sets()}
            without = {s.label for s in anat.search(m).minimal_sets()}
            if with_hill != without:
                change = [f"+ {x}" for x in sorted(with_hill - without)] + [f"− {x}" for x in sorted(without - with_hill)]
                diff.append(f"{m} ({', '.join(change)})")
        same.append(f"{anat.label}: " + ("identical" if not diff else "differ for " + ", ".join(diff)))
    lines += ["", "With Hill bounds (Thelen curves at primary position, where every muscle is at its optimal "
              "length, so 0 ≤ F ≤ F0/λ) the minimal sets are: " + "; ".join(same) + ".", ""]
    return "\n".join(lines)


def _column_change_per_degree(model: EyeModel) -> float:
    """Largest relative change max_i |Δg_i| / |g_i| of a moment column for a 1° yaw, pitch or roll."""
    from eomopt.mechanics.paths import muscle_geometry

    G0 = muscle_geometry(model).G
    worst = 0.0
    for angles in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
        G1 = muscle_geometry(model, angles).G
        worst = max(worst, float(np.max(np.linalg.norm(G1 - G0, axis=0) / np.linalg.norm(G0, axis=0))))
    return worst


def flip_pulley_z(model: EyeModel, muscles: Sequence[str]) -> EyeModel:
    """A copy of the model with the pulley z coordinate of the given muscles negated."""
    new = []
    for m in model.muscles:
        if m.name in muscles:
            p = m.pulley.copy()
            p[2] = -p[2]
            m = m.moved(pulley=p)
        new.append(m)
    return model.replace(muscles=tuple(new))


VARIANTS = {"LR z flipped": ("LR",), "MR z flipped": ("MR",), "LR and MR z flipped": ("LR", "MR")}
VARIANT_SHORT = {"LR z flipped": "LR z", "MR z flipped": "MR z", "LR and MR z flipped": "both"}


def _sensitivity(anatomies, findings) -> tuple[str, dict[str, str]]:
    """Section text and, per claim key, a note naming the anatomies/flips that change its verdict."""
    fragile: dict[str, list[str]] = {}
    short: dict[str, list[str]] = {}
    blocks = []
    for base_idx, anat in enumerate(anatomies):
        model = anat.model
        heights = {n: model.muscles[MUSCLES.index(n)].pulley[2] * 1e3 for n in ("LR", "MR")}
        variants = [Anatomy(f"{anat.label}, {name}", flip_pulley_z(model, muscles)) for name, muscles in VARIANTS.items()]
        var_findings = _evaluate(variants)
        for c in CLAIMS:
            base = findings[c.key][base_idx].verdict
            flips = [v.label.split(", ", 1)[1] + f" → {var_findings[c.key][k].verdict}"
                     for k, v in enumerate(variants) if var_findings[c.key][k].verdict != base]
            if flips:
                fragile.setdefault(c.key, []).append(f"{anat.label}: " + "; ".join(flips))
                short.setdefault(c.key, []).append(
                    f"{anat.label} ({', '.join(VARIANT_SHORT[v.label.split(', ', 1)[1]] for k, v in enumerate(variants) if var_findings[c.key][k].verdict != base)})")
        lines = [f"**{anat.label}** (LR pulley z = {heights['LR']:+.2f} mm, MR pulley z = {heights['MR']:+.2f} mm)",
                 "", "| motion | as given | " + " | ".join(VARIANTS) + " |", "|---|---|" + "---|" * len(VARIANTS)]
        for m in MOTIONS:
            cells = [_set_list(anat.search(m).minimal_sets())]
            base_set = {s.label for s in anat.search(m).minimal_sets()}
            for v in variants:
                sets = {s.label for s in v.search(m).minimal_sets()}
                if sets == base_set:
                    cells.append("same")
                else:
                    gained, lost = sorted(sets - base_set), sorted(base_set - sets)
                    cells.append("; ".join(p for p in (("+ " + ", ".join(gained)) if gained else "",
                                                       ("− " + ", ".join(lost)) if lost else "") if p))
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        blocks.append("\n".join(lines) + "\n")
    notes = {k: "fragile: " + " / ".join(v) for k, v in fragile.items()}
    summary = {k: "fragile: " + ", ".join(v) for k, v in short.items()}
    text = ["## Sensitivity to the two unresolved pulley heights", "",
            "The paper's Table 2 lost its minus signs; anatomy cannot sign the sub-millimetre pulley heights of "
            "LR and MR. Each anatomy is re-evaluated with the LR pulley z negated, the MR pulley z negated, and "
            "both. Minimal sets per motion (\"same\" = unchanged; + gained, − lost):", "", *blocks,
            "Claims whose verdict changes under a flip (fragile):", ""]
    if notes:
        text += [f"- {next(c.group + ': ' + c.text for c in CLAIMS if c.key == k)}: {v[len('fragile: '):]}"
                 for k, v in notes.items()]
    else:
        text.append("- none")
    text.append("")
    return "\n".join(text), summary


def _why_three_section(anatomies) -> str:
    spans = []
    for anat in anatomies:
        res = anat.search("elevation")
        full = [s for s in res.subsets if s.margin == math.inf]
        k = min((s.size for s in full), default=None)
        spans.append(f"{anat.label}: {k if k else 'no'}-muscle sets" + (f" ({_set_list([s for s in full if s.size == k], 4)})" if k else ""))
    n_min = {a.label: sum(len(a.search(m).minimal_sets()) for m in MOTIONS) for a in anatomies}
    return "\n".join([
        "## Why three?", "",
        "The torque lives in three dimensions and a muscle can only pull, so a set S produces T exactly when "
        "T lies in the convex cone spanned by the moment columns g_i, i ∈ S. By Carathéodory's theorem for "
        "cones, any T in the cone of all six columns already lies in the cone of at most three linearly "
        "independent columns, so three muscles always suffice (the six columns positively span R³ in each "
        "anatomy here, so that is every T); and a pair spans only a plane through the "
        "origin, which contains a given torque axis only by coincidence, so for generic geometry three are "
        "also necessary. That is what the search finds for every primitive motion in every anatomy (each pair "
        "refuted by a checked certificate); it is a consequence of three torque dimensions and one-way "
        "actuators, not by itself evidence for the paper's particular muscle groups: the model finds several "
        "minimal triples per motion (" + ", ".join(f"{k}: {v} over six motions" for k, v in n_min.items())
        + "), and which triple is used is decided by cost or control, not by the count. Producing every "
        "direction (a cone equal to R³) needs at least four muscles (one more than the dimension, the "
        "\"N + 1\" of cable robots); the smallest positively spanning sets are " + "; ".join(spans) + ".", ""])


def _provenance(anatomies, problems, generated) -> str:
    lines = ["# The paper's claims against the model", "",
             "Kim, Imran & Yi, *Analysis of Motion and Internal Loading in Redundantly Actuated Human Eyeball*, "
             "IEEE Access 8 (2020). Generated by `eomopt paper`; do not edit by hand.", "",
             "## Provenance", "",
             f"- eomopt {__version__}, Python {platform.python_version()}",
             f"- generated {generated}",
             "- problem files (SHA-256):"]
    for spec in problems:
        path = resolve_problem(spec)
        try:
            shown = path.resolve().relative_to(PROBLEMS_DIR.parent)
        except ValueError:
            shown = path
        lines.append(f"  - `{shown}`: `{problem_hash(path)}`")
    vers = solver_versions()
    lines.append("- solvers: " + ", ".join(f"{k} {v}" for k, v in vers.items()))
    mag = ", ".join(f"{a.label} {default_magnitude(a.model):.4e} N·m" for a in anatomies)
    lines += [
        f"- conditions: primary position; target torque I·α along each motion's axis with α = 2θ/t², "
        f"θ = {DEFAULT_ANGLE_DEG:g}°, t = {DEFAULT_DURATION_S:g} s ({mag}); no Hill bounds unless stated; "
        f"balance tolerance {DEFAULT_RTOL:g} (relative, ∞-norm); forces are F of Eq. 5 (tension / λ).",
        "- verdicts: **holds** / **holds only partly** / **fails** by the rule printed next to each claim; "
        "off-axis rotations θ = |r⊥| t² / (2I) of the residual torque r over the paper's 0.1 s trajectory.",
        "- muscle sets are written in the order LR, MR, SR, IR, SO, IO (the paper's Table 4 order is "
        "SR, SO, LR, MR, IR, IO).", ""]
    return "\n".join(lines)


def _notes_section() -> str:
    return "\n".join([
        "## Notes on the paper's text", "",
        "- Table 4 keeps {SR, SO, LR} for intorsion and {MR, IR, IO} for extorsion, while the text and "
        "Table 3 make MR the third muscle of intorsion and LR that of extorsion; both readings are checked "
        "above (Table 4 rows and Table 3 rows).",
        "- The text's adduction torque T_z = 4.8 × 10⁴ mg·mm²/s² (4.8e-8 N·m) would turn the kim2020 globe "
        "by only about 0.03° in 0.1 s; the report uses 10° in 0.1 s instead. Which sets balance a motion does "
        "not depend on the magnitude (forces scale linearly, without Hill bounds); off-axis angles scale with "
        "it, so the depression row also gives the angle per degree of depression.",
        "- Section IV's sentence on elevation names SO and IR as the partners of LR; Table 3 and Table 4 give "
        "SR and IO, which is what is checked.", ""])


#: Module that provides ``simulation_section(models) -> str`` (written separately).
SIMULATION_MODULE = "eomopt.report.paper_simulation"


def _simulation_section(models) -> str:
    """The simulation section when :data:`SIMULATION_MODULE` is importable, else ''."""
    if importlib.util.find_spec(SIMULATION_MODULE) is None:
        logger.info("%s not found; simulation section skipped", SIMULATION_MODULE)
        return ""
    return importlib.import_module(SIMULATION_MODULE).simulation_section(models)


def paper_report(problems: Sequence[str] = DEFAULT_PROBLEMS, *, generated: str | None = None,
                 simulation: bool = True, sensitivity: bool = True,
                 extra_sections: Sequence[Callable[[list[EyeModel]], str]] = ()) -> str:
    """The Markdown report on the given anatomies.

    Args:
        problems: problem files or bundled names (default the three bundled anatomies).
        generated: date string for the header (default now, UTC, ISO 8601).
        simulation: append the simulation section when
            ``eomopt.report.paper_simulation`` is installed.
        sensitivity: include the pulley-height sensitivity section.
        extra_sections: more functions of the loaded models returning Markdown, appended
            after the built-in sections (and after the simulation section, if any).

    Returns:
        The report text.
    """
    if isinstance(problems, str):
        problems = [p.strip() for p in problems.split(",") if p.strip()]
    if not problems:
        raise InputError("no problem given")
    models = [load_problem(p) for p in problems]
    anatomies = [Anatomy(m.name, m) for m in models]
    generated = generated or _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    findings = _evaluate(anatomies)
    sens_text, fragile = _sensitivity(anatomies, findings) if sensitivity else ("", {})
    sections = [
        _provenance(anatomies, problems, generated),
        _summary_section(anatomies, findings, fragile),
        _claims_section(anatomies, findings),
        _minimal_section(anatomies),
        sens_text,
        _why_three_section(anatomies),
        _moment_section(anatomies),
        _notes_section(),
    ]
    if simulation:
        sections.append(_simulation_section(models))
    sections += [f(models) for f in extra_sections]
    return "\n".join(s.rstrip("\n") + "\n" for s in sections if s)


def write_paper_report(path=DEFAULT_OUTPUT, problems: Sequence[str] = DEFAULT_PROBLEMS, **kwargs) -> Path:
    """Write :func:`paper_report` to ``path`` atomically; returns the path."""
    text = paper_report(problems, **kwargs)
    return write_text_atomic(path, text)
