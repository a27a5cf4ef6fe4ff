"""The kernel's data, by name: numba records over numpy structured arrays.

The fused kernel holds no Python object, so it takes three structured arrays whose
fields it reads by name (numba compiles a field access to a fixed offset, as fast as
an index into a flat array):

- ``STATE``: one record, everything that carries over from one control period to the
  next. ``state.master``, ``state.slave`` and ``state.robot`` (the operator robot of
  experiment 1) are :data:`PLANT_STATE` records, so a line of the kernel reads
  ``state.slave.x``.
- ``PARAMS``: one record made from :class:`~core.params.SimParams`, group by group and
  field by field with the same names (``params.controller.y1``,
  ``params.master.mass_kg``); strings become their index in the allowed choices, and
  ``params.derived`` holds what the kernel would otherwise recompute every call (the
  sigmas, the discrete poles of the lags, the environment and operator codes).
- ``SAMPLE``: one output sample; the channels are its fields, documented in
  :data:`CHANNEL_DOC` (the one list of channels the API, CSV and charts read).
- ``state.link`` (:data:`LINK`): the communication channel (core.physics.channel): per direction
  a ring buffer of the packets in flight and what the receiver holds, the random
  generator, the passivity observers' energies (core.physics.passivity) and the few states the
  architectures keep (core.physics.architectures). It is the bulk of the state record
  (:data:`STATE_BYTES`): the ring holds 0.55 s of packets at 10 kHz.

Every field is 8 bytes (the ring buffers are arrays of 8-byte numbers), so a record is
also a flat float64 vector (``flat_index``): that is how :mod:`core.analysis.linearize` perturbs
the state.
"""

from __future__ import annotations

import dataclasses
import math
from operator import attrgetter

import numpy as np

from . import plugin_table
from .physics.architectures import ARCHITECTURES
from .physics.channel import N_COLS, N_SLOTS, steps
from .physics.controller import scaled_sigmas
from .physics.environments import ENVIRONMENTS, PLUGIN_ENVIRONMENT
from .physics.native import CONTACT_PARAMS, CONTACT_STATE, LAW_PARAMS, LAW_STATE
from .physics.operators import OPERATORS

F8, I8, U8 = np.float64, np.int64, np.uint64

PLANT_STATE = np.dtype([
    ("x", F8),        # true position [m]
    ("v", F8),        # true velocity [m/s]
    ("x_enc", F8),    # encoder reading [m]
    ("v_est", F8),    # pseudo-derivative velocity [m/s]
    ("z_dob", F8),    # DOB low-pass state [N]
    ("z_rfob", F8),   # RFOB low-pass state [N]
    ("u", F8),        # motor force command k_n i_ref after saturation [N]
    ("f_dis", F8),    # DOB estimate of the disturbance f_d, eq. (6) [N]
    ("f", F8),        # RFOB estimate of the reaction force, eq. (9) [N]
    ("yank", F8),     # the yank the controller uses [N/s]
    ("q", F8), ("qd", F8), ("qdd", F8),                    # alpha-beta-gamma filter, eqs. 34-39
    ("lp_prev", F8), ("lp1", F8), ("lp2", F8), ("lp3", F8),  # Euler + 3rd-order low-pass
], align=True)

LINK_DIR = np.dtype([  # one direction of the channel (core.physics.channel.transfer)
    ("sent", I8),          # packets sent: the number of the next one
    ("next", I8),          # the oldest packet not yet delivered (or dropped)
    ("rx_x", F8), ("rx_v", F8), ("rx_f", F8), ("rx_aux", F8), ("rx_e", F8),  # held: newest delivered
    ("ring", F8, (N_SLOTS, N_COLS)),  # packets in flight, columns core.physics.channel.COLUMNS
    ("arrival", I8, (N_SLOTS,)),      # their arrival period; -1 - arrival if lost
], align=True)

LINK = np.dtype([
    ("rng", U8),           # splitmix64 state of the jitter and loss draws
    ("e_in_m", F8), ("e_out_m", F8),  # energy into / out of the master port [J] (core.physics.passivity)
    ("e_in_s", F8), ("e_out_s", F8),  # same at the slave port
    ("po_m", F8), ("po_s", F8),       # passivity observers W_m, W_s [J]
    ("e_pc_m", F8), ("e_pc_s", F8),   # energy each side's passivity controller dissipated [J]
    ("e_pend_m", F8), ("e_pend_s", F8),  # energy not yet counted as in or out [J]
    ("wave_m", F8), ("wave_s", F8),   # the wave each side computed last (sent next period)
    ("x_sd", F8),          # wave mode: the slave's position command, the integral of v_sd [m]
    ("e_wave", F8),        # wave mode: energy the wave channel has taken in, sum T (F_m v_m - F_s v_sd) [J]
    ("acc_m", F8), ("vprev_m", F8),  # four-channel: the master's estimate of the slave's
    ("acc_s", F8), ("vprev_s", F8),  # acceleration and the velocity it last received; the slave's
    # a controller plugin's state (core.plugins): each side's law keeps its own
    *[(f"law_m{i}", F8) for i in range(LAW_STATE)], *[(f"law_s{i}", F8) for i in range(LAW_STATE)],
    *[(f"contact{i}", F8) for i in range(CONTACT_STATE)],  # a contact plugin's state
    ("plugin_fault", I8),  # 1: a plugin returned a non-finite value (core.physics.guard.PLUGIN)
    ("s2m", LINK_DIR),     # slave -> master: what the master receives
    ("m2s", LINK_DIR),     # master -> slave
], align=True)

STATE = np.dtype([
    ("step", I8),          # control periods since reset: the index of the next sample
    ("master", PLANT_STATE),
    ("slave", PLANT_STATE),
    ("robot", PLANT_STATE),  # experiment 1's operator robot (used by the "robot" operator)
    ("target_cmd", F8),    # hand target as commanded (mouse, script) [m]
    ("target", F8),        # hand target after the hand's lag [m]
    ("hammer_t0", F8),     # start of the hammering script [s]
    ("nail_depth", F8),    # [m]
    ("fault", I8),         # divergence-guard code (core.physics.guard.FAULTS), 0: none
    ("fault_step", I8),
    ("link", LINK),        # the channel, last: the hot fields above share cache lines
], align=True)
STATE_BYTES = STATE.itemsize

# (name, description with unit): the one list of output channels.
CHANNEL_DOC: dict[str, str] = {
    "t": "time [s]",
    "x_m": "master position, encoder [m]",
    "x_s": "slave position, encoder [m]",
    "v_m": "master velocity, pseudo-derivative [m/s]",
    "v_s": "slave velocity, pseudo-derivative [m/s]",
    "f_m": "master reaction force, RFOB (eq. 9), + against +x [N]",
    "f_s": "slave reaction force, RFOB (eq. 9), + against +x [N]",
    "yank_m": "master yank, filtered [N/s]",
    "yank_s": "slave yank, filtered [N/s]",
    "f_op": "true operator force on the master, + in +x [N]",
    "f_env": "true environment force on the slave, + against +x [N]",
    "nail_depth": "nail depth in the wood [m]",
    "target": "operator hand target, after the hand's lag [m]",
    "u_m": "master motor force command k_n i_ref after saturation [N]",
    "u_s": "slave motor force command k_n i_ref after saturation [N]",
    "channel_energy": "the lower of the two passivity observers min(W_m, W_s) (core.physics.passivity): "
                      "< 0, the teleoperator has given out at that port more than the other took in [J]",
}
CHANNELS: tuple[str, ...] = tuple(CHANNEL_DOC)
SAMPLE = np.dtype([(c, F8) for c in CHANNELS], align=True)
N_CHANNELS = len(CHANNELS)

DERIVED = np.dtype([
    ("sigma1", F8), ("sigma2", F8), ("sigma3", F8),  # eqs. (32)-(33), scaled (core.physics.controller)
    ("sigma3_s", F8),      # the slave's force gain: sigma3 times position_scale*force_scale
    ("w2", F8),            # force D gain in use: 0 in P force control (one code path)
    ("dt", F8),            # physics sub-step [s]
    ("a_v_master", F8), ("a_v_slave", F8), ("a_v_robot", F8),  # pseudo-derivative poles
    ("a_dis", F8), ("a_reac", F8),  # 1 - exp(-g T) of the DOB and RFOB
    ("a_lp", F8),          # pole of the Euler baseline's low-pass stages
    ("a_target", F8),      # 1 - exp(-T / tau) of the hand's lag
    ("environment", I8),   # index in core.physics.environments.ENVIRONMENTS
    ("operator", I8),      # index in core.physics.operators.OPERATORS
    ("delay_steps", I8), ("jitter_steps", I8),  # the channel's D and J_max [control periods]
    ("ideal", I8),         # 1: no delay, jitter or loss (the packet is handed over directly)
    ("direct", I8),        # 1: ideal and unscaled: each side reads the other's signals as they are
    ("x_m2s", F8), ("x_s2m", F8),  # position and velocity scale into the receiver's frame
    ("f_m2s", F8), ("f_s2m", F8),  # force and yank scale into the receiver's frame
    ("e_m2s", F8), ("e_s2m", F8),  # energy scale into the receiver's frame (port power ratio)
    ("pp_m", F8), ("pp_s", F8),    # position-position: kappa/(1+kappa), 1/(1+kappa)
    ("sqrt_2b", F8),       # sqrt(2 b) of the wave transform
    ("a_acc", F8),         # four-channel: 1 - exp(-g_a T) of the acceleration estimate
], align=True)

PLUGIN = np.dtype([  # the plugins in use (core.plugins), written by pack from the registry
    ("law_m", I8), ("law_s", I8),      # addresses of the sides' compiled laws (0: none)
    ("accel_m", I8), ("accel_s", I8),  # 1: the side's law gives an acceleration (DOB on)
    ("n_law_state", I8),               # state variables each side's law keeps
    ("contact", I8),                   # address of the compiled contact model (0: none)
    ("n_contact_state", I8),           # state variables the contact model keeps
    *[(f"l{i}", F8) for i in range(LAW_PARAMS)],      # the law's parameters, spec order
    *[(f"c{i}", F8) for i in range(CONTACT_PARAMS)],  # the contact model's
], align=True)


def _group_dtype(cls) -> np.dtype:
    """A record with one 8-byte field per dataclass field: float, int, or the index of a
    string in the class's CHOICES."""
    out = []
    inst = cls()
    for f in dataclasses.fields(cls):
        v = getattr(inst, f.name)
        out.append((f.name, I8 if isinstance(v, (int, str)) and not isinstance(v, float) else F8))
    return np.dtype(out, align=True)


def _params_dtype() -> np.dtype:
    from .params import SimParams

    out = []
    inst = SimParams()
    for f in dataclasses.fields(SimParams):
        v = getattr(inst, f.name)
        if f.name == "plugin_values":  # packed into the plugin record
            continue
        if dataclasses.is_dataclass(v):
            out.append((f.name, _group_dtype(type(v))))
        else:
            out.append((f.name, I8 if isinstance(v, int) else F8))
    out.append(("derived", DERIVED))
    out.append(("plugin", PLUGIN))
    return np.dtype(out, align=True)


PARAMS = _params_dtype()
_TOP_NAMES = tuple(n for n in PARAMS.names if n not in ("derived", "plugin"))  # SimParams' fields


def _records(n: int, dtype: np.dtype) -> np.recarray:
    # a recarray reads by attribute in Python too (``S[0].slave.x``), which is also what
    # lets the kernel run as plain Python with NUMBA_DISABLE_JIT; numba types it as the
    # plain structured array
    return np.zeros(int(n), dtype).view(np.recarray)


def new_state(n: int = 1) -> np.recarray:
    """A zeroed state array (the kernel takes a one-record array; sweeps take n)."""
    return _records(n, STATE)


def new_params(n: int = 1) -> np.recarray:
    """A zeroed parameter array (fill it with :func:`pack`)."""
    return _records(n, PARAMS)


def new_samples(n: int) -> np.recarray:
    """An output array of n samples."""
    return _records(n, SAMPLE)


_GROUP_READERS: dict = {}


def _group_reader(cls):
    """(an attrgetter of a dataclass's fields in order, [(position, choices)] of its
    string fields), made once per class (dataclasses.fields was a third of pack's time)."""
    got = _GROUP_READERS.get(cls)
    if got is None:
        names = tuple(f.name for f in dataclasses.fields(cls))
        choices = getattr(cls, "CHOICES", {})
        got = _GROUP_READERS[cls] = (attrgetter(*names),
                                     [(i, choices[n]) for i, n in enumerate(names) if n in choices])
    return got


def _group_values(obj) -> tuple:
    """The fields of a parameter group in its record's order, strings as their index in
    the class's CHOICES: what one assignment writes into the group's record."""
    read, choices = _group_reader(type(obj))
    values = read(obj)
    if not isinstance(values, tuple):  # attrgetter of one name
        values = (values,)
    if choices:
        values = list(values)
        for i, allowed in choices:
            # a plugin's name (validated against the table) packs as the code after the
            # built-ins: core.physics.architectures.PLUGIN
            values[i] = allowed.index(values[i]) if values[i] in allowed else len(allowed)
        values = tuple(values)
    return values


def pack(params, environment: str, operator: str, P: np.ndarray | None = None) -> np.ndarray:
    """Fill (or create) the one-record parameter array from a SimParams, the slave's
    environment and who acts on the master (names from ENVIRONMENTS, OPERATORS)."""
    if P is None:
        P = new_params()
    # the record as a plain numpy.void (a view of P's memory): its fields are set in C,
    # a recarray record's through numpy's Python-level numpy.record methods
    # and each group is written by one assignment of its values
    rec = P.view(np.ndarray).view(PARAMS)[0]
    for name in _TOP_NAMES:
        v = getattr(params, name)
        rec[name] = _group_values(v) if dataclasses.is_dataclass(v) else v
    T = params.T_s
    c, o, ch = params.controller, params.observers, params.channel
    d = rec["derived"]
    ap, af = ch.position_scale, ch.force_scale
    kappa = ap * af
    d["sigma1"], d["sigma2"], d["sigma3"], d["sigma3_s"] = scaled_sigmas(c.k_es_n_Npm, c.k_em_n_Npm, kappa)
    d["w2"] = c.w2 if c.force_control == "PD" else 0.0
    d["dt"] = T / params.substeps
    d["a_v_master"] = math.exp(-params.master.velocity_cutoff_radps * T)
    d["a_v_slave"] = math.exp(-params.slave.velocity_cutoff_radps * T)
    d["a_v_robot"] = math.exp(-params.robot.velocity_cutoff_radps * T)
    d["a_dis"] = 1.0 - math.exp(-o.g_dis_radps * T)
    d["a_reac"] = 1.0 - math.exp(-o.g_reac_radps * T)
    d["a_lp"] = math.exp(-params.filter.lp_cutoff_radps * T)
    d["a_target"] = 1.0 - math.exp(-T / params.operator.hand_target_tau_s)
    d["environment"] = ENVIRONMENTS.index(environment) if environment in ENVIRONMENTS else PLUGIN_ENVIRONMENT
    rec["plugin"] = _plugin_values(params, environment)
    d["operator"] = OPERATORS.index(operator)
    d["delay_steps"] = steps(ch.delay_s, T)
    d["jitter_steps"] = steps(ch.jitter_s, T)
    d["ideal"] = int(d["delay_steps"] == 0 and d["jitter_steps"] == 0 and ch.loss == 0.0)
    d["direct"] = int(bool(d["ideal"]) and ap == 1.0 and af == 1.0)
    d["x_m2s"], d["x_s2m"] = ap, 1.0 / ap
    d["f_m2s"], d["f_s2m"] = 1.0 / af, af
    d["e_m2s"], d["e_s2m"] = ap / af, af / ap
    d["pp_m"], d["pp_s"] = kappa / (1.0 + kappa), 1.0 / (1.0 + kappa)
    d["sqrt_2b"] = math.sqrt(2.0 * ch.wave_impedance)
    d["a_acc"] = 1.0 - math.exp(-params.accel_cutoff_in_use_radps * T)
    flat = P.view(F8)
    if not np.all(np.isfinite(flat[_FLOAT_SLOTS_P])):  # e.g. kappa * k_es,n overflowing
        bad = [p for p in _float_paths(PARAMS) if not math.isfinite(flat[flat_index(PARAMS, p)])]
        raise ValueError(f"{bad[0]}={float(flat[flat_index(PARAMS, bad[0])])!r}: the kernel's coefficients "
                         f"must be finite; with these parameters not finite: {', '.join(bad)} (a product "
                         "or ratio of parameters beyond float range, in core.records.pack)")
    return P


def _plugin_values(params, environment: str) -> tuple:
    """The plugin record's values (:data:`PLUGIN`): the addresses and parameters of the
    channel's controller plugin and the environment's contact plugin, from this process's
    table (core.plugin_table); zeros for the built-ins."""
    law_m = law_s = acc_m = acc_s = n_law = address = n_contact = 0
    law = [0.0] * LAW_PARAMS
    cont = [0.0] * CONTACT_PARAMS
    arch = params.channel.architecture
    if arch not in ARCHITECTURES:
        pl = plugin_table.controller(arch)
        law_m, law_s = pl.addresses
        acc_m, acc_s = (int(s == "acceleration") for s in pl.sides)
        n_law = pl.n_state
        v = params.plugin_vector(pl)
        law[:len(v)] = v
    if environment not in ENVIRONMENTS:
        pc = plugin_table.contact(environment)
        address, n_contact = pc.address, pc.n_state
        v = params.plugin_vector(pc)
        cont[:len(v)] = v
    return (law_m, law_s, acc_m, acc_s, n_law, address, n_contact, *law, *cont)


def plant_record(plant) -> np.recarray:
    """A one-record array of a PlantParams, as the kernel's ``params.master`` holds it."""
    P = _records(1, PARAMS.fields["master"][0])
    P[0] = _group_values(plant)
    return P


def flat_index(dtype: np.dtype, path: str) -> int:
    """Index of a dotted field (``"slave.x"``) in the record viewed as float64s."""
    offset = 0
    dt = dtype
    for part in path.split("."):
        sub, off = dt.fields[part][:2]
        offset += off
        dt = sub
    if dt.itemsize != 8:
        raise ValueError(f"{path!r}: not a scalar field")
    return offset // 8


def leaf_paths(dtype: np.dtype, prefix: str = "") -> list[str]:
    """Every scalar field of a record, dotted, in layout order (arrays such as the
    channel's ring buffer are not scalar fields and are left out)."""
    out = []
    for name in dtype.names:
        sub = dtype.fields[name][0]
        if sub.names:
            out += leaf_paths(sub, f"{prefix}{name}.")
        elif sub.shape == ():
            out.append(prefix + name)
    return out


def _float_paths(dtype) -> list[str]:
    return [p for p in leaf_paths(dtype) if _leaf_dtype(dtype, p) == F8]


def _float_slots(dtype) -> np.ndarray:
    return np.array([flat_index(dtype, p) for p in leaf_paths(dtype)
                     if _leaf_dtype(dtype, p) == F8], dtype=np.int64)


def _leaf_dtype(dtype, path):
    dt = dtype
    for part in path.split("."):
        dt = dt.fields[part][0]
    return dt


_FLOAT_SLOTS_P = _float_slots(PARAMS)
assert STATE.itemsize % 8 == 0 and PARAMS.itemsize % 8 == 0 and SAMPLE.itemsize % 8 == 0
