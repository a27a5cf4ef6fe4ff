"""Bilateral controller, eqs. (31)-(33)."""

import numpy as np
import pytest

import core
from core.physics.controller import desired_accelerations, error_roots


def test_matches_the_matrix_form_of_eq_31_on_random_inputs():
    rng = np.random.default_rng(1)
    for _ in range(200):
        e_p, e_v, e_f, e_y = rng.normal(size=4) * [0.01, 0.1, 5.0, 100.0]
        y1, w1, y2, w2 = rng.uniform(0.1, 5000, 4)
        k_es, k_em = rng.uniform(1, 1e4, 2)
        eta = k_es / k_em
        s1, s2, s3 = eta / (eta + 1), 1 / (eta + 1), 1 / (k_es + k_em)
        a_m, a_s = desired_accelerations(e_p, e_v, e_f, e_y, y1, w1, y2, w2, s1, s2, s3)
        M = np.array([[k_es, 1.0], [-k_em, 1.0]]) / (k_es + k_em)
        ref = M @ np.array([-w1 * e_v - y1 * e_p, -w2 * e_y - y2 * e_f])
        assert a_m == pytest.approx(ref[0], rel=1e-12, abs=1e-12)
        assert a_s == pytest.approx(ref[1], rel=1e-12, abs=1e-12)
        # and it imposes eq. (26) on the ideal error dynamics: A x_des = -W e' - Y e
        A = np.array([[1.0, -1.0], [k_em, k_es]])
        assert A @ [a_m, a_s] == pytest.approx([-w1 * e_v - y1 * e_p, -w2 * e_y - y2 * e_f])


def test_works_on_arrays_like_on_scalars():
    rng = np.random.default_rng(2)
    e = rng.normal(size=(4, 50))
    a_m, a_s = desired_accelerations(*e, 3000.0, 200.0, 75.0, 5.0, 1 / 3, 2 / 3, 1 / 300)
    for k in (0, 17, 49):
        m, s = desired_accelerations(*e[:, k], 3000.0, 200.0, 75.0, 5.0, 1 / 3, 2 / 3, 1 / 300)
        assert (a_m[k], a_s[k]) == pytest.approx((m, s))


def test_p_equals_pd_when_the_yank_error_is_zero():
    rng = np.random.default_rng(3)
    for _ in range(50):
        e_p, e_v, e_f = rng.normal(size=3)
        p = desired_accelerations(e_p, e_v, e_f, 0.0, 3000.0, 200.0, 75.0, 0.0, 1 / 3, 2 / 3, 1 / 300)
        pd = desired_accelerations(e_p, e_v, e_f, 0.0, 3000.0, 200.0, 75.0, 5.0, 1 / 3, 2 / 3, 1 / 300)
        assert p == pd


def test_table_i_roots_of_eq_27():
    r1, r2 = error_roots(3000.0, 200.0)
    assert r1 == pytest.approx(-16.334, abs=1e-3)
    assert r2 == pytest.approx(-183.666, abs=1e-3)


def test_sigmas_from_the_design_stiffnesses():
    c = core.ControllerParams()
    assert c.eta == 0.5
    assert c.sigmas == pytest.approx((1 / 3, 2 / 3, 1 / 300))
    c2 = c.with_eta(1.0)
    assert c2.sigmas == pytest.approx((0.5, 0.5, 1 / 300))  # sigma3 kept


def test_kernel_in_p_mode_is_pd_with_w2_zero():
    """One code path: the kernel's P is exactly PD with w2 = 0, sample for sample."""
    a = core.simulate("wall", "P", duration=0.5)
    b = core.simulate("wall", "PD", duration=0.5, w2=0.0)
    c = core.simulate("wall", "PD", duration=0.5)
    assert np.array_equal(a.array(), b.array())
    assert not np.array_equal(a.f_s, c.f_s)
