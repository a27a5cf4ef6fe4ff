"""Live parameter changes (core.Simulation.set_params, core.physics.channel.prepare_link): one that
changes nothing leaves the whole state record bit-identical, in every architecture and
passivity mode; a real one moves nothing but what the new value itself implies (issue 20,
item 4)."""

import numpy as np
import pytest

import core
from core.physics.operators import SOFT_HAND

DRAG = 4000  # 0.4 s of the drag scenario: the hand target steps +20 mm at 0.1 s
EVERY = 10  # a no-op set_params every millisecond

CASES = [(arch, pas, delay, scale) for arch in core.ARCHITECTURES for pas in ("off", "tdpa")
         for delay in (0.0, 0.005) for scale in (1.0, 1.5)
         if pas == "off" or arch in core.physics.architectures.TDPA_ARCHITECTURES]
CASES += [("position-position", "wave", delay, 1.0) for delay in (0.0, 0.005)]


def _params(arch, pas, delay, scale, hand=SOFT_HAND):
    return core.SimParams().replace(architecture=arch, passivity=pas, delay_s=delay, position_scale=scale,
                                    force_scale=scale, **hand)


@pytest.mark.parametrize("arch,pas,delay,scale", CASES)
def test_a_set_params_that_changes_nothing_leaves_state_and_run_bit_identical(arch, pas, delay, scale):
    """A drag with a no-op set_params every millisecond (the same params, and an equal copy
    made by replace) gives the same bytes, state and samples, as the drag without them."""
    p = _params(arch, pas, delay, scale)
    ref = core.Simulation(p, "drag", buffer=DRAG)
    want = ref.step(DRAG).array()
    sim = core.Simulation(p, "drag", buffer=EVERY)
    got = []
    for i in range(DRAG // EVERY):
        got.append(sim.step(EVERY).array())
        before = sim.S.tobytes()
        if i % 2:
            sim.set_params()
        else:
            sim.set_params(sim.params.replace(y1=sim.params.controller.y1))
        assert sim.S.tobytes() == before, f"state changed by a no-op set_params at step {sim.steps}"
    got = np.hstack(got)
    assert ref.fault == sim.fault == ""
    assert np.array_equal(want, got)
    assert ref.S.tobytes() == sim.S.tobytes()


def test_four_channel_no_op_set_params_every_millisecond_does_not_run_the_slave_to_its_end_stop():
    """Before the fix each call kicked the acceleration estimates by (1 - exp(-g_a T)) v / T
    (17 m/s^2 at 0.57 m/s) and the soft hand's drag ran the slave onto its end stop."""
    p = core.SimParams().replace(architecture="four-channel", **SOFT_HAND)
    sim = core.Simulation(p, "drag", buffer=EVERY)
    x_s = []
    for _ in range(5000 // EVERY):
        x_s.append(sim.step(EVERY).x_s)
        sim.set_params()
    x_s = np.concatenate(x_s)
    assert sim.fault == ""
    assert p.slave.x_min_m + 0.01 < x_s.min() and x_s.max() < 0.03  # the drag is to 20 mm
    assert x_s[-1] == pytest.approx(0.02, abs=1e-3)


@pytest.mark.parametrize("arch", core.ARCHITECTURES)
def test_a_gain_change_touches_no_state(arch):
    """Mid-drag, y1 x 1.5 and w2 x 2: the state record is untouched (the commands then change
    by what the new gains give on the same errors, and only by that)."""
    sim = core.Simulation(_params(arch, "off", 0.0, 1.0), "drag")
    sim.step(1500)
    before = sim.S.tobytes()
    sim.set_params(y1=4500.0, w2=10.0)
    assert sim.S.tobytes() == before


@pytest.mark.parametrize("scale", [1.0, 1.5])
def test_four_channel_delay_on_and_off_does_not_kick_the_acceleration_estimates(scale):
    """Delay 0 -> 5 ms -> 0 -> 5 ms -> 0 mid-drag. The estimate a'[k] = a'[k-1] +
    (1 - exp(-g_a T)) (q[k] - a'[k-1]) differences the velocity read, q[k] = (v'[k] -
    v'[k-1]) / T: at each switch q stays within the accelerations it had just before (a
    delay switched on holds the reading, q = 0; switched off, the reading jumps from
    v(t - 5 ms) to v(t), and differencing that jump gave q ~ 50 times the acceleration)."""
    sim = core.Simulation(_params("four-channel", "off", 0.0, scale), "drag", buffer=1)
    lk = sim.record.link
    a = float(sim.P[0].derived.a_acc)

    def inputs(n):
        q = np.empty((n, 2))
        for i in range(n):
            prev = np.array([lk.acc_m, lk.acc_s])
            sim.step(1)
            q[i] = prev + (np.array([lk.acc_m, lk.acc_s]) - prev) / a
        return q

    inputs(1100)  # the drag under way
    for delay in (0.005, 0.0, 0.005, 0.0):
        before = inputs(100)
        sim.set_params(delay_s=delay)
        q = inputs(1)[0]
        usual = np.max(np.abs(before), axis=0)
        assert np.all(np.abs(q) <= 1.5 * usual), (delay, q, usual)
    assert sim.fault == ""


@pytest.mark.parametrize("arch", core.ARCHITECTURES)
def test_a_delay_switched_on_again_delivers_no_packet_left_from_the_last_time(arch):
    """0 -> 5 ms -> 0 -> 5 ms: without delay the kernel skips the channel, so the packets in
    flight when the delay went off must go with it; switched on again, each side holds
    the other's signals of the switch for the 5 ms (50 periods) the first new packet takes."""
    sim = core.Simulation(_params(arch, "off", 0.0, 1.0), "drag")
    lk, s = sim.record.link, sim.record
    sim.step(1100)
    for delay in (0.005, 0.0):
        sim.set_params(delay_s=delay)
        sim.step(30)  # 30 packets in flight when the delay goes off
    sim.set_params(delay_s=0.005)
    held = (float(lk.m2s.rx_x), float(lk.s2m.rx_x))
    assert held == (float(s.master.x_enc), float(s.slave.x_enc))
    for _ in range(50):
        sim.step(1)
        assert (lk.m2s.rx_x, lk.s2m.rx_x) == held  # nothing delivered for 50 periods
    sim.step(1)
    assert lk.m2s.rx_x != held[0] and sim.fault == ""
