"""Passivity across the delayed channel (core.passivity): the observers, TDPA, wave variables."""

import numpy as np
import pytest

import core
from core.operators import SOFT_HAND  # the hand these were built on
from core.passivity import TOLERANCE_J

T = 1e-4


def run_chunks(p, scenario, seconds, chunk=100):
    """Step in chunks; returns (result of the last second, min over chunk ends of the wave
    channel's energy, the simulation)."""
    sim = core.Simulation(p, scenario)
    e_min = np.inf
    parts = []
    for _ in range(int(round(seconds / (chunk * T)))):
        parts.append(sim.step(chunk).array())
        e_min = min(e_min, float(sim.record.link.e_wave))
    data = np.hstack(parts)
    return core.Result.from_array(data), e_min, sim


def test_the_master_observer_counts_the_hands_work():
    """At rest after pressing the spring, what the master port's observer took in net is
    the work the hand did on the master, sum f_op v_m T (estimates against truth: 5 %)."""
    sim = core.Simulation(core.SimParams().replace(**SOFT_HAND), "spring")
    r = sim.step(30_000)
    lk = sim.record.link
    work = float(np.sum(r.f_op * r.v_m) * T)
    assert work > 0.02
    assert lk.e_in_m - lk.e_out_m == pytest.approx(work, rel=0.05)


def test_tdpa_holds_the_wall_contact_that_the_delay_makes_oscillate():
    """20 ms each way against the steel wall: the paper's scheme oscillates and its
    observer shows the energy it generates; with TDPA the motion settles and the
    observers never read below the controller's tolerance. The price: the slave presses
    harder than the operator feels (the damper holds the master back)."""
    p = core.SimParams().replace(delay_s=0.02)
    plain = core.simulate("wall", duration=4.0, params=p)
    tdpa = core.simulate("wall", duration=4.0, params=p.replace(passivity="tdpa"))
    late = slice(-10_000, None)
    assert plain.fault == "" and tdpa.fault == ""
    assert np.std(plain.f_s[late]) > 2.0  # a limit cycle
    assert plain.channel_energy.min() < -0.05  # the observer sees it generating energy
    assert np.std(tdpa.f_s[late]) < 0.3 and np.max(np.abs(tdpa.v_s[late])) < 0.01  # settled
    assert tdpa.channel_energy.min() >= -TOLERANCE_J
    assert np.max(tdpa.x_s) < 0.032 and np.max(tdpa.x_m) < 0.05  # bounded
    err = abs(np.mean(tdpa.f_m[late] + tdpa.f_s[late]))
    assert err > 0.5  # transparency is what it costs


def test_tdpa_switched_on_live_starts_from_zero_energy():
    sim = core.Simulation(core.SimParams().replace(delay_s=0.02), "wall")
    sim.step(5000)
    assert sim.record.link.e_in_m > 0.0
    sim.set_params(passivity="tdpa")
    lk = sim.record.link
    assert lk.e_in_m == lk.e_out_m == lk.e_in_s == lk.e_out_s == 0.0
    assert not np.any(lk.m2s.ring[:, core.channel.E]) and not np.any(lk.s2m.ring[:, core.channel.E])
    assert sim.step(10_000).channel_energy.min() >= -TOLERANCE_J


@pytest.mark.parametrize("scenario", ["spring", "wall"])
def test_wave_channel_is_passive_for_any_constant_delay(scenario):
    """position-position with wave variables: the channel's energy sum T (F_m v_m - F_s v_sd)
    never goes negative, whatever the delay, and the motion stays bounded."""
    for d in (0.0, 0.01, 0.05, 0.2, 0.5):
        p = core.SimParams().replace(architecture="position-position", passivity="wave", delay_s=d,
                                     **SOFT_HAND)
        r, e_min, _ = run_chunks(p, scenario, 3.0)
        assert r.fault == "", d
        assert e_min >= -1e-12, d
        # within the travel (the operator robot may push the master onto its end stop)
        assert np.max(np.abs(r.x_m)) < 0.16 and np.max(np.abs(r.v_s)) < 1.0, d


def test_wave_variables_let_the_positions_drift_apart_with_delay():
    """The known price of wave variables: the slave tracks the integral of velocity waves,
    so under the operator robot's push the master ends further from the slave, the
    longer the delay."""
    drift = []
    for d in (0.0, 0.1, 0.3):
        p = core.SimParams().replace(architecture="position-position", passivity="wave", delay_s=d)
        r = core.simulate("wall", duration=4.0, params=p)
        drift.append(float(np.mean(r.x_m[-1000:] - r.x_s[-1000:])))
    assert drift[0] < drift[1] < drift[2]
    assert drift[2] - drift[0] > 0.02


def test_wave_mode_is_refused_where_it_does_not_apply():
    with pytest.raises(ValueError, match=r"passivity='wave' with architecture='acceleration'"):
        core.SimParams().replace(passivity="wave")
    with pytest.raises(ValueError, match="force-position"):
        core.SimParams().replace(passivity="wave", architecture="force-position")
    with pytest.raises(ValueError, match="both scales 1"):
        core.SimParams().replace(passivity="wave", architecture="position-position", position_scale=2.0)
    with pytest.raises(ValueError, match="passivity"):
        core.SimParams().replace(passivity="magic")


def test_switching_wave_on_live_starts_the_waves_at_rest():
    p = core.SimParams().replace(architecture="position-position", delay_s=0.05)
    sim = core.Simulation(p, "drag")
    sim.step(3000)
    slave = sim.S[0]["slave"].tobytes()
    sim.set_params(passivity="wave")
    assert sim.S[0]["slave"].tobytes() == slave
    assert sim.record.link.x_sd == sim.record.slave.x_enc
    r = sim.step(20_000)
    assert r.fault == "" and abs(r.x_s[-1] - 0.02) < 5e-3  # wave drift: a few mm


def test_tdpa_limit_stops_only_motion_against_the_external_force():
    """core.passivity.limit while the observer is negative: with the operator pushing in
    +x (f < 0), a command that would move the device back (below c_stop) is raised to
    c_stop; one that moves it on with the push is left alone; so is anything once the
    observer is positive again."""
    from core.passivity import limit

    c_stop = -2.0  # the command that stops the device within the period
    assert limit(-5.0, c_stop, -5.8, -1e-3) == c_stop  # would move against the push
    assert limit(3.0, c_stop, -5.8, -1e-3) == 3.0  # moves with it: energy flows in
    assert limit(5.0, c_stop, 5.8, -1e-3) == c_stop  # mirror image
    assert limit(-7.0, c_stop, 5.8, -1e-3) == -7.0
    assert limit(-5.0, c_stop, -5.8, 1e-3) == -5.0  # passive so far: untouched


def test_tdpa_observer_does_not_drain_while_the_contact_rests():
    """The README's three clicks: the wall, the 5.8 N force source, 20 ms, then TDPA. Once
    the ringing has stopped the observer must stay where it is: the encoder's dither
    moves energy back and forth, which must not count as output every other sample."""
    sim = core.Simulation(core.SimParams(), "wall")
    sim.set_operator("constant")
    sim.step(20_000)
    sim.set_params(delay_s=0.02)
    assert np.std(sim.step(30_000).f_s[-10_000:]) > 2.0  # it rings
    sim.set_params(passivity="tdpa")
    settle = sim.step(20_000)
    assert np.std(settle.f_s[-5000:]) < 0.1
    w0 = settle.channel_energy[-1]
    rest = sim.step(100_000)  # 10 s at rest against the wall
    assert rest.channel_energy.min() >= -TOLERANCE_J
    assert abs(rest.channel_energy[-1] - w0) < 1e-4


@pytest.mark.parametrize("arch,scenario", [(a, s) for a in core.ARCHITECTURES for s in ("spring", "wall")
                                           if (a, s) != ("force-position", "wall")])
def test_tdpa_observers_stay_within_tolerance_at_100_ms(arch, scenario):
    """Every architecture with TDPA at 100 ms each way, except force-position against the
    wall: its force-display master, flung by the stiff operator robot, moves faster than
    the RFOB can follow, and its observer reads tens of mJ below zero (docs/results)."""
    r = core.simulate(scenario, duration=4.0, architecture=arch, delay_s=0.1, passivity="tdpa", **SOFT_HAND)
    assert r.fault == "" and r.channel_energy.min() >= -TOLERANCE_J
