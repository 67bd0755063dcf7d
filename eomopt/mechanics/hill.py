"""Hill-type force bounds from the Thelen 2003 curves (docs/conventions.md §4).

With normalised length l~ = l / l_opt, activation a in [0, 1] and a rigid tendon the
tension is F0 (a f_L(l~) + f_PE(l~)), so at any orientation

    F0 f_PE(l~)  <=  tension  <=  F0 (f_L(l~) + f_PE(l~)),

    f_L(l~)  = exp(-(l~ - 1)² / 0.45),
    f_PE(l~) = (exp(5 (l~ - 1) / 0.6) - 1) / (exp(5) - 1)  for l~ > 1, else 0.

The optimisation variable F_i is a tension divided by the model's tension scale (λ in
``moment`` strength mode, 1 in ``capacity`` mode), so the bounds on F are divided by it.

A muscle with a tendon slack length l_s (e.g. read from an OpenSim model) has a rigid
tendon of that length: the fibres take the rest of the path, l_M − l_s. With a pennation
angle α₀ at optimal fibre length, the fibres keep their height h = l_opt sin α₀ (OpenSim's
parallelogram model), so the fibre length is l_f = √(h² + (l_M − l_s)²), l~ = l_f / l_opt,
and the tension along the tendon is the fibre force times cos α = (l_M − l_s) / l_f.
A path shorter than its tendon (l_M ≤ l_s) leaves the tendon slack: both bounds are 0.
Without these fields l_s = 0 and α₀ = 0: l~ = l_M / l_opt, as above. These are the Thelen
curves, not the Millard 2012 curves of the UPAT OpenSim muscles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eomopt.mechanics.paths import muscle_geometry
from eomopt.model.eye import EyeModel

_GAMMA = 0.45  # Thelen's active force-length shape factor
_KPE = 5.0  # passive exponential shape factor
_E0 = 0.6  # passive strain at F0
#: Longest normalised fibre length l~ = l_f / l_opt the Hill bounds are computed for. f_PE
#: grows as e^(8.3 l~): at 10 it is already 2.5e30 F0, and from about 86 it overflows the
#: float range (an optimal length of 1 µm on a 40 mm path gave inf bounds and a numpy
#: overflow warning). Beyond it the optimal length (or tendon slack length) is refused.
MAX_NORMALISED_LENGTH = 10.0


def active_force_length(l_norm):
    """Thelen active force-length curve f_L(l~) (dimensionless)."""
    l_norm = np.asarray(l_norm, dtype=float)
    return np.exp(-((l_norm - 1.0) ** 2) / _GAMMA)


def passive_force_length(l_norm):
    """Thelen passive force-length curve f_PE(l~) (dimensionless), zero for l~ <= 1."""
    l_norm = np.asarray(l_norm, dtype=float)
    stretched = np.maximum(l_norm - 1.0, 0.0)
    return (np.exp(_KPE * stretched / _E0) - 1.0) / (np.exp(_KPE) - 1.0)


def _tendons(model: EyeModel) -> tuple[np.ndarray, np.ndarray]:
    """Tendon slack length l_s (m) and pennation α₀ (rad) of each muscle, 0 where not given."""
    slack = np.array([m.tendon_slack_length or 0.0 for m in model.muscles])
    pennation = np.array([m.pennation_angle or 0.0 for m in model.muscles])
    return slack, pennation


def optimal_lengths(model: EyeModel) -> np.ndarray:
    """l_opt of each muscle (m): the file's value, else the fibre length at primary position
    (the path length, less the tendon slack length when given)."""
    primary = muscle_geometry(model).lengths - _tendons(model)[0]
    return np.array([m.optimal_length if m.optimal_length is not None else primary[i]
                     for i, m in enumerate(model.muscles)])


@dataclass(frozen=True)
class ForceBounds:
    """Lower and upper bounds on F (units of F, i.e. N of tension / tension scale), shape (6,)."""

    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def unbounded(cls) -> "ForceBounds":
        """F >= 0 with no upper bound."""
        return cls(np.zeros(6), np.full(6, np.inf))


def hill_bounds(model: EyeModel, orientation=None, *, lengths=None, l_opt=None) -> ForceBounds:
    """Hill bounds on F at an orientation (or for given path lengths in m)."""
    lengths = muscle_geometry(model, orientation).lengths if lengths is None else \
        _length_array(lengths, "lengths", batch=True)
    l_opt = optimal_lengths(model) if l_opt is None else _length_array(l_opt, "l_opt", batch=False)
    if lengths.ndim == 2 and not len(lengths):  # an empty batch: empty bounds
        return ForceBounds(np.empty((0, 6)), np.empty((0, 6)))
    slack, pennation = _tendons(model)
    along = lengths - slack  # fibre length projected on the tendon
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused by _check_stretch
        if np.any(pennation > 0):
            height = l_opt * np.sin(pennation)
            fibre = np.sqrt(height**2 + np.maximum(along, 0.0) ** 2)
            cos_alpha = np.where(fibre > 0, np.maximum(along, 0.0) / np.where(fibre > 0, fibre, 1.0), 0.0)
        else:
            fibre, cos_alpha = along, 1.0
        l_norm = fibre / l_opt
    _check_stretch(model, l_norm * (along > 0), l_opt, fibre)
    f_pe = passive_force_length(l_norm)
    f_l = active_force_length(l_norm)
    scale = model.f0 / model.tension_scale * cos_alpha * (along > 0)
    return ForceBounds(scale * f_pe, scale * (f_l + f_pe))


def _length_array(value, name: str, *, batch: bool) -> np.ndarray:
    """Path lengths (``batch``: (6,) or (N, 6), >= 0) or optimal lengths ((6,), > 0) in m, finite and real.

    Raises:
        InputError: a complex, boolean, string or object array, another shape, a non-finite
            or negative (an optimal length: non-positive) value.
    """
    from eomopt.arrays import real_array
    from eomopt.errors import InputError

    arr = real_array(value, name)
    shapes = "(6,) or (N, 6)" if batch else "(6,)"
    if not (arr.shape == (6,) or (batch and arr.ndim == 2 and arr.shape[1] == 6)):
        raise InputError(f"{name} must be an array of shape {shapes} (m, one per muscle), got shape {arr.shape}")
    bad = ~np.isfinite(arr) | ((arr <= 0) if not batch else (arr < 0))
    if bad.any():
        raise InputError(f"{name} must be finite {'non-negative' if batch else 'positive'} lengths in m; got "
                         f"{arr.reshape(-1)[np.flatnonzero(bad.reshape(-1))[0]]!r}")
    return arr


def _check_stretch(model: EyeModel, l_norm, l_opt, fibre) -> None:
    """ProblemError naming the muscle and its field when a fibre is stretched beyond MAX_NORMALISED_LENGTH.

    ``l_norm`` and ``fibre`` are (6,) or (N, 6) (one row per orientation, as the sweep's
    batched geometry gives them); the first offending case's muscle is named.
    """
    l_norm = np.asarray(l_norm, dtype=float)
    bad = np.argwhere(~(l_norm.reshape(-1, 6) <= MAX_NORMALISED_LENGTH))
    if not len(bad):
        return
    from eomopt.errors import ProblemError

    row, i = (int(v) for v in bad[0])
    m = model.muscles[i]
    field = "optimal_length" if m.optimal_length is not None else (
        "tendon_slack_length" if m.tendon_slack_length is not None else None)
    shape = l_norm.reshape(-1, 6).shape
    l_opt = np.broadcast_to(np.asarray(l_opt, dtype=float), shape)
    fibre = np.broadcast_to(np.asarray(fibre, dtype=float), shape)
    in_mm = np.float64(1e3)
    with np.errstate(over="ignore"):  # a length of 1e308 m is inf mm in the message
        fibre_mm, l_opt_mm = float(fibre[row, i] * in_mm), float(l_opt[row, i] * in_mm)
    raise ProblemError(
        f"the fibre is {l_norm.reshape(-1, 6)[row, i]:.3g} times its optimal length here (fibre "
        f"{fibre_mm:.4g} mm, l_opt {l_opt_mm:.4g} mm); the Hill bounds are defined up to "
        f"{MAX_NORMALISED_LENGTH:g} times; expected an optimal length (and tendon slack length) that leave the "
        "fibre near its optimal length",
        file=model.source, muscle=m.name, field=field)
