"""alpha-beta-gamma filter (eqs. 34-42) and the Euler + low-pass baseline."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.physics.filters import alpha_beta_gamma, check_alpha_beta_gamma, euler_lowpass_derivative

T = 1e-4
TABLE_I = (0.5, 0.0005, 0.000002)
FAST = (0.5, 0.05, 0.002)


@pytest.mark.parametrize("gains,n", [(TABLE_I, 100_000), (FAST, 5_000)])
def test_zero_steady_state_error_on_a_ramp(gains, n):
    t = np.arange(n) * T
    q, qd, qdd = alpha_beta_gamma(3.0 + 2.5 * t, T, *gains)
    assert abs(q[-1] - (3.0 + 2.5 * t[-1])) < 1e-9
    assert abs(qd[-1] - 2.5) < 1e-6
    assert abs(qdd[-1]) < 1e-3


@pytest.mark.parametrize("gains,n", [(TABLE_I, 100_000), (FAST, 5_000)])
def test_zero_steady_state_error_on_a_parabola(gains, n):
    t = np.arange(n) * T
    a = 40.0
    q, qd, qdd = alpha_beta_gamma(1.0 - 3.0 * t + 0.5 * a * t**2, T, *gains)
    assert abs(q[-1] - (1.0 - 3.0 * t[-1] + 0.5 * a * t[-1] ** 2)) < 1e-8
    assert abs(qd[-1] - (-3.0 + a * t[-1])) < 1e-5
    assert abs(qdd[-1] - a) < 1e-2


def test_first_step_follows_the_equations():
    # From zero states the prediction is zero, so the update is the gains times q_o.
    alpha, beta, gamma = TABLE_I
    q, qd, qdd = alpha_beta_gamma([2.0, 2.0], T, alpha, beta, gamma)
    assert q[0] == pytest.approx(alpha * 2.0)
    assert qd[0] == pytest.approx(beta / T * 2.0)
    assert qdd[0] == pytest.approx(gamma / (2 * T * T) * 2.0)
    # second step: predict (34)-(36) from the first, update (37)-(39)
    qp = q[0] + T * qd[0] + 0.5 * T * T * qdd[0]
    r = 2.0 - qp
    assert q[1] == pytest.approx(qp + alpha * r)
    assert qd[1] == pytest.approx(qd[0] + T * qdd[0] + beta / T * r)
    assert qdd[1] == pytest.approx(qdd[0] + gamma / (2 * T * T) * r)


def test_a_parabola_is_a_fixed_point():
    # Started on the exact state, the residual stays zero: exactness on polynomials.
    from core.physics.filters import abg_step

    a, v, x = 7.0, -1.0, 0.3
    q, qd, qdd = x, v, a
    for k in range(1, 1000):
        q, qd, qdd = abg_step(q, qd, qdd, x + v * k * T + 0.5 * a * (k * T) ** 2, T, *TABLE_I)
    assert q == pytest.approx(x + v * 999 * T + 0.5 * a * (999 * T) ** 2, abs=1e-12)
    assert qd == pytest.approx(v + a * 999 * T, abs=1e-9)
    assert qdd == pytest.approx(a, abs=1e-6)


@pytest.mark.parametrize("alpha,beta,gamma,eq", [
    (0.0, 0.1, 0.01, "eq. 40"), (2.0, 0.1, 0.01, "eq. 40"), (-1, 0.1, 0.01, "eq. 40"),
    (0.5, 0.0, 0.01, "eq. 41"), (0.5, 3.0, 0.01, "eq. 41"), (1.5, 1.0, 0.01, "eq. 41"),
    (0.5, 0.1, 0.0, "eq. 42"), (0.5, 0.1, 4 * 0.5 * 0.1 / 1.5, "eq. 42"), (0.5, 0.1, 1.0, "eq. 42"),
])
def test_bounds_are_enforced_and_named(alpha, beta, gamma, eq):
    with pytest.raises(ValueError, match=eq):
        check_alpha_beta_gamma(alpha, beta, gamma)
    with pytest.raises(ValueError, match=eq):
        alpha_beta_gamma(np.zeros(3), T, alpha, beta, gamma)


@pytest.mark.parametrize("bad", [math.nan, math.inf, "0.5", None])
def test_non_numbers_are_refused(bad):
    with pytest.raises(ValueError, match="alpha"):
        check_alpha_beta_gamma(bad, 0.1, 0.01)


def _spectral_radius(alpha, beta, gamma, T=1e-4):
    """Largest pole of the filter, its transition matrix read off the implementation."""
    from core.physics.filters import abg_step

    cols = [abg_step(*np.eye(3)[j], 0.0, T, alpha, beta, gamma) for j in range(3)]
    return max(abs(np.linalg.eigvals(np.array(cols).T)))


@settings(max_examples=80, deadline=None)
@given(alpha=st.floats(0.01, 1.99), fb=st.floats(0.01, 0.99), fg=st.floats(0.01, 0.99))
def test_inside_the_bounds_the_filter_is_stable(alpha, fb, fg):
    beta = fb * (4 - 2 * alpha)
    gamma = fg * 4 * alpha * beta / (2 - alpha)
    check_alpha_beta_gamma(alpha, beta, gamma)
    assert _spectral_radius(alpha, beta, gamma) < 1.0  # Jury, eqs. (40)-(42)


@pytest.mark.parametrize("alpha,beta,gamma", [
    (2.05, 0.1, 0.01), (0.5, 3.05, 0.1), (0.5, 0.1, 1.02 * 4 * 0.5 * 0.1 / 1.5),
])
def test_just_outside_the_bounds_the_filter_is_unstable(alpha, beta, gamma):
    assert _spectral_radius(alpha, beta, gamma) > 1.0


@settings(max_examples=60, deadline=None)
@given(alpha=st.floats(-5, 5), beta=st.floats(-5, 5), gamma=st.floats(-5, 5))
def test_check_accepts_exactly_the_bounds(alpha, beta, gamma):
    inside = 0 < alpha < 2 and 0 < beta < 4 - 2 * alpha and 0 < gamma < 4 * alpha * beta / (2 - alpha)
    if inside:
        check_alpha_beta_gamma(alpha, beta, gamma)
    else:
        with pytest.raises(ValueError):
            check_alpha_beta_gamma(alpha, beta, gamma)


def test_baseline_differentiates_a_ramp_exactly_in_steady_state():
    t = np.arange(20_000) * T
    d = euler_lowpass_derivative(5.0 * t, T, 1000.0)
    assert d[-1] == pytest.approx(5.0, rel=1e-9)
    # a 3rd-order lag of 1000 rad/s: 3 ms of group delay, so at 1 ms it is still small
    assert d[10] < 0.5


def test_baseline_low_pass_attenuates_above_its_cutoff():
    t = np.arange(200_000) * T
    for w, expect in ((100.0, 1.0), (10_000.0, (1000 / 10_000) ** 3)):
        d = euler_lowpass_derivative(np.sin(w * t), T, 1000.0)
        gain = np.max(np.abs(d[-20_000:])) / w
        assert gain == pytest.approx(expect, rel=0.15)
