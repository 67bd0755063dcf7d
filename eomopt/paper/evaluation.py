"""Evaluate every claim on every anatomy and every sign choice: one :class:`PaperResults`.

The first problem is the paper's own data (kim2020 by default); its four pulley-sign
combinations are the main columns of the report, followed by the other anatomies as
given. Every anatomy's four combinations are evaluated, so that the report can say what
the signs decide on each.
"""

from __future__ import annotations

import datetime as _dt
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from eomopt.errors import InputError
from eomopt.model.problem_file import load_problem
from eomopt.paper.anatomy import Anatomy
from eomopt.paper.claims import CLAIMS
from eomopt.paper.sensitivity import (ANATOMY_CONSISTENT, Consequences, column_label, consequences, sign_role,
                                      sign_variants)
from eomopt.paper.verdicts import Claim, Finding, evaluate, tally

logger = logging.getLogger(__name__)

#: The bundled anatomies the report covers by default, the paper's own first.
DEFAULT_PROBLEMS = ("kim2020", "seekid", "volkmann")


@dataclass
class PaperResults:
    """Every claim's finding on every anatomy (and sign variant).

    Attributes:
        problems: the problem specs as given.
        anatomies: every evaluated anatomy, in groups of four per problem (as given first).
        findings: claim key → one Finding per anatomy, in the order of ``anatomies``.
        claims: the claims evaluated.
        generated: time stamp of the evaluation (ISO 8601, UTC).
        elapsed_s: wall time of the evaluation.
    """

    problems: list[str]
    anatomies: list[Anatomy]
    findings: dict[str, list[Finding]]
    claims: list[Claim] = field(default_factory=lambda: list(CLAIMS))
    generated: str = ""
    elapsed_s: float = 0.0

    def index(self, base: str, variant: str = "as given") -> int:
        """Position of an anatomy in :attr:`anatomies`."""
        for k, a in enumerate(self.anatomies):
            if a.base == base and a.variant == variant:
                return k
        raise KeyError(f"no anatomy {base} ({variant})")

    def anatomy(self, base: str, variant: str = "as given") -> Anatomy:
        """One evaluated anatomy."""
        return self.anatomies[self.index(base, variant)]

    @property
    def bases(self) -> list[str]:
        """Anatomy names, in the order given."""
        return list(dict.fromkeys(a.base for a in self.anatomies))

    @property
    def main(self) -> str:
        """The paper's own anatomy (the first problem)."""
        return self.bases[0]

    def variants_of(self, base: str) -> list[int]:
        """Positions of one anatomy's sign variants (as given first)."""
        return [k for k, a in enumerate(self.anatomies) if a.base == base]

    @property
    def lead(self) -> int:
        """The column the summary leads with: the paper's anatomy under the anatomy-consistent signs (LR −, MR −)
        when it has unsigned heights, else as given (see eomopt.paper.sensitivity.sign_role)."""
        for k in self.variants_of(self.main):
            if sign_role(self.anatomies[k]) == ANATOMY_CONSISTENT:
                return k
        return self.index(self.main)

    @property
    def columns(self) -> list[int]:
        """The report's main columns: the paper's anatomy under every sign choice, then the others as given."""
        return self.variants_of(self.main) + [self.index(b) for b in self.bases[1:]]

    def label(self, k: int) -> str:
        """Column header of anatomy k."""
        return column_label(self.anatomies[k])

    def finding(self, key: str, base: str, variant: str = "as given") -> Finding:
        """One finding."""
        return self.findings[key][self.index(base, variant)]

    def tally(self, k: int) -> dict[str, int]:
        """Verdict counts of the counted claims on anatomy k (see eomopt.paper.verdicts.tally)."""
        return tally(self.claims, self.findings, k)

    def consequences(self, base: str | None = None) -> Consequences:
        """What the sign choice decides on one anatomy (default the paper's)."""
        cols = self.variants_of(base or self.main)
        return consequences(self.claims, self.findings, cols, [self.label(k) for k in cols])


def evaluate_paper(problems: Sequence[str] | str = DEFAULT_PROBLEMS, *, variants: bool = True,
                   claims: Sequence[Claim] = CLAIMS, generated: str | None = None,
                   load: str = "inertial") -> PaperResults:
    """Evaluate the claims on the given anatomies.

    Args:
        problems: problem files or bundled names (a comma-separated string is split); the
            first is the paper's own data, shown under all four sign choices.
        variants: also evaluate the four pulley-sign combinations of every anatomy.
        claims: the claims to evaluate (default all).
        generated: time stamp for the report (default now, UTC).
        load: the simulated cases' load, ``inertial`` (the paper's) or ``orbital`` (the orbit's
            restoring torque too; the static claims, at primary position at rest, do not change).
    """
    if isinstance(problems, str):
        problems = [p.strip() for p in problems.split(",") if p.strip()]
    problems = list(problems)
    if not problems:
        raise InputError("no problem given")
    start = time.perf_counter()
    anatomies = []
    for spec in problems:
        model = load_problem(spec)
        anatomies += sign_variants(model, load=load) if variants else [Anatomy(model.name, model, load=load)]
    names = [a.base for a in anatomies if a.as_given]
    if len(set(names)) != len(names):
        raise InputError(f"two problems have the same name: {', '.join(names)}")
    findings = evaluate(claims, anatomies)
    generated = generated or _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    elapsed = time.perf_counter() - start
    logger.info("evaluated %d claims on %d anatomies in %.1f s", len(claims), len(anatomies), elapsed)
    return PaperResults(problems, anatomies, findings, list(claims), generated, elapsed)
