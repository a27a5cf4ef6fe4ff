"""What the runner reports about its own timing, and the process's error count.

:class:`Stats` is written by the runner thread only; other threads read the frozen
:class:`StatsSnapshot` it publishes after every wake-up, so no reader ever iterates a
structure the runner is changing. The real-time factor is computed from the steps
actually run, not from simulated time, so a reset (which sends ``t`` back to 0) never
reads as running backwards.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class StatsSnapshot:
    """The runner's timing figures at one instant (immutable)."""

    chunks: int = 0
    late_chunks: int = 0  # wake-ups later than the late threshold after the previous one
    max_gap_s: float = 0.0  # longest gap between wake-ups since start
    max_gap_60s_s: float = 0.0  # longest gap in the last 60 s
    drift_s: float = 0.0  # simulated minus owed time, after the latest chunk
    rt_factor: float = 0.0  # simulated seconds run per wall second, last 2 s
    steps: int = 0  # control periods run (a fault-shortened chunk counts what it ran)
    faults: int = 0
    dropped_s: float = 0.0  # wall time given up after stalls longer than one chunk


class Stats:
    """Timing statistics, owned by the runner thread."""

    WINDOW_S = 2.0  # real-time factor window
    GAP_WINDOW_S = 60.0

    def __init__(self, late_threshold_s: float = 0.05):
        self.late_threshold_s = late_threshold_s
        self.chunks = self.late_chunks = self.steps = self.faults = 0
        self.max_gap_s = self.drift_s = self.dropped_s = 0.0
        self.sim_s = 0.0  # simulated seconds run since start (never goes back)
        self._last_wake: float | None = None
        self._window: collections.deque = collections.deque()  # (wall, sim_s)
        # (time, gap), gaps decreasing from the front: the front is the window's maximum
        self._gaps: collections.deque = collections.deque()

    def wake(self, now: float) -> float:
        """A wake-up at ``now``; returns the gap since the previous one (0 at the first)."""
        gap = 0.0 if self._last_wake is None else now - self._last_wake
        self._last_wake = now
        if gap > 0.0:
            self.max_gap_s = max(self.max_gap_s, gap)
            while self._gaps and self._gaps[-1][1] <= gap:
                self._gaps.pop()
            self._gaps.append((now, gap))
        if gap > self.late_threshold_s:
            self.late_chunks += 1
        return gap

    def restart_gaps(self) -> None:
        """The next wake-up has no predecessor (after warm-up, or a start)."""
        self._last_wake = None

    def ran(self, now: float, steps: int, period_s: float) -> None:
        """``steps`` control periods of ``period_s`` were run by the wake-up at ``now``."""
        self.chunks += 1
        self.steps += steps
        self.sim_s += steps * period_s
        w = self._window
        w.append((now, self.sim_s))
        while len(w) > 2 and w[-1][0] - w[1][0] >= self.WINDOW_S:
            w.popleft()

    def rt_factor(self) -> float:
        """Simulated seconds per wall second over the last ~2 s."""
        w = self._window
        if len(w) < 2 or w[-1][0] <= w[0][0]:
            return 0.0
        return (w[-1][1] - w[0][1]) / (w[-1][0] - w[0][0])

    def max_gap_since(self, t0: float) -> float:
        """Longest gap between wake-ups that ended after clock time ``t0``."""
        g = self._gaps
        while g and g[0][0] < t0:
            g.popleft()
        return g[0][1] if g else 0.0

    def snapshot(self, now: float) -> StatsSnapshot:
        """The figures now, frozen."""
        return StatsSnapshot(chunks=self.chunks, late_chunks=self.late_chunks, max_gap_s=self.max_gap_s,
                             max_gap_60s_s=self.max_gap_since(now - self.GAP_WINDOW_S),
                             drift_s=self.drift_s, rt_factor=self.rt_factor(), steps=self.steps,
                             faults=self.faults, dropped_s=self.dropped_s)


class ErrorCount:
    """Exceptions caught anywhere in the process (runner, GUI callbacks, API handlers):
    the one counter written from several threads, so it has its own lock."""

    def __init__(self):
        self._lock = threading.Lock()
        self._n = 0

    def add(self) -> None:
        """Count one more."""
        with self._lock:
            self._n += 1

    @property
    def value(self) -> int:
        """The count so far."""
        return self._n


class RateLimitedLog:
    """At most one log line per interval; the lines held back are counted and reported
    with the next one, so a burst of late chunks is one line, not hundreds. The interval
    starts at ``interval_s`` and doubles after each line logged, up to ``max_interval_s``,
    so a loaded machine that is late all the time gets a summary every few minutes
    instead of a constant stream; after a quiet ``max_interval_s`` it starts over."""

    def __init__(self, logger: logging.Logger, interval_s: float = 10.0, clock=time.monotonic,
                 max_interval_s: float = 300.0):
        self.logger, self.interval_s, self.clock = logger, interval_s, clock
        self.max_interval_s = max(interval_s, max_interval_s)
        self._next = -float("inf")
        self._wait = interval_s
        self.suppressed = 0

    def warning(self, msg: str, *args, exc_info: bool = False) -> bool:
        """Log ``msg % args`` unless one was logged within the current interval; True if logged."""
        now = self.clock()
        if now < self._next:
            self.suppressed += 1
            return False
        if now - self._next > self.max_interval_s:  # quiet for long: start over at the shortest
            self._wait = self.interval_s
        if self.suppressed:
            msg += f" (and {self.suppressed} more like it in the last {self._last_wait:.0f} s)"
            self.suppressed = 0
        nxt = min(2 * self._wait, self.max_interval_s)
        if nxt > self._wait or self._wait == self.max_interval_s:
            msg += f"; the next such line in {self._wait:.0f} s at the earliest"
        self.logger.warning(msg, *args, exc_info=exc_info)
        self._next, self._last_wait, self._wait = now + self._wait, self._wait, nxt
        return True
