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


class Text:
    """A ``str`` column as int32 codes into its distinct values: what a checkpoint stores, and what a task
    that knows its patterns builds without a Python string per row (a population repeats few set lists).

    A sequence of str (``len``, iteration, indexing, ``==`` against a list); ``[k] = s`` sets one value.
    """

    __slots__ = ("codes", "values")

    def __init__(self, codes, values):
        self.codes = np.asarray(codes, dtype=np.int32)
        self.values = list(values)

    @classmethod
    def of(cls, strings) -> "Text":
        """The Text of a sequence of str (a Text as it is)."""
        if isinstance(strings, Text):
            return strings
        index: dict = {}
        codes = np.fromiter((index.setdefault(s, len(index)) for s in strings), dtype=np.int32, count=len(strings))
        return cls(codes, index)

    def canonical(self) -> "Text":
        """The same strings, values in order of first use and each once (the encoding is then a function of the
        strings alone, whichever way the column was built)."""
        if not len(self.codes):
            return Text(self.codes, [])
        used, first, inverse = np.unique(self.codes, return_index=True, return_inverse=True)
        order = np.argsort(first, kind="stable")
        rank = np.empty(len(order), dtype=np.int32)
        rank[order] = np.arange(len(order), dtype=np.int32)
        values = [self.values[int(u)] for u in used[order]]
        if len(set(values)) != len(values):  # the same string under two codes: merge them
            return Text.of(self.tolist())
        return Text(rank[np.asarray(inverse).reshape(-1)], values)

    def array(self) -> np.ndarray:
        """An object array of the strings."""
        return np.array(self.values + [""], dtype=object)[:-1][self.codes]

    def tolist(self) -> list:
        return self.array().tolist()

    def __len__(self) -> int:
        return len(self.codes)

    def __iter__(self):
        return iter(self.tolist())

    def __getitem__(self, k):
        if isinstance(k, (int, np.integer)):
            return self.values[int(self.codes[k])]
        return self.array()[k].tolist()

    def __setitem__(self, k: int, value: str) -> None:
        if value not in self.values:
            self.values.append(value)
        self.codes[k] = self.values.index(value)

    def __eq__(self, other):
        return self.tolist() == (other.tolist() if isinstance(other, Text) else list(other))

    def __repr__(self) -> str:
        return f"Text({self.tolist()!r})"


class Columns:
    """Rows of one table as columns.

    Args:
        table: the :class:`eomopt.tables.Table` the rows belong to.
        cases: int64 (n,), the case of each row (rows of a case are consecutive).
        data: every column of ``table`` by name: a numpy array of its dtype, or for a
            ``str`` column a list (or object array) of str, or a :class:`Text`.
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

    def rows(self) -> list[dict]:
        """The rows as dicts of Python values (for the per-row interfaces; the sweep itself never builds them)."""
        names = [c.name for c in self.table.columns]
        values = [self.data[n].tolist() if isinstance(self.data[n], (Text, np.ndarray)) else list(self.data[n])
                  for n in names]
        return [dict(zip(names, row)) for row in zip(*values)]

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
        if len(parts) == 1:
            return parts[0]
        cases = np.concatenate([p.cases for p in parts])
        order = np.argsort(cases, kind="stable")
        data = {}
        for c in table.columns:
            if c.dtype == "str":
                texts = [Text.of(p.data[c.name]) for p in parts]
                values: dict = {}
                codes = []
                for t in texts:  # every part's codes into the union of their values
                    remap = np.array([values.setdefault(v, len(values)) for v in t.values] + [0], dtype=np.int32)
                    codes.append(remap[t.codes])
                data[c.name] = Text(np.concatenate(codes)[order], values)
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
            text = Text.of(v).canonical()
            codes = text.codes
            encoded = [s.encode("utf-8") for s in text.values]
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
                data[c.name] = Text(codes, values)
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
                alone = len(self.table.columns) == 1
                if isinstance(v, Text):  # each distinct value quoted once
                    text = np.array([_quote(s, alone) for s in v.values] + [""], dtype=object)[v.codes].tolist()
                else:
                    quoted: dict = {}
                    text = [quoted.get(s) or quoted.setdefault(s, _quote(s, alone)) for s in v]
            cols.append(text)
        lines = "\n".join(map(",".join, zip(*cols))) + "\n" if len(self) else ""
        if header:
            lines = csv_header(self.table) + lines
        return lines

    def counts(self, name: str) -> dict:
        """{value: number of rows} of a ``str`` column."""
        text = Text.of(self.data[name])
        n = np.bincount(text.codes, minlength=len(text.values)) if len(text.codes) else np.zeros(len(text.values))
        out: dict = {}
        for value, k in zip(text.values, n.tolist()):
            if k:
                out[value] = out.get(value, 0) + int(k)
        return out


def csv_header(table) -> str:
    """The header line of a table's CSV (column names quoted as the csv module would), with its ``\n``."""
    return ",".join(_quote(n, False) for n in table.names) + "\n"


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
