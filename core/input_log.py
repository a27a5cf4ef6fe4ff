"""Input logs: what an operator did to a simulation, step by step, and its replay.

A live run is deterministic given its start and its inputs: the kernel has no hidden
randomness (the channel's jitter and loss come from a generator in the state), and
every input lands between control periods. So an :class:`InputLog` (a checkpoint of
the state and parameters, then every input stamped with the control step at which it
was applied) replays the run bit for bit, and :func:`replay` with changes shows the
same hand input through another controller (P instead of PD, another filter, another
architecture).

Inputs (``kind``: ``value``):

- ``"target"``: the hand target [m] (mouse, gamepad, API), Simulation.set_operator_target;
- ``"params"``: the full parameter set after a change (dotted names, SimParams.flat());
- ``"operator"``: who acts on the master (a name of core.OPERATORS).

A reset (or a scenario switch, or the guard's recovery) starts the step count again,
so it starts a new log: :meth:`InputRecorder.restart`.

>>> rec = InputRecorder(sim)            # the live app keeps one
>>> sim.set_operator_target(0.02); rec.record("target", 0.02)
>>> r = replay(rec.log(), force_control="P")
"""

from __future__ import annotations

import base64
import json
import math
from dataclasses import dataclass, field

import numpy as np

from .params import SimParams
from .physics.operators import OPERATORS
from .records import STATE
from .scenarios import SCENARIOS
from .simulation import Result, Simulation

KINDS = ("target", "params", "operator")
FORMAT = "yanksim-input-log/1"
# What a recorder keeps at most (a live log is taken between two control periods, so
# it must stay cheap to copy and to send); when full, it keeps only a fresh checkpoint.
MAX_INPUTS = 20_000
MAX_PARAM_SETS = 200  # each is the whole parameter set (~2.5 KB of JSON)


def params_from_flat(flat: dict) -> SimParams:
    """A SimParams from SimParams.flat()'s dotted names (validated)."""
    return SimParams().replace(**flat)


@dataclass
class InputLog:
    """A checkpoint (step, state, parameters, scenario, operator) and the inputs since.

    ``inputs`` is a list of (step, kind, value), steps non-decreasing and >= start_step;
    ``end_step`` is the step the log was taken at (replay runs to it).
    """

    start_step: int
    state: bytes
    params: dict
    scenario: str
    operator: str
    inputs: list = field(default_factory=list)
    end_step: int = 0
    version: str = ""

    def to_json(self) -> dict:
        """A JSON-ready dict (the state as base64 of its record bytes)."""
        return {"format": FORMAT, "version": self.version, "start_step": self.start_step,
                "end_step": self.end_step, "state": base64.b64encode(self.state).decode(),
                "state_dtype": STATE.descr.__repr__(), "params": self.params,
                "scenario": self.scenario, "operator": self.operator,
                "inputs": [{"step": s, "kind": k, "value": v} for s, k, v in self.inputs]}

    @classmethod
    def from_json(cls, d: dict | str) -> InputLog:
        """Read :meth:`to_json`'s dict (or its JSON text); ValueError names what is wrong
        (a missing or mistyped field, an input out of order, beyond the limits of
        :func:`check_limits`), whatever the input: never another exception."""
        if isinstance(d, (str, bytes)):
            try:
                d = json.loads(d)
            except RecursionError:
                raise ValueError("the log nests arrays or objects too deeply to be an input log") from None
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ValueError(f"format={d.get('format') if isinstance(d, dict) else type(d).__name__!r}: "
                             f"must be {FORMAT!r}")
        start, end = _int(d, "start_step"), _int(d, "end_step")
        if start < 0 or end < start:
            raise ValueError(f"start_step={start}, end_step={end}: must be 0 <= start_step <= end_step")
        steps = end - start
        if steps > MAX_REPLAY_STEPS:
            raise ValueError(f"end_step={end}: {steps} steps after start_step={start}; a replay runs at "
                             f"most {MAX_REPLAY_STEPS} (60 s at 10 kHz)")
        text = _typed(d, "state", str)
        try:
            state = base64.b64decode(text, validate=True)
        except ValueError:
            raise ValueError("state: not base64 text") from None
        if len(state) != STATE.itemsize or d.get("state_dtype") != STATE.descr.__repr__():
            raise ValueError("state: recorded by another version of the kernel's state layout")
        params = _typed(d, "params", dict)
        scenario, operator = _typed(d, "scenario", str), _typed(d, "operator", str)
        if scenario not in SCENARIOS:
            raise ValueError(f"scenario={scenario[:80]!r}: must be one of {list(SCENARIOS)}")
        if operator not in OPERATORS:
            raise ValueError(f"operator={operator[:80]!r}: must be one of {list(OPERATORS)}")
        version = d.get("version", "")
        if not isinstance(version, str):
            raise ValueError(f"version={version!r}: must be a string")
        items = _typed(d, "inputs", list)
        if len(items) > MAX_REPLAY_INPUTS:
            raise ValueError(f"inputs: {len(items)} of them; a replay takes at most {MAX_REPLAY_INPUTS}")
        inputs, last, param_sets = [], start, 0
        for k, item in enumerate(items):
            where = f"inputs[{k}]"
            if not isinstance(item, dict):
                raise ValueError(f"{where}: must be an object with step, kind and value")
            step, kind, value = _int(item, "step", where), item.get("kind"), item.get("value")
            if kind not in KINDS:
                raise ValueError(f"{where}: kind={kind!r}: must be one of {KINDS}")
            if step < last:
                raise ValueError(f"{where}: step={step}: inputs must be in step order (after {last})")
            if step > end:
                raise ValueError(f"{where}: step={step}: after end_step={end}")
            last = step
            if kind == "target":
                if isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not math.isfinite(float(value) if abs(value) < 1e300 else math.inf):
                    raise ValueError(f"{where}: target value={_short(value)}: must be a finite number")
                value = float(value)
            elif kind == "operator":
                if value not in OPERATORS:
                    raise ValueError(f"{where}: operator value={_short(value)}: must be one of "
                                     f"{list(OPERATORS)}")
            else:
                if not isinstance(value, dict):
                    raise ValueError(f"{where}: params value={_short(value)}: must be an object of "
                                     "dotted names (SimParams().flat())")
                param_sets += 1
                if param_sets > MAX_REPLAY_PARAM_SETS:
                    raise ValueError(f"inputs: more than {MAX_REPLAY_PARAM_SETS} parameter sets; a replay "
                                     f"takes at most {MAX_REPLAY_PARAM_SETS}")
            inputs.append((step, kind, value))
        return cls(start, state, dict(params), scenario, operator, inputs, end, version)


# What a replay takes (checked before it runs): a live log reaches about 34 s back and
# holds at most MAX_INPUTS inputs and MAX_PARAM_SETS parameter sets; a replay's samples
# take 16 channels x 8 bytes a step (60 s at 10 kHz: 77 MB, twice while they are joined).
MAX_REPLAY_STEPS = 600_000
MAX_REPLAY_INPUTS = 100_000
MAX_REPLAY_PARAM_SETS = 2_000


def _short(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _typed(d: dict, key: str, typ: type, where: str = ""):
    if key not in d:
        raise ValueError(f"{where + ': ' if where else ''}{key}: missing")
    v = d[key]
    if not isinstance(v, typ) or isinstance(v, bool):
        what = {int: "an integer", str: "a string", dict: "an object", list: "a list"}[typ]
        raise ValueError(f"{where + ': ' if where else ''}{key}={_short(v)}: must be {what}")
    return v


def _int(d: dict, key: str, where: str = "") -> int:
    v = _typed(d, key, int, where)
    if abs(v) > 2 ** 62:
        raise ValueError(f"{where + ': ' if where else ''}{key}={_short(v)}: out of range")
    return v


class InputRecorder:
    """Keeps an input log of a Simulation: a checkpoint every ``checkpoint_steps`` and the
    inputs since the oldest checkpoint kept (``keep`` of them). Call :meth:`record` after
    each input is applied, :meth:`checkpoint` between chunks (it takes one when due) and
    :meth:`restart` after a reset or a scenario switch."""

    def __init__(self, sim: Simulation, checkpoint_steps: int = 50_000, keep: int = 8,
                 max_inputs: int = MAX_INPUTS, max_param_sets: int = MAX_PARAM_SETS):
        self.sim = sim
        self.every = int(checkpoint_steps)
        self.keep = int(keep)
        self.max_inputs, self.max_param_sets = int(max_inputs), int(max_param_sets)
        self._checkpoints: list[tuple[int, bytes, dict, str, str]] = []
        self._inputs: list[tuple[int, str, object]] = []
        self._param_sets = 0  # "params" inputs among _inputs (each holds the whole set)
        self.shortened = 0  # times the log was full and dropped what came before a checkpoint
        self.checkpoint(force=True)

    @property
    def full(self) -> bool:
        """The log holds ``max_inputs`` inputs or ``max_param_sets`` parameter sets."""
        return len(self._inputs) >= self.max_inputs or self._param_sets >= self.max_param_sets

    def checkpoint(self, force: bool = False) -> None:
        """Take a checkpoint of the simulation now if one is due (or ``force``)."""
        step = self.sim.steps
        if not force and self._checkpoints and step - self._checkpoints[-1][0] < self.every:
            return
        s = self.sim
        self._checkpoints.append((step, s.S.tobytes(), s.params.flat(), s.scenario.name, s.operator))
        if len(self._checkpoints) > self.keep:
            del self._checkpoints[0]
        first = self._checkpoints[0][0]
        if self._inputs and self._inputs[0][0] < first:
            self._inputs = [i for i in self._inputs if i[0] >= first]
            self._param_sets = sum(1 for i in self._inputs if i[1] == "params")

    def record(self, kind: str, value=None) -> None:
        """Note an input just applied to the simulation, at its current step (for
        ``"params"`` the full parameter set in use is logged, whatever ``value`` is)."""
        if kind not in KINDS:
            raise ValueError(f"kind={kind!r}: must be one of {KINDS}")
        if kind == "params":
            value = self.sim.params.flat()
            self._param_sets += 1
        self._inputs.append((self.sim.steps, kind, value))
        if self.full:
            # Full: a checkpoint now holds every input so far (the state, parameters and
            # operator they left), so they go and the log starts again from it. It then
            # reaches back less far, never holds more, and still replays exactly.
            self._checkpoints.clear()
            self._inputs.clear()
            self._param_sets = 0
            self.shortened += 1
            self.checkpoint(force=True)

    def restart(self) -> None:
        """Forget everything and checkpoint now (after a reset: steps start again at 0)."""
        self._checkpoints.clear()
        self._inputs.clear()
        self._param_sets = 0
        self.checkpoint(force=True)

    def log(self, since_step: int | None = None, version: str = "") -> InputLog:
        """The log from the latest checkpoint at or before ``since_step`` (default: the
        oldest kept) to now."""
        cps = self._checkpoints
        cp = cps[0]
        if since_step is not None:
            for c in cps:
                if c[0] <= since_step:
                    cp = c
        step, state, params, scenario, operator = cp
        inputs = [i for i in self._inputs if i[0] >= step]
        return InputLog(step, state, params, scenario, operator, inputs, self.sim.steps, version)


def replay(log: InputLog | dict | str, **changes) -> Result:
    """Run an input log headless; returns its samples from the checkpoint to the end.

    ``changes`` (parameter names as SimParams.replace, e.g. ``force_control="P"``,
    ``w2=10``) are pinned: they override the logged parameters throughout, so the same
    inputs drive another controller. Unchanged, the replay equals the live run bit for
    bit.
    """
    if not isinstance(log, InputLog):
        log = InputLog.from_json(log)

    def params(flat):
        return params_from_flat(flat).replace(**changes) if changes else params_from_flat(flat)

    # every parameter set checked before the first step (a bad one is refused, not met
    # half-way); each is validated once and used from here
    try:
        first = params(log.params)
    except TypeError as e:
        raise ValueError(f"params: {e}") from None
    sets, now = {}, first
    for k, (_, kind, value) in enumerate(log.inputs):
        if kind == "params":
            try:
                sets[k] = now = params(value)
            except (TypeError, ValueError) as e:
                raise ValueError(f"inputs[{k}]: {e}") from None
        elif kind == "target" and not now.master.x_min_m <= value <= now.master.x_max_m:
            raise ValueError(f"inputs[{k}]: target value={value!r}: outside the master's travel "
                             f"[{now.master.x_min_m}, {now.master.x_max_m}] m")
    sim = Simulation(first, log.scenario, buffer=1, operator=log.operator)
    sim.S[:] = np.frombuffer(log.state, dtype=STATE)
    chunks = [sim.step(0)]
    pending, k = log.inputs, 0  # consumed by index: no list re-shuffled per input
    while True:
        until = pending[k][0] if k < len(pending) else log.end_step
        if until > sim.steps:
            r = sim.step(until - sim.steps)
            chunks.append(r)
            if r.fault:
                break
        if k >= len(pending):
            break
        _, kind, value = pending[k]
        k += 1
        if kind == "target":
            sim.set_operator_target(value)
        elif kind == "params":
            sim.set_params(sets[k - 1])
        elif kind == "operator":
            sim.set_operator(value)
    data = np.hstack([c.array() for c in chunks])
    last = chunks[-1]
    return Result.from_array(data, scenario=last.scenario, force_control=last.force_control,
                             fault=last.fault)

