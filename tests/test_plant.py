"""core.physics.plant: eq. (1)'s motor, its friction, end stops, encoder and velocity estimate."""

import math

import numpy as np
import pytest

import core
from core.physics.plant import (
    COULOMB_V_EPS,
    acceleration,
    encoder,
    end_stop_force,
    friction,
    motor_force,
    pseudo_derivative,
)
from core.records import PLANT_STATE, plant_record


def test_friction_is_viscous_plus_regularised_coulomb():
    assert friction(0.1, 2.0, 0.0) == pytest.approx(0.2)
    assert friction(0.1, 0.0, 1.5) == pytest.approx(1.5 * math.tanh(0.1 / COULOMB_V_EPS))
    assert friction(-0.1, 2.0, 1.5) == pytest.approx(-friction(0.1, 2.0, 1.5))


def test_end_stops_push_back_and_never_pull():
    assert end_stop_force(0.16, 0.0, -0.05, 0.15, 1e5, 50.0) == pytest.approx(1e3)
    assert end_stop_force(-0.06, 0.0, -0.05, 0.15, 1e5, 50.0) == pytest.approx(-1e3)
    assert end_stop_force(0.1, 5.0, -0.05, 0.15, 1e5, 50.0) == 0.0
    assert end_stop_force(0.151, -10.0, -0.05, 0.15, 1e5, 50.0) == 0.0  # leaving fast: no pull


def test_acceleration_is_eq_1_with_the_load_force_of_eq_6():
    pp = plant_record(core.PlantParams(mass_kg=0.5, viscous_Nspm=2.0, gravity_mps2=1.0))[0]
    # (u - (b v - m g + f_e)) / m
    assert acceleration(0.0, 0.3, 4.0, 1.0, pp) == pytest.approx((4.0 - (0.6 - 0.5 + 1.0)) / 0.5)


def test_the_encoder_counts_whole_steps_below_x():
    assert encoder(1.2e-6, 5e-7) == pytest.approx(1e-6)
    assert encoder(-1e-7, 5e-7) == pytest.approx(-5e-7)


def test_the_pseudo_derivative_tracks_a_ramp_after_its_lag():
    T, g = 1e-4, 2000.0
    a = math.exp(-g * T)
    v, x_prev = 0.0, 0.0
    for k in range(1, 200):
        x = 0.05 * k * T  # 50 mm/s
        v = pseudo_derivative(v, x, x_prev, 1.0 / T, a)
        x_prev = x
    assert v == pytest.approx(0.05, rel=1e-9)


def test_the_motor_saturates_and_the_true_force_constant_scales_it():
    pp = plant_record(core.PlantParams(force_constant_NpA=11.0))[0]
    ps = np.zeros(1, PLANT_STATE).view(np.recarray)[0]
    ps.f_dis = 1.0
    assert motor_force(ps, pp, 10.0) == pytest.approx((0.3 * 10.0 + 1.0) * 1.1)  # eq. (8)
    assert ps.u == pytest.approx(4.0)
    assert motor_force(ps, pp, 1e3) == pytest.approx(10.0 * 1.1) and ps.u == 10.0
    assert motor_force(ps, pp, -1e3) == pytest.approx(-11.0) and ps.u == -10.0


def test_the_recorded_command_never_exceeds_the_limit_in_a_hard_impact():
    r = core.simulate("nail", "P", duration=2.0)
    assert np.max(np.abs(r.u_s)) == 10.0  # the hammer saturates its motor, and no more
