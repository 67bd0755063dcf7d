"""Validation of the engine's array inputs: shapes, finiteness, bounds (InputError on bad input).

The checks are those of :class:`eomopt.formulations.problem.ForceProblem` and of the
formulations' parameters, per case, so that any case can be handed to the general path;
messages name the argument and the first case at fault.
"""

from __future__ import annotations

import numpy as np

from eomopt.errors import InputError

def first_bad(mask) -> int:
    """Index of the first case (leading axis) where mask is True somewhere."""
    mask = np.asarray(mask)
    return int(np.flatnonzero(mask.reshape(len(mask), -1).any(axis=1))[0])


def kernel_array(arr) -> np.ndarray:
    """arr as a C-contiguous, aligned, *writeable* array (a copy only when needed).

    numba compiles one specialisation of an entry point per argument type, and a read-only
    array (a broadcast view, a caller's frozen array) is another type: without this, a call
    with a (6,) row instead of an (N, 6) array would compile the whole engine again (tens of
    seconds) and cache a second copy of it.
    """
    return np.require(arr, requirements=("C", "A", "W"))


def per_case(name, value, n, default, *, dtype=float, width=6) -> np.ndarray:
    """C-contiguous (n, width) array from None (the default), a (width,) row or an (n, width) array."""
    if value is None:
        return np.full((n, width), default, dtype=dtype)
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a numeric array: {exc}") from None
    if arr.shape == (width,):
        arr = np.broadcast_to(arr, (n, width))
    if arr.shape != (n, width):
        raise InputError(f"{name} must have shape ({width},) or ({n}, {width}), got {arr.shape}")
    return kernel_array(arr)


def geometry(G, torque):
    """G (N, 3, 6) and torque (N, 3) (or (3,)) as finite contiguous float arrays."""
    try:
        G = np.asarray(G, dtype=float)
        torque = np.asarray(torque, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"G and torque must be numeric arrays: {exc}") from None
    if G.ndim != 3 or G.shape[1:] != (3, 6):
        raise InputError(f"G must have shape (N, 3, 6) (N·m per unit force), got {G.shape}")
    n = G.shape[0]
    if torque.shape == (3,):
        torque = np.broadcast_to(torque, (n, 3))
    if torque.shape != (n, 3):
        raise InputError(f"torque must have shape ({n}, 3) or (3,) (N·m), got {torque.shape}")
    if n and not np.isfinite(G).all():
        raise InputError(f"G must be finite; case {first_bad(~np.isfinite(G))} is not")
    if n and not np.isfinite(torque).all():
        raise InputError(f"torque must be finite; case {first_bad(~np.isfinite(torque))} is not")
    return kernel_array(G), kernel_array(torque)


def bounds(lower, upper, n):
    """lower, upper (n, 6): 0 <= lower (finite) <= upper (+inf allowed)."""
    given = lower is not None or upper is not None
    lower = per_case("lower", lower, n, 0.0)
    upper = per_case("upper", upper, n, np.inf)
    if n and given:  # the defaults (0, +inf) are valid by construction
        bad = ~np.isfinite(lower) | (lower < 0)
        if bad.any():
            raise InputError(f"lower bounds must be finite and >= 0 (N); case {first_bad(bad)} is not")
        bad = np.isnan(upper) | (upper < lower)
        if bad.any():
            raise InputError(f"upper bounds must satisfy upper >= lower (N, +inf allowed); case {first_bad(bad)} "
                             "does not")
    return lower, upper


def positive(name, value, n, default=1.0):
    """A positive finite (n, 6) array (f0, weights)."""
    arr = per_case(name, value, n, default)
    if n and value is not None:
        bad = ~np.isfinite(arr) | (arr <= 0)
        if bad.any():
            raise InputError(f"{name} must be positive and finite; case {first_bad(bad)} is not")
    return arr


def validated(G, torque, lower, upper, active, f0, weights, rho):
    """All inputs of :func:`eomopt.exact.batch.solve_batch`, checked and C-contiguous."""
    G, torque = geometry(G, torque)
    n = G.shape[0]
    lower, upper = bounds(lower, upper, n)
    given = active is not None
    active = per_case("active", active, n, True, dtype=bool)
    if n and given and not active.any(axis=1).all():
        raise InputError(f"at least one muscle must be active in every case; case {first_bad(~active.any(axis=1))} "
                         "has none")
    f0 = positive("f0", f0, n)
    weights = positive("weights", weights, n)
    try:
        rho = np.asarray(rho, dtype=float)
        rho = kernel_array(np.broadcast_to(rho, (n,)))
    except (TypeError, ValueError) as exc:
        raise InputError(f"rho must be a number of N or an (N,) array: {exc}") from None
    bad = ~np.isfinite(rho) | (rho < 0)
    if n and bad.any():
        raise InputError(f"rho must be a non-negative number of N; case {int(np.flatnonzero(bad)[0])} is not")
    return G, torque, lower, upper, active, f0, weights, rho
