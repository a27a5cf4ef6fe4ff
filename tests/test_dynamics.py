"""Closed-loop physics against closed-form results."""

import numpy as np
import pytest

import core
from core.analysis.linearize import fit_damped_sine, fit_real_modes
from core.physics.controller import error_roots


@pytest.mark.parametrize("mode", ["P", "PD"])
def test_position_error_decays_with_the_roots_of_eq_27(mode):
    # e_p'' = a_m - a_s = -(w1 e_p' + y1 e_p): the force terms cancel, exactly with ideal
    # observers; theirs lag, so the default's stiff hand (1000 N/m) shifts the fast root
    # by 7 % (PD) to 13 % (P), the soft hand by about 4 %.
    r = core.simulate("free", mode, duration=0.3, x_m0=0.01, x_s0=0.0, **core.physics.operators.SOFT_HAND)
    slow, fast = fit_real_modes(r.t, r.x_m - r.x_s).rates
    r1, r2 = error_roots(3000.0, 200.0)
    assert slow == pytest.approx(r1, rel=0.03)
    assert fast == pytest.approx(r2, rel=0.06)


SPRINGS = core.Scenario("springs", "spring", "hand", x_m0=0.04, x_s0=0.04)
# Both environments springs matching the design: hand 200 N/m = k_em, spring 100 N/m = k_es
SPRING_KW = dict(core.physics.operators.SOFT_HAND, hand_damping_Nspm=0.0, spring_stiffness_Npm=100.0)


def test_p_force_error_oscillates_undamped_as_eq_28_with_w2_zero():
    r = core.simulate(SPRINGS, "P", duration=3.0, **SPRING_KW)
    sigma, omega = fit_damped_sine(r.t[::20], (r.f_m + r.f_s)[::20]).rates
    assert omega == pytest.approx(np.sqrt(75.0), rel=0.03)
    assert abs(sigma) < 0.5  # the only damping is the observers' lag


def test_pd_force_error_decays_with_the_roots_of_eq_28():
    # A yank filter fast enough for 8 rad/s (Table I's is ~2 Hz wide, see the report).
    r = core.simulate(SPRINGS, "PD", duration=3.0, alpha=0.5, beta=0.01, gamma=1e-4, **SPRING_KW)
    sigma, omega = fit_damped_sine(r.t[::20], (r.f_m + r.f_s)[::20]).rates
    root = error_roots(75.0, 5.0)[0]
    assert sigma == pytest.approx(root.real, rel=0.15)
    assert omega == pytest.approx(root.imag, rel=0.03)


def test_dob_rejects_a_constant_disturbance():
    # 5 m/s^2 of gravity along the rail on both plants: 1.5 N each. With the DOB the hand
    # holds the master at its target with no force at all: the loop never feels it.
    kw = {"master.gravity_mps2": 5.0, "slave.gravity_mps2": 5.0}
    sim = core.Simulation(core.SimParams().replace(**kw), "free")
    sim.set_operator_target(0.0)
    sim.step(30_000)
    r = sim.step(10_000)
    assert np.max(np.abs(r.x_m)) < 5e-6 and np.max(np.abs(r.x_s)) < 5e-6
    assert np.max(np.abs(r.f_op)) < 0.01  # vs 3 N to hold both plants without a DOB
    # f_d of eq. (6) holds gravity's load force -m g; the DOB has it to 1 %
    # and the motor supplies the holding force (the DOB estimate of f_d, eq. 6), to 1 %
    assert np.mean(r.u_s) == pytest.approx(-0.3 * 5.0, rel=0.01)
    assert np.mean(r.u_m) == pytest.approx(-0.3 * 5.0, rel=0.01)
    assert abs(np.mean(r.f_s)) < 0.01  # identified gravity is not an external force (eq. 9)


def test_rfob_recovers_a_constant_external_force():
    r = core.simulate("wall", "PD", duration=3.0)
    last = slice(-5000, None)
    assert np.mean(r.f_s[last]) == pytest.approx(np.mean(r.f_env[last]), rel=0.01)
    assert np.mean(r.f_m[last]) == pytest.approx(-5.8, rel=0.01)  # the operator robot's push


def _friction_slope(r):
    """Least-squares slope of the slave's force estimate against its velocity [N s/m]."""
    moving = np.abs(r.v_s) > 0.005
    return np.polyfit(r.v_s[moving], r.f_s[moving], 1)[0]


def test_rfob_subtracts_identified_friction():
    # Free motion: the only force the RFOB can see is friction that was not identified.
    known = core.simulate("drag", "PD", duration=0.6, **{"slave.viscous_Nspm": 20.0,
                                                         "slave.viscous_n_Nspm": 20.0})
    unknown = core.simulate("drag", "PD", duration=0.6, **{"slave.viscous_Nspm": 20.0,
                                                           "slave.viscous_n_Nspm": 0.0})
    assert abs(_friction_slope(known)) < 1.0
    assert _friction_slope(unknown) == pytest.approx(20.0, rel=0.1)


def test_nail_depth_never_decreases_and_stops_when_home():
    # a soft wood (the old default, 20 N + 2000 N/m) that the scripted hammer drives home
    # in 7 s; the default's harder wood takes several strikes more (issue 23 item 6)
    p = core.SimParams().replace(nail_r0_N=20.0, nail_r1_Npm=2000.0)
    r = core.simulate("nail", "P", duration=7.0, params=p)
    d = r.nail_depth
    assert np.all(np.diff(d) >= 0.0)
    assert d[-1] == pytest.approx(p.environment.nail_length_m)
    home = np.argmax(d >= p.environment.nail_length_m)
    assert np.all(d[home:] == p.environment.nail_length_m)
    # after home, the hammer presses the wood: the face stays at the head
    assert r.x_s[-1] == pytest.approx(p.environment.nail_m + p.environment.nail_length_m, abs=2e-4)


def test_nail_only_moves_under_more_than_its_resistance():
    from core.physics.environments import nail_contact

    x_n, k, r0, r1, length = 0.05, 2e5, 20.0, 2000.0, 0.008
    # 10 N on the head (< R0): the nail holds
    f, d = nail_contact(x_n + 10.0 / k, 0.0, 0.0, x_n, k, 0.0, r0, r1, length, 5e5)
    assert (f, d) == (pytest.approx(10.0), 0.0)
    # 30 N worth of squeeze at depth 0: it advances until the force equals R0 + R1 depth
    f, d = nail_contact(x_n + 30.0 / k, 0.0, 0.0, x_n, k, 0.0, r0, r1, length, 5e5)
    assert d > 0 and f == pytest.approx(r0 + r1 * d)
    assert k * (x_n + 30.0 / k - x_n - d) == pytest.approx(f)
    # pulled back, it stays where it is
    f2, d2 = nail_contact(x_n, 0.0, d, x_n, k, 0.0, r0, r1, length, 5e5)
    assert (f2, d2) == (0.0, d)
    # a quasi-static 5.8 N push from rest on the head does not drive it
    sim = core.Simulation(core.SimParams(), core.Scenario("n", "nail", "constant", 0.05, 0.05))
    r = sim.step(20_000)
    assert r.nail_depth[-1] == 0.0
    assert np.mean(r.f_env[-5000:]) == pytest.approx(5.8, rel=0.02)


@pytest.mark.parametrize("scenario", list(core.SCENARIOS))
@pytest.mark.parametrize("mode", ["P", "PD"])
def test_every_scenario_stays_finite_for_5_s(scenario, mode):
    r = core.simulate(scenario, mode, duration=5.0)
    assert len(r) == 50_000 and r.fault == ""
    assert np.all(np.isfinite(r.array()))


def test_the_actuator_saturates_at_its_limit_and_the_plant_feels_only_that():
    # a 1 N limit on the master: the drag asks for more, so the command sits at the limit,
    # never beyond, and the master accelerates no faster than 1 N (+ the hand) allows; its
    # motor, which gives the free master its 4 kg feel, cannot hold the hand back as hard
    lim = 1.0
    soft = core.physics.operators.SOFT_HAND  # a hand that a 1 N motor can hold back noticeably
    r = core.simulate("drag", "PD", duration=0.4, **{"master.force_limit_N": lim}, **soft)
    free = core.simulate("drag", "PD", duration=0.4, **soft)
    assert np.max(np.abs(free.u_m)) > 2 * lim  # unsaturated, the drag needs more than the limit
    assert np.max(np.abs(r.u_m)) == lim and np.count_nonzero(np.abs(r.u_m) == lim) > 100
    m = core.SimParams().master.mass_kg
    acc = (r.v_m[200:] - r.v_m[:-200]) / 0.02  # over 20 ms: the encoder's counts averaged out
    hand = np.max(np.abs(r.f_op))
    assert np.max(np.abs(acc)) < 1.1 * (lim + hand) / m
    assert np.max(r.x_m[:2500]) > 1.1 * np.max(free.x_m[:2500])


def test_mode_switch_leaves_the_state_untouched():
    sim = core.Simulation(core.SimParams(), "wall")
    sim.step(3000)
    before = sim.snapshot()
    sim.set_force_control("P")
    assert np.array_equal(before, sim.S)
    a = sim.step(1)
    sim2 = core.Simulation(core.SimParams(), "wall")
    sim2.step(3000)
    b = sim2.step(1)
    # the first sample after the switch is the same (it depends on the state only) ...
    assert a.x_s[0] == b.x_s[0] and a.f_s[0] == b.f_s[0]
    # ... and P differs from PD only through w2 * e_y in the command
    assert a.u_s[0] != b.u_s[0]
    assert sim.force_control == "P"


def test_hand_drag_moves_master_then_slave():
    r = core.simulate("drag", "PD", duration=1.5)
    i = np.searchsorted(r.t, 0.1)
    assert abs(r.x_m[i]) < 1e-5
    assert r.x_m[-1] == pytest.approx(0.02, abs=5e-4)
    assert r.x_s[-1] == pytest.approx(r.x_m[-1], abs=5e-5)
    # the slave tracks the master all along (eq. 27's error stays small)
    assert np.max(np.abs(r.x_m - r.x_s)) < 5e-4


def test_simulation_reset_restores_the_nail():
    sim = core.Simulation(core.SimParams(), "nail")
    sim.step(30_000)
    assert sim.nail_depth > 0
    sim.reset()
    assert sim.nail_depth == 0 and sim.t == 0.0
