"""Declarative validation of formulation parameters (eomopt.formulations.params)."""

import numpy as np
import pytest

from eomopt.errors import FormulationError
from eomopt.formulations.params import Interval, Optional_, Param, Vector, validate_params

DECLARED = {
    "rho": Param(Interval(0.0, None), 1e-3, "N", "a weight"),
    "k": Param(Interval(1, 6, integer=True), 3, "", "a count"),
    "w": Param(Optional_(Vector(6, positive=True)), None, "1", "weights"),
}


def test_defaults_fill_missing_parameters():
    """Parameters not given take their declared defaults."""
    assert validate_params("F", DECLARED, {}) == {"rho": 1e-3, "k": 3, "w": None}


def test_values_are_coerced_to_canonical_types():
    """An integral float becomes an int, a list becomes a read-only float array."""
    out = validate_params("F", DECLARED, {"k": 2.0, "w": [1, 2, 3, 4, 5, 6]})
    assert out["k"] == 2 and isinstance(out["k"], int)
    assert out["w"].dtype == float and not out["w"].flags.writeable


@pytest.mark.parametrize("name,value,needle", [
    ("rho", -1.0, "rho must be a finite number >= 0 (N), got -1.0"),
    ("rho", float("nan"), "rho must be a finite number"),
    ("rho", "1", "rho must be"),
    ("k", 7, "k must be an integer >= 1 and <= 6"),
    ("k", 2.5, "k must be an integer"),
    ("k", True, "k must be an integer"),
    ("w", [1, 1, 1, 1, 1, 0], "w must be positive finite numbers, shape (6,) (or None)"),
    ("w", [1, 1, 1], "w must be positive finite numbers"),
    ("w", "ones", "w must be"),
])
def test_bad_values_name_owner_parameter_and_expectation(name, value, needle):
    """A value violating its constraint raises FormulationError naming the owner, the parameter and the rule."""
    with pytest.raises(FormulationError) as info:
        validate_params("Owner", DECLARED, {name: value})
    assert str(info.value).startswith("Owner: ") and needle in str(info.value)


def test_unknown_parameter_lists_the_known_ones():
    """A misspelt parameter is refused with the list of the declared ones."""
    with pytest.raises(FormulationError, match="unknown parameter 'rh'; its parameters: rho, k, w"):
        validate_params("Owner", DECLARED, {"rh": 1.0})


def test_open_left_interval_excludes_its_limit():
    """Interval(0, open_left=True) refuses 0 and accepts a positive number."""
    c = Interval(0.0, None, open_left=True)
    with pytest.raises(ValueError):
        c.coerce(0.0)
    assert c.coerce(np.float64(2.0)) == 2.0
