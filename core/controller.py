"""Bilateral controller, eqs. (31)-(33): PD on position, P or PD on force.

Errors (eqs. 18-19, 31): e_p = x_m - x_s, e_v = v_m - v_s, e_f = f_m + f_s,
e_y = yank_m + yank_s. With eta = k_es/k_em, sigma1 = eta/(eta+1),
sigma2 = 1/(eta+1), sigma3 = 1/(k_es + k_em):

    a_m = -sigma1 (w1 e_v + y1 e_p) - sigma3 (w2 e_y + y2 e_f)      (32)
    a_s = +sigma2 (w1 e_v + y1 e_p) - sigma3 (w2 e_y + y2 e_f)      (33)

so that, on acceleration-controlled plants in spring environments,
e_p'' + w1 e_p' + y1 e_p = 0 (27) and e_f'' + w2 e_f' + y2 e_f = 0 (28).
P force control is this same law with w2 = 0.
"""

from __future__ import annotations

import math

from numba import njit

FORCE_CONTROL_MODES = ("P", "PD")  # P: w2 = 0 in the same law


@njit(cache=True, inline="always")
def desired_accelerations(e_p, e_v, e_f, e_y, y1, w1, y2, w2, sigma1, sigma2, sigma3):
    """(a_m, a_s) of eqs. (32)-(33). Works on scalars and on numpy arrays alike."""
    pos = w1 * e_v + y1 * e_p
    frc = sigma3 * (w2 * e_y + y2 * e_f)
    return -sigma1 * pos - frc, sigma2 * pos - frc


def error_roots(y: float, w: float) -> tuple[complex, complex]:
    """Roots of s^2 + w s + y = 0, eqs. (27)-(28): for Table I's position channel
    (y1 = 3000, w1 = 200) they are -16.3 and -183.7 1/s."""
    disc = w * w - 4.0 * y
    if disc >= 0:
        r = math.sqrt(disc)
        return (-w + r) / 2.0, (-w - r) / 2.0
    r = math.sqrt(-disc)
    return complex(-w / 2.0, r / 2.0), complex(-w / 2.0, -r / 2.0)
