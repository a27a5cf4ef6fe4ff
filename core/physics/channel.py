"""The communication channel between the master side and the slave side.

Every control period each side sends one packet of its own signals (``COLUMNS``:
position, velocity, force, an extra signal the architecture needs, and the energy the
passivity observer saw entering at its port). The channel delivers it to the other side
after a one-way delay, the same in both directions:

    arrival(k) = k + D + J_k,     D = round(delay_s / T_s),
                 J_k uniform in {0, ..., round(jitter_s / T_s)}

and a packet is lost with probability ``loss``. In period n the receiver takes packets
in the order they were sent, as long as the next one has arrived (arrival <= n); it
holds the newest one delivered (``rx_*``), which is what its controller uses. So jitter
is a random extra delay that never reorders packets: one that arrives early waits for
the one before it, as on an ordered link. A lost packet delivers nothing:
the receiver holds the last value it had. With D = 0, no jitter and no loss the packet
sent in period n is received in period n, which is the delay-free loop.

The packets in flight live in a ring buffer of ``N_SLOTS`` packets inside the state
record (core.records.LINK_DIR), preallocated, so the kernel allocates nothing. At most
D + J_max + 1 packets are in flight, hence the rule D + J_max <= N_SLOTS - 1 =
``CAPACITY_STEPS`` control periods (0.55 s at 10 kHz: a 0.5 s delay plus 50 ms of
jitter), checked by core.params.SimParams.

Random numbers (jitter, loss) come from a splitmix64 generator (Steele, Lea and Flood
2014) whose 64-bit state is a field of the state record: a snapshot, a replay or a
sweep repeats bit for bit, and numba's global ``np.random`` is never used.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# one packet: (position [m], velocity [m/s], force [N], extra, input energy [J]); "extra"
# is the yank [N/s] for the acceleration architecture, the wave variable [sqrt(W)] in
# wave mode (core.physics.passivity), unused otherwise
COLUMNS = ("x", "v", "f", "aux", "energy")
X, V, F, AUX, E = range(len(COLUMNS))
N_COLS = len(COLUMNS)
CAPACITY_STEPS = 5500  # delay + jitter, in control periods
N_SLOTS = CAPACITY_STEPS + 1

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_INV_2_53 = 1.0 / 9007199254740992.0


@njit(cache=True)
def _mix(z):
    """splitmix64's output function (a bijection of 64-bit words)."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True)
def uniform(lk):
    """Next number of the generator whose state is ``lk.rng``, uniform in [0, 1)."""
    lk.rng += _GOLDEN
    return np.float64(_mix(lk.rng) >> _S11) * _INV_2_53


def seed_state(seed: int) -> np.uint64:
    """The generator's state after a reset with ``seed`` (any integer >= 0)."""
    return np.uint64(int(seed) % (1 << 64))


@njit(cache=True)
def _hold(d, slot):
    d.rx_x = d.ring[slot, X]
    d.rx_v = d.ring[slot, V]
    d.rx_f = d.ring[slot, F]
    d.rx_aux = d.ring[slot, AUX]
    d.rx_e = d.ring[slot, E]


@njit(cache=True)
def transfer(d, lk, k, delay, jitter, loss, ideal, x, v, f, aux, e):
    """Send this period's packet (x, v, f, aux, e) into direction ``d`` (a LINK_DIR record)
    and deliver, into ``d.rx_*``, every packet that has arrived by period k.

    ``delay``, ``jitter``: D and J_max in control periods; ``loss``: probability;
    ``ideal``: D = J_max = 0 and no loss, where the packet is handed over directly (the
    ring is not touched, the counters are kept so a later change of delay starts from
    an empty channel). ``lk`` holds the random generator."""
    if ideal:
        d.rx_x = x
        d.rx_v = v
        d.rx_f = f
        d.rx_aux = aux
        d.rx_e = e
        d.sent += 1
        d.next = d.sent
        return
    # send
    a = k + delay
    if jitter > 0:
        a += int(uniform(lk) * (jitter + 1))
    lost = loss > 0.0 and uniform(lk) < loss
    slot = d.sent % N_SLOTS
    d.ring[slot, X] = x
    d.ring[slot, V] = v
    d.ring[slot, F] = f
    d.ring[slot, AUX] = aux
    d.ring[slot, E] = e
    d.arrival[slot] = -1 - a if lost else a  # a lost packet keeps its place, carries nothing
    d.sent += 1
    # receive, in order: a packet that has not arrived holds back the ones behind it
    while d.next < d.sent:
        slot = d.next % N_SLOTS
        code = d.arrival[slot]
        if (code if code >= 0 else -1 - code) > k:
            break
        if code >= 0:
            _hold(d, slot)
        d.next += 1


def is_ideal(params) -> bool:
    """No delay, jitter or loss: each packet is handed over in the period it is sent (the
    derived flag ``ideal``)."""
    ch = params.channel
    return steps(ch.delay_s, params.T_s) == 0 and steps(ch.jitter_s, params.T_s) == 0 and ch.loss == 0.0


def is_direct(params) -> bool:
    """No delay, jitter, loss or scaling: the kernel lets each side read the other's
    signals as they are (the derived flag ``direct``)."""
    ch = params.channel
    return is_ideal(params) and ch.position_scale == 1.0 and ch.force_scale == 1.0


def steps(seconds: float, T_s: float) -> int:
    """A duration in whole control periods (the channel's unit)."""
    return int(round(seconds / T_s))


def read_velocities(s, params) -> tuple[float, float]:
    """The other side's velocity each side reads now under ``params``, in its own frame:
    (v_s' at the master, v_m' at the slave) [m/s], as core.physics.kernel.bilateral forms them.

    With no delay, jitter or loss (:func:`is_ideal`) a side reads the other's latest
    estimate ``v_est``, the one it read in the last period: directly, or handed over
    that period (what the receivers hold may be stale: direct, the kernel does not fill
    them; just switched from a delay, they hold a delayed value). Otherwise it reads what
    its receiver holds. Either times the frame's scale, the same product as the kernel's
    (v_s' = (1/alpha_p) v, v_m' = alpha_p v, the factors of core.records.pack; 1 x v = v
    when direct), so an unchanged channel gives the same bits."""
    lk = s.link
    ap = params.channel.position_scale
    if is_ideal(params):
        v_s, v_m = s.slave.v_est, s.master.v_est
    else:
        v_s, v_m = lk.s2m.rx_v, lk.m2s.rx_v
    return (1.0 / ap) * float(v_s), ap * float(v_m)


def prepare_link(s, params, old=None) -> None:
    """Set the link's states of state record ``s`` for ``params`` so nothing jumps.

    After a reset (``old`` None; the record zeroed): the generator seeded, each side
    holding the other's start position. On a live change from ``old``: switching the
    TDPA on starts its energies from zero (in flight too: packets sent before carry no
    energy); switching wave mode on (or its architecture) starts the waves at rest
    (core.physics.passivity.wave_rest) and the slave's command where the slave is; switching
    to the four-channel starts its acceleration estimates at zero.

    The four-channel's estimate a'[k] differences the other side's velocity as read,
    (v'[k] - v'[k-1]) / T (core.physics.architectures.lag_derivative): its memory v'[k-1] is set
    to what each side reads now under ``params`` (:func:`read_velocities`), so the next
    difference is the signal's own one-period change, whatever changed. A change that
    alters nothing the sides read leaves it bit-identical; one that does (a delay
    removed: the received velocity jumps from v(t - D T) to v(t); a new position scale)
    moves the memory with the reading instead of kicking the estimate by
    (1 - exp(-g_a T)) (jump) / T. Delay, jitter and loss need nothing else: packets in
    flight keep their arrival, except that a change to the direct loop drops them (the
    kernel stops reading the channel; a delay set later starts from an empty one)."""
    from .passivity import wave_rest

    lk = s.link
    ch = params.channel
    if old is None:
        lk.rng = seed_state(ch.seed)
    if old is None or (is_direct(old) and not is_direct(params)):
        # the kernel skips the receivers while nothing is delayed or scaled (core.physics.kernel):
        # they start from what each side would have received last
        oc0 = ch if old is None else old.channel
        sides = ((lk.m2s, s.master, lk.wave_m, lk.e_in_m), (lk.s2m, s.slave, lk.wave_s, lk.e_in_s))
        for d, ps, w, e in sides:
            d.rx_x, d.rx_v, d.rx_f = ps.x_enc, ps.v_est, ps.f
            d.rx_aux = w if oc0.passivity == "wave" else ps.yank
            d.rx_e = e
    if old is not None and not is_direct(old) and is_direct(params):
        # the kernel stops calling transfer: the packets in flight are dropped now, as the
        # ideal path drops them every period, or a later delay would deliver them stale
        for d in (lk.m2s, lk.s2m):
            d.next = d.sent
    oc = None if old is None else old.channel
    if oc is not None and ch.passivity == "tdpa" and oc.passivity != "tdpa":
        lk.e_in_m = lk.e_out_m = lk.e_in_s = lk.e_out_s = lk.e_pend_m = lk.e_pend_s = 0.0
        lk.e_pc_m = lk.e_pc_s = 0.0
        for d in (lk.m2s, lk.s2m):
            d.ring[:, E] = 0.0
            d.rx_e = 0.0
    wave_was = oc is not None and oc.passivity == "wave" and oc.architecture == ch.architecture
    if ch.passivity == "wave" and not wave_was:
        w = wave_rest(float(s.master.v_est), ch.wave_impedance)
        lk.wave_m = lk.wave_s = w
        for d in (lk.m2s, lk.s2m):
            d.ring[:, AUX] = w
            d.rx_aux = w
        lk.x_sd = s.slave.x_enc
    if ch.architecture == "four-channel":
        if oc is None or oc.architecture != "four-channel":
            lk.acc_m = lk.acc_s = 0.0
        lk.vprev_m, lk.vprev_s = read_velocities(s, params)
