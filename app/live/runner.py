"""The real-time runner: one thread advances the simulation pair in chunks paced by the
wall clock; every other thread talks to it through commands and reads snapshots.

The parts, one job each:

- :class:`~app.live.pacer.Pacer`: the steps the wall clock owes (clock and period only);
- :class:`~app.live.pair.SimPair`: the simulation, its compare twin, their recordings and
  the recovery from faults and exceptions;
- :class:`~app.live.commands.CommandQueue`: changes from any thread, applied in order
  between chunks by the runner thread;
- :class:`~app.live.stats.Stats`: timing figures, published frozen;
- :class:`~app.live.tap.Tap`: the recording, which the runner fills chunk by chunk and
  publishes with its view; screen-rate readers read it from their own cursors
  (:meth:`Runner.cursor`) without a command.

Nothing is shared between threads except through the command queue, the tap, the
hand-target slot and the immutable :class:`RunnerView` the runner publishes after every
wake-up and every command. A caller whose command has returned sees its effect in
:attr:`Runner.view`. The hand target of a drag is posted, not commanded
(:meth:`Runner.post_operator_target`): it waits for nothing, and only the newest posted
before a chunk is applied, at its start.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

import core
from core.params import FORCE_CONTROL_MODES

from .commands import CommandQueue
from .pacer import Pacer
from .pair import OPERATOR_KINDS, SimPair, TwinSpec, checked_target
from .stats import ErrorCount, RateLimitedLog, Stats, StatsSnapshot
from .tap import Cursor

log = logging.getLogger("yanksim.runner")

SPEED_RANGE = (0.01, 1.0)
COMMAND_TIMEOUT_S = 5.0
COPY_PIECE = 40_000  # samples per command when copying a recording (4 s, ~1 ms of the runner's time)


@dataclass(frozen=True)
class RunnerView:
    """Everything readers need, at one instant. Immutable: publish a new one, never edit."""

    version: int  # bumped by every command, so viewers know to refresh their controls
    state: Mapping[str, float]  # latest sample by channel (core.CHANNELS)
    twin_state: Mapping[str, float] | None  # the compare twin's, None without one
    twin: TwinSpec  # how the twin differs from the main run (when it runs)
    params: core.SimParams
    scenario: core.Scenario
    operator: str
    paused: bool
    speed: float
    t: float
    steps: int  # control periods since the last reset
    nail_depth: float
    fault: str  # the divergence guard's report, '' when clear
    faults: int
    mode_switches: tuple[tuple[float, str], ...]  # (t, mode) of the latest switches
    stats: StatsSnapshot
    errors: int
    published_at: float = 0.0  # the runner's clock (monotonic) when this view was made
    robot_x: float = 0.0  # the operator robot's position [m] (drawn in the scene)

    @property
    def force_control(self) -> str:
        """"P" or "PD", the main run's mode."""
        return self.params.controller.force_control

    @property
    def compare(self) -> bool:
        """Is the twin running?"""
        return self.twin_state is not None


class Runner:
    """Owns the simulation pair; one thread advances it, everyone else sends commands.

    ``clock`` is injectable so pacing can be tested without time: without a started
    thread, commands are applied at once on the caller's thread and :meth:`tick` is
    called by hand.
    """

    def __init__(self, params: core.SimParams | None = None, scenario: str = "nail",
                 force_control: str = "PD", record_seconds: float = 30.0,
                 period_s: float = 0.004, max_chunk_s: float = 0.25,
                 late_threshold_s: float = 0.05,
                 clock: Callable[[], float] = time.monotonic):
        p = (params or core.SimParams()).replace(force_control=force_control)
        self.clock = clock
        self.period_s = period_s
        self.late_threshold_s = late_threshold_s
        self.errors = ErrorCount()
        self._pair = SimPair(p, scenario, record_seconds, max_chunk_s)
        self._pacer = Pacer(clock, p.T_s)
        self._stats = Stats(late_threshold_s)
        self._commands = CommandQueue()
        self._late_log = RateLimitedLog(log, interval_s=10.0, clock=clock)
        self._error_log = RateLimitedLog(log, interval_s=5.0, clock=clock)
        self._version = 0
        self._inline = threading.Lock()  # commands applied on callers' threads, one at a time
        self._probe_lock = threading.Lock()  # divergence probes, one at a time (off the runner)
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._target_lock = threading.Lock()  # held only to swap the slot, never across a chunk
        self._target_slot: float | None = None  # the newest posted hand target, not yet applied
        self.targets_applied = 0  # posted targets applied (a burst between two chunks counts once)
        self.view: RunnerView = self._build_view()
        self._pair.tap.publish(self.view, False)

    # -- the command path (any thread) ---------------------------------------------------
    def command(self, fn: Callable[[SimPair], Any], timeout: float = COMMAND_TIMEOUT_S,
                changes: bool = True) -> Any:
        """Run ``fn(pair)`` on the runner thread between chunks and return its result.
        Its exception (a validation error) propagates to the caller and nothing changes.
        TimeoutError if the runner does not get to it within ``timeout`` (then it never
        runs). ``changes=False``: a read, which does not bump the view's version."""
        def apply():
            if changes:
                self._version += 1
            return fn(self._pair)

        if self.running and threading.current_thread() is not self._thread:
            fut = self._commands.submit(apply)
            try:
                return fut.result(timeout)
            except TimeoutError:
                if fut.cancel():  # still queued: it will not run
                    raise
                return fut.result()  # already running: it finishes within its chunk
        with self._inline:
            fut = self._commands.submit(apply)
            self._commands.drain(self._publish, budget_s=math.inf)
            return fut.result(0)

    def set_params(self, **changes) -> core.SimParams:
        """Change parameters by name (as :meth:`core.SimParams.replace`); validated by
        core's rules, by what the live runner can keep in real time, and by a trial on
        a copy (a set that diverges at once is refused). A new control period restarts
        the run. Returns the parameters now in force."""
        def validated(pair: SimPair) -> core.SimParams:
            new = pair.main.params.replace(**changes)  # validates; raises before any change
            pair.check_live(new, twin=pair.twin is not None)
            return new

        def prepare(pair: SimPair):
            new = validated(pair)
            return new, pair.probe(new), pair.probe_key()

        new, probe, key = self.command(prepare, changes=False)
        self._trial(probe, changes)  # off the runner thread: it runs on copies

        def apply(pair: SimPair):
            nonlocal new
            if pair.probe_key() != key:  # changed meanwhile (another client): check and try again
                new = validated(pair)
                self._trial(pair.probe(new), changes)
            # checked once, by validated(), for the pair as it is now (the key says so)
            if pair.set_params(new, checked=True):
                self._pacer.set_period(new.T_s)
            return new
        return self.command(apply)

    def _trial(self, probe, changes: dict) -> None:
        """Run a divergence probe (on the caller's thread, one at a time: a flood of
        PATCHes costs at most one core's worth of probes, never the runner's time);
        ValueError if it diverges."""
        with self._probe_lock:
            why = probe.run()
        if why:
            raise ValueError(f"{_named(changes)}: {why}; nothing changed")

    def set_force_control(self, mode: str) -> None:
        """"P" or "PD", live, with no jump in the state (the twin takes the other)."""
        if mode not in FORCE_CONTROL_MODES:
            raise ValueError(f"mode={mode!r}: must be one of {list(FORCE_CONTROL_MODES)}")
        self.command(lambda pair: pair.set_params(pair.main.params.replace(force_control=mode))
                     if pair.main.force_control != mode else None)

    def set_operator_target(self, x_m: float) -> None:
        """Where the hand pulls the master [m]; takes over from the operator buttons.
        Waits until it is applied (the API's answer says so); a drag posts instead."""
        self.command(lambda pair: pair.set_operator_target(x_m))

    def post_operator_target(self, x_m: float) -> None:
        """Where the hand pulls the master [m], without waiting: the target is checked
        (ValueError, as :meth:`set_operator_target`, against the parameters in force) and
        put in a one-target slot, which the runner empties at the start of its next
        wake-up. Latest wins: of a burst posted between two chunks only the newest is
        applied. For the drag and the gamepad, on event loops that must never wait for
        the runner's chunk."""
        x = checked_target(x_m, [self.view.params])
        with self._target_lock:
            self._target_slot = x  # without a thread (tests): applied by the next tick()

    def _apply_posted_target(self) -> None:
        """The newest posted target, if any, applied (runner thread, between chunks)."""
        if self._target_slot is None:
            return
        with self._target_lock:
            x, self._target_slot = self._target_slot, None
        if x is None:
            return
        pair = self._pair
        takes_over = any(s.operator != "hand" for s in pair.sims())
        try:
            pair.set_operator_target(x)
        except ValueError:  # the parameters changed since it was checked: dropped
            self._error_log.warning("posted hand target %r refused", x, exc_info=True)
            return
        self.targets_applied += 1
        if takes_over:  # who acts changed: viewers refresh their controls
            self._version += 1

    def set_operator(self, kind: str) -> None:
        """Who acts on the master (one of OPERATOR_KINDS), tried on a copy first."""
        if kind not in OPERATOR_KINDS:
            raise ValueError(f"operator={kind!r}: must be one of {list(OPERATOR_KINDS)}")

        probe, key = self.command(lambda pair: (pair.probe(pair.main.params, operator=kind),
                                                pair.probe_key()), changes=False)
        self._trial(probe, {"operator": kind})

        def apply(pair: SimPair):
            if pair.probe_key() != key:
                self._trial(pair.probe(pair.main.params, operator=kind), {"operator": kind})
            pair.set_operator(kind)
        self.command(apply)

    def set_scenario(self, name: str) -> None:
        """Switch scenario and start it; clears a fault report."""
        core.get_scenario(name)  # validate first
        self.command(lambda pair: pair.set_scenario(name))

    def reset(self) -> None:
        """Back to the scenario start, the hand on the master; clears a fault report."""
        self.command(lambda pair: pair.reset())

    def set_run(self, paused: bool | None = None, speed: float | None = None) -> None:
        """Pause or resume, and the speed factor (simulated seconds per wall second)."""
        if paused is not None and not isinstance(paused, bool):
            raise ValueError(f"paused={paused!r}: must be true or false")
        if speed is not None:
            if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not math.isfinite(speed) \
                    or not (SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]):
                raise ValueError(f"speed={speed!r}: must be a number in [{SPEED_RANGE[0]}, {SPEED_RANGE[1]}]")

        def apply(pair: SimPair):
            if paused is not None:
                self._pacer.set_paused(paused)
            if speed is not None:
                self._pacer.set_speed(float(speed))
        self.command(apply)

    def single_step(self, steps: int = 10) -> str:
        """Advance ``steps`` control periods now. A running simulation is paused first
        (stepping while it runs would be invisible); returns what was done."""
        cap = self._pair.chunk_cap
        if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= cap:
            raise ValueError(f"steps={steps!r}: must be an integer in [1, {cap}]")

        def apply(pair: SimPair):
            was_running = not self._pacer.paused
            if was_running:
                self._pacer.set_paused(True)
            done = self._run(pair, steps)  # stepping by hand is not owed by the clock
            self._stats.ran(self.clock(), done, pair.main.params.T_s)
            ms = 1e3 * steps * pair.main.params.T_s
            return f"paused, then stepped {ms:g} ms" if was_running else f"stepped {ms:g} ms"
        return self.command(apply)

    def set_compare(self, on: bool, force_control: str | None = None, architecture: str | None = None,
                    passivity: str | None = None) -> None:
        """Run a twin on the same hand input, or stop it. By default the twin runs the
        other force-control mode; ``force_control`` ("other", "same", "P", "PD"),
        ``architecture`` and ``passivity`` ("same" or a name) say otherwise
        (:class:`~app.live.pair.TwinSpec`; what is not given keeps its current setting)."""
        if not isinstance(on, bool):
            raise ValueError(f"on={on!r}: must be true or false")
        changes = {k: v for k, v in (("force_control", force_control), ("architecture", architecture),
                                     ("passivity", passivity)) if v is not None}

        def apply(pair: SimPair):
            spec = dataclasses.replace(pair.twin_spec, **changes) if changes else None
            pair.set_compare(on, spec)
        self.command(apply)

    def samples(self, seconds: float, twin: bool = False,
                channels: tuple[str, ...] | None = None) -> np.ndarray:
        """A copy of the newest ``seconds`` of full-rate samples (``channels`` x time,
        default every channel of core.CHANNELS in that order; oldest first). Long ones
        are copied a piece at a time, newest first, each piece its own command, so the
        runner never stops for one big copy; the run restarting midway ends the copy
        there (what was copied, the newest part, is returned)."""
        if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"seconds={seconds!r}: must be a finite number >= 0")
        rows = slice(None) if channels is None else [core.CHANNELS.index(c) for c in channels]
        width = len(core.CHANNELS) if channels is None else len(rows)

        def first(pair: SimPair):
            epoch, end, held, T = pair.mark(twin)
            n = min(held, int(round(seconds / T)))
            if n <= COPY_PIECE:  # one piece: copied here, no second round trip
                return n, epoch, end, (pair.piece(twin, epoch, end - n, n, rows) if n else
                                       np.empty((width, 0)))
            return n, epoch, end, None

        n, epoch, end, whole = self.command(first, changes=False)
        if whole is not None:
            return whole
        out = np.empty((width, n))
        k = n  # out[:, k:] is filled
        while k > 0:
            m = min(COPY_PIECE, k)
            start = end - (n - k) - m
            piece = self.command(lambda pair, s=start, m=m: pair.piece(twin, epoch, s, m, rows),
                                 changes=False)
            if piece is None:
                break
            out[:, k - m:k] = piece
            k -= m
        return out[:, k:]

    def input_log(self, seconds: float) -> dict:
        """The input log (core.replay) reaching at least ``seconds`` back, or to the last
        reset: a state checkpoint and every input since, each at the control step the
        runner applied it. ``core.replay`` of it reproduces the main run bit for bit."""
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) \
                or not (math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"seconds={seconds!r}: must be a finite number >= 0")
        from .. import __version__

        def take(pair: SimPair):
            since = pair.main.steps - int(round(seconds / pair.main.params.T_s))
            return pair.inputs.log(since_step=max(0, since), version=__version__)
        return self.command(take, changes=False).to_json()

    # -- the loop (the runner thread) ----------------------------------------------------
    def tick(self) -> int:
        """One wake-up: apply queued commands, then run the steps owed (at most one
        chunk). Returns the steps run."""
        now = self.clock()
        gap = self._stats.wake(now)
        if gap > self.late_threshold_s:
            self._late_log.warning("late chunk: %.0f ms since the previous wake-up (caught up)", 1e3 * gap)
        self._apply_posted_target()
        self._commands.drain(self._publish)
        pair, pacer = self._pair, self._pacer
        owed = pacer.owed(now)
        cap = pair.chunk_cap
        if owed > cap:
            # Far behind (a stall): give up the excess rather than fast-forward the user
            # through seconds of motion; it is counted, not silent.
            self._stats.dropped_s += pacer.give_up(owed - cap)
            owed = cap
        done = self._run(pair, owed) if owed > 0 else 0
        pacer.ran(done)
        self._stats.ran(now, done, pair.main.params.T_s)
        self._stats.drift_s = pacer.drift_s(now)
        self._publish()
        return done

    def _run(self, pair: SimPair, n: int) -> int:
        """Advance the pair ``n`` steps, recovering from what goes wrong; the steps run."""
        try:
            adv = pair.advance(n)
        except Exception:
            self.errors.add()
            self._error_log.warning("chunk failed; state restored", exc_info=True)
            self._pacer.give_up(n)  # the clock owes them no longer: no retry storm
            return 0
        if adv.pause:
            self._pacer.set_paused(True)
        self._stats.faults = pair.faults
        return adv.steps

    def _build_view(self) -> RunnerView:
        pair, sim = self._pair, self._pair.main
        return RunnerView(
            version=self._version, state=types.MappingProxyType(pair.state(sim)),
            twin_state=types.MappingProxyType(pair.state(pair.twin)) if pair.twin is not None else None,
            twin=pair.twin_spec, params=sim.params, scenario=sim.scenario, operator=sim.operator,
            paused=self._pacer.paused, speed=self._pacer.speed, t=sim.t, steps=sim.steps,
            nail_depth=sim.nail_depth, fault=pair.fault, faults=pair.faults,
            mode_switches=tuple(pair.mode_switches), stats=self._stats.snapshot(self.clock()),
            errors=self.errors.value, published_at=self.clock(),
            robot_x=sim.robot_x)

    def _publish(self) -> None:
        view = self._build_view()
        self.view = view  # one reference assignment: readers see old or new
        self._pair.tap.publish(view, self._pair.twin is not None)  # the samples up to it, with it

    def cursor(self, channels: tuple[str, ...] | None = None,
               twin_channels: tuple[str, ...] | None = None) -> Cursor:
        """A reader's own cursor on the recording (app.live.tap): ``read(limit)`` once a
        frame returns the samples published since its last read, with no command."""
        return self._pair.tap.cursor(channels, twin_channels)

    def _loop(self) -> None:
        wake = self._commands.wake
        next_tick = self.clock()
        while not self._stop.is_set():
            wake.wait(max(0.0, next_tick - self.clock()))
            wake.clear()
            try:
                if self.clock() < next_tick:  # woken by a command: apply it, run no chunk
                    self._apply_posted_target()
                    self._commands.drain(self._publish)
                    continue
                self.tick()
            except Exception:  # never let the runner die
                self.errors.add()
                self._error_log.warning("runner tick failed", exc_info=True)
            next_tick = self.clock() + self.period_s

    def start(self) -> None:
        """Warm every path up, then start the runner thread."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._pair.warm()
        self._stats.restart_gaps()
        self._pacer.rebase()
        self._publish()
        self._thread = threading.Thread(target=self._loop, name="yanksim-runner", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread (within ``timeout``); commands queued meanwhile are applied."""
        self._stop.set()
        self._commands.wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        with self._inline:
            self._commands.drain(self._publish, budget_s=math.inf)

    @property
    def running(self) -> bool:
        """Is the runner thread alive?"""
        return self._thread is not None and self._thread.is_alive()


def _named(changes: dict) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in changes.items())


__all__ = ["Runner", "RunnerView", "SPEED_RANGE", "OPERATOR_KINDS"]
