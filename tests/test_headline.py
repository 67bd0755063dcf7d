"""The summary printed at the end of ``eomopt reproduce``, against numbers computed here."""

import numpy as np

from eomopt.analysis.search import search_subsets
from eomopt.formulations.closed_form import table4_active
from eomopt.formulations.problem import force_problem
from eomopt.mechanics.motions import MOTIONS
from eomopt.report.headline import headline
from eomopt.solvers.engine import ForceSolver


def test_headline_has_one_line_per_motion_and_flags_negative_tensions(kim):
    """Six motion lines; a Table 4 set is flagged NEGATIVE iff its Eq. 9 tensions (computed here) have one ≤ 0."""
    text = headline(kim)
    lines = {line.split()[0]: line for line in text.splitlines()[2:]}
    assert set(lines) == set(MOTIONS)
    for motion, line in lines.items():
        sol = ForceSolver("pinv-augmented").solve(force_problem(kim, motion=motion))
        negative = bool(np.any(sol.forces[list(table4_active(motion))] <= 0))
        assert ("NEGATIVE" in line) == negative, motion
        assert f" {search_subsets(kim, motion=motion).min_size()}  " in line
