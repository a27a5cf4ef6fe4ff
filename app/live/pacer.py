"""Pacing by steps owed: how many control periods the wall clock has earned.

The pacer knows a clock, the control period and the speed factor, and counts the steps
it has been told were run since its base; nothing about simulations. At every wake-up
the runner asks :meth:`Pacer.owed` and runs exactly those steps, so a late wake-up is
caught up in the next chunk and simulated time never drifts from the wall clock.
Changing the period, the speed or pausing starts a new base, so steps run at the old
rate are never counted again at the new one.
"""

from __future__ import annotations

import math
from collections.abc import Callable


class Pacer:
    """Steps owed by ``clock`` (seconds) at ``period_s`` x ``speed``."""

    def __init__(self, clock: Callable[[], float], period_s: float, speed: float = 1.0):
        self.clock = clock
        self.period_s = period_s
        self.speed = speed
        self.paused = False
        self._base_wall = clock()
        self._given = 0  # steps run since the base

    def rebase(self) -> None:
        """Owe nothing from now on: a new base at the current clock reading."""
        self._base_wall = self.clock()
        self._given = 0

    def set_period(self, period_s: float) -> None:
        """A new control period; the steps owed start again from now."""
        self.rebase()
        self.period_s = period_s

    def set_speed(self, speed: float) -> None:
        """A new speed factor (simulated seconds per wall second), from now."""
        self.rebase()
        self.speed = speed

    def set_paused(self, paused: bool) -> None:
        """Paused owes nothing; resuming does not catch up the paused time."""
        self.rebase()
        self.paused = paused

    def owed(self, now: float) -> int:
        """Steps earned by the clock at ``now`` and not yet run."""
        if self.paused:
            return 0
        earned = math.floor((now - self._base_wall) * self.speed / self.period_s + 1e-9)
        return earned - self._given

    def ran(self, steps: int) -> None:
        """``steps`` of the owed ones were run."""
        self._given += steps

    def give_up(self, steps: int) -> float:
        """Forgive ``steps`` owed steps (a stall too long to catch up); returns the wall
        seconds given up."""
        lost = steps * self.period_s / self.speed
        self._base_wall += lost
        return lost

    def drift_s(self, now: float) -> float:
        """Simulated minus owed time [s] (0 while paused)."""
        if self.paused:
            return 0.0
        return self._given * self.period_s - (now - self._base_wall) * self.speed
