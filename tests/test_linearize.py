"""core.linearize against closed forms."""

import numpy as np
import pytest

import core
from core import linearize as L
from core.controller import error_roots

T = 1e-4
NO_QUANT = {"master.encoder_m": 1e-12, "slave.encoder_m": 1e-12}


def _modes_at_rest(**kw):
    p = core.SimParams().replace(**NO_QUANT, **kw)
    sim = core.Simulation(p, core.Scenario("rest", "free", "none"))
    sim.step(10)
    J, idx = L.jacobian(L.equilibrium(sim.S, sim.P), sim.P)
    return L.modes(J, T, idx)


@pytest.mark.parametrize("mode", ["P", "PD"])
def test_free_motion_modes_include_eq_27_roots(mode):
    z, s, zeta, share = _modes_at_rest(force_control=mode)
    for r, rel in zip(error_roots(3000.0, 200.0), (0.02, 0.07), strict=True):
        # z = exp(r T): eq. (27)'s designed roots, shifted a little by the observers' and
        # the velocity filter's lags, which the continuous design ignores
        nearest = z[np.argmin(np.abs(z - np.exp(r * T)))]
        assert np.log(nearest).real / T == pytest.approx(r, rel=rel)


def test_abg_filter_modes_are_exact():
    z, s = L.abg_poles(0.5, 0.0005, 0.000002, T)
    slow = s[np.argmax(s.imag)]
    assert slow.real == pytest.approx(-4.992, abs=0.01) and slow.imag == pytest.approx(13.243, abs=0.01)
    # in free motion with P force control the filter does not feed back: its modes appear
    # unchanged in the loop's Jacobian, with no participation in the mechanics
    zz, ss, zeta, share = _modes_at_rest(force_control="P")
    k = np.argmin(np.abs(ss - slow))
    assert abs(ss[k] - slow) < 1e-3 and share[k] < 1e-6


def test_jacobian_of_a_linear_map_is_exact():
    # the filter alone: abg_transition is the Jacobian of abg_step in (q, qd, qdd)
    from core.filters import abg_step

    A = L.abg_transition(0.5, 0.01, 1e-4, T)
    x = np.array([1.0, 2.0, 3.0])
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1.0
        step = [np.array(abg_step(*y, 0.0, T, 0.5, 0.01, 1e-4)) for y in (x + e, x)]
        col = step[0] - step[1]
        assert np.allclose(col, A[:, j], rtol=1e-9, atol=1e-9)


def test_rate_gain_is_one_at_low_frequency():
    g = L.abg_rate_gain(0.5, 0.0005, 0.000002, T, [1e-3j, 0.1j])
    assert np.allclose(g, 1.0, atol=1e-3)


def test_fits_recover_known_modes():
    t = np.arange(3000) * T
    r1, r2 = L.fit_real_modes(t, 0.01 * np.exp(-16.3 * t) - 0.002 * np.exp(-183.7 * t))
    assert r1 == pytest.approx(-16.3, rel=1e-4) and r2 == pytest.approx(-183.7, rel=1e-4)
    t = np.arange(1500) * 2e-3
    sig, om = L.fit_damped_sine(t, np.exp(-2.5 * t) * np.cos(8.29 * t + 0.3) + 0.1)
    assert sig == pytest.approx(-2.5, rel=1e-4) and om == pytest.approx(8.29, rel=1e-4)
