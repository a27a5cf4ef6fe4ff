"""Bilateral architectures (core.physics.architectures), scaling, and the delay analysis of their
contact loops (core.analysis.delay_analysis) against the nonlinear simulation."""

import numpy as np
import pytest

import core
from core.analysis import delay_analysis as DA
from core.analysis.linearize import equilibrium, jacobian
from core.physics.controller import desired_accelerations, scaled_sigmas
from core.physics.operators import SOFT_HAND  # the hand these were built on

TAIL = 10_000  # the last second at 10 kHz


def tail(x, n=TAIL):
    return float(np.mean(x[-n:]))


@pytest.mark.parametrize("arch", core.ARCHITECTURES)
def test_every_architecture_reflects_the_contact_force_without_delay(arch):
    r = core.simulate("spring", duration=3.0, architecture=arch, **SOFT_HAND)
    assert r.fault == ""
    f_s = tail(r.f_s)
    assert f_s > 1.0  # pressing the spring
    assert tail(r.f_m) == pytest.approx(-f_s, rel=0.01)  # action = reaction
    assert tail(r.f_env) == pytest.approx(f_s, rel=0.01)  # and the RFOB reads the true force
    gap = tail(r.x_m) - tail(r.x_s)
    if arch == "position-position":
        # no force sensing: the coupling spring m_n y1 / 2 carries the force, so it stretches
        assert gap == pytest.approx(f_s / (0.5 * 0.3 * 3000.0), rel=0.01)
    else:
        assert abs(gap) < 2e-6


@pytest.mark.parametrize("arch,ap,af", [("acceleration", 2.0, 2.0), ("acceleration", 1.5, 3.0),
                                         ("force-position", 0.8, 1.5), ("four-channel", 2.0, 2.0),
                                         ("four-channel", 1.5, 3.0)])
def test_a_scaled_system_tracks_the_scaled_references(arch, ap, af):
    """The slave follows position_scale x_m and the operator feels force_scale times the
    slave's force, in steady contact with the spring."""
    r = core.simulate("spring", duration=6.0, architecture=arch, position_scale=ap, force_scale=af,
                      **SOFT_HAND)
    n = 2 * TAIL
    assert r.fault == "" and tail(r.f_s, n) > 1.0
    assert tail(r.x_s, n) == pytest.approx(ap * tail(r.x_m, n), rel=2e-3)
    assert tail(r.f_m, n) == pytest.approx(-af * tail(r.f_s, n), rel=0.01)


def test_scaled_position_position_reflects_the_scaled_force():
    r = core.simulate("spring", duration=3.0, architecture="position-position", position_scale=2.0,
                      force_scale=2.0, **SOFT_HAND)
    assert tail(r.f_m) == pytest.approx(-2.0 * tail(r.f_s), rel=0.01)


def test_scaled_sigmas_give_eqs_27_28_for_the_scaled_errors():
    """With A = [[alpha_p, -1], [k_em, alpha_f k_es]] (eq. 21 for e_p = alpha_p x_m - x_s,
    e_f = f_m + alpha_f f_s), the master's and slave's laws in their own frames give
    A x_des = -W e' - Y e."""
    rng = np.random.default_rng(4)
    for _ in range(100):
        ap, af = rng.uniform(0.1, 10.0, 2)
        k_es, k_em = rng.uniform(1.0, 1e4, 2)
        y1, w1, y2, w2 = rng.uniform(0.1, 5000.0, 4)
        e_p, e_v, e_f, e_y = rng.normal(size=4) * [0.01, 0.1, 5.0, 100.0]
        s1, s2, s3m, s3s = scaled_sigmas(k_es, k_em, ap * af)
        # the master sees e_p / alpha_p and e_f; the slave e_p and e_f / alpha_f
        a_m = desired_accelerations(e_p / ap, e_v / ap, e_f, e_y, y1, w1, y2, w2, s1, s2, s3m)[0]
        a_s = desired_accelerations(e_p, e_v, e_f / af, e_y / af, y1, w1, y2, w2, s1, s2, s3s)[1]
        A = np.array([[ap, -1.0], [k_em, af * k_es]])
        assert A @ [a_m, a_s] == pytest.approx([-w1 * e_v - y1 * e_p, -w2 * e_y - y2 * e_f], rel=1e-9)
    assert scaled_sigmas(100.0, 200.0) == core.ControllerParams().sigmas + (1.0 / 300.0,)


@pytest.mark.parametrize("arch", core.ARCHITECTURES[1:])
def test_switching_architecture_live_leaves_the_plants_alone_and_runs_on(arch):
    sim = core.Simulation(core.SimParams().replace(**SOFT_HAND), "drag")
    sim.step(2000)  # mid-drag
    before = sim.snapshot()
    sim.set_params(architecture=arch)
    for side in ("master", "slave", "robot"):
        assert before[0][side].tobytes() == sim.S[0][side].tobytes()
    r = sim.step(15_000)
    assert r.fault == ""
    assert r.x_s[-1] == pytest.approx(0.02, abs=1e-3)  # it finishes the drag
    back = sim.snapshot()
    sim.set_params(architecture="acceleration")
    assert back[0]["slave"].tobytes() == sim.S[0]["slave"].tobytes()


def test_four_channel_hides_the_devices_mass_the_others_do_not():
    """Lawrence's transparency gains cancel the devices' own inertia (below g_a): a quick
    drag costs the hand less force than with position-position's bare 0.6 kg or the
    acceleration scheme's 4 kg virtual master (1 / (sigma3 y2))."""
    peak = {a: float(np.max(np.abs(core.simulate("drag", duration=0.6, architecture=a, **SOFT_HAND).f_op)))
            for a in ("four-channel", "position-position", "acceleration")}
    assert peak["four-channel"] < 0.97 * peak["position-position"] < peak["acceleration"]


@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_four_channel_holds_the_steel_wall_without_delay(scale):
    """The local force feedback split (core.physics.architectures) counts each force once in the
    devices' common motion; Lawrence's plain C_2 = C_3 = 1 rings against the wall when
    position and force are scaled by 2."""
    r = core.simulate("wall", duration=3.0, architecture="four-channel", position_scale=scale,
                      force_scale=scale)
    assert r.fault == "" and np.std(r.f_s[-TAIL:]) < 0.3
    assert tail(r.f_m) == pytest.approx(-scale * tail(r.f_s), rel=0.02)


def test_broken_loop_closed_without_delay_is_the_kernels_own_jacobian():
    """Closing the broken channel with r = s (A + B C, D = 0) must give the modes of the
    delay-free kernel linearised directly (core.analysis.linearize)."""
    p = core.SimParams().replace(**SOFT_HAND)
    loop = DA.broken_loop(p, "spring")
    assert loop.converged and np.all(loop.D == 0.0)
    closed = loop.A + loop.B @ loop.C
    sim = core.Simulation(p.replace(**DA.NO_QUANT), "spring")
    sim.step(20_000)
    eq = equilibrium(sim.S, sim.P)
    assert eq.converged
    J, idx = jacobian(eq.state, sim.P)
    assert loop.fields == core.analysis.linearize.memory_fields(sim.P)  # the same states, in order
    # entry by entry, relative to each column's scale (central differences agree to ~1e-8)
    assert np.max(np.abs(closed - J) / (np.abs(J).max(axis=0) + 1e-12)) < 1e-5
    # and the delay shows: with one period each way the loop is another one
    assert np.max(np.abs(loop.A - J)) > 1.0


def test_critical_delay_of_the_wall_contact_linear_and_nonlinear_agree():
    """The paper's scheme against the steel wall: the exact discrete characteristic
    equation and the tapped nonlinear simulation give the same critical delay within
    a few control periods."""
    p = core.SimParams()
    cd = DA.linear_critical_delay(DA.broken_loop(p, "wall"))
    assert cd.verified and cd.roots_below == 0 and cd.roots_at > 0
    assert 20 < cd.d_int < 100  # a few ms
    nl = DA.nonlinear_critical_delay(p, "wall", d_max=200)
    assert nl.stable >= 0 and nl.unstable > 0
    assert abs(nl.unstable - cd.d_int) <= max(3, 0.1 * cd.d_int)
    # and the crossing frequency is the contact mode's
    assert 30.0 < cd.omega_radps < 300.0


def test_position_position_spring_contact_is_stable_for_every_delay():
    cd = DA.linear_critical_delay(DA.broken_loop(core.SimParams().replace(architecture="position-position"),
                                                 "spring"))
    assert cd.verified and cd.d_int == -1 and cd.peak_gain < 1.0
