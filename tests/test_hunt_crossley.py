"""The Hunt-Crossley contact (issue 25): its force law, its restitution against Hunt and
Crossley's closed form, the scenario at rest, the sub-step rule and its linearisation."""

import math
import time

import numpy as np
import pytest
from numba import njit

import core
from core.analysis.transparency import environment_of, hunt_crossley_linearised
from core.physics.environments import ENVIRONMENTS, HC_MAX_PENETRATION_M, HUNT_CROSSLEY, environment_force
from core.records import pack

P0 = core.SimParams()
E0 = P0.environment


def _record(params=P0):
    return pack(params, "hunt_crossley", "robot")


@njit(cache=True)
def _forces(P, xs, vs):
    pe = P[0].environment
    out = np.empty(len(xs))
    for i in range(len(xs)):
        out[i], _ = environment_force(HUNT_CROSSLEY, xs[i], vs[i], 0.0, pe)
    return out


@njit(cache=True)
def _bounce(P, v_in, mass, dt):
    """A free mass arriving at the contact at v_in, by the kernel's semi-implicit Euler
    sub-step (v first, then x); its speed once it has left again."""
    pe = P[0].environment
    x = pe.hc_m
    v = v_in
    for _ in range(10_000_000):
        f, _d = environment_force(HUNT_CROSSLEY, x, v, 0.0, pe)
        v += dt * (-f / mass)
        x += dt * v
        if x < pe.hc_m and v < 0.0:
            return -v
    return math.nan


def exact_restitution(lam_v_in):
    """Hunt-Crossley's exact e(v_in): v dv/dd = -(k/m) d^n (1 + lambda v) integrates to
    G(v) = lambda v - ln(1 + lambda v) taking the same value at v_in and at -v_out
    (whatever k, n and m), solved for u = lambda v_out in (0, 1) by bisection."""
    target = lam_v_in - math.log1p(lam_v_in)
    lo, hi = 0.0, 1.0 - 1e-16
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if -mid - math.log1p(-mid) < target:
            lo = mid
        else:
            hi = mid
    return lo / lam_v_in


def test_it_is_appended_so_the_old_codes_stay():
    assert ENVIRONMENTS[:4] == ("free", "wall", "spring", "nail")
    assert ENVIRONMENTS[HUNT_CROSSLEY] == "hunt_crossley"


def test_the_force_law_is_its_closed_form_clamped_at_zero():
    k, n, lam, xc = E0.hc_stiffness_Npmn, E0.hc_exponent, E0.hc_damping_spm, E0.hc_m
    d = np.array([-1e-3, 0.0, 1e-4, 5e-4, 1e-3, 1e-3, 1e-3, 2e-3])
    v = np.array([0.5, -0.3, 0.0, 0.1, -0.05, -1.0 / lam, -0.5, 1.0])
    f = _forces(_record(), xc + d, v)
    want = np.where(d > 0, k * np.clip(d, 0, None) ** n * np.clip(1.0 + lam * v, 0.0, None), 0.0)
    assert f == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert f[0] == 0.0 and f[1] == 0.0  # outside and at the surface: nothing (continuous)
    assert f[5] == pytest.approx(0.0, abs=1e-9) and f[6] == 0.0  # leaving fast: clamped, never pulls
    # local stiffness n k d^(n-1) at 1 mm is the wall's 1e5 N/m
    assert n * k * 1e-3 ** (n - 1) == pytest.approx(1e5, rel=0.01)


@pytest.mark.parametrize("v_in", [0.005, 0.02, 0.05, 0.1, 0.2])
def test_restitution_follows_hunt_and_crossley(v_in):
    lam = E0.hc_damping_spm
    v_out = _bounce(_record(), v_in, P0.slave.mass_kg, P0.T_s / P0.substeps)
    e = v_out / v_in
    # the symplectic sub-step keeps the contact's energy balance: 1e-8 apart at 10 us
    assert e == pytest.approx(exact_restitution(lam * v_in), rel=1e-4)
    if lam * v_in < 0.05:  # the small-speed form
        assert e == pytest.approx(1.0 - 2.0 / 3.0 * lam * v_in, rel=0.02)


def test_the_defaults_restitute_0_7_at_0_1_mps():
    assert exact_restitution(E0.hc_damping_spm * 0.1) == pytest.approx(0.7, abs=0.005)


def test_the_closed_form_matches_a_fine_rk4_of_the_ode():
    """The reference itself: RK4 at 1 us of m d'' = -k d^n (1 + lambda d')."""
    k, n, lam, m = E0.hc_stiffness_Npmn, E0.hc_exponent, E0.hc_damping_spm, P0.slave.mass_kg
    v_in = 0.1

    def acc(d, v):
        return -k * max(d, 0.0) ** n * max(1.0 + lam * v, 0.0) / m

    d, v, h = 0.0, v_in, 1e-6
    while True:
        k1d, k1v = v, acc(d, v)
        k2d, k2v = v + 0.5 * h * k1v, acc(d + 0.5 * h * k1d, v + 0.5 * h * k1v)
        k3d, k3v = v + 0.5 * h * k2v, acc(d + 0.5 * h * k2d, v + 0.5 * h * k2v)
        k4d, k4v = v + h * k3v, acc(d + h * k3d, v + h * k3v)
        d += h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d)
        v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if d < 0.0 and v < 0.0:
            break
    assert -v / v_in == pytest.approx(exact_restitution(lam * v_in), rel=2e-3)


def test_the_scenario_runs_and_rests_on_the_static_force():
    r = core.simulate("hunt_crossley", "PD", duration=1.0)
    assert r.fault == "" and np.all(np.isfinite(r.array()))
    f0 = P0.operator.constant_force_N
    tail = slice(-1000, None)  # the last 0.1 s
    assert np.max(np.abs(r.v_s[tail])) < 1e-3
    assert np.mean(r.f_env[tail]) == pytest.approx(f0, rel=0.02)
    d0 = (f0 / E0.hc_stiffness_Npmn) ** (1.0 / E0.hc_exponent)
    assert np.mean(r.x_s[tail]) - E0.hc_m == pytest.approx(d0, rel=0.05)


@pytest.mark.parametrize("changes, field", [
    ({"hc_stiffness_Npmn": 1e12}, "hc_stiffness_Npmn"),
    ({"hc_damping_spm": 1e4}, "hc_damping_spm"),
    ({"substeps": 1, "hc_damping_spm": 50.0}, "hc_damping_spm"),
    ({"hc_exponent": 3.5}, "hc_exponent"),
    ({"hc_exponent": 0.5}, "hc_exponent"),
    ({"hc_stiffness_Npmn": 0.0}, "hc_stiffness_Npmn"),
    ({"hc_damping_spm": -1.0}, "hc_damping_spm"),
    ({"hc_m": math.nan}, "hc_m"),
])
def test_a_bad_value_is_refused_naming_its_field(changes, field):
    with pytest.raises(ValueError) as e:
        P0.replace(**changes)
    assert str(e.value).startswith(f"{field}=")


def test_the_rule_resolves_the_contact_at_its_deepest():
    p = P0.replace(substeps=1)  # the defaults pass even at one sub-step
    e, dt, m = p.environment, p.T_s, p.slave.mass_kg
    d = HC_MAX_PENETRATION_M
    assert math.sqrt(e.hc_exponent * e.hc_stiffness_Npmn * d ** (e.hc_exponent - 1) / m) * dt <= 1.0
    assert e.hc_damping_spm * e.hc_stiffness_Npmn * d ** e.hc_exponent * dt / m <= 1.0
    assert core.params.constraints("environment.hc_exponent") == {"ge": 1.0, "le": 3.0}


@pytest.mark.parametrize("f0", [1.0, 5.8, 10.0])
def test_the_linearised_environment_is_the_force_law_s_derivative(f0):
    k, n, lam, xc = E0.hc_stiffness_Npmn, E0.hc_exponent, E0.hc_damping_spm, E0.hc_m
    env = hunt_crossley_linearised(P0, f0)
    d0 = (f0 / k) ** (1.0 / n)
    h, hv = d0 * 1e-4, 1e-4
    fd = _forces(_record(), np.array([xc + d0 - h, xc + d0 + h, xc + d0, xc + d0]),
                 np.array([0.0, 0.0, -hv, hv]))
    assert _forces(_record(), np.array([xc + d0]), np.array([0.0]))[0] == pytest.approx(f0, rel=1e-12)
    assert env.kind == "wall"
    assert env.stiffness_Npm == pytest.approx((fd[1] - fd[0]) / (2 * h), rel=1e-6)
    assert env.damping_Nspm == pytest.approx((fd[3] - fd[2]) / (2 * hv), rel=1e-9)
    assert env.damping_Nspm == pytest.approx(lam * f0, rel=1e-12)


def test_transparency_and_the_live_tab_use_the_one_mapping():
    from app.live.workers import environment_for

    env = environment_of(P0, "hunt_crossley")  # under the robot's push
    assert env == hunt_crossley_linearised(P0, P0.operator.constant_force_N)
    assert environment_for(P0, "hunt_crossley") == env
    t = core.transparency(P0, [1.0, 10.0, 100.0], environment="hunt_crossley")
    assert np.allclose(t.Z_e, env.impedance(2 * np.pi * np.array([1.0, 10.0, 100.0])))
    with pytest.raises(ValueError, match="force_N"):
        hunt_crossley_linearised(P0, -1.0)


def test_the_live_app_runs_the_hunt_crossley_scenario_and_draws_it(server):
    """The scenario dropdown lists it (core.SCENARIOS): the live run, the scene and the
    panel take it without an error, and the robot's push rests on the contact."""
    from tests.conftest import wait_for

    c = server.client
    errors = c.get("/api/state").json()["errors"]
    assert c.put("/api/scenario", json={"name": "hunt_crossley"}).status_code == 200
    assert c.put("/api/operator", json={"kind": "robot"}).status_code == 200
    assert wait_for(lambda: c.get("/api/state").json()["f_env"] > 1.0, timeout=15)
    time.sleep(0.5)  # a few frames of the viewer (scene and panel rebuilt for it)
    st = c.get("/api/state").json()
    assert st["scenario"] == "hunt_crossley" and st["errors"] == errors and st["fault"] == ""
