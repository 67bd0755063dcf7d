"""The two pulley heights whose sign the paper lost, and what their sign decides.

Table 2's LR and MR pulley heights (0.33 and 0.14 mm) lost their minus signs with the
rest of the text, and anatomy cannot sign them. eomopt's kim2020.toml signs them
LR −0.33, MR +0.14 (docs/conventions.md §1). Every claim is evaluated under all four
combinations (:func:`sign_variants`); :func:`consequences` says which claims a sign
decides, and which pairs of claims no sign lets hold together.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from eomopt.model.eye import EyeModel
from eomopt.model.paper_data import UNSIGNED_PULLEY_HEIGHTS_MM
from eomopt.paper.anatomy import Anatomy
from eomopt.paper.verdicts import HOLDS

#: The flips evaluated, in the column order of the report.
VARIANTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("as given", ()),
    ("LR z flipped", ("LR",)),
    ("MR z flipped", ("MR",)),
    ("LR and MR z flipped", ("LR", "MR")),
)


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


def sign_variants(model: EyeModel, *, hill: bool = False, load: str = "inertial") -> list[Anatomy]:
    """The model under the four sign combinations of the LR and MR pulley heights, as given first.

    The variants share the as-given anatomy's amplitude study: its case (SO+IR) involves
    neither LR nor MR; and each simulated case whose set does not contain a flipped muscle is
    integrated once for the variants that agree on the set (``Anatomy.shared``).
    """
    shared: dict = {}  # the simulated cases whose set pulls with the same muscles (see Anatomy.shared)
    base = Anatomy(model.name, model, hill=hill, load=load, shared=shared)
    out = [base]
    for name, muscles in VARIANTS[1:]:
        flipped = flip_pulley_z(model, muscles)
        anat = Anatomy("", flipped, base=model.name, variant=name, hill=hill, load=load, amplitude_from=base,
                       shared=shared)
        anat.label = f"{model.name} ({anat.signs_label})"
        out.append(anat)
    return out


#: The role of a sign choice of the paper's own data (Table 2 with the unsigned heights of
#: UNSIGNED_PULLEY_HEIGHTS_MM): the one its problem file uses was chosen so that the paper's
#: worked examples hold (problems/kim2020.toml; docs/conventions.md §1); the one with both
#: pulleys below the horizontal is the anatomy's (SEE-KID's own LR and MR pulleys are at
#: z = −0.3 mm).
TUNED, ANATOMY_CONSISTENT = "tuned", "anatomy-consistent"


def has_unsigned_heights(anat: Anatomy) -> bool:
    """The anatomy is the paper's Table 2: its LR and MR pulley heights are the unsigned ones, in either sign."""
    return all(abs(abs(anat.pulley_z_mm(m)) - v) < 1e-9 for m, v in UNSIGNED_PULLEY_HEIGHTS_MM.items())


def sign_role(anat: Anatomy) -> str:
    """:data:`TUNED`, :data:`ANATOMY_CONSISTENT` or ``""`` for a sign variant of the paper's Table 2."""
    if not has_unsigned_heights(anat):
        return ""
    if anat.pulley_z_mm("LR") < 0 and anat.pulley_z_mm("MR") < 0:
        return ANATOMY_CONSISTENT
    return TUNED if anat.as_given else ""


def column_label(anat: Anatomy) -> str:
    """Header of a report column: ``kim2020: LR −0.33 MR +0.14 (as given, tuned)``."""
    signs = " ".join(f"{m} {anat.pulley_z_mm(m):+.2f}".replace("-", "−") for m in ("LR", "MR"))
    notes = [n for n in ("as given" if anat.as_given else "", sign_role(anat)) if n]
    return f"{anat.base}: {signs}" + (f" ({', '.join(notes)})" if notes else "")


@dataclass(frozen=True)
class Consequences:
    """What the sign choice decides, on one anatomy's four variants.

    Attributes:
        decided: claim key → labels of the variants where it holds (only claims whose
            verdict differs between the variants).
        exclusive: pairs of claim keys that hold in some variants each but in none together.
        holds: variant label → number of counted claims that hold there.
    """

    decided: dict[str, list[str]]
    exclusive: list[tuple[str, str]]
    holds: dict[str, int]


def consequences(claims, findings: dict, columns: Sequence[int], labels: Sequence[str]) -> Consequences:
    """Which claims the signs decide, and which pairs cannot hold together (counted claims only)."""
    decided, where = {}, {}
    for c in claims:
        if not c.counted:
            continue
        verdicts = [findings[c.key][k].verdict for k in columns]
        holding = [labels[j] for j, v in enumerate(verdicts) if v == HOLDS]
        where[c.key] = set(holding)
        if len(set(verdicts)) > 1:
            decided[c.key] = holding
    keys = list(decided)
    exclusive = [(a, b) for i, a in enumerate(keys) for b in keys[i + 1:]
                 if where[a] and where[b] and not (where[a] & where[b])]
    holds = {lab: sum(findings[c.key][k].verdict == HOLDS for c in claims if c.counted)
             for lab, k in zip(labels, columns)}
    return Consequences(decided, exclusive, holds)


def minimal_set_changes(variants: Sequence[Anatomy], motions) -> list[dict]:
    """Per motion and variant: the minimal sets, and what changed from the as-given anatomy."""
    rows = []
    base = variants[0]
    for m in motions:
        given = [s.label for s in base.search(m).minimal_sets()]
        for v in variants:
            sets = [s.label for s in v.search(m).minimal_sets()]
            rows.append({"anatomy": v.base, "variant": v.variant, "LR_pulley_z_mm": v.pulley_z_mm("LR"),
                         "MR_pulley_z_mm": v.pulley_z_mm("MR"), "motion": m, "minimal_sets": ";".join(sets),
                         "gained": ";".join(sorted(set(sets) - set(given))),
                         "lost": ";".join(sorted(set(given) - set(sets)))})
    return rows


__all__ = ["ANATOMY_CONSISTENT", "TUNED", "VARIANTS", "has_unsigned_heights", "sign_role", "Consequences", "column_label", "consequences", "flip_pulley_z",
           "minimal_set_changes", "sign_variants"]
