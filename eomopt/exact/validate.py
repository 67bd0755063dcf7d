"""Validation of the engine's array inputs: shapes, finiteness, bounds (InputError on bad input).

The checks are those of :class:`eomopt.formulations.problem.ForceProblem` and of the
formulations' parameters, per case, so that any case can be handed to the general path;
messages name the argument and the first case at fault.
"""

from __future__ import annotations

import numpy as np

from eomopt.arrays import real_array
from eomopt.errors import InputError

#: The magnitudes a case may have (the force, moment and torque scales of
#: :class:`eomopt.solvers.reductions.Scale`, the same rule the command line applies).
TINY = float(np.finfo(float).tiny)
HUGE = float(np.finfo(float).max)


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
    """C-contiguous (n, width) array from an (n, width) array, or a (1, width) row shared by every
    case from None (the default) or a (width,) row.

    The kernels read row ``c`` of an (n, width) array and row 0 of a (1, width) one
    (:func:`eomopt.exact.scaling.load_case`): a default or a shared row is neither
    materialised for every case nor read from memory for each.
    """
    if value is None:
        return np.full((1, width), default, dtype=dtype)
    arr = real_array(value, name, kinds="biu" if dtype is bool else "fiu", dtype=dtype)
    if arr.shape == (width,):
        return kernel_array(arr.reshape(1, width))
    if arr.shape != (n, width):
        raise InputError(f"{name} must have shape ({width},) or ({n}, {width}), got {arr.shape}")
    return kernel_array(arr)


def geometry(G, torque):
    """G (N, 3, 6) and torque (N, 3) (or (3,)) as finite contiguous float arrays."""
    G = real_array(G, "G")
    torque = real_array(torque, "torque")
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
    """All inputs of :func:`eomopt.exact.batch.solve_batch`, checked and C-contiguous; bounds, masks,
    f0, weights (and ρ) given for all cases at once are one row (:func:`per_case`)."""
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
    rho = real_array(rho, "rho")
    try:
        rho = kernel_array(rho.reshape(1) if rho.shape in ((), (1,)) else np.broadcast_to(rho, (n,)))
    except ValueError:
        raise InputError(f"rho must be a number of N or an ({n},) array, got shape {rho.shape}") from None
    bad = ~np.isfinite(rho) | (rho < 0)
    if n and bad.any():
        raise InputError(f"rho must be a non-negative number of N; case {int(np.flatnonzero(bad)[0])} is not")
    return G, torque, lower, upper, active, f0, weights, rho


def thread_count(threads) -> int | None:
    """``threads`` of :func:`~eomopt.exact.batch.solve_batch`: None (every CPU) or an integer >= 1."""
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise InputError(f"threads must be an integer >= 1 (or None: every available CPU), got {threads!r}")
    return int(threads)


def out_of_range(G, torque, lower) -> dict[int, str]:
    """Cases whose magnitudes leave double precision: {case: why}, the rule of the command line.

    With g = max |G|, f = max(max finite |lower|, max |T| / g) (the force scale) and g·f
    (the torque scale), each non-zero scale must lie in [TINY, HUGE] (2.2e-308 to
    1.8e308), as :class:`eomopt.solvers.reductions.Scale` requires of a single problem:
    a torque of 5e-324 N·m (subnormal) would otherwise be "solved" with forces that are
    round-off. These cases get status ``error``.
    """
    n = G.shape[0]
    if not n:
        return {}
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
        g = np.abs(G).reshape(n, -1).max(axis=1)
        t = np.abs(torque).max(axis=1)
        low = np.where(np.isfinite(lower), np.abs(lower), 0.0).max(axis=1)
        f = np.maximum(low, np.where(g > 0, t / np.where(g > 0, g, 1.0), 0.0))
        gf = g * f
    out = {}
    for name, scale, given in (("moment", g, g > 0), ("force", f, f > 0), ("torque", gf, (g > 0) & (f > 0))):
        bad = given & ~((scale >= TINY) & (scale <= HUGE))
        for c in np.flatnonzero(bad):
            out.setdefault(int(c), f"the problem's {name} scale is {scale[c]:.3g}, outside the range of double "
                                   f"precision ({TINY:.1e} to {HUGE:.1e}); give torques, moment arms and forces of "
                                   "sane magnitude")
    return out
