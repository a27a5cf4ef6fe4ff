"""What acts on the master. Forces are operator forces, positive in +x.

- ``constant``: a pure force source of ``constant_force_N`` (the idealised operator).
- ``hand``: a hand impedance, f = clip(K (x_t - x) - D v, +-F_max), pulling the master
  toward a target x_t; the commanded target (a mouse, a script) is smoothed by a
  first-order lag, since a mouse updates it at only ~20 Hz.
- ``hammer``: the same hand, stiffer, whose target a script swings between a back and a
  strike position (raised cosine) for a while, then holds at a push position
  (experiment 2: hammer the nail for 5 s, then keep pushing).
- ``robot``: experiment 1's operator robot as the paper built it (section 5.1): a third
  LM2070-class linear motor with its own DOB and RFOB, coupled to the master by a stiff
  link (a spring-damper, k_l and d_l), under force control:

      f_op = k_l (x_r - x_m) + d_l (v_r - v_m)                     (the link)
      a_r  = K_f (F_ref - f_r_hat) / m_n + K_p (x_t - x_r) - K_d v_r

  with f_r_hat the robot's RFOB estimate of the link force (eq. 9). K_f > 0 and
  K_p = K_d = 0 is the force-controlled robot holding F_ref = ``constant_force_N``;
  K_f = 0 with K_p, K_d > 0 is a position-controlled robot following the hand target.
  The link's damper is what damps the force loop: with the master held, the robot's
  force loop is m s^2 + K_f d_l s + K_f k_l (observers ideal).
"""

from __future__ import annotations

import math

from numba import njit

OPERATORS = ("none", "constant", "hand", "hammer", "robot")
NONE, CONSTANT, HAND, HAMMER, ROBOT = range(len(OPERATORS))

# The soft hand the analyses of a hand pressing a spring were built on (eq. 12's check,
# the delay table's hand-pressed spring, experiment 1's 200 N/m arm): the default hand
# until 0.2, which is too soft to hammer (core.params.OperatorParams).
SOFT_HAND = {"hand_stiffness_Npm": 200.0, "hand_damping_Nspm": 20.0, "hand_force_limit_N": 20.0}


@njit(cache=True, inline="always")
def hand_force(x_t, x, v, k, d, f_max):
    """Spring-damper hand toward x_t, limited to +-f_max [N]."""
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
def operator_force(kind, x_t, x_m, v_m, x_r, v_r, po):
    """Force of operator ``kind`` on the master, + in +x; ``po`` the operator parameters."""
    if kind == HAND:
        return hand_force(x_t, x_m, v_m, po.hand_stiffness_Npm, po.hand_damping_Nspm,
                          po.hand_force_limit_N)
    if kind == HAMMER:
        return hand_force(x_t, x_m, v_m, po.hammer_stiffness_Npm, po.hammer_damping_Nspm,
                          po.hammer_force_limit_N)
    if kind == CONSTANT:
        return po.constant_force_N
    if kind == ROBOT:
        return po.robot_link_stiffness_Npm * (x_r - x_m) + po.robot_link_damping_Nspm * (v_r - v_m)
    return 0.0


@njit(cache=True, inline="always")
def robot_acceleration(f_hat, x, v, x_t, mass_n, po):
    """Desired acceleration of the operator robot (its force and position loops)."""
    return (po.robot_force_gain * (po.constant_force_N - f_hat) / mass_n
            + po.robot_position_gain_ps2 * (x_t - x) - po.robot_velocity_gain_ps * v)
