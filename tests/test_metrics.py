"""Metrics against signals whose figures are known in closed form."""

import numpy as np
import pytest

from core import metrics


def test_settling_time_of_a_first_order_step():
    t = np.arange(0, 2, 1e-4)
    tau = 0.1
    y = 1 - np.exp(-t / tau)
    # inside 2 % of the final value after tau ln(50)
    assert metrics.settling_time(t, y, band=0.02, final=1.0) == pytest.approx(tau * np.log(50), abs=2e-4)


def test_settling_time_of_an_excursion_that_returns_to_zero():
    t = np.arange(0, 3, 1e-4)
    y = t * np.exp(-t / 0.1)  # starts and ends at 0, peak 0.1/e at t = 0.1
    ts = metrics.settling_time(t, y, band=0.05, final=0.0)
    # inside 5 % of the peak from then on
    assert np.all(np.abs(y[t >= ts]) <= 0.05 * y.max() + 1e-15)
    assert np.abs(y[t >= ts - 1e-3]).max() > 0.05 * y.max()


def test_settling_time_against_a_given_scale():
    # an excursion that decays from 1 to 0: within 5 % of a peak of 1 after ln(20) tau
    t = np.arange(0, 2, 1e-4)
    tau = 0.1
    y = np.exp(-t / tau)
    ts = metrics.settling_time(t, y, band=0.05, final=0.0, scale=1.0)
    assert ts == pytest.approx(tau * np.log(20), abs=2e-4)
    # the same band taken relative to twice the peak is reached a time tau ln 2 earlier
    ts = metrics.settling_time(t, y, band=0.05, final=0.0, scale=2.0)
    assert ts == pytest.approx(tau * np.log(10), abs=2e-4)


def test_settling_time_is_nan_when_it_cannot_be_said():
    t = np.arange(0, 1, 1e-3)
    never = np.sin(40 * t)
    assert np.isnan(metrics.settling_time(t, never, band=0.05, final=0.0, scale=1.0))
    assert np.isnan(metrics.settling_time(t, t, t0=float("nan")))  # no contact, no clock
    assert np.isnan(metrics.settling_time(t, t, t0=2.0))  # no sample after t0


def test_overshoot_of_a_second_order_step():
    t = np.arange(0, 5, 1e-4)
    z, wn = 0.3, 10.0
    wd = wn * np.sqrt(1 - z**2)
    y = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / np.sqrt(1 - z**2) * np.sin(wd * t))
    expect = 100 * np.exp(-z * np.pi / np.sqrt(1 - z**2))
    assert metrics.overshoot_pct(y, start=0.0, final=1.0) == pytest.approx(expect, rel=1e-3)


def test_steady_state_error():
    f_m = np.full(1000, -5.8)
    f_s = np.full(1000, 5.8 * 0.95)
    assert metrics.steady_state_error_pct(f_s, f_m) == pytest.approx(5.0)


def test_phases_and_table_ii_errors():
    t = np.arange(0, 1, 1e-3)
    f_env = np.where(t >= 0.5, 1.0, 0.0)
    free, impact, contact = metrics.phase_masks(t, f_env, impact_window=0.05)
    assert free.sum() == 500 and impact.sum() == 50 and contact.sum() == 450

    class R:
        pass

    r = R()
    r.t, r.f_env = t, f_env
    r.x_m = np.ones_like(t)
    r.x_s = np.where(t < 0.5, 0.99, 0.98)
    r.v_m = r.v_s = np.ones_like(t)
    r.f_m = -np.ones_like(t)
    r.f_s = np.ones_like(t)
    r.yank_m = r.yank_s = np.zeros_like(t)
    e = metrics.phase_errors(r)
    assert e["free"]["position"] == pytest.approx((1.0, 1.0))
    assert e["contact"]["position"] == pytest.approx((2.0, 2.0))
    assert e["impact"]["force"] == (0.0, 0.0)
