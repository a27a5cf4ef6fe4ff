"""core.paper.motion_control: Fig. 2's loop, the true yank (eq. 12) and the SNR of eq. (43)."""

import math

import numpy as np
import pytest

from core.paper import motion_control as mc

T = 1e-4


@pytest.fixture(scope="module")
def clean():
    t, ref = mc.fig2_reference(3.0, T)
    return t, ref, mc.simulate_motion_control(ref, T=T)


def test_snr_is_eq_43():
    t = np.arange(10_000) * T
    u = math.sqrt(2.0) * np.sin(2 * np.pi * 5 * t)  # rms 1
    n = 0.25 * np.where(np.arange(len(t)) % 2, 1.0, -1.0)  # rms 0.25
    assert mc.snr(u + n, u) == pytest.approx(4.0, rel=1e-3)


def test_the_true_yank_is_k_e_times_the_velocity_eq_12(clean):
    t, ref, r = clean
    k_e = 1000.0
    inside = r["x"] > 0.0  # the reference keeps the plant pressing the spring at x_e = 0
    assert inside[10_000:].all()
    assert np.allclose(r["yank_true"][inside], k_e * r["v"][inside], rtol=0, atol=1e-12)
    # ... and it is the derivative of the true force, f_env = k_e x (eq. 11)
    dfdt = np.gradient(r["f_env"], T)  # to O(T) of the period's changing motor force
    assert np.max(np.abs(dfdt[10_000:-1] - r["yank_true"][10_000:-1])) < 1e-2 * np.max(np.abs(r["yank_true"]))


def test_the_rfob_estimates_the_spring_force_within_its_lag(clean):
    t, ref, _ = clean
    r = mc.simulate_motion_control(ref, T=T, encoder_m=1e-20)  # quantisation off
    late = slice(10_000, None)  # after the observers' start-up
    # a first-order lag of g = 1000 rad/s trails a ramp of slope y by y / g
    lag = np.max(np.abs(r["yank_true"][late])) / 1000.0
    assert np.max(np.abs(r["f_hat"][late] - r["f_env"][late])) < 1.5 * lag
    # with the 500 nm encoder the estimate chatters, within 5 % rms of the force
    q = clean[2]
    err = q["f_hat"][late] - q["f_env"][late]
    assert np.sqrt(np.mean(err ** 2)) < 0.05 * np.sqrt(np.mean(q["f_env"][late] ** 2))


def test_the_abg_yank_tracks_the_true_one_noise_free(clean):
    t, ref, r = clean
    snrs, _ = mc.yank_snrs(ref, r, 0.0, (1000.0,), T)
    assert snrs["abg_same_estimator"] == math.inf or snrs["abg_same_estimator"] > 1e6
    assert snrs["abg"] > 2.0  # lag only: the filter is 2.3 Hz wide


def test_noise_calibration_hits_its_target(clean):
    t, ref, r = clean
    cal = mc.calibrate_noise(ref, r, 1.428, 1000.0, T, rtol=1e-3)
    assert cal["converged"] and cal["snr"] == pytest.approx(1.428, rel=0.01)
    with pytest.raises(ValueError, match="target_snr=1000"):
        mc.calibrate_noise(ref, r, 1000.0, 1000.0, T)


def test_bad_reference_is_a_clear_error():
    with pytest.raises(ValueError, match="x_ref"):
        mc.simulate_motion_control(np.array([0.0, math.nan]))
    with pytest.raises(ValueError, match="kp=-1"):
        mc.simulate_motion_control(np.zeros(10), kp=-1.0)
