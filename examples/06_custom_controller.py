"""A controller of your own: a PD position law with PD force feedback whose force
derivative the law computes itself (a filtered difference of the force error, kept in
``state``), registered as the architecture "fd_law" and compared with the paper's law
("acceleration") on the steel wall: settling and peak force, transparency and critical
delay. ``yanksim serve --plugin examples/06_custom_controller.py`` loads the same law."""

import os
import time

import numpy as np
from numba import njit

import core
from core.analysis import zwidth
from core.analysis.delay_analysis import broken_loop, linear_critical_delay, nonlinear_critical_delay
from core.plugins import F, Param, V, X, register_controller


@njit  # a helper the laws call must be compiled too (the laws themselves are, at registration)
def _force_term(own, held, T, par, state):
    """kf e_f + kdf de_f/dt [m/s^2]; de_f/dt low-passed at g (backward Euler), in state."""
    e_f = own[F] + held[F]  # both + against +x (eq. 9): zero when the forces balance
    a = T * par[4] / (1.0 + T * par[4])
    state[1] += a * ((e_f - state[0]) / T - state[1])
    state[0] = e_f
    return par[2] * e_f + par[3] * state[1]


def master(own, held, T, par, state):  # a desired acceleration [m/s^2]; the DOB is added
    pos = par[0] * (own[X] - held[X]) + par[1] * (own[V] - held[V])
    return -0.5 * pos - _force_term(own, held, T, par, state)


def slave(own, held, T, par, state):
    pos = par[0] * (held[X] - own[X]) + par[1] * (held[V] - own[V])
    return 0.5 * pos - _force_term(own, held, T, par, state)


register_controller("fd_law", master, slave, n_state=2, doc="PD position, PD force (own derivative)", params=[
    Param("kp", 3000.0, "1/s^2", "position stiffness per unit mass", gt=0.0),
    Param("kd", 200.0, "1/s", "position damping per unit mass", ge=0.0),
    Param("kf", 0.25, "1/kg", "acceleration per newton of force error", ge=0.0, le=10.0),
    Param("kdf", 0.0167, "s/kg", "acceleration per N/s of force-error rate", ge=0.0, le=1.0),
    Param("g", 300.0, "rad/s", "cut-off of the force-error derivative", gt=0.0, le=5000.0)])

if __name__ == "__main__":
    quick = bool(os.environ.get("YANKSIM_EXAMPLE_QUICK"))  # the tests shorten it
    for arch in ("acceleration", "fd_law"):
        t_start = time.perf_counter()
        r = core.simulate("wall", architecture=arch, duration=0.6 if quick else 2.0)
        t0 = core.metrics.contact_onsets(r.f_env, r.t)[0]
        settle = core.metrics.settling_time(r.t, r.f_s, band=0.05, t0=t0)
        p = core.SimParams().replace(architecture=arch)
        tr = core.transparency(p, [1.0, 10.0, 50.0], "wall")
        ratio = ", ".join(f"{x:.3f}" for x in np.abs(tr.Z_t / tr.Z_e))
        loop = broken_loop(p, "wall")
        lin = linear_critical_delay(loop)
        line = (f"{arch:>12}: f_s within 5 % {settle - t0:.3f} s after contact, peak wall force "
                f"{r.f_env.max():.2f} N; |Z_t|/|Z_e| at 1, 10, 50 Hz: {ratio}; critical delay "
                f"linear {lin.d_real * p.T_s * 1e3:.2f} ms")
        if not quick:
            nl = nonlinear_critical_delay(p, "wall", loop=loop, cap_s=10.0)
            line += f", nonlinear {nl.stable}-{nl.unstable} periods"
        zw = zwidth.critical_delay(core.SimParams(), architecture=arch)  # 1e5 N/m, a force source
        line += f"; on 1e5 N/m {zw['delay_s'] * 1e3:.2f} ms"
        print(f"{line} ({time.perf_counter() - t_start:.1f} s)")
