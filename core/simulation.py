"""The Python face of the kernel: :class:`Simulation` (stepped, live) and
:func:`simulate` (one headless run)."""

from __future__ import annotations

import dataclasses
import io
import json
import math
from dataclasses import dataclass

import numpy as np

from .kernel import advance
from .layout import (
    CHANNELS,
    FAULTS,
    N_CHANNELS,
    N_STATE,
    OPERATORS,
    S_DEPTH,
    S_FAULT,
    S_FAULT_STEP,
    S_HAM_T0,
    S_STEP,
    S_TARGET,
    S_TARGET_CMD,
    SM,
    SS,
    X_ENC,
    X_X,
    pack,
)
from .params import FORCE_CONTROL_MODES, SimParams
from .plant import encoder
from .scenarios import Scenario, get_scenario


def samples_csv(data: np.ndarray, comment: str = "") -> str:
    """Channels x samples (core.layout.CHANNELS order) as CSV text with a header line."""
    buf = io.StringIO()
    header = (f"# {comment}\n" if comment else "") + ",".join(CHANNELS)
    np.savetxt(buf, data.T, delimiter=",", header=header, comments="", fmt="%.9g")
    return buf.getvalue()


@dataclass
class Result:
    """Samples of a run, one numpy array per channel (see core.layout.CHANNEL_DOC).

    Positions, velocities, forces and yanks are what the controller saw (encoder,
    pseudo-derivative, RFOB, filter); ``f_op`` and ``f_env`` are the true forces.
    """

    t: np.ndarray
    x_m: np.ndarray
    x_s: np.ndarray
    v_m: np.ndarray
    v_s: np.ndarray
    f_m: np.ndarray
    f_s: np.ndarray
    yank_m: np.ndarray
    yank_s: np.ndarray
    f_op: np.ndarray
    f_env: np.ndarray
    nail_depth: np.ndarray
    target: np.ndarray
    u_m: np.ndarray
    u_s: np.ndarray
    scenario: str = ""
    force_control: str = ""
    fault: str = ""

    @classmethod
    def from_array(cls, data: np.ndarray, **meta) -> Result:
        return cls(*(data[i] for i in range(N_CHANNELS)), **meta)

    def array(self) -> np.ndarray:
        """Channels stacked as rows, in core.layout.CHANNELS order."""
        return np.vstack([getattr(self, c) for c in CHANNELS])

    def __len__(self) -> int:
        return len(self.t)

    def to_csv(self, path) -> None:
        text = samples_csv(self.array(), f"scenario={self.scenario} force_control={self.force_control}")
        with open(path, "w") as f:
            f.write(text)

    def to_npz(self, path) -> None:
        meta = json.dumps({"scenario": self.scenario, "force_control": self.force_control,
                           "fault": self.fault})
        np.savez(path, meta=np.array(meta), **{c: getattr(self, c) for c in CHANNELS})


_CHANNEL_FIELDS = tuple(f.name for f in dataclasses.fields(Result))[:N_CHANNELS]
assert _CHANNEL_FIELDS == CHANNELS, "Result fields must follow core.layout.CHANNELS"


class Simulation:
    """A master-slave system you advance by hand, the way the live app does.

    >>> sim = Simulation(SimParams(), "wall")
    >>> samples = sim.step(10_000)          # 1 s at 10 kHz
    >>> sim.set_force_control("P")          # live, no jump in the state
    """

    def __init__(self, params: SimParams | None = None, scenario: str | Scenario = "nail",
                 buffer: int = 100_000):
        self._params = params if params is not None else SimParams()
        if not isinstance(self._params, SimParams):
            raise ValueError(f"params={params!r}: must be a SimParams")
        self._scenario = get_scenario(scenario)
        self._operator = self._scenario.operator
        self.S = np.zeros(N_STATE)
        self.P = pack(self._params, self._scenario.environment, self._operator)
        self._buf = np.zeros((N_CHANNELS, int(buffer)))
        self._last = np.zeros(N_CHANNELS)
        self.reset()

    # -- properties -------------------------------------------------------------------
    @property
    def params(self) -> SimParams:
        return self._params

    @property
    def scenario(self) -> Scenario:
        return self._scenario

    @property
    def operator(self) -> str:
        return self._operator

    @property
    def force_control(self) -> str:
        return self._params.controller.force_control

    @property
    def steps(self) -> int:
        """Control periods advanced since the last reset (the index of the next sample)."""
        return int(self.S[S_STEP])

    @property
    def t(self) -> float:
        """Time of the next sample [s]."""
        return self.S[S_STEP] * self._params.T_s

    @property
    def fault(self) -> str:
        return FAULTS[int(self.S[S_FAULT])]

    @property
    def state(self) -> dict[str, float]:
        """The latest sample, by channel name."""
        return {c: float(v) for c, v in zip(CHANNELS, self._last, strict=False)}

    # -- commands ---------------------------------------------------------------------
    def reset(self, x_m0: float | None = None, x_s0: float | None = None) -> None:
        """Back to the scenario's start (the nail pulled out, the hand at the master)."""
        x_m0 = self._scenario.x_m0 if x_m0 is None else float(x_m0)
        x_s0 = self._scenario.x_s0 if x_s0 is None else float(x_s0)
        for name, x in (("x_m0", x_m0), ("x_s0", x_s0)):
            if not math.isfinite(x):
                raise ValueError(f"{name}={x!r}: must be finite")
        self.S[:] = 0.0
        for base, x, plant in ((SM, x_m0, self._params.master), (SS, x_s0, self._params.slave)):
            self.S[base + X_X] = x
            self.S[base + X_ENC] = encoder(x, plant.encoder_m)
        self.S[S_TARGET_CMD] = self.S[S_TARGET] = x_m0
        self._last[:] = 0.0
        self._last[CHANNELS.index("x_m")] = x_m0
        self._last[CHANNELS.index("x_s")] = x_s0
        self._last[CHANNELS.index("target")] = x_m0

    def step(self, n: int) -> Result:
        """Advance n control periods; returns their samples (a fault stops it early)."""
        n = int(n)
        if n < 0:
            raise ValueError(f"n={n}: must be >= 0")
        if n > self._buf.shape[1]:
            self._buf = np.zeros((N_CHANNELS, n))
        done = advance(self.S, self.P, self._buf, 0, n) if n else 0
        data = self._buf[:, :done].copy()
        if done:
            self._last[:] = data[:, -1]
        return Result.from_array(data, scenario=self._scenario.name,
                                 force_control=self.force_control, fault=self.fault)

    def set_params(self, params: SimParams | None = None, **changes) -> SimParams:
        """Replace the parameters (whole, or by name as SimParams.replace); the state is
        kept, so the change takes effect at the next step with no jump."""
        new = params if params is not None else self._params
        if not isinstance(new, SimParams):
            raise ValueError(f"params={params!r}: must be a SimParams")
        if changes:
            new = new.replace(**changes)
        pack(new, self._scenario.environment, self._operator, self.P)
        self._params = new
        return new

    def set_force_control(self, mode: str) -> None:
        """"P" or "PD", live: only w2's use changes, the state is untouched."""
        if mode not in FORCE_CONTROL_MODES:
            raise ValueError(f"mode={mode!r}: must be one of {FORCE_CONTROL_MODES}")
        self.set_params(self._params.replace(force_control=mode))

    def set_operator_target(self, x_m: float) -> None:
        """Where the hand pulls the master [m] (smoothed inside the kernel)."""
        x = float(x_m)
        lo, hi = self._params.master.x_min_m, self._params.master.x_max_m
        if not (math.isfinite(x) and lo <= x <= hi):
            raise ValueError(
                f"target_m={x_m!r}: must be finite and within the master's travel [{lo}, {hi}] m")
        self.S[S_TARGET_CMD] = x

    def set_operator(self, kind: str) -> None:
        """Who acts on the master: "hand", "constant" (operator robot), "hammer" (scripted
        hammering hand, its script starting now) or "none"."""
        if kind not in OPERATORS:
            raise ValueError(f"operator={kind!r}: must be one of {list(OPERATORS)}")
        if kind == "hammer":
            self.S[S_HAM_T0] = self.t
        if kind == "hand" and self._operator != "hand":
            self.S[S_TARGET_CMD] = self.S[S_TARGET] = self.S[SM + X_X]  # grab where it is
        self._operator = kind
        pack(self._params, self._scenario.environment, kind, self.P)

    def set_scenario(self, scenario: str | Scenario) -> None:
        """Switch scenario and reset to its start."""
        self._scenario = get_scenario(scenario)
        self._operator = self._scenario.operator
        pack(self._params, self._scenario.environment, self._operator, self.P)
        self.reset()

    def snapshot(self) -> np.ndarray:
        """A copy of the full state (restore it with :meth:`restore`)."""
        return self.S.copy()

    def restore(self, snapshot: np.ndarray) -> None:
        self.S[:] = snapshot
        self.S[S_FAULT] = 0.0

    def clear_fault(self) -> None:
        self.S[S_FAULT] = 0.0
        self.S[S_FAULT_STEP] = 0.0

    @property
    def nail_depth(self) -> float:
        return float(self.S[S_DEPTH])


def simulate(scenario: str | Scenario = "wall", force_control: str = "PD", duration: float = 1.0,
             params: SimParams | None = None, **overrides) -> Result:
    """One headless run. ``overrides`` are parameter names (``y1``, ``w2``, ``eta``,
    ``alpha``, ``slave.mass_kg``, ...) and the initial positions ``x_m0``, ``x_s0``.

    >>> r = simulate("wall", "P", duration=2.0)
    >>> r.f_s.max()
    """
    sc = get_scenario(scenario)
    x0 = {k: overrides.pop(k) for k in ("x_m0", "x_s0") if k in overrides}
    if sc.environment != "free" or x0:
        sc = dataclasses.replace(sc, **x0)
    p = (params or SimParams()).replace(force_control=force_control, **overrides)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and 0 < duration <= 3600):
        raise ValueError(f"duration={duration!r}: must be a number of seconds in (0, 3600]")
    n = int(round(duration / p.T_s))
    sim = Simulation(p, sc, buffer=1)
    out = np.zeros((N_CHANNELS, n))
    done = 0
    events = sorted(sc.events)
    for t_ev, target in events + [(math.inf, None)]:
        stop = n if math.isinf(t_ev) else min(n, int(round(t_ev / p.T_s)))
        if stop > done:
            done += advance(sim.S, sim.P, out, done, stop - done)
            if sim.fault:
                break
        if target is not None and done < n:
            sim.set_operator_target(target)
    return Result.from_array(out[:, :done], scenario=sc.name, force_control=force_control,
                             fault=sim.fault)
