"""Passivity of the teleoperator across a delayed channel: the time-domain passivity
observer and controller (``tdpa``) and wave variables (``wave``).

**Ports and energies (every mode).** The teleoperator (both devices, their controllers
and the channel) is a two-port between the operator and the environment. Its power
inputs, from the RFOB forces (eq. 9, + against +x) and the velocity estimates, are

    P_m = -f_m v_m     (the operator's force on the master is -f_m)
    P_s = -f_s v_s     (the environment's force on the slave is -f_s)

less what the device itself stores (its kinetic energy and an end stop's spring,
:func:`device_energy`: a device giving back what the operator put into it is no
generation), and each side integrates its input and output energy separately (Ryu,
Artigas and Preusche 2010's network form of the time-domain passivity approach):

    E_in,i[n]  = T sum_k max(P_i[k], 0),   E_out,i[n] = T sum_k max(-P_i[k], 0)

(over runs of samples of one sign, gathered to ``ENERGY_QUANTUM_J``: :func:`port_energy`).

Each side sends its E_in through the channel with its packets (delayed, jittered and
lost like them: a held energy is an old, smaller one, so the check stays conservative).
The passivity observer of each side compares what it gave out with what the other side
has been seen to take in:

    W_m[n] = E_in,s[n - D] - E_out,m[n],    W_s[n] = E_in,m[n - D] - E_out,s[n]     [J]

W_m, W_s >= 0 for all n implies E_in,m + E_in,s - E_out,m - E_out,s >= 0: the two-port
has generated no energy. ``channel_energy`` (a recorded channel) is min(W_m, W_s), the
binding one (a sum would let one side's surplus hide the other's deficit). With
scaling, energy crossing from the master counts position_scale / force_scale times at
the slave (the ratio of the two ports' powers under ideal tracking), and the inverse back.

**tdpa** (Hannaford and Ryu 2002, "Time-domain passivity control of haptic interfaces",
IEEE T-RA 18(1); Ryu, Artigas and Preusche 2010, "A passivity-based controller for
bilateral teleoperation with time-varying delay", Control Eng. Practice 18(6)): while a
side's observer is negative, a variable damper on that side's device takes out what
would flow out: its gain is, each period, the one that stops the device's motion
against its external force within the period (:func:`limit`): the command is bounded
by c_stop, with

    c_stop = -m_n v / T                       (acceleration-controlled: a_des = -v/T)
    c_stop = -m_n v / T + f + b_n v           (force-controlled: m_n a = c - f - b_n v)

Motion with the external force (energy flowing in) is never resisted. This is Hannaford
and Ryu's damper alpha = -W/(T v^2) at the largest gain a sampled loop can apply
without reversing the motion (a damper that overshoots makes the device chatter, and
each reversal leaks energy the observer never gets back). The observer measures the
physical ports, so the limit reaches it through the device's motion a period later: W
can dip below zero by about one period's outflow; :data:`TOLERANCE_J` is the bound the
tests hold it to.

**wave** (Niemeyer and Slotine 1991, "Stable adaptive teleoperation", IEEE J. Oceanic
Eng. 16(1); 2004, "Telemanipulation with time delays", IJRR 23(9)): for the architecture
that sends a velocity forward and returns the force of the slave's servo
(``position-position``), the channel carries the waves instead, with wave impedance b:

    master:  F_m = b v_m - sqrt(2b) v_w,     u_w = sqrt(2b) v_m - v_w   (sent)
    slave:   v_sd = (sqrt(2b) u_w - F_s)/b,  v_w = u_w - sqrt(2/b) F_s   (sent)

where v_w, u_w are the waves received. The master displays -F_m; the slave's servo
(position-position's slave PD) tracks x_sd = integral of v_sd and returns its force F_s,
which depends on v_sd (its damping), so waves arriving at the slave are partly absorbed.
(force-position would return its RFOB force, which v_sd does not move: a free end, where
waves reflect without loss; core.params refuses that combination.) Then
F_m v_m = (u_w^2 - v_w^2)/2 at the master and F_s v_sd the same of the slave's waves,
so with u_w(slave) = u_w(master) D periods late and the converse the channel's energy
sum T (F_m v_m - F_s v_sd) (``link.e_wave``) is T/2 times the squares of the waves in
flight: >= 0 for any constant delay. Each side's wave is computed after it has heard
the other, so it leaves one period later: wave mode adds one control period each way.
Position drift: x_sd integrates velocity waves, so x_s need not return to x_m (waves in
flight, force, losses): shown, not corrected.
"""

from __future__ import annotations

import math

from numba import njit

PASSIVITY_MODES = ("off", "tdpa", "wave")
OFF, TDPA, WAVE = range(len(PASSIVITY_MODES))
TOLERANCE_J = 5e-3  # the most the observers may read below zero: ~2 ms of a 2 W outflow
# energy that must gather before it counts as in or out: 20x what one encoder count
# (500 nm) moves under the actuator's 10 N, 50x below the tolerance
ENERGY_QUANTUM_J = 1e-4


@njit(cache=True, inline="always")
def device_energy(v, x, pp):
    """What a device itself stores [J]: its kinetic energy at the velocity estimate v and,
    past an end stop at the encoder reading x, the stop's spring energy."""
    h = 0.5 * pp.mass_n_kg * v * v
    if x > pp.x_max_m:
        pen = x - pp.x_max_m
        h += 0.5 * pp.stop_stiffness_Npm * pen * pen
    elif x < pp.x_min_m:
        pen = pp.x_min_m - x
        h += 0.5 * pp.stop_stiffness_Npm * pen * pen
    return h


@njit(cache=True, inline="always")
def port_energy(e_in, e_out, pending, dE):
    """(E_in, E_out, pending) after an energy dE [J] entered the port (out if negative).

    The increments gather in ``pending`` until it passes ENERGY_QUANTUM_J either way, and
    only then count as in or out: a sensor dithering between two encoder counts moves
    energy back and forth that cancels there, where a split sample by sample would
    count every other sample as output and drain the observer for ever."""
    pending += dE
    if pending > ENERGY_QUANTUM_J:
        return e_in + pending, e_out, 0.0
    if pending < -ENERGY_QUANTUM_J:
        return e_in, e_out - pending, 0.0
    return e_in, e_out, pending


@njit(cache=True, inline="always")
def limit(c, c_stop, f, W):
    """The TDPA controller on one side: command c [N] limited, while the observer W [J]
    is negative, so that the device cannot move against its external force f (+ against
    +x) in the next period: at most c_stop (the command that stops it within the period)
    when f > 0, at least c_stop when f < 0. Motion with the external force (energy in)
    is never resisted."""
    if W >= 0.0:
        return c
    if f > 0.0 and c > c_stop:
        return c_stop
    if f < 0.0 and c < c_stop:
        return c_stop
    return c


@njit(cache=True, inline="always")
def wave_master(v_m, v_w, b, sqrt_2b):
    """(F_m, u_w): the force the master displays against v_m and the wave it sends."""
    return b * v_m - sqrt_2b * v_w, sqrt_2b * v_m - v_w


@njit(cache=True, inline="always")
def wave_slave(u_w, f_s, b, sqrt_2b):
    """(v_sd, v_w): the velocity command decoded at the slave and the wave it returns,
    for a returned force f_s."""
    return (sqrt_2b * u_w - f_s) / b, u_w - sqrt_2b / b * f_s


def wave_rest(v: float, b: float) -> float:
    """Both waves of a channel at rest with the master at velocity v and no force:
    u_w = v_w = sqrt(b/2) v (F_m = 0, v_sd = v): where switching wave mode on starts."""
    return math.sqrt(0.5 * b) * v
