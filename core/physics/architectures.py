"""Bilateral control architectures: what each side commands from its own signals and the
other side's, as the channel delivered them (core.physics.channel).

Every law is written in the frame of the side that computes it. The channel's scaling
turns the other side's signals into that frame: the slave reads the master's position,
velocity (and acceleration) times alpha_p = ``position_scale`` and its force and yank
divided by alpha_f = ``force_scale``; the master reads the slave's position, velocity
divided by alpha_p and its force and yank times alpha_f. So the slave follows alpha_p x_m
and the operator feels alpha_f times the slave's force. Primes below mark received,
scaled signals; e_p = x_m - x_s' at the master and x_m' - x_s at the slave, likewise
e_v; e_f = f_m + f_s' and f_m' + f_s, e_y likewise. m_n, b_n: each side's nominal mass
and viscous friction; kappa = alpha_p alpha_f.

Each law gives a command c [N] per side and whether the side adds its DOB's
disturbance estimate (eq. 8): u = c + f_dis_hat (acceleration-controlled, c = m_n a_des)
or u = c (force-controlled). With no delay and ideal sensing all four are transparent
in free motion and in contact in the static sense; they differ in dynamics and in what
delay does to them.

``acceleration`` (default; the paper, eqs. 31-33, P force control is w2 = 0): both sides
acceleration-controlled,

    a_m = -sigma1 (w1 e_v + y1 e_p) - sigma3 (w2 e_y + y2 e_f)
    a_s = +sigma2 (w1 e_v + y1 e_p) - sigma3_s (w2 e_y + y2 e_f)

(sigmas: core.physics.controller.scaled_sigmas; kappa = 1 gives eqs. 32-33).

``position-position``: PD on the position error at each side, no force sensing, no DOB
(a DOB would reject the operator's own push):

    c_m = -kappa/(1+kappa) m_n (y1 e_p + w1 e_v),   c_s = 1/(1+kappa) m_n (y1 e_p + w1 e_v)

so with equal masses e_p obeys eq. (27) in free motion, and in static contact the
operator feels alpha_f times the environment's force through the coupling spring.

``force-position``: the slave is a position servo on the master's position (DOB on,
a_s = y1 e_p + w1 e_v: eq. 27 for the tracking error), the master a force display of
the slave's RFOB force (no DOB): c_m = -f_s'.

``four-channel``: Lawrence's four-channel scheme (D. A. Lawrence, "Stability and
transparency in bilateral teleoperation", IEEE T-RA 9(5), 1993), force-controlled on
both sides, with the plant impedances Z_m = m_n,m s + b_n,m, Z_s = m_n,s s + b_n,s
(velocity to force), local PD controllers C_m = C_s = m_n (w1 + y1/s) and the gains of
ideal transparency C_1 = Z_s + C_s, C_2 = 1, C_3 = 1, C_4 = -(Z_m + C_m):

    c_m = -C_m (v_m) - C_4 (v_s') - C_2 F_e' = -m_n,m (y1 e_p + w1 e_v) + m_n,m a_s' + b_n,m v_s' - f_s'
    c_s = -C_s (v_s) + C_1 (v_m') + C_3 F_h' = +m_n,s (y1 e_p + w1 e_v) + m_n,s a_m' + b_n,s v_m' - f_m'

(F_h = -f_m, F_e = f_s), except that each side feeds back part of its own force estimate
and receives the rest of the other's: c_m carries kappa/(1+kappa) f_m - 1/(1+kappa) f_s'
and c_s carries 1/(1+kappa) f_s - kappa/(1+kappa) f_m' instead of -f_s' and -f_m' (halves
without scaling). That is Hashtrudi-Zaad and Salcudean's local force feedback
(C_6 = -kappa/(1+kappa), C_5 = -1/(1+kappa), C_2 = 1 + C_6, C_3 = 1 + C_5: "Transparency in
time-delayed systems and the effect of local force feedback for transparent
teleoperation", IEEE T-RA 18(1), 2002), which keeps ideal transparency; this split is
the one that makes the lags of the two RFOBs cancel in the devices' common motion and,
with scaling (kappa != 1), keeps the forces out of the position error. Lawrence's
C_2 = C_3 = 1 counts each force twice in the common motion (once physically, once
through the channel) and leaks them into the position error when scaled: with
position_scale = force_scale = 2 it rings against the steel wall without delay (tests).

With exact accelerations, no delay and nominal plants the two equations give
(Z_m + C_m + Z_s + C_s) e_v = 0 and F_h = alpha_f F_e: velocity and force are
transmitted exactly (ideal transparency, Lawrence's hybrid matrix); e_p obeys eq. (27).
The other side's acceleration a' is each side's difference of the received velocity
through a first-order lag of cut-off g_a. The common motion then obeys
m_n (1 + kappa) s/(s + g_a) s x = F_h - alpha_f F_e: below g_a the devices' mass is
hidden, above it felt. Against a spring k and an operator of damping D that is
m_n (1+kappa) s^3 + D s^2 + (k + g_a D) s + g_a k = 0, stable (Routh) for any stiffness
only if g_a < D / (m_n (1 + kappa)); g_a = 18 N s/m / (m_n (1 + kappa))
(``ACCEL_DAMPING_NSPM``; 30 rad/s for 0.3 kg unscaled) keeps it so for the hand's
20 N s/m. That is Lawrence's trade: transparency up to g_a, stability above. The
operator feels Z_t = kappa Z_e + m_n (1 + kappa) s^2/(s + g_a) (core.transparency.
four_channel_closed_form): unscaled on a 1000 N/m spring within 1 dB of Z_e below ~4 Hz.
``ChannelParams.accel_cutoff_radps`` sets g_a (0: this rule).

The DOB's own estimate, (u - f_dis_hat)/m_n = a + s/(s + g_dis) f_d/m_n, would be faster
(g_dis = 1000 rad/s) but is not offered: it is local to each side, so it would need a
packet column of its own (the packet's extra signal is the yank), it carries every
change of the disturbance f_d, contact force included, through at high frequency, and
by the Routh bound above a faster estimate loses stiff contacts unless the operator's
damping grows with it. A higher ``accel_cutoff_radps`` shows that trade directly.
"""

from __future__ import annotations

from numba import njit

from .controller import desired_accelerations

ARCHITECTURES = ("acceleration", "position-position", "force-position", "four-channel")
ACCELERATION, POSITION_POSITION, FORCE_POSITION, FOUR_CHANNEL = range(len(ARCHITECTURES))
PLUGIN = len(ARCHITECTURES)  # the code of every controller plugin (core.plugins): the law is data
# the architectures whose channel can carry wave variables: velocity forward, and back a
# force that depends on it (the slave servo's). force-position returns a sensed force the
# velocity command does not move: its waves would reflect at both ends without loss.
WAVE_ARCHITECTURES = ("position-position",)
# TDPA's observer sits at the motors (core.physics.passivity): force-position's master only shows
# the slave's force, zero in free motion, so no energy enters there that a passive
# controller could let the slave's servo spend, and the slave could never be moved
TDPA_ARCHITECTURES = tuple(a for a in ARCHITECTURES if a != "force-position")
# four-channel: the acceleration estimate's cut-off is g_a = this / (m_n (1 + kappa)) (see
# the module docstring): 30 rad/s for the 0.3 kg devices unscaled, unless
# ChannelParams.accel_cutoff_radps sets it (core.params.SimParams.accel_cutoff_in_use_radps)
ACCEL_DAMPING_NSPM = 18.0


@njit(cache=True)
def acceleration_master(e_p, e_v, e_f, e_y, c, d, m_n):
    """c_m = m_n a_m, eq. (32) with the scaled sigmas."""
    return m_n * desired_accelerations(e_p, e_v, e_f, e_y, c.y1, c.w1, c.y2, d.w2,
                                       d.sigma1, d.sigma2, d.sigma3)[0]


@njit(cache=True)
def acceleration_slave(e_p, e_v, e_f, e_y, c, d, m_n):
    """c_s = m_n a_s, eq. (33) with the scaled sigmas."""
    return m_n * desired_accelerations(e_p, e_v, e_f, e_y, c.y1, c.w1, c.y2, d.w2,
                                       d.sigma1, d.sigma2, d.sigma3_s)[1]


@njit(cache=True)
def position_pd(e_p, e_v, c, m_n):
    """m_n (y1 e_p + w1 e_v): the position channel's force [N] on a mass m_n (eq. 27)."""
    return m_n * (c.y1 * e_p + c.w1 * e_v)


@njit(cache=True)
def wave_pd_force(x_sd, x_s, u_w, v_s, k, dmp, b, sqrt_2b):
    """The slave servo force of position-position in wave mode, F_s = k (x_sd - x_s) +
    dmp (v_sd - v_s) with v_sd = (sqrt(2b) u_w - F_s)/b (core.physics.passivity), solved for F_s."""
    return (k * (x_sd - x_s) + dmp * (sqrt_2b * u_w / b - v_s)) / (1.0 + dmp / b)


@njit(cache=True)
def lag_derivative(est, v_prev, v_now, inv_T, one_minus_a):
    """The derivative of a sampled velocity through a first-order lag: new estimate."""
    return est + one_minus_a * ((v_now - v_prev) * inv_T - est)
