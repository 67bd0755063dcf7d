"""Claims, findings and the rules of the tally.

A :class:`Claim` is one statement of the paper with the rule that checks it; applied to
an :class:`~eomopt.paper.anatomy.Anatomy` it gives a :class:`Finding`: a verdict, a short
text with the deciding numbers, a longer detail, and the key numbers themselves.

Verdicts:

* **holds**: every part of the claim is what the model computes;
* **holds only partly**: the main part holds, a secondary part does not (the finding says which);
* **fails**: the main part is contradicted;
* **depends on the force rule**: a two-muscle motion's verdict differs between the force
  rules the paper may have used (nnls, exact on the two axes the motion names, literal
  Eq. 9; eomopt.paper.rules); the finding gives each;
* **not testable**: the model cannot decide it (the paper gives no number to compare, or
  the claim needs what the model does not have, e.g. a control law); the finding gives
  the model's numbers anyway.

A sign verdict that rests on a moment component smaller than :data:`MARGINAL_FRACTION`
of the muscle's main component is marked *marginal*: a sub-millimetre change of the
geometry can flip it.

The tally counts only claims the paper makes itself (``counted``): the clinical roles it
revises (Table 1's MR and LR rows) and the clinical two-muscle view it rejects [21] are
shown, with the model's verdict, but are not the paper's failures. "not testable"
findings are not counted either.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

HOLDS, PARTLY, FAILS, UNTESTABLE = "holds", "holds only partly", "fails", "not testable"
#: The verdict of a claim whose verdict differs between the force rules the paper may have used
#: for a two-muscle motion (eomopt.paper.rules); the finding gives each rule's verdict.
RULE_DEPENDS = "depends on the force rule"
VERDICTS = (HOLDS, PARTLY, FAILS, RULE_DEPENDS, UNTESTABLE)
#: A moment component below this fraction of the muscle's main one is "no effect" in
#: Table 1's sense, and a sign verdict resting on it is marked marginal (fixed a priori).
MARGINAL_FRACTION = 0.05

#: How a claim depends on the assumed amplitude (10° in 0.1 s).
AMPLITUDE_FREE = "free"        # the verdict and its deciding ratios do not depend on it
AMPLITUDE_SCALES = "numbers ∝ θ"  # the verdict does not, the numbers scale with it
AMPLITUDE_DEPENDS = "verdict depends"  # the verdict itself depends on the amplitude


@dataclass(frozen=True)
class Finding:
    """The model's answer to one claim on one anatomy.

    Attributes:
        verdict: one of :data:`VERDICTS`.
        short: a few words and the deciding number, for a table cell.
        detail: the numbers behind the verdict.
        marginal: the verdict rests on a component below :data:`MARGINAL_FRACTION`.
        values: the key numbers (SI units or dimensionless), for tests and CSV files.
    """

    verdict: str
    short: str
    detail: str = ""
    marginal: bool = False
    values: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.verdict not in VERDICTS + ("not evaluated",):
            raise ValueError(f"unknown verdict {self.verdict!r}")

    @property
    def label(self) -> str:
        """The verdict with ``, marginal`` when it is."""
        return self.verdict + (", marginal" if self.marginal else "")


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and the rule that checks it.

    Attributes:
        key: short identifier.
        group: report section.
        text: the claim as the paper makes it.
        where: where the paper makes it.
        rule: how the verdict is decided (fixed before looking at the numbers).
        check: function of an Anatomy returning a Finding.
        counted: the claim is the paper's own (False: a view it cites and rejects or revises).
        amplitude: :data:`AMPLITUDE_FREE`, :data:`AMPLITUDE_SCALES` or :data:`AMPLITUDE_DEPENDS`.
        note: why the claim is not counted, if it is not.
    """

    key: str
    group: str
    text: str
    where: str
    rule: str
    check: Callable
    counted: bool = True
    amplitude: str = AMPLITUDE_FREE
    note: str = ""


def evaluate(claims: Sequence[Claim], anatomies) -> dict[str, list[Finding]]:
    """Every claim on every anatomy: {claim key: [Finding per anatomy]}.

    A check that raises is reported as "not evaluated" with the error, never hidden.
    """
    import logging

    log = logging.getLogger(__name__)
    out = {}
    for claim in claims:
        findings = []
        for anat in anatomies:
            try:
                findings.append(claim.check(anat))
            except Exception as exc:  # noqa: BLE001 - a failed check is a finding, the report goes on
                log.warning("claim %s on %s raised %s: %s", claim.key, anat.label, type(exc).__name__, exc)
                findings.append(Finding("not evaluated", f"{type(exc).__name__}: {exc}"[:200]))
        out[claim.key] = findings
    return out


def tally(claims: Sequence[Claim], findings: dict[str, list[Finding]], column: int) -> dict[str, int]:
    """Verdict counts in one anatomy column.

    Returns ``{holds, holds only partly, fails, not testable, marginal, not counted}``: the
    first four over the claims the paper makes (``counted``), ``marginal`` how many of
    those verdicts are marginal, ``not counted`` the views the paper cites and rejects;
    and, per verdict v, ``marginal v``: how many of the v verdicts are marginal.
    """
    counts = {v: 0 for v in VERDICTS}
    counts.update({"marginal": 0, "not counted": 0})
    counts.update({marginal_key(v): 0 for v in (HOLDS, PARTLY, FAILS)})
    for claim in claims:
        f = findings[claim.key][column]
        if not claim.counted:
            counts["not counted"] += 1
        elif f.verdict in counts:
            counts[f.verdict] += 1
            if f.marginal and f.verdict != UNTESTABLE:
                counts["marginal"] += 1
                counts[marginal_key(f.verdict)] += 1
    return counts


def by_rule(verdicts: dict[str, str]) -> str:
    """One verdict from each force rule's: the common one, or :data:`RULE_DEPENDS` when they differ."""
    values = set(verdicts.values())
    return values.pop() if len(values) == 1 else RULE_DEPENDS


def marginal_key(verdict: str) -> str:
    """Key of :func:`tally`'s count of the marginal verdicts among those that are ``verdict``."""
    return f"marginal {verdict}"
