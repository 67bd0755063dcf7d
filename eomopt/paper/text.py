"""Number formatting shared by the paper's checks and its Markdown (plain functions, no state)."""

from __future__ import annotations

import numpy as np

from eomopt.model.muscles import MUSCLES


def num(x: float, digits: int = 3) -> str:
    """``1.234`` / ``−1.234`` (a true minus sign; no ``−0.000`` for a value that rounds to zero)."""
    return f"{round(float(x), digits) + 0.0:.{digits}f}".replace("-", "−")


def mN(values, subset=None, digits: int = 3) -> str:
    """``MR 1.095, SR 0.461 mN`` for forces or tensions in N (all muscles or a subset)."""
    idx = range(len(MUSCLES)) if subset is None else subset
    return ", ".join(f"{MUSCLES[i]} {num(values[i] * 1e3, digits)}" for i in idx) + " mN"


def signed(x: float, digits: int = 3) -> str:
    """``+0.123`` / ``−0.123`` with a true minus sign; ``0`` for an exact zero."""
    if x == 0:
        return "0"
    return f"{x:+.{digits}f}".replace("-", "−")


def sci(x: float, digits: int = 2) -> str:
    """``1.5e−05`` with a true minus sign."""
    return f"{x:.{digits}e}".replace("-", "−")


def pct(x: float, digits: int = 1) -> str:
    """``12.3 %`` for a fraction."""
    if not np.isfinite(x):
        return "—"
    return f"{100 * x:.{digits}f} %"


def share(q: float) -> str:
    """``410%`` for a ratio up to 10, ``28650×`` above."""
    return f"{q:.0%}" if q <= 10 else f"{q:.0f}×"


def rotation_words(theta_deg: float, axis: int, digits: int = 3) -> str:
    """``0.636° clockwise about z`` for a signed angle about an axis (counter-clockwise positive)."""
    sense = "counter-clockwise" if theta_deg > 0 else "clockwise"
    return f"{abs(theta_deg):.{digits}f}° {sense} about {'xyz'[axis]}"


def vector_mN(v) -> str:
    """``(−0.756, −0.458, −0.310) mN`` for a force vector in N."""
    return "(" + ", ".join(signed(x * 1e3) for x in v) + ") mN"


def md_escape(text: str) -> str:
    """Escape a table cell: pipes and newlines."""
    return str(text).replace("|", "\\|").replace("\n", " ")
