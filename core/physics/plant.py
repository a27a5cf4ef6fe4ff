"""The 1-DOF linear motor, eqs. (1)-(6), and its sensors.

    m x'' = k_t i - f_l,    f_l = b x' + Fc sgn(x') - m g_x + f_e + f_stop       (1)-(6)

Integration: semi-implicit (symplectic) Euler over ``substeps`` sub-steps per
control period with the motor force held, as a DAC holds it. It is explicit, so a
unilateral contact switches exactly at a sub-step, and symplectic, so a stiff
undamped contact neither gains nor loses energy numerically (explicit Euler would
pump energy in, which is the very oscillation under study). At 10 us sub-steps a
1e6 N/m contact on 0.3 kg (1826 rad/s) has omega*dt = 0.018, well inside the
method's stability limit of 2.

Coulomb friction is regularised as Fc tanh(v / 1 mm/s) so the explicit step stays
stable; the controller only sees the encoder (quantised) and a pseudo-derivative
velocity v = g_v s/(s + g_v) x, at 10 kHz.

Functions taking ``pp`` read a plant parameter record (core.params.PlantParams by
name); ``ps`` is a plant state record (core.records.PLANT_STATE).
"""

from __future__ import annotations

import math

from numba import njit

COULOMB_V_EPS = 1e-3  # m/s: regularisation of sgn(v)
# Adding and removing this flushes what a decaying lag leaves below 1e-46 to zero:
# subnormal numbers cost ~100 cycles each and would slow a still plant down by 30 %.
DENORMAL_GUARD = 1e-30


@njit(cache=True, inline="always")
def flush(x):
    """x with a subnormal remainder flushed to zero (see DENORMAL_GUARD)."""
    return (x + DENORMAL_GUARD) - DENORMAL_GUARD


@njit(cache=True, inline="always")
def friction(v, b, fc):
    """Viscous + regularised Coulomb friction force, against +x when v > 0."""
    f = b * v
    if fc > 0.0:
        f += fc * math.tanh(v / COULOMB_V_EPS)
    return f


@njit(cache=True, inline="always")
def device_force(v, pp):
    """What the device's own nominal model takes of a motor force at velocity v [N]: its
    friction, less the weight of its nominal mass (what eq. 9's RFOB subtracts from u)."""
    return friction(v, pp.viscous_n_Nspm, pp.coulomb_n_N) - pp.mass_n_kg * pp.gravity_mps2


@njit(cache=True, inline="always")
def end_stop_force(x, v, xmin, xmax, k, d):
    """Load force of the end stops (unilateral spring-dampers), against +x."""
    if x > xmax:
        f = k * (x - xmax) + d * v
        return f if f > 0.0 else 0.0
    if x < xmin:
        f = k * (x - xmin) + d * v
        return f if f < 0.0 else 0.0
    return 0.0


@njit(cache=True, inline="always")
def acceleration(x, v, u_true, f_e, pp):
    """x'' of eq. (1) with the load force of eq. (6); u_true = k_t i, f_e against +x."""
    m = pp.mass_kg
    f_l = (friction(v, pp.viscous_Nspm, pp.coulomb_N) - m * pp.gravity_mps2 + f_e + pp.load_N
           + end_stop_force(x, v, pp.x_min_m, pp.x_max_m, pp.stop_stiffness_Npm, pp.stop_damping_Nspm))
    return (u_true - f_l) / m


@njit(cache=True, inline="always")
def encoder(x, resolution):
    """Incremental encoder reading: whole counts below x."""
    return math.floor(x / resolution) * resolution


@njit(cache=True, inline="always")
def pseudo_derivative(v_prev, x_now, x_prev, inv_T, a):
    """Velocity by backward difference through a first-order lag of pole a = exp(-g_v T)."""
    return flush(a * v_prev + (1.0 - a) * (x_now - x_prev) * inv_T)


@njit(cache=True, inline="always")
def sense(ps, pp, inv_T, a_v):
    """Encoder reading and pseudo-derivative velocity of the plant, into ps."""
    x_enc = encoder(ps.x, pp.encoder_m)
    ps.v_est = pseudo_derivative(ps.v_est, x_enc, ps.x_enc, inv_T, a_v)
    ps.x_enc = x_enc


@njit(cache=True, inline="always")
def motor_force(ps, pp, a_des):
    """Eq. (8) turned into a current: k_n i_ref = m_n a_des + f_dis_hat, saturated at the
    force limit and stored in ps.u; returns the force the true k_t makes of it."""
    return actuate(ps, pp, pp.mass_n_kg * a_des + ps.f_dis)


@njit(cache=True, inline="always")
def actuate(ps, pp, u):
    """The force command u = k_n i_ref, saturated at the force limit and stored in ps.u;
    returns the force the true k_t makes of it."""
    if u > pp.force_limit_N:
        u = pp.force_limit_N
    elif u < -pp.force_limit_N:
        u = -pp.force_limit_N
    ps.u = u
    return u * pp.force_constant_NpA / pp.force_constant_n_NpA
