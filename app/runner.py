"""The real-time runner: advances the core in chunks paced by the wall clock.

Pacing is by steps owed, not by counting sleeps: at every wake-up the runner computes
how many 100 us steps the wall clock (times the speed factor) has earned since the
last rebase and runs exactly those, so a late wake-up is caught up in the next chunk
and the simulation never drifts. Every change (gains, mode, scenario, operator
target, pause, speed) goes through :meth:`Runner.command`, which holds the same lock
as a chunk: changes land between chunks, atomically, in the order they were made.

In compare mode a twin simulation runs the other force-control mode on the same
hand input, so P and PD can be watched side by side.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

import core

from .ring import Ring

log = logging.getLogger("yanksim.runner")

SPEED_RANGE = (0.01, 1.0)
OPERATOR_BUTTONS = ("hand", "constant", "hammer")


@dataclass
class RunStats:
    """What the runner reports about its own timing."""

    chunks: int = 0
    late_chunks: int = 0  # wake-ups later than late_threshold_s after the previous one
    max_gap_s: float = 0.0
    drift_s: float = 0.0  # simulated minus owed time, after the latest chunk
    rt_factor: float = 0.0  # simulated seconds per wall second over the last window
    steps: int = 0
    faults: int = 0
    errors: int = 0
    dropped_s: float = 0.0  # wall time given up after stalls longer than one chunk
    gap_log: collections.deque = field(default_factory=lambda: collections.deque(maxlen=4096))

    def max_gap_since(self, t0: float) -> float:
        """Longest gap between wake-ups seen after clock time t0 (gaps > 10 ms are logged)."""
        return max((g for t, g in self.gap_log if t >= t0), default=0.0)
    window: list = field(default_factory=list)


class Runner:
    """Owns the simulation(s); one thread advances them, everyone else sends commands.

    ``clock`` and ``sleep`` are injectable so pacing can be tested without time.
    """

    def __init__(self, params: core.SimParams | None = None, scenario: str = "nail",
                 force_control: str = "PD", record_seconds: float = 30.0,
                 period_s: float = 0.004, max_chunk_s: float = 0.25,
                 late_threshold_s: float = 0.05,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        p = (params or core.SimParams()).replace(force_control=force_control)
        self.sim = core.Simulation(p, scenario, buffer=int(max_chunk_s / p.T_s) + 1)
        self.sim.set_operator("hand")  # the mouse-driven hand in every scenario
        self.twin: core.Simulation | None = None
        self.lock = threading.RLock()
        self.clock, self.sleep = clock, sleep
        self.period_s = period_s
        self.max_chunk_steps = int(max_chunk_s / p.T_s)
        self.late_threshold_s = late_threshold_s
        self.ring = Ring(len(core.CHANNELS), int(record_seconds / p.T_s))
        self.twin_ring = Ring(len(core.CHANNELS), int(record_seconds / p.T_s))
        self.paused = False
        self.speed = 1.0
        self.stats = RunStats()
        self.fault = ""
        self.fault_time = 0.0
        self.mode_switches: list[tuple[float, str]] = []
        self.version = 0  # bumped by every command, so viewers know to refresh
        self._base_wall = self.clock()
        self._base_steps = 0
        self._last_wake = None
        self._safe = self.sim.snapshot()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.listeners: list[Callable[[str], None]] = []

    # -- commands (any thread) -----------------------------------------------------------
    def command(self, fn: Callable[[Runner], object], what: str = "") -> object:
        """Run ``fn(self)`` between chunks, atomically. Exceptions propagate to the
        caller (validation errors), and nothing else changes."""
        with self.lock:
            result = fn(self)
            self.version += 1
        for cb in list(self.listeners):
            try:
                cb(what)
            except Exception:  # a viewer's bug never breaks a command
                log.exception("listener failed")
        return result

    def set_params(self, **changes) -> core.SimParams:
        def apply(r: Runner):
            new = r.sim.params.replace(**changes)  # validates; raises before any change
            if new.controller.force_control != r.sim.force_control:
                r.mode_switches.append((r.sim.t, new.controller.force_control))
            r.sim.set_params(new)
            if r.twin is not None:
                r.twin.set_params(new.replace(force_control=_other(new.controller.force_control)))
            return new
        return self.command(apply, "params")

    def set_force_control(self, mode: str) -> None:
        if mode not in ("P", "PD"):
            raise ValueError(f"mode={mode!r}: must be 'P' or 'PD'")

        def apply(r: Runner):
            if r.sim.force_control != mode:
                r.sim.set_force_control(mode)
                if r.twin is not None:
                    r.twin.set_force_control(_other(mode))
                r.mode_switches.append((r.sim.t, mode))
                del r.mode_switches[:-50]
        self.command(apply, "force_control")

    def set_operator_target(self, x_m: float) -> None:
        def apply(r: Runner):
            if r.sim.operator != "hand":
                r.sim.set_operator("hand")  # grabbing the handle takes over from a button
                if r.twin is not None:
                    r.twin.set_operator("hand")
            r.sim.set_operator_target(x_m)
            if r.twin is not None:
                r.twin.set_operator_target(x_m)
        self.command(apply, "operator")

    def set_operator(self, kind: str) -> None:
        if kind not in OPERATOR_BUTTONS:
            raise ValueError(f"operator={kind!r}: must be one of {OPERATOR_BUTTONS}")

        def apply(r: Runner):
            for s in r._sims():
                s.set_operator(kind)
        self.command(apply, "operator")

    def set_scenario(self, name: str) -> None:
        core.get_scenario(name)  # validate first

        def apply(r: Runner):
            for s in r._sims():
                s.set_scenario(name)
                s.set_operator("hand")
            r._after_reset()
        self.command(apply, "scenario")

    def reset(self) -> None:
        def apply(r: Runner):
            for s in r._sims():
                s.reset()
                s.set_operator("hand")
            r._after_reset()
        self.command(apply, "reset")

    def set_run(self, paused: bool | None = None, speed: float | None = None) -> None:
        if speed is not None:
            if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not math.isfinite(speed) \
                    or not (SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]):
                raise ValueError(f"speed={speed!r}: must be a number in [{SPEED_RANGE[0]}, {SPEED_RANGE[1]}]")

        def apply(r: Runner):
            r._rebase()
            if paused is not None:
                r.paused = bool(paused)
            if speed is not None:
                r.speed = float(speed)
        self.command(apply, "run")

    def single_step(self, steps: int = 10) -> None:
        """Advance ``steps`` periods now (meant for a paused runner)."""
        if not (isinstance(steps, int) and 1 <= steps <= self.max_chunk_steps):
            raise ValueError(f"steps={steps!r}: must be an integer in [1, {self.max_chunk_steps}]")

        def apply(r: Runner):
            r._advance(steps)
            r._base_steps += steps  # stepping by hand is not owed by the clock
        self.command(apply, "step")

    def set_compare(self, on: bool) -> None:
        def apply(r: Runner):
            if on and r.twin is None:
                p = r.sim.params
                twin = core.Simulation(p.replace(force_control=_other(p.controller.force_control)),
                                       r.sim.scenario, buffer=r.max_chunk_steps + 1)
                twin.set_operator(r.sim.operator)
                twin.S[:] = r.sim.S  # same state, other mode: they part from here
                r.twin_ring.clear()
                r.twin = twin
            elif not on:
                r.twin = None
        self.command(apply, "compare")

    def clear_fault(self) -> None:
        def apply(r: Runner):
            r.fault = ""
        self.command(apply, "fault")

    # -- reading (any thread) ------------------------------------------------------------
    def recording(self, seconds: float, twin: bool = False) -> np.ndarray:
        n = int(seconds / self.sim.params.T_s)
        with self.lock:
            return (self.twin_ring if twin else self.ring).last(n)

    def snapshot_state(self) -> dict:
        with self.lock:
            s = self.sim.state
            s.update(force_control=self.sim.force_control, scenario=self.sim.scenario.name,
                     operator=self.sim.operator, paused=self.paused, speed=self.speed,
                     rt_factor=self.stats.rt_factor, drift_s=self.stats.drift_s,
                     late_chunks=self.stats.late_chunks, max_gap_s=self.stats.max_gap_s,
                     max_gap_60s_s=self.stats.max_gap_since(self.clock() - 60.0),
                     errors=self.stats.errors, fault=self.fault,
                     compare=self.twin is not None)
            if self.twin is not None:
                s["twin"] = self.twin.state
            return s

    # -- the loop ------------------------------------------------------------------------
    def owed_steps(self, now: float) -> int:
        """Steps the wall clock has earned and not yet been given."""
        if self.paused:
            return 0
        T = self.sim.params.T_s
        earned = math.floor((now - self._base_wall) * self.speed / T + 1e-9)
        return earned - (self.sim_steps_since_base())

    def sim_steps_since_base(self) -> int:
        return self.sim.steps - self._base_steps

    def tick(self) -> int:
        """One wake-up: run the steps owed (at most one chunk). Returns steps run."""
        now = self.clock()
        st = self.stats
        if self._last_wake is not None:
            gap = now - self._last_wake
            st.max_gap_s = max(st.max_gap_s, gap)
            if gap > 0.01:
                st.gap_log.append((now, gap))
            if gap > self.late_threshold_s:
                st.late_chunks += 1
                log.warning("late chunk: %.0f ms since the previous wake-up (caught up)", 1e3 * gap)
        self._last_wake = now
        done = 0
        with self.lock:
            owed = self.owed_steps(now)
            if owed > self.max_chunk_steps:
                # Far behind (a stall): give up the excess rather than fast-forward the
                # user through seconds of motion; it counts as drift reset, not silent.
                lost = (owed - self.max_chunk_steps) * self.sim.params.T_s / self.speed
                self._base_wall += lost
                st.dropped_s += lost
                owed = self.max_chunk_steps
            if owed > 0:
                try:
                    done = self._advance(owed)
                except Exception:
                    st.errors += 1
                    log.exception("chunk failed; state restored")
                    self.sim.restore(self._safe)
                    self._rebase()
            T = self.sim.params.T_s
            if not self.paused:
                st.drift_s = self.sim_steps_since_base() * T - (now - self._base_wall) * self.speed
            st.window.append((now, self.sim.t))
            while len(st.window) > 2 and st.window[-1][0] - st.window[0][0] > 2.0:
                st.window.pop(0)
            (w0, s0), (w1, s1) = st.window[0], st.window[-1]
            st.rt_factor = (s1 - s0) / (w1 - w0) if w1 > w0 else 0.0
        st.chunks += 1
        return done

    def _advance(self, n: int) -> int:
        self._safe = self.sim.snapshot()
        res = self.sim.step(n)
        self.ring.append(res.array())
        if self.twin is not None:
            self.twin_ring.append(self.twin.step(n).array())
        self.stats.steps += n
        bad = self.sim.fault or (self.twin.fault if self.twin is not None else "")
        if bad:
            self._recover(bad)
        return n

    def _recover(self, reason: str) -> None:
        """The divergence guard fired: back to the scenario's start, keep running."""
        self.stats.faults += 1
        self.fault = f"{reason} at t = {self.sim.t:.4f} s: reset to the scenario start"
        self.fault_time = self.clock()
        log.warning("fault: %s", self.fault)
        for s in self._sims():
            s.clear_fault()
            s.reset()
        self._after_reset()

    def _after_reset(self) -> None:
        self.ring.clear()
        self.twin_ring.clear()
        self.mode_switches.clear()
        if self.twin is not None:
            self.twin.S[:] = self.sim.S
        self._rebase()

    def _rebase(self) -> None:
        self._base_wall = self.clock()
        self._base_steps = self.sim.steps

    def _sims(self):
        return [self.sim] + ([self.twin] if self.twin is not None else [])

    # -- thread --------------------------------------------------------------------------
    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        with self.lock:
            self._warm()
            self._rebase()
        self._thread = threading.Thread(target=self._loop, name="yanksim-runner", daemon=True)
        self._thread.start()

    def _warm(self) -> None:
        """One chunk through every path, then put the state back: first calls pay for
        lazy set-up (tens of ms) that would otherwise count as a late chunk."""
        snap = self.sim.snapshot()
        self._advance(10)
        self.sim.restore(snap)
        self.ring.clear()
        self.twin_ring.clear()
        self.stats.steps = 0
        self._last_wake = None

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.tick()
            except Exception:  # never let the runner die
                self.stats.errors += 1
                log.exception("runner tick failed")
            self._stop.wait(self.period_s) if self.sleep is time.sleep else self.sleep(self.period_s)

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()


def _other(mode: str) -> str:
    return "P" if mode == "PD" else "PD"


__all__ = ["Runner", "RunStats", "SPEED_RANGE"]
