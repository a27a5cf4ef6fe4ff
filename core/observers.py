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


@njit(cache=True, inline="always")
def observer_step(z, u, v, g_mn, one_minus_a):
    """Advance the estimator one period; returns (z, estimate)."""
    z = z + one_minus_a * (u + g_mn * v - z)
    return z, z - g_mn * v
