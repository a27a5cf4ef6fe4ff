"""The live simulation pair: the simulation the user drives, the optional twin that runs
on the same hand input with another force-control mode, architecture or passivity
setting (:class:`TwinSpec`), their recordings, and recovery from faults and exceptions.

Owned by one thread (the runner's); everything here is called between chunks through
the command path. Recovery, in order of escalation:

- an exception in a chunk restores both simulations to the state before the chunk;
- the divergence guard firing resets both to the scenario start;
- firing again within ``REFAULT_S`` of that reset means the parameters themselves
  diverge: the last parameter set that ran ``GOOD_AFTER_S`` without a fault is
  restored (then Table I's defaults, and the run is paused, if that fails too).

A fault report stays for ``CLEAR_AFTER_S`` of fault-free running after the last fault,
or until the user resets or switches scenario. Parameter changes are tried first on a
throwaway copy (:meth:`SimPair.diverges`): a set that diverges at once is refused, so
it never reaches the live run.
"""

from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass

import numpy as np

import core
from core import plugin_table
from core.input_log import InputRecorder
from core.params import FORCE_CONTROL_MODES

from .stats import RateLimitedLog
from .tap import Tap

log = logging.getLogger("yanksim.runner")

# Who can act on the master: the kernel's operator kinds, named in one place in app/.
OPERATOR_KINDS: tuple[str, ...] = tuple(core.OPERATORS)
LIVE_PERIOD_MIN_S = core.SimParams().T_s  # the recording and charts hold 30 s at this rate
LIVE_SUBSTEPS_PER_S = 2e6  # physics sub-steps per simulated second one run may cost (20x Table I's)
MODE_SWITCHES_KEPT = 50
INPUT_CHECKPOINT_STEPS = 20_000  # a state checkpoint of the input log every 2 s at 10 kHz
INPUT_CHECKPOINTS_KEPT = 17  # so the log always reaches 30 s back (the recording's length)
RING_MARGIN_S = 2.0  # the rings hold this much more than a recording, so one copied piece
                     # by piece is not overwritten at its old end while it is copied


def other_mode(mode: str) -> str:
    """The force-control mode the twin runs."""
    a, b = FORCE_CONTROL_MODES
    return a if mode == b else b


SAME = "same"


def checked_target(x_m, params) -> float:
    """``x_m`` as a hand target [m] for runs with ``params`` (each a core.SimParams):
    a finite number within every master's travel, else ValueError naming the rule."""
    if isinstance(x_m, bool) or not isinstance(x_m, (int, float)):
        raise ValueError(f"target_m={x_m!r}: must be a number")
    try:
        x = float(x_m)
    except OverflowError:
        x = math.inf
    for p in params:
        lo, hi = p.master.x_min_m, p.master.x_max_m
        if not (math.isfinite(x) and lo <= x <= hi):
            shown = x_m if isinstance(x_m, float) or abs(x_m) < 10 ** 30 else f"{x:g}"
            raise ValueError(f"target_m={shown!r}: must be finite and within the master's travel "
                             f"[{lo}, {hi}] m; nothing changed")
    return x


@dataclass(frozen=True)
class TwinSpec:
    """How the compare twin differs from the run the user drives, on the same hand input.

    force_control: ``"other"`` (the default: P against PD), ``"same"``, or a mode of
    ``core.FORCE_CONTROL_MODES``; architecture: ``"same"`` or one of
    ``core.plugin_table.architectures()`` (the built-ins and the controller plugins);
    passivity: ``"same"`` or one of ``core.PASSIVITY_MODES``.
    Everything else is the main run's, and follows it when it changes.
    """

    force_control: str = "other"
    architecture: str = SAME
    passivity: str = SAME

    def __post_init__(self):
        for name, allowed in (("force_control", ("other", SAME, *FORCE_CONTROL_MODES)),
                              ("architecture", (SAME, *plugin_table.architectures())),
                              ("passivity", (SAME, *core.PASSIVITY_MODES))):
            v = getattr(self, name)
            if v not in allowed:
                raise ValueError(f"{name}={v!r}: must be one of {', '.join(allowed)}")

    def params(self, main: core.SimParams) -> core.SimParams:
        """The twin's parameters for the main run's ``main`` (validated by core)."""
        mode = main.controller.force_control
        fc = other_mode(mode) if self.force_control == "other" else \
            mode if self.force_control == SAME else self.force_control
        ch = {k: getattr(self, k) for k in ("architecture", "passivity") if getattr(self, k) != SAME}
        try:
            return main.replace(force_control=fc, **ch)
        except ValueError as e:
            if not ch:
                raise
            # the main run's settings were valid: what clashes is the twin's own setting,
            # which the message would otherwise show as if it were the request's
            own = " and ".join(f"{k}={v!r}" for k, v in ch.items())
            raise ValueError(f"{e} (in the compare twin: {own} is the twin's own setting, "
                             f"not the main run's; change the twin's or stop the twin)") from None

    def fitted(self, main: core.SimParams) -> TwinSpec:
        """This spec, or, if its own architecture or passivity clashes with ``main``, the
        spec with those set back to "same" (its force control kept)."""
        try:
            self.params(main)
            return self
        except ValueError:
            return TwinSpec(force_control=self.force_control)

    def describe(self, main: core.SimParams) -> str:
        """What the twin runs, in the words of the panel (e.g. "P, force-position")."""
        p = self.params(main)
        ch = p.channel
        return ", ".join([p.controller.force_control, ch.architecture]
                         + ([f"passivity {ch.passivity}"] if ch.passivity != "off" else []))


@dataclass(frozen=True)
class Advance:
    """What one chunk did: steps run (fewer than asked if the guard fired), and whether
    the recovery paused the run."""

    steps: int
    pause: bool = False


@dataclass(frozen=True)
class Probe:
    """A trial of parameters on throwaway copies (:meth:`SimPair.probe`): immutable
    inputs, so it runs on any thread (the kernel releases the GIL while it steps)."""

    runs: tuple  # (params, the live state to start from), main run first
    scenario: core.Scenario
    operator: str
    seconds: float

    def run(self) -> str:
        """'' if every run stays inside the guard for ``seconds`` from its live state and
        from the scenario start, else what happened."""
        for p, snap in self.runs:
            n = max(1, int(self.seconds / p.T_s))
            for where, start in (("from the current state", snap), ("from the scenario start", None)):
                sim = core.Simulation(p, self.scenario, buffer=n)
                sim.set_operator(self.operator)
                if start is not None:
                    sim.restore(start)
                done = len(sim.step(n))
                if sim.fault:
                    return (f"the simulation diverges with it {where} ({sim.fault} after "
                            f"{1e3 * done * p.T_s:.1f} ms)")
        return ""


class SimPair:
    """Main simulation + optional twin, recordings, mode-switch marks, fault recovery."""

    PROBE_S = 0.1  # how long a parameter change is tried on a copy before it is applied
    REFAULT_S = 1.0
    GOOD_AFTER_S = 1.0
    CLEAR_AFTER_S = 5.0

    def __init__(self, params: core.SimParams, scenario: str, record_seconds: float = 30.0,
                 max_chunk_s: float = 0.25):
        self.max_chunk_s = max_chunk_s
        self.check_live(params, twin=False)
        self.main = core.Simulation(params, scenario, buffer=self._chunk_cap(params) + 1)
        self.main.set_operator("hand")  # the mouse-driven hand in every scenario
        # every input to the main run, at the step it landed: replays it bit for bit
        self.inputs = InputRecorder(self.main, checkpoint_steps=INPUT_CHECKPOINT_STEPS,
                                    keep=INPUT_CHECKPOINTS_KEPT)
        self.twin: core.Simulation | None = None
        self.twin_spec = TwinSpec()
        capacity = int(round((record_seconds + RING_MARGIN_S) / LIVE_PERIOD_MIN_S))
        # the recording: both rings, what was written to them and the epoch live in the tap,
        # which screen-rate readers read under its lock (app.live.tap)
        self.tap = Tap(len(core.CHANNELS), capacity)
        self.ring, self.twin_ring = self.tap.ring, self.tap.twin_ring
        self.mode_switches: collections.deque = collections.deque(maxlen=MODE_SWITCHES_KEPT)
        self.fault = ""
        self.faults = 0
        # the last parameters and twin spec that ran GOOD_AFTER_S together without a fault
        self._good = (params, TwinSpec())
        self._clean_steps = 0  # steps run since the parameters changed or the last fault
        self._since_fault: int | None = None  # steps run since the last fault (None: none yet)
        self._quick_faults = 0
        self._fault_log = RateLimitedLog(log, interval_s=5.0)
        # core's restore() puts the state back but not the latest sample it reports:
        # after a failed chunk, the sample from before it, until the next good chunk
        self._held: dict[int, dict[str, float]] = {}

    # -- what can run live --------------------------------------------------------------
    def _chunk_cap(self, params: core.SimParams) -> int:
        return max(1, int(self.max_chunk_s / params.T_s))

    @property
    def chunk_cap(self) -> int:
        """The most steps one chunk runs (a stall beyond it is given up, not fast-forwarded)."""
        return self._chunk_cap(self.main.params)

    @staticmethod
    def check_live(params: core.SimParams, twin: bool) -> None:
        """Refuse what the live runner cannot keep in real time; ValueError names the rule."""
        if params.T_s < LIVE_PERIOD_MIN_S:
            raise ValueError(f"T_s={params.T_s!r}: the live simulator runs control periods from "
                             f"{LIVE_PERIOD_MIN_S:g} s up (its 30 s recording holds that rate); "
                             "core.simulate runs shorter ones")
        runs = 2 if twin else 1
        cost = runs * params.substeps / params.T_s
        if cost > LIVE_SUBSTEPS_PER_S:
            raise ValueError(
                f"substeps={params.substeps!r}: with T_s={params.T_s:g} s that is {cost:.3g} physics "
                f"sub-steps per simulated second{' (main and twin)' if twin else ''}; the live simulator "
                f"keeps real time up to {LIVE_SUBSTEPS_PER_S:.3g} (core.simulate has no such limit)")

    def diverges(self, params: core.SimParams, operator: str | None = None) -> str:
        """Try ``params`` (and ``operator``) for PROBE_S on throwaway copies, from the
        current state and from the scenario start; '' if both stay inside the guard,
        else what happened."""
        return self.probe(params, operator).run()

    def probe(self, params: core.SimParams, operator: str | None = None) -> Probe:
        """What :meth:`diverges` runs, taken now (the live states copied, the twin's
        parameters validated) so that it can run on another thread: it touches nothing
        live. ValueError if the twin cannot take ``params``."""
        runs = [(params, self.main.snapshot())]
        if self.twin is not None:
            runs.append((self.twin_spec.params(params), self.twin.snapshot()))
        return Probe(tuple(runs), self.main.scenario, operator or self.main.operator, self.PROBE_S)

    def probe_key(self) -> tuple:
        """What a probe taken now depends on: if it differs when the change lands, the
        probe is taken again (on the runner) rather than trusted."""
        return (self.main.params, self.twin is not None, self.twin_spec, self.main.operator,
                self.main.scenario.name, self.epoch)

    # -- commands -------------------------------------------------------------------------
    def set_params(self, new: core.SimParams, checked: bool = False) -> bool:
        """Apply validated parameters to both runs; True if the control period changed,
        which restarts the run (the kernel's time is steps x T_s, so it would jump).
        ``checked``: :meth:`check_live` already passed for this pair as it is now."""
        if not checked:
            self.check_live(new, twin=self.twin is not None)
        period_changed = new.T_s != self.main.params.T_s
        if new.controller.force_control != self.main.force_control:
            self.mode_switches.append((self.main.t, new.controller.force_control))
        self.main.set_params(new)
        self.inputs.record("params")
        if self.twin is not None:
            self.twin.set_params(self.twin_spec.params(new))
        self._clean_steps = 0
        if period_changed:
            self.reset()
        return period_changed

    def set_operator_target(self, x_m: float) -> None:
        """The hand's target for both runs; grabbing the handle takes over from a button.
        A target refused by either run changes nothing: who acts stays who it was."""
        x = checked_target(x_m, [s.params for s in self.sims()])  # every check first, then every change
        for s in self.sims():
            if s.operator != "hand":
                s.set_operator("hand")
                if s is self.main:
                    self.inputs.record("operator", "hand")
            s.set_operator_target(x)
        self.inputs.record("target", x)

    def set_operator(self, kind: str) -> None:
        """Who acts on the master, in both runs."""
        if kind not in OPERATOR_KINDS:
            raise ValueError(f"operator={kind!r}: must be one of {list(OPERATOR_KINDS)}")
        for s in self.sims():
            s.set_operator(kind)
        self.inputs.record("operator", kind)

    def set_scenario(self, name: str) -> None:
        """Switch both runs to scenario ``name`` and start it, with the hand on the master."""
        for s in self.sims():
            s.set_scenario(name)
            s.set_operator("hand")
        self._restarted()
        self.clear_fault()

    def reset(self, operator: str | None = "hand") -> None:
        """Both runs back to the scenario start and the fault report cleared
        (``operator=None`` keeps who acts)."""
        self._restart(operator)
        self.clear_fault()

    def _restart(self, operator: str | None) -> None:
        for s in self.sims():
            kind = s.operator
            s.reset()
            s.set_operator(operator or kind)
        self._restarted()

    def clear_fault(self) -> None:
        """Forget the fault report (the user restarted the run)."""
        self.fault = ""
        self._quick_faults = 0
        self._since_fault = None

    def set_compare(self, on: bool, spec: TwinSpec | None = None) -> None:
        """Start (from the current state) or stop the twin; ``spec``, if given, says how
        it differs from the main run (a running twin restarts from the main state)."""
        if spec is not None and spec != self.twin_spec:
            spec.params(self.main.params)  # refused here, before anything changes
            self.twin_spec = spec
            if on and self.twin is not None:
                self.twin = None  # started again below with the new spec
        if on and self.twin is None:
            p = self.main.params
            self.check_live(p, twin=True)
            twin = core.Simulation(self.twin_spec.params(p), self.main.scenario, buffer=self.chunk_cap + 1)
            twin.set_operator(self.main.operator)
            twin.restore(self.main.snapshot())  # same state, other mode: they part from here
            self.tap.clear(twin_only=True)
            self.twin = twin
        elif not on:
            self.twin = None

    def _restarted(self) -> None:
        self.inputs.restart()  # a reset starts the step count, and the input log, again
        self._held.clear()
        if self.twin is not None:
            self.twin.restore(self.main.snapshot())
        self._clear_rings()
        self.mode_switches.clear()

    @property
    def epoch(self) -> int:
        """Bumped whenever the rings are cleared (a restart, the twin started again)."""
        return self.tap.epoch

    def _clear_rings(self) -> None:
        self.tap.clear()

    def _append(self, twin: bool, block: np.ndarray) -> None:
        self.tap.append(twin, block)

    # -- running ----------------------------------------------------------------------------
    def sims(self) -> list[core.Simulation]:
        """The main run, then the twin if there is one."""
        return [self.main] + ([self.twin] if self.twin is not None else [])

    def state(self, sim: core.Simulation) -> dict[str, float]:
        """The latest good sample of ``sim`` (one of :meth:`sims`), by channel (a new dict,
        or the held one: not to be changed)."""
        return self._held.get(id(sim)) or sim.state

    def advance(self, n: int) -> Advance:
        """Run ``n`` steps of both; an exception restores both and propagates."""
        safe = [(s.snapshot(), self.state(s)) for s in self.sims()]
        try:
            block = self.main.step_array(n)
            self._append(False, block)
            if self.twin is not None:
                self._append(True, self.twin.step_array(n))
        except Exception:
            for s, (snap, last) in zip(self.sims(), safe, strict=True):
                s.restore(snap)
                self._held[id(s)] = last
            raise
        self._held.clear()
        self.inputs.checkpoint()
        done = block.shape[1]
        bad = self.main.fault or (self.twin.fault if self.twin is not None else "")
        if bad:
            return Advance(done, self._recover(bad, "twin" if not self.main.fault else ""))
        self._clean_steps += done
        T = self.main.params.T_s
        if self._clean_steps * T >= self.GOOD_AFTER_S:
            self._good = (self.main.params, self.twin_spec)
        if self._since_fault is not None:
            self._since_fault += done
            if self.fault and self._since_fault * T >= self.CLEAR_AFTER_S:
                self.fault = ""
            if self._since_fault * T >= self.REFAULT_S:
                self._quick_faults = 0
        return Advance(done)

    def _recover(self, reason: str, which: str) -> bool:
        """The divergence guard fired: reset, escalating if it fires again at once.
        Returns True if the run must pause."""
        self.faults += 1
        T = self.main.params.T_s
        quick = self._since_fault is not None and self._since_fault * T < self.REFAULT_S
        self._quick_faults = self._quick_faults + 1 if quick else 0
        at = f"{reason}{' in the twin' if which else ''} at t = {self.main.t:.4f} s"
        pause = False
        if self._quick_faults == 0:
            what = "reset to the scenario start"
        elif self._quick_faults == 1 and self._good != (self.main.params, self.twin_spec):
            twin = self._apply_recovery(*self._good)
            what = f"it diverged again at once: the last parameters that ran were restored{twin}, then reset"
        else:
            twin = self._apply_recovery(core.SimParams().replace(force_control=self.main.force_control),
                                        self.twin_spec)
            what = f"it diverged again at once: Table I's defaults were restored{twin} and the run paused"
            pause = True
        for s in self.sims():
            s.clear_fault()
        self._restart(operator=None)
        self.fault = f"{at}: {what}"
        self._since_fault = 0
        self._clean_steps = 0
        self._fault_log.warning("fault: %s", self.fault)
        return pause

    def _apply_recovery(self, p: core.SimParams, spec: TwinSpec) -> str:
        """Put ``p`` (and the twin ``spec`` that ran with it) in force, everything worked
        out before anything changes: a twin setting that clashes with ``p`` (it can: the
        spec may have changed since ``p`` ran) is set back to "same". Returns what the
        fault report must add about the twin ('' if nothing)."""
        fitted = spec.fitted(p)
        twin_p = fitted.params(p) if self.twin is not None else None  # cannot raise now
        note = ""
        if fitted != self.twin_spec:
            why = ("the twin's own ones clashed with them" if fitted != spec else
                   "as the twin ran with them")
            note = (f" (with the twin's architecture={fitted.architecture!r} and passivity="
                    f"{fitted.passivity!r}: {why})")
        self.main.set_params(p)
        self.twin_spec = fitted
        if twin_p is not None:
            self.twin.set_params(twin_p)
        return note

    def warm(self) -> None:
        """One chunk and one probe through every path, then put everything back: first
        calls pay for lazy set-up (tens of ms) that would otherwise make a late chunk."""
        snaps = [s.snapshot() for s in self.sims()]
        self.advance(10)
        self.diverges(self.main.params)
        self.ring.last(10)
        for s, snap in zip(self.sims(), snaps, strict=True):
            s.restore(snap)
        self._clear_rings()
        self.inputs.restart()

    def mark(self, twin: bool = False) -> tuple[int, int, int, float]:
        """(epoch, samples written, samples held, T_s) of a ring: where a copy in pieces
        (:meth:`piece`) starts."""
        ring = self.twin_ring if twin else self.ring
        return self.epoch, self.tap.written[twin], ring.count, self.main.params.T_s

    def piece(self, twin: bool, epoch: int, start: int, n: int, rows=slice(None)) -> np.ndarray | None:
        """A copy of samples ``start`` to ``start + n`` (counted from the ring's clearing,
        as :meth:`mark` tells) of channel ``rows`` (indices into core.CHANNELS, default
        all); None if the rings were cleared since or it was overwritten."""
        ring = self.twin_ring if twin else self.ring
        back = self.tap.written[twin] - start
        if epoch != self.epoch or back > ring.count or n > back or n <= 0:
            return None
        i = (ring.head - back) % ring.capacity
        if i + n <= ring.capacity:  # one slice (indexing rows by a list copies already)
            block = ring.data[rows, i:i + n]
            return block.copy() if isinstance(rows, slice) else block
        return np.hstack((ring.data[rows, i:], ring.data[rows, :i + n - ring.capacity]))
