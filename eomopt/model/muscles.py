"""Muscle names, their canonical order and conversions between orders.

eomopt uses Table 2's order everywhere: LR, MR, SR, IR, SO, IO. The paper's force
vector (Eq. 5) and the [A] matrices of its Table 4 use (SR, SO, LR, MR, IR, IO).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from eomopt.errors import InputError
from eomopt.names import MUSCLES, N_MUSCLES  # noqa: F401 - N_MUSCLES: part of this module's API

PAPER_ORDER: tuple[str, ...] = ("SR", "SO", "LR", "MR", "IR", "IO")

#: PAPER_TO_CANONICAL[j] is the canonical index of the paper's j-th muscle.
PAPER_TO_CANONICAL = np.array([MUSCLES.index(m) for m in PAPER_ORDER])


def muscle_index(name: str) -> int:
    """Canonical index of a muscle name (case-insensitive)."""
    key = str(name).strip().upper()
    if key not in MUSCLES:
        raise InputError(f"unknown muscle '{name}'; expected one of {', '.join(MUSCLES)}")
    return MUSCLES.index(key)


def parse_muscles(spec: str | Iterable[str] | None) -> tuple[int, ...] | None:
    """Parse a muscle set such as ``"MR,SR,IR"``, ``"MR+SR+IR"`` or a list of names.

    Returns the sorted canonical indices, or ``None`` (all muscles) when ``spec`` is None.
    Raises InputError for an unknown name, a duplicate or an empty set.
    """
    if spec is None:
        return None
    if isinstance(spec, str):
        names = [p for p in spec.replace("+", ",").split(",") if p.strip()]
    else:
        names = list(spec)
    if not names:
        raise InputError("empty muscle set; name at least one of " + ", ".join(MUSCLES))
    idx = [muscle_index(n) for n in names]
    if len(set(idx)) != len(idx):
        raise InputError(f"muscle set {spec!r} names a muscle twice")
    return tuple(sorted(idx))


def subset_label(indices: Iterable[int]) -> str:
    """Canonical label of a muscle set: names in the order LR, MR, SR, IR, SO, IO joined by '+'."""
    return "+".join(MUSCLES[i] for i in sorted(indices))


def subset_mask(indices: Iterable[int] | None) -> np.ndarray:
    """Boolean mask of length 6, True for muscles in the set (all when None)."""
    mask = np.zeros(N_MUSCLES, dtype=bool)
    if indices is None:
        mask[:] = True
    else:
        mask[list(indices)] = True
    return mask
