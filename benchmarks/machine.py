"""The machine a benchmark ran on, and whether its targets may be judged (issue 18 item 5).

Every benchmark report records the load average (1, 5 and 15 minutes) before and after
its run. A target is judged only when the 1-minute load was at most :data:`LOAD_LIMIT`
at both ends (on the 2 cores the targets are set for); otherwise the verdict column says
"not judged" with the load, and only the ratios measured within the run (contender
against contender, same load) stay meaningful.
"""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass, field

#: Highest 1-minute load average (2 cores) at which a target is judged.
LOAD_LIMIT = 1.5


def load_average() -> tuple[float, float, float]:
    """(1, 5, 15)-minute load averages, NaN where the platform has none."""
    try:
        return tuple(float(x) for x in os.getloadavg())
    except (AttributeError, OSError):
        return (float("nan"),) * 3


@dataclass
class LoadRecord:
    """Load averages before and after a run; :meth:`finish` takes the second."""

    before: tuple[float, float, float] = field(default_factory=load_average)
    after: tuple[float, float, float] | None = None

    def finish(self) -> "LoadRecord":
        self.after = load_average()
        return self

    @property
    def worst(self) -> float:
        """The higher 1-minute load of the two ends (NaN when unknown)."""
        ends = [self.before[0]] + ([self.after[0]] if self.after else [])
        return max(ends)

    @property
    def judgeable(self) -> bool:
        """Whether targets may be judged: both 1-minute loads known and <= LOAD_LIMIT."""
        return self.after is not None and self.worst == self.worst and self.worst <= LOAD_LIMIT

    def verdict(self, met: bool) -> str:
        """'met' / '**not met**' on a quiet machine, else 'not judged (load …)'."""
        if not self.judgeable:
            return f"not judged (load {self.worst:.2f} > {LOAD_LIMIT:g})"
        return "met" if met else "**not met**"

    def lines(self) -> list[str]:
        """Markdown lines stating the machine and the load at both ends."""
        def fmt(t):
            return "unknown" if t is None else " / ".join(f"{x:.2f}" for x in t)

        state = ("targets judged" if self.judgeable else
                 f"**targets not judged**: the 1-minute load exceeded {LOAD_LIMIT:g}; only ratios within this "
                 "run are meaningful")
        return [f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}. "
                f"Load average (1 / 5 / 15 min) before: {fmt(self.before)}, after: {fmt(self.after)} — {state}."]
