"""The communication channel (core.physics.channel) inside the fused kernel."""

import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest

import core
from core.analysis.delay_analysis import velocity_lag
from core.physics.channel import CAPACITY_STEPS, transfer
from core.physics.operators import SOFT_HAND  # the hand these were built on

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
from golden_trace import CASES, COMMIT  # noqa: E402

GOLDEN = np.load(ROOT / "tests" / "data" / f"golden_{COMMIT}.npz")
OLD_CHANNELS = str(GOLDEN[f"{CASES[0][0]}:channels"]).split(",")
OLD_WOOD = {"nail_r0_N": 20.0, "nail_r1_Npm": 2000.0}


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_delay_zero_is_bit_identical_to_the_kernel_before_the_channel(case):
    # tools/golden_trace.py ran these cases on commit ffebf5b's core, before the channel
    name, sc, fc, dur, op, kw = case
    # the hand and the nail's wood of ffebf5b (issue 23 made the wood harder)
    r = core.simulate(sc, fc, duration=dur, operator=op, **{**SOFT_HAND, **OLD_WOOD, **kw})
    assert list(core.CHANNELS[:len(OLD_CHANNELS)]) == OLD_CHANNELS
    a = np.ascontiguousarray(r.array()[:len(OLD_CHANNELS)], dtype=np.float64)
    coarse = GOLDEN[f"{name}:every200"]
    bad = np.nonzero(np.any(a[:, ::200] != coarse, axis=0))[0]
    assert bad.size == 0, f"{name}: first sample differing at t = {bad[0] * 200e-4:.4f} s"
    assert hashlib.sha256(a.tobytes()).hexdigest() == str(GOLDEN[f"{name}:sha256"])


def _run_channel(delay, jitter, loss, seed=0, n=4000):
    """Send packet number k in period k through one direction; return what the receiver
    holds after each period (the number of the newest packet delivered, -1 before any)."""
    S = core.records.new_state()
    lk = S[0].link
    lk.rng = core.physics.channel.seed_state(seed)
    lk.m2s.rx_x = -1.0
    held = np.empty(n)
    for k in range(n):
        transfer(lk.m2s, lk, k, delay, jitter, loss, 0, float(k), 0.0, 0.0, 0.0, 0.0)
        held[k] = lk.m2s.rx_x
    return held


def test_delay_alone_delivers_each_packet_exactly_d_periods_later():
    held = _run_channel(37, 0, 0.0, n=500)
    k = np.arange(500)
    assert np.array_equal(held[37:], k[:-37]) and np.all(held[:37] == -1.0)


def test_jitter_is_an_extra_delay_within_its_bound_and_never_reorders():
    d, j = 20, 15
    held = _run_channel(d, j, 0.0)
    k = np.arange(len(held))
    got = held >= 0
    age = k[got] - held[got]
    assert age.min() >= d and age.max() <= d + j
    assert np.all(np.diff(held) >= 0)  # order preserved: the receiver never goes back
    assert len(np.unique(age)) > j // 2  # and it is random, not a fixed extra delay


def test_loss_drops_about_that_fraction_and_the_receiver_holds_the_last_value():
    loss = 0.3
    held = _run_channel(5, 0, loss, n=20000)
    delivered = np.unique(held[held >= 0]).size
    n_sent = len(held) - 5
    frac = 1.0 - delivered / n_sent
    sd = np.sqrt(loss * (1 - loss) / n_sent)
    assert abs(frac - loss) < 5 * sd
    # while packets are lost the receiver keeps the value it had
    assert np.all(np.diff(held) >= 0) and np.any(np.diff(held[5:]) == 0)


def test_the_seed_makes_jitter_and_loss_repeat_exactly_and_differ_between_seeds():
    a = _run_channel(10, 30, 0.2, seed=7)
    b = _run_channel(10, 30, 0.2, seed=7)
    c = _run_channel(10, 30, 0.2, seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_snapshot_and_replay_repeat_bit_for_bit_with_jitter_and_loss():
    p = core.SimParams().replace(delay_s=0.02, jitter_s=0.01, loss=0.1, seed=3)
    sim = core.Simulation(p, "drag")
    sim.step(2000)
    snap = sim.snapshot()
    first = sim.step(3000).array()
    sim.restore(snap)
    again = sim.step(3000).array()
    assert np.array_equal(first, again)
    # a reset reseeds the generator, so a whole run repeats too, and the seed matters
    sim.reset()
    a = sim.step(5000).array()
    sim.reset()
    assert np.array_equal(a, sim.step(5000).array())
    other = core.Simulation(p.replace(seed=4), "drag")
    assert not np.array_equal(a, other.step(5000).array())


def test_capacity_rule_names_the_values_and_scales_with_the_control_period():
    cap = CAPACITY_STEPS * 1e-4
    core.SimParams().replace(delay_s=0.5, jitter_s=cap - 0.5)  # fits exactly
    with pytest.raises(ValueError,
                       match=r"delay_s=0.\d+ s with jitter_s=0.\d+ s: together at most .* 5500 control"):
        core.SimParams().replace(delay_s=0.5, jitter_s=0.1)
    core.SimParams(T_s=2e-4).replace(delay_s=1.0)  # twice the period, twice the time
    with pytest.raises(ValueError, match="delay_s"):
        core.SimParams().replace(delay_s=-0.01)
    # found by the API fuzzer
    with pytest.raises(ValueError, match=r"delay_s=1.36e\+307 s with jitter_s=0 s"):
        core.SimParams().replace(delay_s=1.36e307)
    with pytest.raises(ValueError, match=r"loss=1.5: must be a probability"):
        core.SimParams().replace(loss=1.5)
    with pytest.raises(ValueError, match="seed"):
        core.SimParams().replace(seed=-1)


def test_refused_channel_change_leaves_the_simulation_untouched():
    sim = core.Simulation(core.SimParams(), "drag")
    sim.step(100)
    snap, P = sim.snapshot(), sim.P.copy()
    with pytest.raises(ValueError):
        sim.set_params(delay_s=0.9)
    assert np.array_equal(snap, sim.S) and np.array_equal(P, sim.P)
    assert sim.params.channel.delay_s == 0.0


def test_changing_the_delay_live_does_not_touch_the_plants_and_the_slave_holds_on():
    sim = core.Simulation(core.SimParams(), "drag")
    sim.step(1500)  # the drag is under way
    before = sim.snapshot()
    sim.set_params(delay_s=0.05)
    for side in ("master", "slave", "robot"):
        assert before[0][side].tobytes() == sim.S[0][side].tobytes()
    r = sim.step(400)  # the slave sees nothing new for 50 ms: its target holds still
    held = sim.record.link.m2s.rx_x
    assert r.fault == "" and np.isfinite(held)


def test_free_drag_the_slave_lags_the_master_by_the_delay():
    """Force-position: the slave follows what it receives of the master and nothing else
    (no force comes back in free motion), so the cross-correlation lag of the velocities
    with delay d is the delay-free lag (the servo's and filters') plus d, within one
    control period. (Where the master is also pulled by the delayed slave, the master's
    own motion changes with d and the lag is not d: see yanksim reproduce.)"""
    T = 1e-4

    def lag(d):
        r = core.simulate("drag", duration=1.0, architecture="force-position", delay_s=d)
        return velocity_lag(r.t, r.v_m, r.v_s, max_lag_s=d + 0.05)

    base = lag(0.0)
    assert 0.0 < base < 0.01  # the servo's own lag
    for d in (0.005, 0.02, 0.05, 0.2):
        assert lag(d) - base == pytest.approx(d, abs=T), d


def test_state_record_size_stays_within_its_budget():
    # the runner copies it every ~4 ms and sweeps hold one per run: 0.55 s of packets
    assert core.records.STATE_BYTES < 600_000


@pytest.mark.parametrize("scenario", ["nail", "wall", "drag"])
def test_the_channel_path_without_delay_equals_the_direct_path_bit_for_bit(scenario):
    """With nothing delayed or scaled the kernel skips the channel (derived.direct); sent
    through the ring-buffer code with no delay instead, every sample must be the same."""
    a = core.Simulation(core.SimParams(), scenario, buffer=8000)
    b = core.Simulation(core.SimParams(), scenario, buffer=8000)
    assert a.P[0].derived.direct == 1
    b.P[0].derived.direct = 0
    ra, rb = a.step(8000).array(), b.step(8000).array()
    assert np.array_equal(ra, rb)
    assert b.record.link.m2s.sent == 8000  # the packets did go through the channel


def test_parameters_whose_coefficients_overflow_are_refused_by_name():
    """Found by the API fuzzer: a scale that overflows a derived coefficient is a
    ValueError naming it (a 422 over HTTP), not an assertion (a 500)."""
    p = core.SimParams().replace(k_es_n_Npm=1e308, position_scale=1e10)
    with pytest.raises(ValueError, match=r"^derived\.sigma1=nan: the kernel's coefficients must be finite"):
        core.Simulation(p, "free")
