"""Proportions with their Wilson score interval (plain functions, no state).

Every proportion the reports show (how often a set balances over perturbed anatomies, the
share of the gaze field where a set is best, the share of sampled torque directions) is
written as ``k/n`` with its 95 % Wilson interval, so that a zero count reads as "at most
the upper bound", not as "never": 0 of 20 has an upper bound of 0.161, 0 of 200 of 0.0188.
"""

from __future__ import annotations

from scipy.stats import binomtest

#: Confidence level of every interval shown.
CONFIDENCE = 0.95


def wilson_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n (scipy.stats.binomtest); (nan, nan) for n = 0.

    Raises:
        ValueError: k or n negative, or k > n.
    """
    k, n = int(k), int(n)
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"a proportion needs 0 <= k <= n; got k = {k}, n = {n}")
    if n == 0:
        return float("nan"), float("nan")
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def proportion_text(k: int, n: int, *, percent: bool = False, digits: int | None = None) -> str:
    """k / n and its 95 % Wilson interval: ``0.45 [0.26, 0.66]``, ``0.010 [0.003, 0.036]`` for n ≥ 100.

    With ``percent``: ``45 % [26, 66 %]``.

    Args:
        k, n: successes and trials.
        percent: write percentages.
        digits: decimals (default: 2 for fractions and 0 for percentages below n = 100; 3 and 1 from
            n = 100, where a count of a few is otherwise rounded away).
    """
    lo, hi = wilson_interval(k, n)
    if n == 0:
        return "— (n = 0)"
    p = k / n
    if percent:
        d = digits if digits is not None else (1 if n >= 100 else 0)
        return f"{100 * p:.{d}f} % [{100 * lo:.{d}f}, {100 * hi:.{d}f} %]"
    d = digits if digits is not None else (3 if n >= 100 else 2)
    return f"{p:.{d}f} [{lo:.{d}f}, {hi:.{d}f}]"

