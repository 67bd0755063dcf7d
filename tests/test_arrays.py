"""Every array input of the public API is checked for dtype and shape (empty included), like the command line."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import eomopt
from eomopt.arrays import real_array
from eomopt.errors import InputError

MODEL = eomopt.load_problem("kim2020")
G = eomopt.moment_matrix(MODEL, (0, 0, 0))
T = np.array([0.0, 1e-5, 0.0])
GS = np.stack([G, G])
LENGTHS = eomopt.muscle_geometry(MODEL).lengths

#: name -> (a valid value, the call with that argument replaced)
CALLS = {
    "solve_batch G": (GS, lambda v: eomopt.solve_batch(v, T)),
    "solve_batch torque": (np.stack([T, T]), lambda v: eomopt.solve_batch(GS, v)),
    "solve_batch lower": (np.zeros(6), lambda v: eomopt.solve_batch(GS, T, lower=v)),
    "solve_batch upper": (np.ones(6), lambda v: eomopt.solve_batch(GS, T, upper=v)),
    "solve_batch f0": (np.ones(6), lambda v: eomopt.solve_batch(GS, T, f0=v)),
    "solve_batch weights": (np.ones(6), lambda v: eomopt.solve_batch(GS, T, weights=v)),
    "solve_batch rho": (np.full(2, 1e-3), lambda v: eomopt.solve_batch(GS, T, rho=v, formulation="elastic")),
    "batch_geometry": (np.zeros((2, 3)), lambda v: eomopt.batch_geometry(MODEL, v)),
    "moment_matrix": (np.zeros(3), lambda v: eomopt.moment_matrix(MODEL, v)),
    "muscle_geometry": (np.zeros(3), lambda v: eomopt.muscle_geometry(MODEL, v)),
    "ForceProblem G": (G, lambda v: eomopt.ForceProblem(v, T)),
    "ForceProblem torque": (T, lambda v: eomopt.ForceProblem(G, v)),
    "ForceProblem lower": (np.zeros(6), lambda v: eomopt.ForceProblem(G, T, lower=v)),
    "ForceProblem upper": (np.ones(6), lambda v: eomopt.ForceProblem(G, T, upper=v)),
    "ForceProblem f0": (np.ones(6), lambda v: eomopt.ForceProblem(G, T, f0=v)),
    "force_problem torque": (T, lambda v: eomopt.force_problem(MODEL, torque=v)),
    "force_problem orientation": (np.zeros(3), lambda v: eomopt.force_problem(MODEL, motion="adduction",
                                                                               orientation=v)),
    "hill_bounds lengths": (LENGTHS, lambda v: eomopt.hill_bounds(MODEL, lengths=v)),
    "hill_bounds l_opt": (LENGTHS, lambda v: eomopt.hill_bounds(MODEL, l_opt=v)),
}

#: kind -> the bad value made from a valid one
BAD = {
    "complex": lambda b: b.astype(complex),
    "object": lambda b: b.astype(object),
    "boolean": lambda b: np.ones(b.shape, dtype=bool),
    "string": lambda b: b.astype(str),
    "nan": lambda b: np.full(b.shape, np.nan),
    "inf": lambda b: np.full(b.shape, -np.inf),  # (+inf is a valid upper bound: none)
    "empty": lambda b: np.empty((0,)),
    "wrong shape": lambda b: np.ones(b.shape + (2,)),
    "ragged": lambda b: [[1.0, 2.0], [3.0]],
}


def test_every_call_accepts_its_valid_value():
    """The walk's base values are valid (so each refusal below is the bad value's)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, (base, call) in CALLS.items():
            call(base)


@pytest.mark.parametrize("kind", BAD)
@pytest.mark.parametrize("name", CALLS)
def test_bad_array_is_an_input_error(name, kind):
    """A complex, object, boolean, string, NaN, infinite, empty, wrong-shape or ragged array is an InputError."""
    base, call = CALLS[name]
    value = BAD[kind](np.asarray(base, dtype=float))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning, no RuntimeWarning
        with pytest.raises(InputError):
            result = call(value)
            pytest.fail(f"{name} accepted a {kind} input: {result!r}")


@pytest.mark.parametrize("call", [
    lambda: eomopt.batch_geometry(MODEL, np.empty((0, 3))).G.shape == (0, 3, 6),
    lambda: eomopt.batch_geometry(MODEL, []).lengths.shape == (0, 6),
    lambda: eomopt.solve_batch(np.empty((0, 3, 6)), np.empty((0, 3))).forces.shape == (0, 6),
    lambda: eomopt.hill_bounds(MODEL, lengths=np.empty((0, 6))).lower.shape == (0, 6),
], ids=["batch_geometry (0, 3)", "batch_geometry []", "solve_batch N=0", "hill_bounds (0, 6)"])
def test_an_empty_batch_is_an_empty_result(call):
    """A batch of no case is an empty result, of the right trailing shape."""
    assert call()


@pytest.mark.parametrize("torque", [[0.0, 0.0, 5e-324], [1e308, 0.0, 0.0]], ids=["subnormal", "1e308"])
def test_magnitudes_outside_double_precision_as_on_the_command_line(torque):
    """solve_batch gives status error where ForceSolver (the command line's path) refuses the magnitude."""
    batch = eomopt.solve_batch(G[None], torque)
    assert list(batch.status) == ["error"] and "outside the range of double precision" in batch.messages[0]
    with pytest.raises(InputError, match="outside the range of double precision"):
        eomopt.ForceSolver("l2", "exact").solve(eomopt.ForceProblem(G, torque))


def test_real_array_names_the_argument_and_dtype():
    """real_array's message names the argument and the dtype it got."""
    with pytest.raises(InputError, match="^G must be real floating-point or integer numbers, got an object"):
        real_array(np.array([1, "a"], dtype=object), "G")
    assert real_array([1, 2], "x").dtype == float and real_array(np.array([True]), "m", kinds="biu", dtype=bool)[0]
