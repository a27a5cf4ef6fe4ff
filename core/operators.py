"""What acts on the master. Forces are operator forces, positive in +x.

- constant: experiment 1's operator robot, a constant push.
- hand: a hand impedance, f = clip(K (x_t - x) - D v, +-F_max), pulling the master
  toward a target x_t; the commanded target (a mouse, a script) is smoothed by a
  first-order lag, since a mouse updates it at only ~20 Hz.
- hammer: the same hand, stiffer, whose target a script swings between a back and a
  strike position (raised cosine) for a while, then holds at a push position
  (experiment 2: hammer the nail for 5 s, then keep pushing).
"""

from __future__ import annotations

import math

from numba import njit

NONE, CONSTANT, HAND, HAMMER = 0, 1, 2, 3


@njit(cache=True, inline="always")
def hand_force(x_t, x, v, k, d, f_max):
    f = k * (x_t - x) - d * v
    if f > f_max:
        return f_max
    if f < -f_max:
        return -f_max
    return f


@njit(cache=True, inline="always")
def hammer_target(t, t0, period, back, strike, duration, push):
    """Scripted hand target of the hammering hand at time t (started at t0)."""
    tau = t - t0
    if tau < 0.0:
        return back
    if tau >= duration:
        return push
    return back + (strike - back) * 0.5 * (1.0 - math.cos(2.0 * math.pi * tau / period))


@njit(cache=True, inline="always")
def operator_force(kind, x_t, x, v, f_const, k_hand, k_hammer, d, f_max):
    if kind == HAND:
        return hand_force(x_t, x, v, k_hand, d, f_max)
    if kind == HAMMER:
        return hand_force(x_t, x, v, k_hammer, d, f_max)
    if kind == CONSTANT:
        return f_const
    return 0.0
