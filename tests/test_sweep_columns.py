"""Columnar chunks (eomopt.analysis.sweep.columns): every declared column survives the checkpoint, and
their CSV text is what pandas' to_csv writes."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eomopt.analysis.sweep.checkpoints import ROWS, chunk_digest
from eomopt.analysis.sweep.columns import Columns
from eomopt.errors import EomoptError
from eomopt.files import write_csv
from eomopt.tables import TABLES, Column, Table

_TRICKY = ["", "ok", "x,y", 'say "hi"', "two\nlines", "cr\rhere", " pad ", "é ü ∑", "MR+SR;LR+IO", ","]
_FLOATS = [0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, 1e-300, 1.5e300, 0.1, 1 / 3, -2.5, 1e16, 123456789.0]


def _values(col: Column, n: int, rng) -> object:
    if col.dtype == "float":
        return np.array([_FLOATS[k] for k in rng.integers(0, len(_FLOATS), n)])
    if col.dtype == "int":
        return rng.integers(-10**12, 10**12, n)
    if col.dtype == "bool":
        return rng.random(n) < 0.5
    return [_TRICKY[k] for k in rng.integers(0, len(_TRICKY), n)]


def _block(table: Table, n: int = 23, seed: int = 0) -> Columns:
    rng = np.random.default_rng(seed)
    return Columns(table, np.repeat(np.arange(n // 2 + 1), 2)[:n], {c.name: _values(c, n, rng) for c in table.columns})


def _frame(block: Columns) -> pd.DataFrame:
    types = {"str": object, "float": "float64", "int": "int64", "bool": "bool"}
    return pd.DataFrame({c.name: pd.Series(block.data[c.name], dtype=types[c.dtype]) for c in block.table.columns})


@pytest.mark.parametrize("table", TABLES, ids=[t.name for t in TABLES])
def test_encode_decode_round_trips_every_declared_column(table):
    """Every column of every declared table comes back from a checkpoint's arrays with its dtype and every bit."""
    block = _block(table)
    arrays = block.encode(ROWS)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as f:
        back = Columns.decode(table, {k: f[k] for k in f.files}, ROWS)
    assert np.array_equal(back.cases, block.cases)
    for c in table.columns:
        got, want = back.data[c.name], block.data[c.name]
        if c.dtype == "str":
            assert got == list(want) and all(type(v) is str for v in got)
        else:
            assert got.dtype == {"float": np.float64, "int": np.int64, "bool": np.bool_}[c.dtype]
            assert np.asarray(want, dtype=got.dtype).tobytes() == got.tobytes()  # NaN, -0.0 and every bit kept


@pytest.mark.parametrize("precision", [17, 10, 3])
def test_csv_text_equals_pandas_to_csv(tmp_path, precision):
    """csv_text writes what write_csv (pandas' to_csv) writes for the same frame: quoting, NaN, inf, -0, bools."""
    table = Table("t", (Column("s", "str"), Column("f", "float"), Column("i", "int"), Column("b", "bool"),
                        Column("g", "float"), Column("t2", "str")))
    block = _block(table, n=200, seed=precision)
    write_csv(_frame(block), tmp_path / "p.csv", precision=precision)
    assert block.csv_text(precision, header=True) == (tmp_path / "p.csv").read_bytes().decode("utf-8")


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.text(max_size=8), st.floats(allow_nan=True, allow_infinity=True)), min_size=1,
                max_size=12))
def test_csv_text_equals_pandas_for_any_text_and_float(rows):
    """For any strings and floats (hypothesis) csv_text and pandas' to_csv give the same text."""
    table = Table("t", (Column("s", "str"), Column("f", "float")))
    block = Columns(table, np.arange(len(rows)), {"s": [r[0] for r in rows], "f": np.array([r[1] for r in rows])})
    want = _frame(block).to_csv(index=False, float_format="%.17g", lineterminator="\n")  # as write_csv does
    assert block.csv_text(17, header=True) == want


def test_from_rows_checks_types_and_coerces_numpy_scalars():
    """from_rows takes exact types as they are, coerces a numpy scalar, and names the column of a wrong value."""
    table = Table("t", (Column("x", "float"), Column("n", "int"), Column("s", "str")))
    block = Columns.from_rows(table, [0, 1], [{"x": 1, "n": 2, "s": "a"}, {"x": np.float64(0.5), "n": np.int64(3),
                                                                         "s": "b"}])
    assert block.data["x"].tolist() == [1.0, 0.5] and block.data["n"].dtype == np.int64
    with pytest.raises(EomoptError, match="column s expects str"):
        Columns.from_rows(table, [0], [{"x": 1.0, "n": 2, "s": 3}])


def test_concat_orders_rows_by_case_and_keeps_a_case_s_rows_in_order():
    """concat sorts by case (stable): two blocks interleaved by case come out in case order."""
    table = Table("t", (Column("k", "int"), Column("s", "str")))
    a = Columns(table, [0, 0, 2], {"k": np.array([1, 2, 3]), "s": ["a", "b", "c"]})
    b = Columns(table, [1, 3], {"k": np.array([4, 5]), "s": ["d", "e"]})
    both = Columns.concat(table, [b, a])
    assert both.cases.tolist() == [0, 0, 1, 2, 3] and both.data["s"] == ["a", "b", "d", "c", "e"]


def test_decode_refuses_a_missing_column_and_bad_codes():
    """A checkpoint's arrays without a column, or with a text code out of range, are refused naming the column."""
    table = Table("t", (Column("x", "float"), Column("s", "str")))
    arrays = Columns(table, [0], {"x": np.array([1.0]), "s": ["a"]}).encode()
    with pytest.raises(EomoptError, match="x is missing"):
        Columns.decode(table, {k: v for k, v in arrays.items() if k != "x"})
    with pytest.raises(EomoptError, match="column s: codes out of range"):
        Columns.decode(table, {**arrays, "s.codes": np.array([5], dtype=np.int32)})


def test_digest_of_encoded_columns_changes_with_one_character():
    """A set name changed by one character changes the chunk digest."""
    table = Table("t", (Column("s", "str"),))
    one = Columns(table, [0, 1], {"s": ["MR+SR", "LR"]}).encode()
    two = Columns(table, [0, 1], {"s": ["MR+SO", "LR"]}).encode()
    assert chunk_digest(one) != chunk_digest(two)


def test_csv_text_of_constant_columns_equals_pandas():
    """Columns of one value (-0.0, +0.0, NaN, inf, an int) are written as pandas writes them."""
    table = Table("t", (Column("a", "float"), Column("b", "float"), Column("c", "float"), Column("d", "float"),
                        Column("e", "int"), Column("f", "float")))
    n = 5
    block = Columns(table, np.arange(n), {"a": np.full(n, -0.0), "b": np.zeros(n), "c": np.full(n, np.nan),
                                          "d": np.full(n, np.inf), "e": np.full(n, 7),
                                          "f": np.array([0.0, -0.0, 0.0, 1.5, np.nan])})
    want = _frame(block).to_csv(index=False, float_format="%.17g", lineterminator="\n")
    assert block.csv_text(17, header=True) == want
