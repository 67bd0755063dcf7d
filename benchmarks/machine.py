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

    def lines(self, per_run: bool = False) -> list[str]:
        """Markdown lines stating the machine and the load at both ends of the whole benchmark.

        ``per_run``: the targets are judged by each run's own load window (:class:`Window`), not by
        these two ends (which include the benchmark's own work), and the line says so.
        """
        def fmt(t):
            return "unknown" if t is None else " / ".join(f"{x:.2f}" for x in t)

        if per_run:
            state = "each target is judged by the load of its own run (see the targets' table)"
        else:
            state = ("targets judged" if self.judgeable else
                     f"**targets not judged**: the 1-minute load exceeded {LOAD_LIMIT:g}; only ratios within "
                     "this run are meaningful")
        return [f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}. "
                f"Load average (1 / 5 / 15 min) before: {fmt(self.before)}, after: {fmt(self.after)} — {state}."]


# --- per workload: wait for a quiet machine, then measure what the others put on it -----------------
#: A timed workload starts once the 1-minute load is below this (so one workload's own load does not
#: count against the next), or after :data:`QUIET_TIMEOUT_S`, which the report then says.
QUIET_LOAD = 1.0
QUIET_TIMEOUT_S = 240.0
#: Seconds between two samples of the machine's runnable tasks during a workload.
SAMPLE_INTERVAL_S = 0.5


@dataclass(frozen=True)
class Wait:
    """How long a workload waited for the 1-minute load to fall below ``limit``."""

    waited_s: float
    reached: bool
    load_then: float
    limit: float

    def text(self) -> str:
        if self.waited_s < 0.05 and self.reached:
            return f"load {self.load_then:.2f} < {self.limit:g}, no wait"
        return (f"waited {self.waited_s:.0f} s for load < {self.limit:g}"
                if self.reached else f"load still {self.load_then:.2f} after {self.waited_s:.0f} s (timed out)")


def wait_for_quiet(limit: float = QUIET_LOAD, timeout_s: float = QUIET_TIMEOUT_S, poll_s: float = 2.0,
                   load=lambda: load_average()[0], clock=None, sleep=None) -> Wait:
    """Wait until the 1-minute load is below ``limit`` or ``timeout_s`` has passed; say which."""
    import time

    clock = clock or time.monotonic
    sleep = sleep or time.sleep
    start = clock()
    while True:
        now = load()
        if now < limit or now != now:  # NaN: no load average here, nothing to wait for
            return Wait(clock() - start, True, now, limit)
        if clock() - start >= timeout_s:
            return Wait(clock() - start, False, now, limit)
        sleep(poll_s)


def _proc_tasks():
    """{pid: (ppid, runnable threads)} of every process (Linux /proc); None elsewhere."""
    try:
        pids = [int(d) for d in os.listdir("/proc") if d.isdigit()]
    except OSError:
        return None
    out = {}
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            running = 0
            for tid in os.listdir(f"/proc/{pid}/task"):
                try:
                    with open(f"/proc/{pid}/task/{tid}/stat") as f:
                        running += f.read().rsplit(")", 1)[1].split()[0] == "R"
                except OSError:
                    pass
        except (OSError, IndexError, ValueError):
            continue
        out[pid] = (ppid, running)
    return out


def outside_runnable(root: int, tasks=None) -> int | None:
    """Runnable threads (state R) of the processes outside ``root``'s process tree, now; None without /proc."""
    tasks = _proc_tasks() if tasks is None else tasks
    if tasks is None:
        return None
    children: dict = {}
    for pid, (ppid, _) in tasks.items():
        children.setdefault(ppid, []).append(pid)
    tree, todo = {root}, [root]
    while todo:
        for child in children.get(todo.pop(), ()):
            if child not in tree:
                tree.add(child)
                todo.append(child)
    return sum(n for pid, (_, n) in tasks.items() if pid not in tree)


class OutsideLoad:
    """The load the *other* processes put on the machine while a block runs: every ``interval_s`` (a daemon
    thread) the runnable threads outside this process's tree (this benchmark, its sweep workers and the
    commands it starts are inside), averaged over the block: what the load average would have been
    without this benchmark.
    """

    def __init__(self, interval_s: float = SAMPLE_INTERVAL_S, root: int | None = None):
        self.interval_s, self.root = interval_s, os.getpid() if root is None else root
        self.samples: list[int] = []
        self._stop = None
        self._thread = None

    def __enter__(self) -> "OutsideLoad":
        import threading

        self._stop = threading.Event()

        def run():
            while not self._stop.is_set():
                n = outside_runnable(self.root)
                if n is not None:
                    self.samples.append(n)
                self._stop.wait(self.interval_s)

        self._thread = threading.Thread(target=run, name="outside-load", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()

    @property
    def mean(self) -> float:
        return sum(self.samples) / len(self.samples) if self.samples else float("nan")

    @property
    def peak(self) -> float:
        return float(max(self.samples)) if self.samples else float("nan")


@dataclass
class Window:
    """One timed workload: the wait for a quiet machine, the 1-minute load before and after, and the
    other processes' load during it (:class:`OutsideLoad`). Use as a context manager around the workload."""

    wait: Wait | None = None
    before: float = float("nan")
    after: float = float("nan")
    outside: OutsideLoad | None = None

    @classmethod
    def quiet(cls, limit: float = QUIET_LOAD, timeout_s: float = QUIET_TIMEOUT_S) -> "Window":
        """A window that first waits (up to ``timeout_s``) for the 1-minute load to fall below ``limit``."""
        return cls(wait=wait_for_quiet(limit, timeout_s))

    def __enter__(self) -> "Window":
        self.before = load_average()[0]
        self.outside = OutsideLoad().__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.outside.__exit__(*exc)
        self.after = load_average()[0]

    @property
    def judgeable(self) -> bool:
        """The 1-minute load before was <= LOAD_LIMIT and the others' mean runnable threads during the run too."""
        o = self.outside.mean if self.outside else float("nan")
        return self.before == self.before and self.before <= LOAD_LIMIT and o == o and o <= LOAD_LIMIT

    def why_not(self) -> str:
        o = self.outside.mean if self.outside else float("nan")
        if not (self.before <= LOAD_LIMIT):
            return f"load before {self.before:.2f} > {LOAD_LIMIT:g}"
        if o != o:
            return "the others' load is unknown (no /proc)"
        return f"others' load during it {o:.2f} > {LOAD_LIMIT:g}"

    def verdict(self, met: bool) -> str:
        """'met' / '**not met**' when judgeable, else 'not judged (why)'."""
        if not self.judgeable:
            return f"not judged ({self.why_not()})"
        return "met" if met else "**not met**"

    def text(self) -> str:
        """``load 0.62 → 1.85, others 0.21 (peak 2)`` and the wait, for the report."""
        o = self.outside
        others = "others unknown" if o is None or not o.samples else f"others {o.mean:.2f} (peak {o.peak:.0f})"
        wait = f"; {self.wait.text()}" if self.wait else ""
        return f"load {self.before:.2f} → {self.after:.2f}, {others}{wait}"
