"""Disturbance observer (eqs. 5-8) and reaction force observer (eq. 9).

Both are the same low-pass estimator in pseudo-derivative form, which needs the
velocity and not the acceleration:

    f_hat = g/(s+g) [u + g m_n v] - g m_n v         (= g/(s+g) [u - m_n x''])

DOB: u = k_n i (the saturated current, what the driver really applied), giving the
whole disturbance f_d of eq. (6). RFOB: u = k_n i - b_n v - Fc_n sgn(v) + m_n g_x,
the identified friction and gravity taken out before the filter, giving the
external force f_e of eq. (9). The lag is discretised exactly for a held input:
z <- z + (1 - exp(-g T)) (u + g m_n v - z).
"""

from __future__ import annotations

from numba import njit

from .plant import friction


@njit(cache=True)
def observer_step(z, u, v, g_mn, one_minus_a):
    """Advance the estimator one period; returns (z, estimate)."""
    z = z + one_minus_a * (u + g_mn * v - z)
    return z, z - g_mn * v


@njit(cache=True)
def estimate_forces(ps, pp, g_dis, g_reac, a_dis, a_reac):
    """DOB (eqs. 5-8) and RFOB (eq. 9) of one plant from its last command ps.u and its
    velocity estimate, into ps.f_dis and ps.f."""
    mn = pp.mass_n_kg
    ps.z_dob, ps.f_dis = observer_step(ps.z_dob, ps.u, ps.v_est, g_dis * mn, a_dis)
    u_r = ps.u - friction(ps.v_est, pp.viscous_n_Nspm, pp.coulomb_n_N) + mn * pp.gravity_mps2
    ps.z_rfob, ps.f = observer_step(ps.z_rfob, u_r, ps.v_est, g_reac * mn, a_reac)
