"""core.analysis.linearize against closed forms, and its reports when it cannot do its job."""

import math

import numpy as np
import pytest

import core
from core.analysis import linearize as L
from core.physics.controller import error_roots
from core.records import STATE, flat_index

T = 1e-4


def _rest(mode="PD", scenario=None, steps=10, **kw):
    p = L.without_quantisation(core.SimParams().replace(force_control=mode, **kw))
    sim = core.Simulation(p, scenario or core.Scenario("rest", "free", "none"), buffer=max(steps, 1))
    sim.step(steps)
    return sim


def _modes_at_rest(**kw):
    sim = _rest(**kw)
    eq = L.equilibrium(sim.S, sim.P)
    return L.modes(eq.jacobian, T, eq.idx)


@pytest.mark.parametrize("mode", ["P", "PD"])
def test_free_motion_modes_include_eq_27_roots(mode):
    md = _modes_at_rest(mode=mode)
    for r, rel in zip(error_roots(3000.0, 200.0), (0.02, 0.07), strict=True):
        # z = exp(r T): eq. (27)'s designed roots, shifted a little by the observers' and
        # the velocity filter's lags, which the continuous design ignores
        nearest = md.z[np.argmin(np.abs(md.z - np.exp(r * T)))]
        assert np.log(nearest).real / T == pytest.approx(r, rel=rel)


def test_abg_filter_modes_are_exact():
    z, s = L.abg_poles(0.5, 0.0005, 0.000002, T)
    slow = s[np.argmax(s.imag)]
    assert slow.real == pytest.approx(-4.992, abs=0.01) and slow.imag == pytest.approx(13.243, abs=0.01)
    # in free motion with P force control the filter does not feed back: its modes appear
    # unchanged in the loop's Jacobian, with no participation in the mechanics
    md = _modes_at_rest(mode="P")
    k = np.argmin(np.abs(md.s - slow))
    assert abs(md.s[k] - slow) < 1e-3 and md.share[k] < 1e-6


def _block(J, idx, rows, cols):
    slot = {int(i): n for n, i in enumerate(idx)}
    r = [slot[flat_index(STATE, n)] for n in rows]
    c = [slot[flat_index(STATE, n)] for n in cols]
    return J[np.ix_(r, c)]


def test_jacobian_of_the_kernel_holds_the_closed_form_blocks():
    sim = _rest(mode="P", steps=200)
    p = sim.params
    J, idx = L.jacobian(sim.S, sim.P)
    # the yank filter of each plant: its own block is the filter's transition matrix
    # (I - K H) Phi of eqs. (34)-(39); in P it does not feed back into anything
    f = p.filter
    A = L.abg_transition(f.alpha, f.beta, f.gamma, T)
    for side in ("master", "slave"):
        q = [f"{side}.q", f"{side}.qd", f"{side}.qdd"]
        assert np.allclose(_block(J, idx, q, q), A, rtol=1e-6, atol=1e-9)
    # the DOB low-pass, z' = z + (1 - e^{-gT})(u + g m_n v - z): dz'/dz and dz'/du
    a = 1.0 - math.exp(-p.observers.g_dis_radps * T)
    blk = _block(J, idx, ["slave.z_dob"], ["slave.z_dob", "slave.u"])
    assert blk[0] == pytest.approx([1.0 - a, a], rel=1e-7)
    # the encoder reads the position of the period's start, the old reading is forgotten
    blk = _block(J, idx, ["master.x_enc"], ["master.x", "master.x_enc"])
    assert blk[0] == pytest.approx([1.0, 0.0], abs=1e-9)


def test_input_and_output_jacobians_are_the_closed_forms():
    from core.analysis import contact_modes as cm

    p, sc = cm.rest_setup("PD", 1e5)
    sim = core.Simulation(p, sc, buffer=1)
    S = cm.rest_guess(sim)
    idx = L.memory_indices(sim.P)
    b = L.input_jacobian(S, sim.P, "operator.constant_force_N", idx)
    slot = {int(i): n for n, i in enumerate(idx)}
    m, dt, N, c_v = p.master.mass_kg, p.T_s / p.substeps, p.substeps, p.master.viscous_Nspm
    # the force acts on the master over N semi-implicit sub-steps, v_j+1 = rho v_j + dt F/m
    # with rho = 1 - c dt/m (viscous friction), x_j+1 = x_j + dt v_j+1
    rho = 1.0 - c_v * dt / m
    dv = [dt / m * (1.0 - rho ** j) / (1.0 - rho) for j in range(1, N + 1)]
    assert b[slot[flat_index(STATE, "master.v")]] == pytest.approx(dv[-1], rel=1e-7)
    assert b[slot[flat_index(STATE, "master.x")]] == pytest.approx(dt * sum(dv), rel=1e-6)
    assert b[slot[flat_index(STATE, "slave.v")]] == pytest.approx(0.0, abs=1e-12)
    # the wall force the sample reports, f = k (x - x_w) + d v
    c = L.output_jacobian(S, sim.P, "f_env", idx)
    assert c[slot[flat_index(STATE, "slave.x")]] == pytest.approx(1e5, rel=1e-7)
    assert c[slot[flat_index(STATE, "slave.v")]] == pytest.approx(p.environment.wall_damping_Nspm, rel=1e-7)
    assert np.count_nonzero(np.abs(c) > 1e-9) == 2
    with pytest.raises(ValueError, match="channel='f_wall'"):
        L.output_jacobian(S, sim.P, "f_wall", idx)


def test_equilibrium_converges_and_says_so():
    sim = _rest(mode="PD", scenario=core.Scenario("w", "wall", "constant", 0.03, 0.03), steps=3000)
    eq = L.equilibrium(sim.S, sim.P)
    assert eq.converged and eq.residual <= 1e-10 and eq.iterations >= 1
    x = np.asarray(eq.state).view(np.float64)[eq.idx]
    r = L.step_map(eq.state, sim.P, eq.idx, x) - x  # F(x) = x, to the rounding of the terms
    assert np.all(np.abs(r) <= 1e-10 * (np.abs(eq.jacobian) @ np.abs(x) + np.abs(x)))
    slot = {int(i): n for n, i in enumerate(eq.idx)}
    assert abs(r[slot[flat_index(STATE, "slave.x")]]) < 1e-12  # metres
    assert np.asarray(eq.state)["slave"]["x"][0] == pytest.approx(0.03 + 5.8 / 1e5, abs=1e-12)


def test_equilibrium_reports_a_case_without_one():
    # a free master pushed by a constant 5.8 N accelerates for ever: F(x) = x has no solution
    sim = _rest(mode="PD", scenario=core.Scenario("push", "free", "constant"), steps=100)
    eq = L.equilibrium(sim.S, sim.P, strict=False)
    assert not eq.converged and eq.residual > 1e-10
    with pytest.raises(L.EquilibriumError, match="relative residual .* > rtol"):
        L.equilibrium(sim.S, sim.P)


def test_equilibrium_that_runs_out_of_steps_is_not_converged():
    sim = _rest(mode="PD", scenario=core.Scenario("w", "wall", "constant", 0.03, 0.03), steps=300)
    eq = L.equilibrium(sim.S, sim.P, max_iter=0, strict=False)
    assert not eq.converged and eq.iterations == 0


def _synthetic_idx(n_mech, n=6):
    """n state slots for a made-up J, the first n_mech of them mechanical."""
    mech = [flat_index(STATE, m) for m in L.MECHANICAL][:n_mech]
    other = [flat_index(STATE, f"{side}.{q}") for side in ("master", "slave") for q in ("q", "qd", "qdd")]
    return np.array(mech + other[: n - n_mech], dtype=np.int64)


def test_a_defective_mode_is_flagged_and_never_chosen():
    # a Jordan block (z = 0.99 twice, one eigenvector) on two mechanical states beside a
    # well-separated mechanical mode and two filter states: its eigenvector matrix is
    # singular, which is what made the old inv(V) fail
    J = np.diag([0.99, 0.99, 0.95, 0.5, 0.4, 0.3])
    J[0, 1] = 1.0
    idx = _synthetic_idx(3)
    assert np.linalg.cond(np.linalg.eig(J)[1]) > 1e12
    md = L.modes(J, T, idx)
    bad = np.isclose(md.z, 0.99)
    assert bad.sum() == 2 and np.all(md.cond[bad] > L.MAX_MODE_COND) and np.all(np.isnan(md.share[bad]))
    good = np.isclose(md.z, 0.95)
    assert md.cond[good][0] == pytest.approx(1.0) and md.share[good][0] == pytest.approx(1.0)
    s, zeta = md.least_damped()
    assert s == pytest.approx(math.log(0.95) / T)  # the defective pair is never the answer
    # nearly defective (eigenvalues 1e-13 apart): finite shares, but not to be trusted
    J[1, 1] = 0.99 + 1e-13
    md = L.modes(J, T, idx)
    bad = np.isclose(md.z, 0.99)
    assert np.all(md.cond[bad] > L.MAX_MODE_COND) and np.all(np.isnan(md.share[bad]))
    assert md.least_damped()[0] == pytest.approx(math.log(0.95) / T)


def test_least_damped_is_nan_when_no_mode_qualifies():
    J = np.diag([0.9, 0.8, 0.7, 0.6, 0.5, 0.4])
    md = L.modes(J, T, _synthetic_idx(0))  # no state is mechanical: every share is 0
    s, zeta = md.least_damped()
    assert math.isnan(s.real) and math.isnan(zeta) and math.isnan(md.slowest().real)
    md = L.modes(J, T)  # without idx there are no shares at all
    assert math.isnan(md.least_damped()[1])


def test_participation_of_a_non_normal_pair_is_exact():
    # x' = A x with A = [[a, c], [0, b]], not normal: participations p_i = l_i r_i in
    # closed form (an inverse-free method must get them right too)
    a, b, c = 0.9, 0.6, 0.5
    J = np.zeros((6, 6))
    J[:2, :2] = [[a, c], [0.0, b]]
    J[2:, 2:] = np.diag([0.3, 0.2, 0.1, 0.05])
    md = L.modes(J, T, _synthetic_idx(1))  # state 0 mechanical, state 1 not
    # mode a: r = (1, 0), l = (1, c / (a - b)) -> p = (1, 0): share 1
    # mode b: r = (c, b - a), l = (0, 1) -> p = (0, 1): share 0
    assert md.share[np.isclose(md.z, a)][0] == pytest.approx(1.0, abs=1e-12)
    assert md.share[np.isclose(md.z, b)][0] == pytest.approx(0.0, abs=1e-12)


def test_balancing_keeps_the_eigenvalues():
    rng = np.random.default_rng(3)
    J = rng.standard_normal((6, 6)) * np.array([1e-6, 1.0, 1e3, 1.0, 1e6, 1.0])[:, None]
    B, d = L.balance(J)
    eig = lambda a: np.sort_complex(np.linalg.eigvals(a))  # noqa: E731
    assert np.allclose(eig(B), eig(J), rtol=1e-9)
    assert np.allclose(B, J * d[None, :] / d[:, None])


def test_step_response_and_dc_gain_of_a_first_order_system():
    a, b, c, n = 0.9, 2.0, 0.5, 50
    y = L.step_response(np.array([[a]]), np.array([b]), np.array([c]), n)
    k = np.arange(n)
    assert np.allclose(y, c * b * (1 - a ** k) / (1 - a), rtol=1e-12)
    assert L.dc_gain(np.array([[a]]), np.array([b]), np.array([c])) == pytest.approx(c * b / (1 - a))


def test_rate_gain_is_one_at_low_frequency():
    g = L.abg_rate_gain(0.5, 0.0005, 0.000002, T, [1e-3j, 0.1j])
    assert np.allclose(g, 1.0, atol=1e-3)


def test_fits_recover_known_modes_and_report_their_quality():
    t = np.arange(3000) * T
    fit = L.fit_real_modes(t, 0.01 * np.exp(-16.3 * t) - 0.002 * np.exp(-183.7 * t))
    assert fit.rates == (pytest.approx(-16.3, rel=1e-4), pytest.approx(-183.7, rel=1e-4))
    assert fit.converged and fit.rel_rms < 1e-6
    t = np.arange(1500) * 2e-3
    fit = L.fit_damped_sine(t, np.exp(-2.5 * t) * np.cos(8.29 * t + 0.3) + 0.1)
    assert fit.rates == (pytest.approx(-2.5, rel=1e-4), pytest.approx(8.29, rel=1e-4))
    assert fit.rel_rms < 1e-6
    # white noise is no damped sine: the fit says so
    noise = np.random.default_rng(0).standard_normal(len(t))
    assert L.fit_damped_sine(t, noise).rel_rms > 0.9
