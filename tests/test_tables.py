"""Tests of eomopt.tables: the declarations, rows and frames, the docs and the README lists."""

import math
import re
from pathlib import Path

import pandas as pd
import pytest

from eomopt.errors import EomoptError
from eomopt.tables import SOLVE, TABLES, Column, Table, markdown

ROOT = Path(__file__).resolve().parents[1]


def _expand(item: str) -> list[str]:
    """Expand one brace pattern such as force_{LR,MR}_N into its names."""
    m = re.search(r"\{([^}]*)\}", item)
    if not m:
        return [item]
    return [n for v in m.group(1).split(",") for n in _expand(item[:m.start()] + v + item[m.end():])]


def _readme_lists() -> dict[str, list[str]]:
    """The column list of each table in the README's Tables section (lines '- **name** (...): `a`, `b`')."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    out = {}
    for name, body in re.findall(r"^- \*\*([a-z-]+)\*\* \([^\n]*?\): (`[^\n]*)$", text, flags=re.M):
        out[name] = [n for item in re.findall(r"`([^`]+)`", body) for n in _expand(item)]
    return out


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.name)
def test_readme_lists_the_declared_columns(table):
    """The README lists exactly the declared columns of every table, in order."""
    assert _readme_lists()[table.name] == table.names


def test_docs_reference_is_generated():
    """docs/tables.md is the current output of eomopt.tables.markdown()."""
    assert (ROOT / "docs" / "tables.md").read_text(encoding="utf-8") == markdown()


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.name)
def test_physical_columns_carry_units(table):
    """Every float column whose name ends in a unit suffix declares a unit."""
    for c in table.columns:
        if c.dtype == "float" and re.search(r"_(N|Nm|m|deg|rad|s|mm|rad_s|rad_s2|N2)$", c.name):
            assert c.unit, c.name


def test_duplicate_columns_are_refused():
    """A table naming a column twice is a programming error."""
    with pytest.raises(ValueError, match="duplicate"):
        Table("t", (Column("a", "str"), Column("a", "float")))


def test_unknown_dtype_is_refused():
    """A column's dtype must be one of str, float, int, bool."""
    with pytest.raises(ValueError, match="dtype"):
        Column("a", "complex")


def test_blank_row_fills_by_dtype():
    """blank() gives '' for str, NaN for float, 0 for int, False for bool."""
    t = Table("t", (Column("a", "str"), Column("b", "float"), Column("c", "int"), Column("d", "bool")))
    row = t.blank()
    assert row["a"] == "" and math.isnan(row["b"]) and row["c"] == 0 and row["d"] is False


def test_check_row_refuses_a_wrong_type():
    """A str where a float is declared is an error naming the column."""
    t = Table("t", (Column("x_N", "float", "N"),))
    with pytest.raises(EomoptError, match="x_N expects float"):
        t.check_row({"x_N": "1"})


def test_frame_refuses_duplicate_keys():
    """Two rows with the same key columns are refused."""
    t = Table("t", (Column("k", "str"), Column("v", "float")), keys=("k",))
    with pytest.raises(EomoptError, match="duplicate key"):
        t.frame([{"k": "a", "v": 1.0}, {"k": "a", "v": 2.0}])


def test_frame_checks_columns_as_check_row_does():
    """frame() gives check_row's frame whether or not a value needs coercion, and refuses what check_row refuses."""
    import numpy as np

    t = Table("t", (Column("a", "str"), Column("b", "float"), Column("c", "int"), Column("d", "bool")))
    plain = [{"a": "x", "b": 1, "c": 2, "d": True, "extra": 0}, {"a": "y", "b": 2.5, "c": 3, "d": False}]
    numpy = [dict(plain[0], b=np.float64(1.0), c=np.int64(2)), plain[1]]
    want = pd.DataFrame({"a": pd.Series(["x", "y"], dtype=object), "b": [1.0, 2.5], "c": [2, 3], "d": [True, False]})
    pd.testing.assert_frame_equal(t.frame(plain), want)
    pd.testing.assert_frame_equal(t.frame(numpy), want)
    with pytest.raises(EomoptError, match="c expects int"):
        t.frame([dict(plain[0], c=2.0)])
    with pytest.raises(EomoptError, match="misses columns \\['d'\\]"):
        t.frame([{"a": "x", "b": 1.0, "c": 2}])


def test_validate_reorders_and_refuses_extra_columns():
    """validate() puts the columns in declared order and names what is missing or extra."""
    frame = pd.DataFrame({c: [] for c in reversed(SOLVE.names)})
    assert list(SOLVE.validate(frame).columns) == SOLVE.names
    with pytest.raises(EomoptError, match="unexpected \\['extra'\\]"):
        SOLVE.validate(frame.assign(extra=[]))
