"""A few readable lines on the default problem, printed at the end of ``eomopt reproduce``.

For each primitive motion at primary position: the paper's Table 4 set through Eq. 9
(are its tensions positive?), the fewest muscles that balance the motion, and the cheapest
minimal set with its l2 tensions. Tensions t = λ F in mN (F is the scaled variable of the
paper's Eq. 5). Everything is recomputed here, not read from files.
"""

from __future__ import annotations

from eomopt.analysis.search import search_subsets
from eomopt.formulations.closed_form import table4_active
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.model.muscles import MUSCLES, subset_label
from eomopt.solvers.engine import ForceSolver


def _tensions_mN(model, forces, subset) -> str:
    t = forces * model.tension_scale
    return ", ".join(f"{MUSCLES[i]} {t[i] * 1e3:+.3f}" for i in subset)


def headline(model) -> str:
    """Plain-text table of the paper's sets against the search, one line per motion."""
    pinv = ForceSolver("pinv-augmented")
    lines = [
        f"{model.name}, primary position, 10° in 0.1 s (tensions λ·F in mN):",
        f"{'motion':<11} {'Table 4 set by Eq. 9':<50} {'fewest':>6}  cheapest minimal set (l2)",
    ]
    for motion in MOTIONS:
        table4 = table4_active(motion)
        sol = pinv.solve(force_problem(model, motion=motion))
        verdict = "ok" if sol.ok else "NEGATIVE"
        paper = f"{subset_label(table4)} {verdict}: {_tensions_mN(model, sol.forces, table4)}"
        result = search_subsets(model, motion=motion)
        best = result.minimal_sets()
        cheapest = f"{best[0].label}: {_tensions_mN(model, best[0].forces, best[0].subset)}" if best else "none balances"
        fewest = result.min_size()
        lines.append(f"{motion:<11} {paper:<50} {fewest if fewest else '-':>6}  {cheapest}")
    return "\n".join(lines)
