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
from dataclasses import dataclass, field

import numpy as np

from .params import SimParams
from .records import STATE
from .simulation import Result, Simulation

KINDS = ("target", "params", "operator")
FORMAT = "yanksim-input-log/1"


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
        """Read :meth:`to_json`'s dict (or its JSON text); ValueError names what is wrong."""
        if isinstance(d, str):
            d = json.loads(d)
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ValueError(f"format={d.get('format') if isinstance(d, dict) else d!r}: "
                             f"must be {FORMAT!r}")
        state = base64.b64decode(d["state"])
        if len(state) != STATE.itemsize or d.get("state_dtype") != STATE.descr.__repr__():
            raise ValueError("state: recorded by another version of the kernel's state layout")
        inputs = []
        last = int(d["start_step"])
        for item in d["inputs"]:
            step, kind = int(item["step"]), item["kind"]
            if kind not in KINDS:
                raise ValueError(f"kind={kind!r}: must be one of {KINDS}")
            if step < last:
                raise ValueError(f"step={step}: inputs must be in step order (after {last})")
            last = step
            inputs.append((step, kind, item.get("value")))
        return cls(int(d["start_step"]), state, dict(d["params"]), str(d["scenario"]),
                   str(d["operator"]), inputs, int(d["end_step"]), str(d.get("version", "")))


class InputRecorder:
    """Keeps an input log of a Simulation: a checkpoint every ``checkpoint_steps`` and the
    inputs since the oldest checkpoint kept (``keep`` of them). Call :meth:`record` after
    each input is applied, :meth:`checkpoint` between chunks (it takes one when due) and
    :meth:`restart` after a reset or a scenario switch."""

    def __init__(self, sim: Simulation, checkpoint_steps: int = 50_000, keep: int = 8):
        self.sim = sim
        self.every = int(checkpoint_steps)
        self.keep = int(keep)
        self._checkpoints: list[tuple[int, bytes, dict, str, str]] = []
        self._inputs: list[tuple[int, str, object]] = []
        self.checkpoint(force=True)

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
            self._inputs = [i for i in self._inputs if i[0] >= first]

    def record(self, kind: str, value=None) -> None:
        """Note an input just applied to the simulation, at its current step (for
        ``"params"`` the full parameter set in use is logged, whatever ``value`` is)."""
        if kind not in KINDS:
            raise ValueError(f"kind={kind!r}: must be one of {KINDS}")
        if kind == "params":
            value = self.sim.params.flat()
        self._inputs.append((self.sim.steps, kind, value))

    def restart(self) -> None:
        """Forget everything and checkpoint now (after a reset: steps start again at 0)."""
        self._checkpoints.clear()
        self._inputs.clear()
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

    sim = Simulation(params(log.params), log.scenario, buffer=1, operator=log.operator)
    sim.S[:] = np.frombuffer(log.state, dtype=STATE)
    chunks = [sim.step(0)]
    pending = list(log.inputs)
    while True:
        until = pending[0][0] if pending else log.end_step
        if until > sim.steps:
            r = sim.step(until - sim.steps)
            chunks.append(r)
            if r.fault:
                break
        if not pending:
            break
        _, kind, value = pending.pop(0)
        if kind == "target":
            sim.set_operator_target(value)
        elif kind == "params":
            sim.set_params(params(value))
        elif kind == "operator":
            sim.set_operator(value)
    data = np.hstack([c.array() for c in chunks])
    last = chunks[-1]
    return Result.from_array(data, scenario=last.scenario, force_control=last.force_control,
                             fault=last.fault)

