"""The Python face of the kernel: :class:`Simulation` (stepped, live) and
:func:`simulate` (one headless run)."""

from __future__ import annotations

import dataclasses
import inspect
import io
import json
import math
from dataclasses import dataclass

import numpy as np

from .params import FORCE_CONTROL_MODES, SimParams
from .physics.channel import prepare_link
from .physics.guard import FAULTS
from .physics.kernel import advance_scripted, store
from .physics.operators import OPERATORS
from .physics.plant import encoder
from .records import CHANNEL_DOC, CHANNELS, N_CHANNELS, new_state, pack
from .scenarios import Scenario, get_scenario

# the kernel writes channel rows in this order (core.physics.kernel.store)
assert tuple(inspect.signature(store).parameters)[2:] == CHANNELS, "store must follow CHANNELS"

CSV_READ_HINT = 'read it with pandas.read_csv(path, comment="#"): the lines starting with # describe the run'


def csv_units() -> str:
    """The CSV files' units line (without its ``# ``): every channel and its unit."""
    return "units: " + "; ".join(f"{c}: {CHANNEL_DOC[c]}" for c in CHANNELS)


def samples_csv(data: np.ndarray, comment: str = "", columns=None, tiny: float = 0.0,
                blank_nan: bool = False) -> str:
    """Rows of ``data`` (core.records.CHANNELS order, or ``columns``) as CSV text: the
    ``comment`` lines (each after ``# ``), a header line, then one line a sample with nine
    significant digits (C formatting: 10 s of samples in about a second). ``tiny``: values
    with |x| < tiny written as 0 (no 3.5e-46 from a decaying filter); ``blank_nan``: NaN
    written as an empty cell (padding, never state: the guard keeps the state finite).
    The one CSV writer of samples (Result.to_csv, the API's recording, the GUI's export)."""
    if tiny:
        data = np.where(np.abs(data) < tiny, 0.0, data)
    buf = io.StringIO()
    header = "".join(f"# {line}\n" for line in comment.split("\n")) if comment else ""
    header += ",".join(CHANNELS if columns is None else columns)
    np.savetxt(buf, data.T, delimiter=",", header=header, comments="", fmt="%.9g")
    text = buf.getvalue()
    return text.replace("nan", "") if blank_nan else text


@dataclass
class Result:
    """Samples of a run, one numpy array per channel (see core.records.CHANNEL_DOC).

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
    channel_energy: np.ndarray
    scenario: str = ""
    force_control: str = ""
    fault: str = ""
    architecture: str = ""   # channel.architecture of the run (a built-in or a plugin)
    plugin_values: str = ""  # the plugin parameters set, "name.p=v ..." ("" for none)

    @classmethod
    def from_array(cls, data: np.ndarray, **meta) -> Result:
        """From a channels x samples array (rows in CHANNELS order)."""
        return cls(*(data[i] for i in range(N_CHANNELS)), **meta)

    def array(self) -> np.ndarray:
        """Channels stacked as rows, in CHANNELS order."""
        return np.vstack([getattr(self, c) for c in CHANNELS])

    def __len__(self) -> int:
        return len(self.t)

    def to_csv(self, path) -> None:
        """Write every channel as CSV: comment lines first (how to read it, the scenario and
        mode, every channel's unit), then a header line and one row a sample."""
        extra = f" architecture={self.architecture}" if self.architecture else ""
        extra += f" {self.plugin_values}" if self.plugin_values else ""
        text = samples_csv(self.array(), f"yanksim run, {CSV_READ_HINT}\nscenario={self.scenario} "
                                         f"force_control={self.force_control}{extra}\n{csv_units()}")
        with open(path, "w") as f:
            f.write(text)

    def to_npz(self, path) -> None:
        """Write every channel and the metadata to a numpy .npz file."""
        meta = json.dumps({"scenario": self.scenario, "force_control": self.force_control,
                           "fault": self.fault, "architecture": self.architecture,
                           "plugin_values": self.plugin_values})
        np.savez(path, meta=np.array(meta), **{c: getattr(self, c) for c in CHANNELS})


_CHANNEL_FIELDS = tuple(f.name for f in dataclasses.fields(Result))[:N_CHANNELS]
assert _CHANNEL_FIELDS == CHANNELS, "Result fields must follow core.records.CHANNELS"


def run_labels(params: SimParams) -> dict[str, str]:
    """What a Result says of the law that made it: its architecture, and the plugin
    parameters set ("pd_law.kp=2000 ..."), so a saved run names its controller."""
    return {"architecture": params.channel.architecture,
            "plugin_values": " ".join(f"{k}={v:g}" for k, v in params.plugin_values)}


def _check_plugin_values_in_use(params: SimParams, scenario: Scenario) -> None:
    """A one-shot run given a plugin's parameter whose plugin it does not use is a
    mistake (the value would change nothing): ValueError naming it and what to add."""
    from . import plugin_table

    for name, _v in params.plugin_values:
        owner = name.split(".")[0]
        if owner in plugin_table.controllers() and params.channel.architecture != owner:
            raise ValueError(f"{name}: set, but the architecture is {params.channel.architecture!r}, so "
                             f"it would change nothing: add architecture={owner!r} (--architecture "
                             f"{owner})")
        if owner in plugin_table.contacts() and scenario.environment != owner:
            raise ValueError(f"{name}: set, but the slave meets {scenario.environment!r}, so it would "
                             f"change nothing: run the scenario {owner!r} or environment={owner!r}")


def _script(scenario: Scenario, params: SimParams) -> tuple[np.ndarray, np.ndarray]:
    """A scenario's (time, target) events as control-step indices and targets."""
    ev = sorted(scenario.events)
    lo, hi = params.master.x_min_m, params.master.x_max_m
    for t, x in ev:
        if not lo <= x <= hi:
            raise ValueError(f"event ({t!r} s, {x!r} m) of scenario {scenario.name!r}: the target "
                             f"must be within the master's travel [{lo}, {hi}] m")
    steps = np.array([int(round(t / params.T_s)) for t, _ in ev], dtype=np.int64)
    targets = np.array([x for _, x in ev], dtype=np.float64)
    return steps, targets


class Simulation:
    """A master-slave system you advance by hand, the way the live app does.

    >>> sim = Simulation(SimParams(), "wall")
    >>> samples = sim.step(10_000)          # 1 s at 10 kHz
    >>> sim.set_force_control("P")          # live, no jump in the state

    ``operator`` overrides the scenario's operator (a name of core.OPERATORS). The
    scenario's scripted hand-target steps (``Scenario.events``) are applied at their
    control step by every :meth:`step`, counted from the last reset. ``buffer`` is
    accepted and ignored (the kernel writes each call's samples straight into the
    array it returns).
    """

    def __init__(self, params: SimParams | None = None, scenario: str | Scenario = "nail",
                 buffer: int = 100_000, operator: str | None = None):
        self._params = params if params is not None else SimParams()
        if not isinstance(self._params, SimParams):
            raise ValueError(f"params={params!r}: must be a SimParams")
        self._scenario = get_scenario(scenario)
        self._operator = self._scenario.operator if operator is None else _operator_name(operator)
        self.S = new_state()  # zeroed: reset() needs not zero it again
        # plain views of the fields read every chunk: a recarray's attribute access costs
        # ~20 us a read, these ~0.3 us (the live runner reads them ~10 times a chunk)
        plain = self.S.view(np.ndarray)
        self._step, self._fault, self._nail = plain["step"], plain["fault"], plain["nail_depth"]
        self._robot_x = plain["robot"]["x"]
        self._bytes = plain.view(np.uint8)  # the record as bytes: reset() zeroes it in place
        self.P = pack(self._params, self._scenario.environment, self._operator)
        self._script = _script(self._scenario, self._params)
        self._last = np.zeros(N_CHANNELS)
        self._reset(None, None, zero=False)

    # -- properties -------------------------------------------------------------------
    @property
    def params(self) -> SimParams:
        """The parameters in use."""
        return self._params

    @property
    def scenario(self) -> Scenario:
        """The scenario in use."""
        return self._scenario

    @property
    def operator(self) -> str:
        """Who acts on the master now (a name of core.OPERATORS)."""
        return self._operator

    @property
    def force_control(self) -> str:
        """"P" or "PD"."""
        return self._params.controller.force_control

    @property
    def script(self) -> tuple[np.ndarray, np.ndarray]:
        """The scenario's events as (control steps, hand targets), as :meth:`step` applies them."""
        return self._script

    @property
    def record(self) -> np.record:
        """The kernel's state record (core.records.STATE), a live view: ``sim.record.slave.x``."""
        return self.S[0]

    @property
    def steps(self) -> int:
        """Control periods advanced since the last reset (the index of the next sample)."""
        return int(self._step[0])

    @property
    def t(self) -> float:
        """Time of the next sample [s]."""
        return self.steps * self._params.T_s

    @property
    def fault(self) -> str:
        """The divergence guard's report ("" if none), see core.physics.guard.FAULTS."""
        return FAULTS[int(self._fault[0])]

    @property
    def state(self) -> dict[str, float]:
        """The latest sample, by channel name."""
        return {c: float(v) for c, v in zip(CHANNELS, self._last, strict=True)}

    @property
    def nail_depth(self) -> float:
        """How far the nail is in the wood [m]."""
        return float(self._nail[0])

    @property
    def robot_x(self) -> float:
        """The operator robot's position [m] (it stays where it is when not acting)."""
        return float(self._robot_x[0])

    # -- commands ---------------------------------------------------------------------
    def reset(self, x_m0: float | None = None, x_s0: float | None = None) -> None:
        """Back to the scenario's start (the nail pulled out, the hand at the master)."""
        self._reset(x_m0, x_s0, zero=True)

    def _reset(self, x_m0, x_s0, zero: bool) -> None:
        x_m0 = self._scenario.x_m0 if x_m0 is None else float(x_m0)
        x_s0 = self._scenario.x_s0 if x_s0 is None else float(x_s0)
        for name, x in (("x_m0", x_m0), ("x_s0", x_s0)):
            if not math.isfinite(x):
                raise ValueError(f"{name}={x!r}: must be finite")
        if zero:
            self._bytes.fill(0)  # as new_state(), without a second half-megabyte record
        s = self.S[0]
        for ps, x, pp in ((s.master, x_m0, self._params.master), (s.slave, x_s0, self._params.slave),
                          (s.robot, x_m0, self._params.robot)):
            ps.x = x
            ps.x_enc = encoder(x, pp.encoder_m)
        s.target_cmd = s.target = x_m0
        prepare_link(s, self._params)
        self._last[:] = 0.0
        for c, v in (("x_m", x_m0), ("x_s", x_s0), ("target", x_m0)):
            self._last[CHANNELS.index(c)] = v

    def step(self, n: int) -> Result:
        """Advance n control periods; returns their samples (a fault stops it early)."""
        return Result.from_array(self.step_array(n), scenario=self._scenario.name,
                                 force_control=self.force_control, fault=self.fault,
                                 **run_labels(self._params))

    def step_array(self, n: int) -> np.ndarray:
        """As :meth:`step`, the samples as a new channels x samples array (rows in
        CHANNELS order, as Result.array), without building a Result: the live runner's
        path, a chunk of ~40 periods 250 times a second."""
        n = int(n)
        if n < 0:
            raise ValueError(f"n={n}: must be >= 0")
        # the kernel writes channel rows straight into the result (core.physics.kernel.store):
        # no sample records to turn into rows
        out = np.empty((N_CHANNELS, n))
        done = advance_scripted(self.S, self.P, out, 0, n, *self._script)
        if done < n:  # a fault stopped it
            out = out[:, :done].copy()
        if done:
            self._last[:] = out[:, -1]
        return out

    def set_params(self, params: SimParams | None = None, **changes) -> SimParams:
        """Replace the parameters (whole, or by name as SimParams.replace); the state is
        kept, so the change takes effect at the next step with no jump. Refused
        (ValueError, nothing changed) if the new travel would not hold the plants where
        they are or where the scenario starts them."""
        new = params if params is not None else self._params
        if not isinstance(new, SimParams):
            raise ValueError(f"params={params!r}: must be a SimParams")
        if changes:
            new = new.replace(**changes)
        s = self.S[0]
        for side, plant, x_now, x_start in (("master", new.master, s.master.x, self._scenario.x_m0),
                                            ("slave", new.slave, s.slave.x, self._scenario.x_s0)):
            for where, x in (("is", float(x_now)), ("starts", x_start)):
                if not (plant.x_min_m <= x <= plant.x_max_m):
                    raise ValueError(
                        f"{side}.x_min_m, {side}.x_max_m = [{plant.x_min_m!r}, {plant.x_max_m!r}]: the "
                        f"{side} {where} at {x:.4g} m, outside that travel")
        pack(new, self._scenario.environment, self._operator, self.P)
        prepare_link(s, new, self._params)
        self._params = new
        self._script = _script(self._scenario, new)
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
        self.S[0].target_cmd = x

    def set_operator(self, kind: str) -> None:
        """Who acts on the master, live: "hand", "constant" (force source), "hammer"
        (scripted hammering hand, its script starting now), "robot" (experiment 1's
        force-controlled operator robot, coupled where the master is) or "none"."""
        kind = _operator_name(kind)
        s = self.S[0]
        if kind == "hammer":
            s.hammer_t0 = self.t
        if kind == "hand" and self._operator != "hand":
            s.target_cmd = s.target = s.master.x  # grab where it is
        if kind == "robot" and self._operator != "robot":
            self._couple_robot()
        self._operator = kind
        pack(self._params, self._scenario.environment, kind, self.P)

    def _couple_robot(self) -> None:
        """Put the operator robot at the master, moving with it, its link relaxed and its
        observers settled (estimates of zero): coupling it causes no jump."""
        m, r, p = self.S[0].master, self.S[0].robot, self._params
        r.x, r.v, r.v_est = m.x, m.v, m.v_est
        r.u = r.f_dis = r.f = 0.0
        r.x_enc = encoder(r.x, p.robot.encoder_m)
        # f_hat = z - g m_n v (core.physics.observers): z = g m_n v makes both estimates zero
        r.z_dob = p.observers.g_dis_radps * p.robot.mass_n_kg * r.v_est
        r.z_rfob = p.observers.g_reac_radps * p.robot.mass_n_kg * r.v_est

    def set_scenario(self, scenario: str | Scenario) -> None:
        """Switch scenario (its environment, operator and script) and reset to its start."""
        self._scenario = get_scenario(scenario)
        self._operator = self._scenario.operator
        self._script = _script(self._scenario, self._params)
        pack(self._params, self._scenario.environment, self._operator, self.P)
        self.reset()

    def snapshot(self) -> np.ndarray:
        """A copy of the full state (restore it with :meth:`restore`)."""
        return self.S.copy()

    def restore(self, snapshot: np.ndarray) -> None:
        """Put a :meth:`snapshot` back (its fault cleared)."""
        self.S[:] = snapshot
        self.clear_fault()

    def clear_fault(self) -> None:
        """Forget the guard's last fault, so the kernel runs again."""
        self.S[0].fault = 0
        self.S[0].fault_step = 0
        self.S[0].link.plugin_fault = 0


def _operator_name(kind) -> str:
    if kind not in OPERATORS:
        raise ValueError(f"operator={kind!r}: must be one of {list(OPERATORS)}")
    return kind


def simulate(scenario: str | Scenario = "wall", force_control: str = "PD", duration: float = 1.0,
             params: SimParams | None = None, operator: str | None = None, environment: str | None = None,
             **overrides) -> Result:
    """One headless run. ``overrides`` are parameter names (``y1``, ``w2``, ``eta``,
    ``alpha``, ``slave.mass_kg``, ``architecture``, a plugin's ``"my_law.kp"``, ...) and
    the initial positions ``x_m0``, ``x_s0``; ``operator`` replaces the scenario's (e.g.
    ``"constant"`` for a pure force source in the wall scenario, whose default is the
    operator ``"robot"``), ``environment`` its environment (a built-in or a registered
    contact plugin, core.plugins).

    >>> r = simulate("wall", "P", duration=2.0)
    >>> r.f_s.max()
    """
    sc = get_scenario(scenario)
    x0 = {k: overrides.pop(k) for k in ("x_m0", "x_s0") if k in overrides}
    if environment is not None:
        x0["environment"] = environment
    if x0:
        sc = dataclasses.replace(sc, **x0)
    p = (params or SimParams()).replace(force_control=force_control, **overrides)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and 0 < duration <= 3600):
        raise ValueError(f"duration={duration!r}: must be a number of seconds in (0, 3600]")
    n = int(round(duration / p.T_s))
    _check_plugin_values_in_use(p, sc)
    sim = Simulation(p, sc, buffer=n, operator=operator)
    r = sim.step(n)
    return r
