"""A sweep chunk's rows as columns: one numpy array per declared column, and its CSV text.

The rows of a chunk travel from the worker to the checkpoint file and on to the CSV as
:class:`Columns`, never as one Python dict per row on the driver's side:

* a worker builds them from its task's rows (:meth:`Columns.from_rows`, checked column by
  column against the table's declared dtypes) or straight from the task's arrays;
* :meth:`Columns.encode` turns them into plain numeric arrays (what a checkpoint ``.npz``
  holds and what is pickled back to the driver): a ``float`` column is float64 (every bit
  kept), ``int`` int64, ``bool`` bool, and a ``str`` column its distinct values (UTF-8
  bytes and their offsets) with one int32 code per row; :meth:`Columns.decode` reverses it;
* :meth:`Columns.csv_text` writes the CSV body exactly as ``pandas.DataFrame.to_csv``
  (``index=False, float_format="%.{p}g", lineterminator="\\n"``) would for a frame with
  the declared dtypes: floats ``%.{p}g`` with NaN empty, ints as digits, bools
  ``True``/``False``, strings quoted only when they hold ``,``, ``"`` or a newline
  (``"`` doubled). :func:`eomopt.files.write_csv` of the same frame gives the same bytes
  (tested), so a sweep's output does not depend on which of the two wrote it.
"""

from __future__ import annotations

import numpy as np

from eomopt.errors import EomoptError

#: numpy dtype of each declared column dtype (``str`` columns are encoded, see the module docstring).
NUMPY = {"float": np.float64, "int": np.int64, "bool": np.bool_}
#: Python types a column accepts as they are (what Table.check_row would leave unchanged, up to int -> float).
_EXACT = {"str": {str}, "bool": {bool}, "int": {int}, "float": {float, int}}


class Columns:
    """Rows of one table as columns.

    Args:
        table: the :class:`eomopt.tables.Table` the rows belong to.
        cases: int64 (n,), the case of each row (rows of a case are consecutive).
        data: every column of ``table`` by name: a numpy array of its dtype, or for a
            ``str`` column a list (or object array) of str.
    """

    __slots__ = ("table", "cases", "data")

    def __init__(self, table, cases, data: dict):
        self.table = table
        self.cases = np.asarray(cases, dtype=np.int64)
        self.data = data
        n = len(self.cases)
        missing = [c.name for c in table.columns if c.name not in data]
        if missing:
            raise EomoptError(f"{table.name}: columns {missing} are missing")
        for c in table.columns:
            if len(data[c.name]) != n:
                raise EomoptError(f"{table.name}: column {c.name} has {len(data[c.name])} values for {n} rows")

    def __len__(self) -> int:
        return len(self.cases)

    # --- building -----------------------------------------------------------------------
    @classmethod
    def from_rows(cls, table, cases, rows: list[dict], where: str = "") -> "Columns":
        """Columns of row dicts (each with every column of ``table``), checked against the declared dtypes.

        A value of another type (a numpy scalar, an int in a str column, ...) goes through
        :meth:`eomopt.tables.Table.check_row`, which coerces it or raises naming the column.
        """
        rows = list(rows)
        try:
            values = {c.name: [r[c.name] for r in rows] for c in table.columns}
        except KeyError:
            values = None
        if values is not None and not all(set(map(type, values[c.name])) <= _EXACT[c.dtype] for c in table.columns):
            values = None
        if values is None:
            rows = [table.check_row(r, f"{where or table.name} row {k}") for k, r in enumerate(rows)]
            values = {c.name: [r[c.name] for r in rows] for c in table.columns}
        data = {c.name: values[c.name] if c.dtype == "str" else np.array(values[c.name], dtype=NUMPY[c.dtype])
                for c in table.columns}
        return cls(table, np.array(cases, dtype=np.int64), data)

    @classmethod
    def concat(cls, table, parts: list["Columns"]) -> "Columns":
        """The rows of ``parts`` together, in case order (a stable sort: a case's rows keep their order)."""
        parts = [p for p in parts if len(p)]
        if not parts:
            return cls(table, np.zeros(0, np.int64), {c.name: [] if c.dtype == "str" else
                                                      np.zeros(0, NUMPY[c.dtype]) for c in table.columns})
        cases = np.concatenate([p.cases for p in parts])
        order = np.argsort(cases, kind="stable")
        data = {}
        for c in table.columns:
            if c.dtype == "str":
                joined = np.array([v for p in parts for v in p.data[c.name]], dtype=object)
                data[c.name] = joined[order].tolist()
            else:
                data[c.name] = np.concatenate([np.asarray(p.data[c.name], dtype=NUMPY[c.dtype]) for p in parts])[order]
        return cls(table, cases[order], data)

    # --- the checkpoint's arrays ----------------------------------------------------------
    def encode(self, prefix: str = "") -> dict[str, np.ndarray]:
        """Plain numeric arrays holding every value (see the module docstring), keyed ``{prefix}{column}...``."""
        out = {f"{prefix}cases": self.cases}
        for c in self.table.columns:
            v = self.data[c.name]
            if c.dtype != "str":
                out[f"{prefix}{c.name}"] = np.ascontiguousarray(v, dtype=NUMPY[c.dtype])
                continue
            index: dict = {}
            codes = np.fromiter((index.setdefault(s, len(index)) for s in v), dtype=np.int32, count=len(v))
            encoded = [s.encode("utf-8") for s in index]
            offsets = np.zeros(len(encoded) + 1, dtype=np.int64)
            np.cumsum([len(b) for b in encoded], out=offsets[1:])
            out[f"{prefix}{c.name}.codes"] = codes
            out[f"{prefix}{c.name}.text"] = np.frombuffer(b"".join(encoded), dtype=np.uint8)
            out[f"{prefix}{c.name}.offsets"] = offsets
        return out

    @classmethod
    def decode(cls, table, arrays, prefix: str = "") -> "Columns":
        """The Columns that :meth:`encode` wrote; raise EomoptError when an array is missing or malformed."""
        try:
            cases = np.asarray(arrays[f"{prefix}cases"])
            data = {}
            for c in table.columns:
                if c.dtype != "str":
                    a = np.asarray(arrays[f"{prefix}{c.name}"])
                    if a.dtype != NUMPY[c.dtype] or a.ndim != 1:
                        raise EomoptError(f"column {c.name} is {a.dtype} {a.shape}, expected 1-d {c.dtype}")
                    data[c.name] = a
                    continue
                codes = np.asarray(arrays[f"{prefix}{c.name}.codes"])
                text = np.asarray(arrays[f"{prefix}{c.name}.text"]).tobytes()
                offsets = np.asarray(arrays[f"{prefix}{c.name}.offsets"])
                if codes.ndim != 1 or offsets.ndim != 1 or len(offsets) < 1 or offsets[0] != 0 \
                        or offsets[-1] != len(text) or np.any(np.diff(offsets) < 0):
                    raise EomoptError(f"column {c.name}: malformed text")
                values = [text[a:b].decode("utf-8") for a, b in zip(offsets[:-1].tolist(), offsets[1:].tolist())]
                if len(codes) and (codes.min() < 0 or codes.max() >= len(values)):
                    raise EomoptError(f"column {c.name}: codes out of range")
                data[c.name] = np.array(values + [""], dtype=object)[:-1][codes].tolist()
        except KeyError as exc:
            raise EomoptError(f"array {exc.args[0]} is missing") from None
        except UnicodeDecodeError:
            raise EomoptError("a text column is not UTF-8") from None
        if cases.dtype != np.int64 or cases.ndim != 1:
            raise EomoptError("the case numbers are malformed")
        return cls(table, cases, data)

    # --- CSV ------------------------------------------------------------------------------
    def csv_text(self, precision: int, *, header: bool = False) -> str:
        """The rows as CSV text (``\\n`` after each row), as pandas' ``to_csv`` writes them (module docstring)."""
        fmt = f"%.{int(precision)}g"
        cols = []
        for c in self.table.columns:
            v = self.data[c.name]
            if c.dtype == "float":
                text = _float_text(np.asarray(v, dtype=np.float64), fmt)
            elif c.dtype == "int":
                a = np.asarray(v, dtype=np.int64)
                text = [str(a[0])] * len(a) if len(a) and (a == a[0]).all() else list(map(str, a.tolist()))
            elif c.dtype == "bool":
                text = np.where(np.asarray(v, dtype=bool), "True", "False").tolist()
            else:
                quoted: dict = {}
                text = [quoted.get(s) or quoted.setdefault(s, _quote(s, len(self.table.columns) == 1)) for s in v]
            cols.append(text)
        lines = "\n".join(map(",".join, zip(*cols))) + "\n" if len(self) else ""
        if header:
            lines = ",".join(_quote(n, False) for n in self.table.names) + "\n" + lines
        return lines


def _float_text(a: np.ndarray, fmt: str) -> list:
    """``fmt % x`` of every float, NaN as ''; a column of one value (same bits) is formatted once, and
    +0.0 (most forces of a set) is '0' without formatting."""
    n = len(a)
    if n == 0:
        return []
    bits = a.view(np.int64)
    if (bits == bits[0]).all():
        return ["" if np.isnan(a[0]) else fmt % float(a[0])] * n
    out = np.full(n, "0", dtype=object)  # fmt % +0.0 == "0" for every %.{p}g
    rest = np.flatnonzero(bits != 0)
    out[rest] = list(map(fmt.__mod__, a[rest].tolist()))
    out[np.isnan(a)] = ""
    return out.tolist()


def _quote(s: str, alone: bool) -> str:
    """A field as the csv module writes it (QUOTE_MINIMAL, ``\\n`` line terminator)."""
    if "," in s or '"' in s or "\n" in s:
        return '"' + s.replace('"', '""') + '"'
    if alone and s == "":
        return '""'
    return s
