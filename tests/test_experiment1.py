"""core.paper.experiment1: the operator models of experiment 1, and figures that do not hinge on
an encoder count edge."""

import math

import numpy as np
import pytest

import core
from core.paper import experiment1 as e1


def test_the_robot_force_loop_is_its_closed_form():
    # master held (a 1e5 kg master barely moves): the force-controlled robot on its link is
    # m s^2 + K_f d_l s + K_f k_l (OperatorParams' docstring), driven to F_ref = 5.8 N
    f = e1.robot_force_loop()
    o, m = core.SimParams().operator, core.SimParams().robot.mass_kg
    assert f["omega_n"] == pytest.approx(math.sqrt(o.robot_force_gain * o.robot_link_stiffness_Npm / m))
    assert f["fit_rel_rms"] < 1e-2 and f["final_N"] == pytest.approx(5.8, rel=1e-3)
    assert f["s_measured"].real == pytest.approx(f["s_closed_form"].real, rel=0.01)
    assert f["s_measured"].imag == pytest.approx(f["s_closed_form"].imag, rel=0.01)
    # a stiffer link, a faster loop: the model follows its parameters
    g = e1.robot_force_loop(core.SimParams().replace(robot_link_stiffness_Npm=8e4))
    assert g["s_measured"].imag == pytest.approx(g["s_closed_form"].imag, rel=0.02)
    assert g["omega_n"] == pytest.approx(2.0 * f["omega_n"])


@pytest.mark.parametrize("name", list(e1.OPERATOR_MODELS))
def test_every_operator_model_holds_the_slave_on_the_wall_with_5_8_N(name):
    m = e1.OPERATOR_MODELS[name]
    r = core.simulate(m.scenario(), "PD", duration=2.0, params=m.sim_params())
    assert r.fault == ""
    assert np.mean(r.f_op[-3000:]) == pytest.approx(5.8, rel=0.01)  # the true operator force
    assert np.mean(r.f_env[-3000:]) == pytest.approx(5.8, rel=0.01)  # the true wall force


def test_walls_shift_by_fractions_of_a_count():
    p = core.SimParams()
    w = e1.wall_shifts(p, 4)
    assert np.allclose(np.diff(w), p.slave.encoder_m / 4) and w[0] == p.environment.wall_m
    with pytest.raises(ValueError, match="shifts=0"):
        e1.wall_shifts(p, 0)


def test_compare_reports_medians_ranges_and_the_winner():
    c = e1.compare(e1.OPERATOR_MODELS["force_source"], shifts=4, duration=1.5)
    for mode in ("P", "PD"):
        s = c[mode]["settling_5pct_s"]
        assert s["of"] == 4 and s["reached"] == 4 and s["min"] <= s["median"] <= s["max"]
        assert c[mode]["faults"] == 0
    tp, tpd = c["P"]["settling_5pct_s"]["median"], c["PD"]["settling_5pct_s"]["median"]
    assert c["ratio_P_over_PD"] == pytest.approx(tp / tpd)
    assert c["winner"] == ("PD" if tp > tpd else "P")
    overlap = not (c["P"]["settling_5pct_s"]["min"] > c["PD"]["settling_5pct_s"]["max"]
                   or c["PD"]["settling_5pct_s"]["min"] > c["P"]["settling_5pct_s"]["max"])
    assert c["clear"] == (not overlap)


def test_a_figure_not_reached_in_every_run_has_no_median():
    s = e1._summary([0.3, math.nan, 0.4])
    assert math.isnan(s["median"]) and (s["reached"], s["of"]) == (2, 3)
    assert (s["min"], s["max"]) == (0.3, 0.4)


@pytest.mark.parametrize("mode", ["P", "PD"])
def test_force_errors_follow_eq_25_not_w2(mode):
    # a slave force constant 5 % above nominal is a disturbance the RFOB attributes to the
    # wall: the estimates still balance, the true wall force is 5 % off, in P as in PD
    e = e1.force_errors(mode, duration=2.0)
    assert e["fault"] == "" and e["sse_kt_pct"] < 0.01
    assert e["true_error_kt_pct"] == pytest.approx(5.0, rel=0.01)


# -- the robot's own loop: its stability limit in closed form (issue 20, item 6) ----------------
SOFT_LINKS = [(1e4, 5.5), (5e3, 5.5), (2e4, 11.0)]


def _link(k, d, **kw):
    return core.SimParams().replace(robot_link_stiffness_Npm=k, robot_link_damping_Nspm=d, **kw)


@pytest.mark.parametrize("k,d", SOFT_LINKS)
def test_the_closed_form_gain_limit_is_where_the_held_robot_loop_turns_unstable_in_the_kernel(k, d):
    p = _link(k, d)
    lim = e1.robot_gain_limit(p)
    assert 1.0 < lim < 3.0
    # the model itself: the least damped root crosses the unit circle there
    assert e1.robot_loop_rate(p, 0.99 * lim) < 0.0 < e1.robot_loop_rate(p, 1.01 * lim)
    # the kernel (encoder counts, force limit and all): 5 % below the limit the link force
    # rings down, 5 % above it does not (it grows into a limit cycle held by the force limit)
    below = e1.held_master_envelope(p.replace(robot_force_gain=0.95 * lim))
    above = e1.held_master_envelope(p.replace(robot_force_gain=1.05 * lim))
    assert below[-1] < 0.2 * below[0] and np.all(np.diff(below[len(below) // 2:]) < 0)
    assert above[-1] > 0.5 * above[0]


def test_the_gain_limit_follows_the_link_and_the_default_link_is_far_from_it():
    # lighter damping, lower limit; the default link (zeta 0.32 at K_f = 1) is far inside
    assert e1.robot_gain_limit(_link(1e4, 5.5)) < e1.robot_gain_limit(_link(1e4, 11.0))
    assert e1.robot_gain_limit() > 5.0 * core.SimParams().operator.robot_force_gain
    M0, M1 = e1.robot_loop_matrices(_link(1e4, 5.5))
    assert np.linalg.matrix_rank(M1) == 1  # K_f enters through the command alone


def test_on_the_soft_light_link_near_the_limit_pd_settles_faster_by_about_the_papers_ratio():
    # issue 20 item 6: 1e4 N/m, 5.5 N s/m, K_f = 2.3 (the paper's "gains pushed to the limits")
    m = e1.OPERATOR_MODELS["robot_soft_2.3"]
    assert m.params == {"robot_link_stiffness_Npm": 1e4, "robot_link_damping_Nspm": 5.5,
                        "robot_force_gain": 2.3}
    c = e1.compare(m)
    assert c["winner"] == "PD" and c["clear"] and c["ratio_P_over_PD"] > 1.5
    assert c["P"]["faults"] == c["PD"]["faults"] == 0


def test_the_window_map_gives_the_closed_form_limit_and_both_modes_per_cell():
    w = e1.window_map(stiffnesses=(1e4,), dampings=(5.5,), gain_ratios=(0.5, 1.5), shifts=4)
    assert w["axes"] == {"k_l_Npm": [1e4], "d_l_Nspm": [5.5], "gain_ratio": [0.5, 1.5]}
    lim = e1.robot_gain_limit(_link(1e4, 5.5))
    below, above = w["cells"]
    for c, r in ((below, 0.5), (above, 1.5)):
        assert (c["k_l_Npm"], c["d_l_Nspm"], c["gain_ratio"]) == (1e4, 5.5, r)
        assert c["gain_limit"] == pytest.approx(lim) and c["gain"] == pytest.approx(r * lim)
        for mode in ("P", "PD"):
            assert c[mode]["faults"] == 0 and c[mode]["settling_5pct_s"]["of"] == 4
            assert math.isfinite(c[mode]["overshoot_x_m_pct"]["median"])
    # inside the robot's own limit P settles faster; past it, where the master's yielding
    # keeps the coupled loop stable, PD does
    assert below["winner"] == "P" and above["winner"] == "PD" and above["ratio_P_over_PD"] > 1.5
