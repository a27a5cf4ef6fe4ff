"""Passivity across the delayed channel (core.physics.passivity): the observers, TDPA, wave variables."""

import numpy as np
import pytest

import core
from core.physics.operators import SOFT_HAND  # the hand these were built on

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


def _observers_from_samples(r, p, delay_steps):
    """min(W_m, W_s) recomputed from a run's samples (passivity off, so the recorded motor
    commands are the ones the observer saw), written from core.physics.passivity's equations:
    P = -(u - b_n v - F_c,n tanh(v / 1 mm/s) + m_n g) v at each motor, split into E_in and
    E_out in runs gathered to the quantum, E_in received D + 1 periods late (what a side
    sends or hands over in period k is its energy counted up to period k - 1)."""
    from core.physics.passivity import ENERGY_QUANTUM_J as q

    def books(u, v, dev):
        ein, eout, pend = np.zeros(len(u)), np.zeros(len(u)), np.zeros(len(u))
        a = b = c = 0.0
        for i in range(len(u)):
            c += -T * (u[i] - (dev.viscous_n_Nspm * v[i] + dev.coulomb_n_N * np.tanh(v[i] / 1e-3)
                               - dev.mass_n_kg * dev.gravity_mps2)) * v[i]
            if c > q:
                a, c = a + c, 0.0
            elif c < -q:
                b, c = b - c, 0.0
            ein[i], eout[i], pend[i] = a, b, c
        return ein, eout, pend

    im, om, pm = books(r.u_m, r.v_m, p.master)
    is_, os_, ps = books(r.u_s, r.v_s, p.slave)
    lag = delay_steps + 1

    def late(e):
        return np.concatenate([np.zeros(lag), e[:len(e) - lag]])

    return np.minimum(late(is_) - om + pm, late(im) - os_ + ps)


@pytest.mark.parametrize("delay_s", [0.0, 0.02])
def test_the_observers_integrate_each_motors_power_as_the_equations_say(delay_s):
    """Recomputed from the samples, independently, the recorded channel_energy is the
    energy-reference observer of core.physics.passivity, sample for sample."""
    p = core.SimParams().replace(delay_s=delay_s)
    r = core.simulate("wall", duration=1.5, params=p)
    w = _observers_from_samples(r, p, int(round(delay_s / T)))
    assert np.max(np.abs(w - r.channel_energy)) < 1e-9


def _tdpa_figures(r, limit_N, F=5.8):
    """The issue's figures of one wall run: lowest observer, share of samples below zero
    after the impact, share of the last second with the slave's command at its limit, and
    the force tracking error |mean(f_m + f_s)| / F over the last second."""
    late = slice(-10_000, None)
    impact = int(np.argmax(r.f_env > 0.1))
    return {"min_W": float(r.channel_energy.min()),
            "below": float(np.mean(r.channel_energy[impact:] < 0.0)),
            "at_limit": float(np.mean(np.abs(r.u_s[late]) >= limit_N - 1e-9)),
            "error": float(abs(np.mean(r.f_m[late] + r.f_s[late])) / F)}


@pytest.mark.parametrize("limit_N", [10.0, 40.0])
def test_tdpa_dissipates_the_delays_energy_without_holding_the_wall_contact(limit_N):
    """20 ms each way against the steel wall, the 5.8 N operator robot: the paper's scheme
    rings and its observers read far below zero; with TDPA the observer comes back to zero
    at once (below zero in at most 5 % of the samples after the impact, never by more than
    round-off), the slave's command stays off its actuator limit and the wall feels the
    operator's force within 25 %: the controller dissipates the deficit, it does not hold
    the device (the brake it replaced left the slave at its 10 N limit, 72 % off, and at
    17 N with 40 N motors)."""
    p = core.SimParams().replace(delay_s=0.02, **{"slave.force_limit_N": limit_N,
                                                  "master.force_limit_N": limit_N})
    plain = core.simulate("wall", duration=4.0, params=p)
    tdpa = core.simulate("wall", duration=8.0, params=p.replace(passivity="tdpa"))
    assert plain.fault == "" and tdpa.fault == ""
    assert np.std(plain.f_s[-10_000:]) > 2.0 and plain.channel_energy.min() < -0.05
    f = _tdpa_figures(tdpa, limit_N)
    assert f["min_W"] >= -1e-12, f
    assert f["below"] <= 0.05, f
    assert f["at_limit"] <= 0.05, f
    assert f["error"] < 0.25, f
    assert np.std(tdpa.f_s[-10_000:]) < 0.1 * np.std(plain.f_s[-10_000:])


@pytest.mark.parametrize("arch", core.physics.architectures.TDPA_ARCHITECTURES)
@pytest.mark.parametrize("scenario", ["spring", "drag"])
def test_tdpa_leaves_the_hand_pressed_spring_and_the_drag_where_they_would_settle(arch, scenario):
    """Every architecture TDPA applies to, 20 ms each way, the soft hand: the observers
    stay at or above zero and the run ends where it ends without TDPA (the controller
    acts only on the delay's excess energy)."""
    p = core.SimParams().replace(delay_s=0.02, architecture=arch, **SOFT_HAND)
    off = core.simulate(scenario, duration=8.0, params=p)
    on = core.simulate(scenario, duration=8.0, params=p.replace(passivity="tdpa"))
    assert on.fault == ""
    assert on.channel_energy.min() >= -1e-12 and np.mean(on.channel_energy < 0.0) <= 0.05
    assert abs(on.x_s[-1] - off.x_s[-1]) < 5e-4 and abs(on.x_m[-1] - off.x_m[-1]) < 5e-4
    assert np.max(np.abs(on.u_s[-10_000:])) < p.slave.force_limit_N


def test_tdpa_is_refused_for_force_position_with_the_reason():
    with pytest.raises(ValueError, match=r"passivity='tdpa' with architecture='force-position'.*free motion"):
        core.SimParams().replace(passivity="tdpa", architecture="force-position")


def test_the_passivity_controller_is_a_damper_that_takes_out_exactly_the_deficit():
    """core.physics.passivity.damper (Hannaford and Ryu 2002, eqs. 11-13): nothing while the observer
    is non-negative or the device is at rest; otherwise u' = u - alpha v with
    alpha = -W / (T v^2), crediting T alpha v^2 = -W; clipped at the actuator's limit it
    credits only what the clipped force took out."""
    from core.physics.passivity import damper

    assert damper(3.0, 0.01, 0.0, T, 10.0) == (3.0, 0.0)
    assert damper(3.0, 0.0, -1e-3, T, 10.0) == (3.0, 0.0)  # at rest: never forced
    W, v, u = -2e-7, 0.01, 3.0
    out, credit = damper(u, v, W, T, 10.0)
    alpha = -W / (T * v * v)
    assert out == pytest.approx(u - alpha * v, rel=1e-12)
    assert credit == pytest.approx(-W, rel=1e-12) and credit == pytest.approx(T * alpha * v * v, rel=1e-12)
    out, credit = damper(u, -v, W, T, 10.0)  # moving the other way: the damper pushes back
    assert out == pytest.approx(u + alpha * v, rel=1e-12) and credit == pytest.approx(-W, rel=1e-12)
    out, credit = damper(9.0, -0.001, -1e-3, T, 10.0)  # would need 10,000 N: clipped
    assert out == 10.0 and credit == pytest.approx(T * (9.0 - 10.0) * -0.001) and 0.0 < credit < 1e-3


def test_tdpa_switched_on_live_starts_from_zero_energy():
    sim = core.Simulation(core.SimParams().replace(delay_s=0.02), "wall")
    sim.step(5000)
    assert sim.record.link.e_in_m > 0.0
    sim.set_params(passivity="tdpa")
    lk = sim.record.link
    assert lk.e_in_m == lk.e_out_m == lk.e_in_s == lk.e_out_s == lk.e_pc_m == lk.e_pc_s == 0.0
    E = core.physics.channel.E
    assert not np.any(lk.m2s.ring[:, E]) and not np.any(lk.s2m.ring[:, E])
    assert sim.step(10_000).channel_energy.min() >= -1e-12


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


def test_tdpa_switched_on_live_quiets_the_ringing_wall_for_good():
    """The README's three clicks: the wall, the 5.8 N force source, 20 ms, then TDPA while
    it rings. Over the 10 s that follow the observer never reads below zero, the ringing
    stays below a fifth of what it was on average (below 0.3 of it in every second), and
    the wall feels the operator's force within 25 %. What remains is the controller's own
    ripple, in bursts: it cancels the motor's push in the periods where the master would
    give out energy it has not got."""
    sim = core.Simulation(core.SimParams(), "wall")
    sim.set_operator("constant")
    sim.step(20_000)
    sim.set_params(delay_s=0.02)
    ringing = float(np.std(sim.step(30_000).f_s[-10_000:]))
    assert ringing > 2.0
    sim.set_params(passivity="tdpa")
    sim.step(30_000)
    ripple = []
    for _ in range(10):
        r = sim.step(10_000)
        assert r.channel_energy.min() >= -1e-12
        assert abs(np.mean(r.f_env) - 5.8) < 0.25 * 5.8
        ripple.append(np.std(r.f_s))
    assert max(ripple) < 0.3 * ringing and np.mean(ripple) < 0.2 * ringing


@pytest.mark.parametrize("arch,scenario", [(a, s) for a in core.physics.architectures.TDPA_ARCHITECTURES
                                           for s in ("spring", "wall")])
def test_tdpa_observers_stay_within_tolerance_at_100_ms(arch, scenario):
    """Every architecture TDPA applies to, at 100 ms each way: no fault, and the observers
    never read below zero by more than round-off."""
    r = core.simulate(scenario, duration=4.0, architecture=arch, delay_s=0.1, passivity="tdpa", **SOFT_HAND)
    assert r.fault == "" and r.channel_energy.min() >= -1e-12
