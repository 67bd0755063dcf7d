"""Checked numeric array inputs of the Python API: real numbers only, by dtype.

``np.asarray(x, dtype=float)`` turns a complex array into its real part (with a
``ComplexWarning`` only), booleans into 0 and 1 and strings of digits into numbers. The
array entry points (:func:`eomopt.solve_batch`, :func:`eomopt.batch_geometry`, ...) take
their inputs through :func:`real_array` instead, which accepts real floating and integer
dtypes (and lists of Python numbers) and refuses the rest by name.

Low in the stack (numpy only), so that mechanics and the exact engine share it.
"""

from __future__ import annotations

import numpy as np

from eomopt.errors import InputError

#: dtype kinds accepted as numbers: real floating, signed and unsigned integers.
REAL_KINDS = "fiu"


def real_array(value, name: str, *, kinds: str = REAL_KINDS, dtype=float) -> np.ndarray:
    """``value`` as an array of ``dtype``, if its own dtype is of one of ``kinds``.

    Args:
        value: an array or a (nested) sequence of numbers.
        name: the argument's name, for the message.
        kinds: accepted numpy dtype kinds (default real floating and integer; ``"biu"``
            for a boolean mask).
        dtype: the dtype returned.

    Raises:
        InputError: a complex, boolean (unless accepted), string, object or ragged input.
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise InputError(f"{name} must be a numeric array: {exc}") from None
    if arr.dtype.kind not in kinds:
        what = {"c": "complex", "b": "boolean", "U": "string", "S": "bytes", "O": "object (mixed or non-numeric)",
                "M": "datetime", "m": "timedelta"}.get(arr.dtype.kind, str(arr.dtype))
        allowed = "real floating-point or integer" if kinds == REAL_KINDS else f"of dtype kind {kinds!r}"
        article = "an" if what[0] in "aeiou" else "a"
        raise InputError(f"{name} must be {allowed} numbers, got {article} {what} array")
    return arr.astype(dtype, copy=False)
