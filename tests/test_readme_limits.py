"""The limits README's guarantees section states are the constants the code enforces."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _guarantees() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index("## What eomopt guarantees on bad input and faults")
    section = text[start:text.index("\n## ", start + 1)]
    return " ".join(section.split())  # one line: the statements wrap


def _number(pattern: str) -> float:
    """The number the pattern's group captures in the section (thousands separators dropped)."""
    found = re.findall(pattern, _guarantees())
    assert len(found) == 1, f"{pattern!r} found {len(found)} times in the README's guarantees"
    return float(found[0].replace(",", ""))


def _constants():
    from eomopt.analysis import simulate
    from eomopt.analysis.sweep.spec import MAX_CASES
    from eomopt.cli.common import EXIT_NO_CASE_SUCCEEDED
    from eomopt.files import MAX_INPUT_BYTES, MAX_TOML_DEPTH

    return {
        r"may be nested at most (\d+) deep": MAX_TOML_DEPTH,
        r"may have at most ([\d,]+) bytes": MAX_INPUT_BYTES,
        r"\(([\d.]+) MiB\)": MAX_INPUT_BYTES / 2**20,
        r"an `--angle` from ([\de.+-]+) to": simulate.ANGLE_RANGE_DEG[0],
        r"an `--angle` from [\de.+-]+ to ([\d.]+) deg": simulate.ANGLE_RANGE_DEG[1],
        r"a `--duration` from ([\de.+-]+) to": simulate.DURATION_RANGE_S[0],
        r"a `--duration` from [\de.+-]+ to ([\d.]+) s": simulate.DURATION_RANGE_S[1],
        r"after ([\d,]+) force solves": simulate.MAX_RHS_EVALUATIONS,
        r"at most ([\d,]+) fixed steps": simulate.MAX_STEPS,
        r"The limit is ([\d,]+) cases": MAX_CASES,
        r"(\d): `solve`, `search` or `sweep` ran and wrote its outputs, but no case succeeded": EXIT_NO_CASE_SUCCEEDED,
    }


@pytest.mark.parametrize("pattern", list(_constants()))
def test_readme_limit_equals_the_code(pattern):
    """Each limit in the README's guarantees equals the constant the code enforces."""
    assert _number(pattern) == pytest.approx(_constants()[pattern], rel=0, abs=0)


def test_cli_copies_of_the_limits_equal_the_library():
    """The CLI's own copies (it does not import the library at start) equal the library's constants."""
    from eomopt.analysis import simulate
    from eomopt.cli import common, main
    from eomopt.cli import simulate as cli_simulate

    assert main.EXIT_NO_CASE_SUCCEEDED == common.EXIT_NO_CASE_SUCCEEDED == 3
    assert (cli_simulate.ANGLE_RANGE_DEG, cli_simulate.DURATION_RANGE_S, cli_simulate.MAX_RHS_EVALUATIONS) == (
        simulate.ANGLE_RANGE_DEG, simulate.DURATION_RANGE_S, simulate.MAX_RHS_EVALUATIONS)


def test_exit_codes_in_the_readme_are_the_help_epilog_ones():
    """Every exit code the README defines is listed in `eomopt --help`."""
    from eomopt.cli.main import build_parser

    epilog = build_parser([]).epilog
    codes = set(re.findall(r"\b(\d{1,3}): ", _guarantees().split("**One line")[0]))
    assert codes == {"0", "1", "2", "3", "130", "143"}
    for code in codes:
        assert re.search(rf"\b{code} ", epilog), (code, epilog)
