"""core.physics.operators: the hand, the hammering script, the force source and the operator robot."""

import math

import numpy as np
import pytest

import core
from core.analysis.linearize import fit_damped_sine
from core.physics.operators import hammer_target, hand_force


def test_the_hand_is_a_spring_damper_limited_to_its_force():
    assert hand_force(0.01, 0.0, 0.0, 200.0, 20.0, 20.0) == pytest.approx(2.0)
    assert hand_force(0.0, 0.0, 0.1, 200.0, 20.0, 20.0) == pytest.approx(-2.0)
    assert hand_force(1.0, 0.0, 0.0, 200.0, 20.0, 20.0) == 20.0
    assert hand_force(-1.0, 0.0, 0.0, 200.0, 20.0, 20.0) == -20.0


def test_the_hammering_script_swings_a_raised_cosine_then_pushes():
    back, strike, period, dur, push = 0.0, 0.08, 0.8, 5.0, 0.07
    assert hammer_target(0.9, 1.0, period, back, strike, dur, push) == back  # before it starts
    assert hammer_target(1.0, 1.0, period, back, strike, dur, push) == pytest.approx(back)
    assert hammer_target(1.4, 1.0, period, back, strike, dur, push) == pytest.approx(strike)
    assert hammer_target(1.2, 1.0, period, back, strike, dur, push) == pytest.approx(0.04)
    assert hammer_target(6.0, 1.0, period, back, strike, dur, push) == push


def test_the_force_source_pushes_its_force_from_the_first_sample():
    r = core.simulate("wall", "PD", duration=0.01, operator="constant")
    assert np.all(r.f_op == core.OperatorParams().constant_force_N)


def test_the_operator_robot_holds_its_force_through_the_link():
    r = core.simulate("wall", "PD", duration=3.0)  # the wall scenario's operator
    assert r.f_op[0] == 0.0  # the link starts relaxed
    assert np.mean(r.f_op[-5000:]) == pytest.approx(5.8, rel=0.005)
    assert np.mean(r.f_env[-5000:]) == pytest.approx(5.8, rel=0.01)  # and the wall gets it


def test_the_robot_force_loop_has_the_closed_form_roots():
    """Master pinned (1 t of it): m s^2 + K_f d_l s + K_f k_l = 0 (observers ideal)."""
    p = core.SimParams().replace(**{"master.mass_kg": 1e3, "master.mass_n_kg": 1e3})
    r = core.Simulation(p, "free", operator="robot").step(1500)
    o, m = p.operator, p.robot.mass_n_kg
    wn = math.sqrt(o.robot_force_gain * o.robot_link_stiffness_Npm / m)
    zeta = o.robot_force_gain * o.robot_link_damping_Nspm / (2 * math.sqrt(m * o.robot_force_gain
                                                                           * o.robot_link_stiffness_Npm))
    fit = fit_damped_sine(r.t[10:], r.f_op[10:], sigma_range=(-200, 0), omega_range=(50, 600))
    assert fit.converged
    sigma, omega = fit.rates
    assert sigma == pytest.approx(-zeta * wn, rel=0.02)
    assert omega == pytest.approx(wn * math.sqrt(1 - zeta * zeta), rel=0.02)


def test_coupling_the_robot_mid_run_causes_no_jump():
    sim = core.Simulation(core.SimParams(), "drag")
    sim.step(3000)  # the master moving toward its 20 mm target
    v = sim.record.master.v
    assert abs(v) > 1e-3
    sim.set_operator("robot")
    assert sim.record.robot.x == sim.record.master.x and sim.record.robot.v == v
    r = sim.step(1)
    assert abs(r.f_op[0]) < 1e-9  # relaxed link, moving together
    r = sim.step(2000)
    # a P force loop that must also accelerate its own 0.3 kg with the master falls short
    # by m_r a_m / K_f: what it holds is F_ref - m_r a_m (K_f = 1)
    a_m = np.mean(np.gradient(r.v_m, r.t)[-500:])
    assert a_m > 0.5
    assert np.mean(r.f_op[-500:]) == pytest.approx(5.8 - 0.3 * a_m, rel=0.01)


def test_a_position_controlled_robot_follows_the_hand_target():
    kw = dict(robot_force_gain=0.0, robot_position_gain_ps2=2500.0, robot_velocity_gain_ps=100.0)
    sim = core.Simulation(core.SimParams().replace(**kw), "free", operator="robot")
    sim.set_operator_target(0.02)
    sim.step(20_000)
    assert sim.record.robot.x == pytest.approx(0.02, abs=2e-4)
    assert sim.record.master.x == pytest.approx(0.02, abs=5e-4)  # dragged along by the link
