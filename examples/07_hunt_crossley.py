"""The built-in Hunt-Crossley contact, f = k d^n (1 + lambda v): its coefficient of
restitution against impact velocity (a free slave-sized mass bouncing off it, the
kernel's sub-step, against Hunt and Crossley's closed form), its linearisation Z_e under
the robot's 5.8 N push, and the same law written as a contact plugin, run beside the
built-in on experiment 1 (the largest force difference printed)."""

import math
import os

import numpy as np
from numba import njit

import core
from core.analysis.transparency import hunt_crossley_linearised
from core.physics.environments import HUNT_CROSSLEY, environment_force
from core.plugins import Param, register_contact
from core.records import pack

P = core.SimParams()
E = P.environment


def hc(x, v, dt, par, state):  # the same law as a plugin: + against +x, never pulls
    pen = x - par[0]
    if pen <= 0.0:
        return 0.0
    f = par[1] * pen ** par[2] * (1.0 + par[3] * v)
    return f if f > 0.0 else 0.0


register_contact("hc_plugin", hc, params=[
    Param("x_c", E.hc_m, "m"), Param("k", E.hc_stiffness_Npmn, "N/m^n", gt=0),
    Param("n", E.hc_exponent, "", ge=1, le=3), Param("lam", E.hc_damping_spm, "s/m", ge=0)])


@njit
def rebound_speed(v_in, mass, dt, rec):
    """A free mass reaching the built-in contact at v_in, by the kernel's semi-implicit
    Euler sub-step (v, then x) at dt: its speed once it has left."""
    x, v = rec.hc_m, v_in
    while not (x < rec.hc_m and v < 0.0):
        v -= dt * environment_force(HUNT_CROSSLEY, x, v, 0.0, rec)[0] / mass
        x += dt * v
    return -v


def closed_form(u_in):
    """e(v_in) of Hunt and Crossley: u - ln(1 + u) (u = lambda v) is the same at
    u_in and at -u_out; bisection for u_out in (0, 1)."""
    lo, hi, want = 0.0, 1.0 - 1e-15, u_in - math.log1p(u_in)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if -mid - math.log1p(-mid) < want else (lo, mid)
    return lo / u_in


if __name__ == "__main__":  # importing (yanksim serve --plugin this file) only registers hc_plugin
    rec = pack(P, "hunt_crossley", "robot")[0].environment  # the kernel's parameter record
    print(f"{'v_in [m/s]':>10} {'e simulated':>12} {'e closed form':>14} {'1 - 2/3 lambda v':>17}")
    for v_in in (0.005, 0.02, 0.05, 0.1, 0.2):
        e = rebound_speed(v_in, P.slave.mass_kg, P.T_s / P.substeps, rec) / v_in
        lv = E.hc_damping_spm * v_in
        print(f"{v_in:10.3f} {e:12.5f} {closed_form(lv):14.5f} {1 - 2 * lv / 3:17.5f}")

    env = hunt_crossley_linearised(P)
    freqs = np.array([1.0, 10.0, 100.0])
    tr = core.transparency(P, freqs, "hunt_crossley")
    print(f"Z_e linearised at {P.operator.constant_force_N:g} N: k = {env.stiffness_Npm:.4g} N/m, "
          f"d = {env.damping_Nspm:.4g} N s/m; |Z_e| at 1, 10, 100 Hz = "
          + ", ".join(f"{z:.4g}" for z in np.abs(env.impedance(2 * np.pi * freqs))) + " N s/m; |Z_t|/|Z_e| = "
          + ", ".join(f"{z:.3f}" for z in np.abs(tr.Z_t / tr.Z_e)))

    duration = 0.5 if os.environ.get("YANKSIM_EXAMPLE_QUICK") else 2.0  # the tests shorten it
    built_in = core.simulate("hunt_crossley", duration=duration)
    plugin = core.simulate("hunt_crossley", environment="hc_plugin", duration=duration)
    print(f"experiment 1, {duration:g} s: peak contact force {built_in.f_env.max():.3f} N, at rest "
          f"{built_in.f_env[-100:].mean():.3f} N; plugin - built-in: max |f_env| difference "
          f"{np.max(np.abs(plugin.f_env - built_in.f_env)):.3g} N, max |x_s| difference "
          f"{np.max(np.abs(plugin.x_s - built_in.x_s)):.3g} m")
