"""Bilateral controller, eqs. (31)-(33): PD on position, P or PD on force.

Errors (eqs. 18-19, 31): e_p = x_m - x_s, e_v = v_m - v_s, e_f = f_m + f_s,
e_y = yank_m + yank_s. With eta = k_es/k_em, sigma1 = eta/(eta+1),
sigma2 = 1/(eta+1), sigma3 = 1/(k_es + k_em):

    a_m = -sigma1 (w1 e_v + y1 e_p) - sigma3 (w2 e_y + y2 e_f)      (32)
    a_s = +sigma2 (w1 e_v + y1 e_p) - sigma3 (w2 e_y + y2 e_f)      (33)

so that, on acceleration-controlled plants in spring environments,
e_p'' + w1 e_p' + y1 e_p = 0 (27) and e_f'' + w2 e_f' + y2 e_f = 0 (28).
P force control is this same law with w2 = 0.

Scaling (core.params.ChannelParams): the slave follows alpha_p x_m and the operator
feels alpha_f times the slave's force, alpha_p = position_scale, alpha_f = force_scale.
The errors become e_p = alpha_p x_m - x_s and e_f = f_m + alpha_f f_s, so the matrix of
eq. (21) becomes A = [[alpha_p, -1], [k_em, alpha_f k_es]] with det A = kappa k_es + k_em,
kappa = alpha_p alpha_f. Eq. (22) with this A, each side writing the errors in its own
frame (the master divides the slave's position by alpha_p, the slave divides the
master's force by alpha_f: core.physics.architectures), gives eqs. (32)-(33) with

    sigma1 = kappa eta / (kappa eta + 1),  sigma2 = 1 / (kappa eta + 1),
    sigma3 = 1 / (kappa k_es + k_em) at the master,  kappa sigma3 at the slave,

and still eqs. (27)-(28) for e_p and e_f: x_s -> alpha_p x_m, f_m -> -alpha_f f_s.
kappa = 1 is the paper's (the slave's sigma3 then equals the master's).
"""

from __future__ import annotations

import math

from numba import njit

FORCE_CONTROL_MODES = ("P", "PD")  # P: w2 = 0 in the same law


@njit(cache=True)
def desired_accelerations(e_p, e_v, e_f, e_y, y1, w1, y2, w2, sigma1, sigma2, sigma3):
    """(a_m, a_s) of eqs. (32)-(33). Works on scalars and on numpy arrays alike."""
    pos = w1 * e_v + y1 * e_p
    frc = sigma3 * (w2 * e_y + y2 * e_f)
    return -sigma1 * pos - frc, sigma2 * pos - frc


def scaled_sigmas(k_es: float, k_em: float, kappa: float = 1.0) -> tuple[float, float, float, float]:
    """(sigma1, sigma2, sigma3 of the master, sigma3 of the slave) for the design
    stiffnesses and kappa = position_scale * force_scale (see the module docstring).
    With kappa = 1 they are eqs. (32)-(33)'s eta/(eta+1), 1/(eta+1), 1/(k_es+k_em) twice,
    to the last bit."""
    ke = kappa * (k_es / k_em)
    det = kappa * k_es + k_em
    return ke / (ke + 1.0), 1.0 / (ke + 1.0), 1.0 / det, kappa / det


def error_roots(y: float, w: float) -> tuple[complex, complex]:
    """Roots of s^2 + w s + y = 0, eqs. (27)-(28): for Table I's position channel
    (y1 = 3000, w1 = 200) they are -16.3 and -183.7 1/s."""
    disc = w * w - 4.0 * y
    if disc >= 0:
        r = math.sqrt(disc)
        return (-w + r) / 2.0, (-w - r) / 2.0
    r = math.sqrt(-disc)
    return complex(-w / 2.0, r / 2.0), complex(-w / 2.0, -r / 2.0)
