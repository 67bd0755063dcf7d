"""Progress of long runs (sweeps, simulations): a bar on a terminal or in a notebook, log lines elsewhere.

:class:`Progress` picks its form from where the output goes:

* a terminal (stderr is a TTY): a ``tqdm`` bar on stderr;
* a Jupyter notebook: ``tqdm.auto``'s widget bar;
* anything else (a file, a pipe, CI logs, ``nohup``): one line on the ``eomopt.progress``
  logger at most every :data:`LOG_INTERVAL_S` seconds, with the count, the percentage, the
  elapsed time and an estimate of the time left, e.g.
  ``gaze-field: 2400/6084 cases (39.4 %), 1 min 10 s elapsed, about 1 min 48 s left``.

Library code never prints: the log lines go through :mod:`logging` (the CLI shows the
``eomopt.progress`` logger's INFO lines unless ``--no-progress`` is given).
"""

from __future__ import annotations

import logging
import sys
import time

log = logging.getLogger("eomopt.progress")

#: Seconds between two progress lines when the output is not a terminal.
LOG_INTERVAL_S = 10.0


def in_notebook() -> bool:
    """True inside a Jupyter kernel (where stderr is not a TTY but a bar can be shown)."""
    shell = sys.modules.get("IPython")
    if shell is None or "ipykernel" not in sys.modules:
        return False
    try:
        return type(shell.get_ipython()).__name__ == "ZMQInteractiveShell"
    except Exception:  # noqa: BLE001 - any failure means: not a notebook
        return False


def duration_text(seconds: float) -> str:
    """A duration for people: ``42 s``, ``3 min 5 s``, ``2 h 10 min``."""
    seconds = max(0.0, float(seconds))
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{int(seconds // 60)} min {int(seconds % 60)} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60)} min"


class Progress:
    """Progress of ``total`` units of work.

    Args:
        total: units of work in all (cases, steps, simulated milliseconds ...).
        desc: what is running (the sweep's name, ``simulate``).
        unit: name of one unit, for the messages.
        enabled: ``False``: nothing; ``True`` or ``None``: a bar on a terminal or in a
            notebook, log lines otherwise.
        initial: units already done (a resumed sweep).
        delay_s: show nothing before this many seconds (short runs stay silent).
        interval_s: seconds between two log lines (default :data:`LOG_INTERVAL_S`).
        clock: the time source (for tests).
    """

    def __init__(self, total: float, *, desc: str, unit: str = "it", enabled: bool | None = None,
                 initial: float = 0, delay_s: float = 0.0, interval_s: float | None = None,
                 clock=time.monotonic):
        self.total, self.desc, self.unit = float(total), desc, unit
        self.n = float(initial)
        self._initial = float(initial)
        self._clock = clock
        self._start = clock()
        interval_s = LOG_INTERVAL_S if interval_s is None else interval_s
        self._last = self._start + max(0.0, delay_s - interval_s)
        self._interval = interval_s
        self._lines = 0
        self._logged = None
        self._bar = None
        self.mode = "off"
        if enabled is False:
            return
        if in_notebook() or sys.stderr.isatty():
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, initial=initial, unit=unit, desc=desc, file=sys.stderr,
                             dynamic_ncols=True, smoothing=0.05, delay=delay_s)
            self.mode = "bar"
        else:
            self.mode = "log"

    def update(self, n: float = 1) -> None:
        """Record ``n`` more units done."""
        self.n += n
        if self._bar is not None:
            self._bar.update(n)
        elif self.mode == "log":
            now = self._clock()
            if now - self._last >= self._interval:
                self._last = now
                self._log(now)

    def set(self, n: float) -> None:
        """Record that ``n`` units are done in all (never going back)."""
        if n > self.n:
            self.update(n - self.n)

    def _log(self, now: float) -> None:
        elapsed = now - self._start
        done = self.n - self._initial
        pct = 100.0 * self.n / self.total if self.total > 0 else 100.0
        left = ""
        if 0 < done and self.n < self.total:
            left = f", about {duration_text(elapsed / done * (self.total - self.n))} left"
        log.info("%s: %s/%s %s (%.1f %%), %s elapsed%s", self.desc, _count(self.n), _count(self.total), self.unit,
                 pct, duration_text(elapsed), left)
        self._lines += 1
        self._logged = self.n

    def close(self) -> None:
        """Finish: close the bar, or log the final line if any line was logged."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.mode == "log" and self._lines and self._logged != self.n:
            self._log(self._clock())
        self.mode = "off"

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _count(x: float) -> str:
    return f"{x:.0f}" if float(x).is_integer() else f"{x:.3g}"
