"""Declarative validation of formulation parameters (in the style of scikit-learn's ``_param_validation``).

A formulation declares its parameters once, as a mapping from name to a
:class:`Param` (a constraint, a default, a unit and a one-line meaning)::

    class Elastic(Formulation):
        parameters = {"rho": Param(Interval(0.0, None), 1e-3, "N", "weight of the linear term")}

:func:`validate_params` checks and coerces the values given to the constructor and
raises :class:`~eomopt.errors.FormulationError` naming the formulation, the parameter
and what was expected: ``Elastic: rho must be a finite number >= 0 (N), got -1``.
Coerced values are immutable (floats, ints, read-only arrays), so that a formulation
compares and hashes by its parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from eomopt.errors import FormulationError


class Constraint:
    """A constraint on one parameter value: :meth:`coerce` returns the clean value or raises ValueError."""

    def coerce(self, value):  # pragma: no cover - abstract
        """The value, converted to its canonical immutable type; ValueError when it violates the constraint."""
        raise NotImplementedError

    def describe(self) -> str:  # pragma: no cover - abstract
        """What a valid value is, for error messages ("a finite number >= 0")."""
        raise NotImplementedError


@dataclass(frozen=True)
class Interval(Constraint):
    """A real (or, with ``integer=True``, an integral) number in [left, right]; None = unbounded side.

    Args:
        left, right: inclusive limits, or None.
        integer: the value must be an integer (bool refused).
        open_left: the left limit is excluded.
    """

    left: float | None = None
    right: float | None = None
    integer: bool = False
    open_left: bool = False

    def coerce(self, value):
        if isinstance(value, (bool, np.bool_)):
            raise ValueError
        if self.integer:
            if isinstance(value, Integral):
                value = int(value)
            elif isinstance(value, Real) and float(value).is_integer():
                value = int(value)
            else:
                raise ValueError
        else:
            if not isinstance(value, Real):
                raise ValueError
            value = float(value)
            if not math.isfinite(value):
                raise ValueError
        if self.left is not None and (value < self.left or (self.open_left and value == self.left)):
            raise ValueError
        if self.right is not None and value > self.right:
            raise ValueError
        return value

    def describe(self) -> str:
        what = "an integer" if self.integer else "a finite number"
        parts = []
        if self.left is not None:
            parts.append(f"{'>' if self.open_left else '>='} {self.left:g}")
        if self.right is not None:
            parts.append(f"<= {self.right:g}")
        return what + (" " + " and ".join(parts) if parts else "")


@dataclass(frozen=True)
class Vector(Constraint):
    """A vector of ``length`` finite numbers, optionally all positive (> 0).

    The coerced value is a read-only float array.
    """

    length: int
    positive: bool = False

    def coerce(self, value):
        if isinstance(value, (str, bytes)):
            raise ValueError
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError from None
        if arr.shape != (self.length,) or not np.all(np.isfinite(arr)):
            raise ValueError
        if self.positive and not np.all(arr > 0):
            raise ValueError
        arr.setflags(write=False)
        return arr

    def describe(self) -> str:
        return f"{'positive ' if self.positive else ''}finite numbers, shape ({self.length},)"


@dataclass(frozen=True)
class Optional_(Constraint):
    """None, or a value satisfying ``inner``."""

    inner: Constraint

    def coerce(self, value):
        return None if value is None else self.inner.coerce(value)

    def describe(self) -> str:
        return f"{self.inner.describe()} (or None)"


@dataclass(frozen=True)
class Param:
    """One declared parameter.

    Args:
        constraint: what a valid value is.
        default: the value when none is given (must satisfy the constraint).
        unit: SI unit of the parameter (``N``), ``1`` when dimensionless, empty for counts.
        doc: what it does.
    """

    constraint: Constraint
    default: object = None
    unit: str = ""
    doc: str = ""


def validate_params(owner: str, declared: dict[str, Param], given: dict) -> dict:
    """Check ``given`` against the ``declared`` parameters of ``owner``; return every parameter, coerced.

    Raises:
        FormulationError: an unknown parameter name, or a value violating its constraint;
            the message names ``owner``, the parameter, the expectation and the value.
    """
    unknown = [k for k in given if k not in declared]
    if unknown:
        known = ", ".join(declared) or "none"
        raise FormulationError(f"{owner}: unknown parameter {unknown[0]!r}; its parameters: {known}")
    out = {}
    for name, param in declared.items():
        value = given.get(name, param.default)
        try:
            out[name] = param.constraint.coerce(value)
        except ValueError:
            unit = f" ({param.unit})" if param.unit and param.unit != "1" else ""
            shown = np.asarray(value).tolist() if isinstance(value, np.ndarray) else value
            raise FormulationError(f"{owner}: {name} must be {param.constraint.describe()}{unit}, got {shown!r}") \
                from None
    return out
