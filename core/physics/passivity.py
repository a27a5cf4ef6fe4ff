"""Passivity of the teleoperator across a delayed channel: the time-domain passivity
observer and controller (``tdpa``) and wave variables (``wave``).

**Ports and energies (every mode).** The network whose passivity is watched is what
the bilateral controller and the channel make between the two devices: its ports are
the motors. At side i (m: master, s: slave) the network outputs the motor's force
command u_i (k_n i_ref after saturation, eq. 8) and takes in the device's velocity
estimate v_i, so each port has impedance causality. The power into the network is

    P_i[n] = -u_i[n] v_i[n]     [W]     (the motor absorbs energy when u opposes v)

(Ryu, Kwon and Hannaford 2004, "Stable teleoperation with time-domain passivity
control", IEEE T-RA 20(2), eq. (3), with the force and velocity of one port). The
devices, the operator and the environment lie outside: with the DOB's ideal tracking
m_n a = m_n a_des this is the operator's (environment's) power less what the device's
inertia stores. Each side integrates its input and output energy separately (Ryu,
Artigas and Preusche 2010, "A passive bilateral control scheme for a teleoperator with
time-varying communication delay", Mechatronics 20(7), eqs. (8)-(9)):

    E_in,i[n]  = T sum_k max(P_i[k], 0),   E_out,i[n] = T sum_k max(-P_i[k], 0)

(over runs of samples of one sign, gathered to ``ENERGY_QUANTUM_J``: :func:`port_energy`).
The energy still gathering (``pending``, at most the quantum either way) counts in the
side's own observer at once, so the controller sees every sample's outflow as it
happens; it reaches the other side once it has passed the quantum. The books are
therefore exact to within one quantum per side at any instant: the two-port is passive
with a stored energy of at most 2 ``ENERGY_QUANTUM_J`` to start from.

Each side sends its E_in through the channel with its packets (delayed, jittered and
lost like them: a held energy is an old, smaller one, so the check stays conservative).
The passivity observer (PO) of each side compares what it gave out with what the other
side has been seen to take in, credited with what its own controller dissipated
(Ryu, Artigas and Preusche 2010, eqs. (12)-(13), :func:`observer`):

    W_m[n] = E_in,s[n - D] - E_out,m[n] + pending_m[n] + E_pc,m[n - 1]
    W_s[n] = E_in,m[n - D] - E_out,s[n] + pending_s[n] + E_pc,s[n - 1]     [J]

W_m, W_s >= 0 for all n implies E_in,m + E_in,s - E_out,m - E_out,s >= 0: the two-port
has generated no energy. ``channel_energy`` (a recorded channel) is min(W_m, W_s) after
the controller has acted, the binding one (a sum would let one side's surplus hide the
other's deficit). With scaling, energy crossing from the master counts position_scale /
force_scale times at the slave (the ratio of the two ports' powers under ideal
tracking), and the inverse back.

**tdpa**, the passivity controller (PC) (Hannaford and Ryu 2002, "Time-domain passivity
control of haptic interfaces", IEEE T-RA 18(1), eqs. (11)-(13); Ryu, Artigas and
Preusche 2010, eq. (14)): at the port the observer measures, an impedance-type PC is a
variable damper in series with the motor force (:func:`damper`):

    alpha_i[n] = -W_i[n] / (T v_i[n]^2)   if W_i[n] < 0, else 0     [N s/m]
    u_i'[n]    = u_i[n] - alpha_i[n] v_i[n]
    E_pc,i[n]  = E_pc,i[n - 1] + T alpha_i[n] v_i[n]^2

so the energy the step would have given out beyond the budget is taken out in the same
step and W_i returns to exactly 0. It acts only while the observer is negative,
removes only this step's deficit and never holds the device: at v_i = 0 nothing can be
dissipated and nothing is commanded. Where the actuator's force limit cuts the damper
short, only what it could take out is credited, and the observer stays negative into
the next period. Every architecture here outputs motor forces, so both sides use the
impedance form (an admittance-type PC, which modifies a velocity, has no port to act
on). What it costs is the position drift the papers report: the slave lags where the
master's energy has not yet arrived.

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
# energy that must gather before it counts as in or out: 200x what one encoder count
# (500 nm) moves under the actuator's 10 N, 5 ms of a 0.2 W outflow. Smaller quanta let a
# side's small back-and-forth count as output every other sample, and the controller
# then cancels the DOB's hold of the operator's push step after step: the master is
# ratcheted forward and the slave presses harder (1e-4 J: 22 %, 1e-3 J: 15-17 % force
# error on the wall at 20 ms, tests/test_passivity.py)
ENERGY_QUANTUM_J = 1e-3


@njit(cache=True)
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


@njit(cache=True)
def observer(e_in_other, e_out, pending, e_pc):
    """The passivity observer of one side, W = E_in,other - E_out + pending + E_pc [J]: the
    energy the other side has been seen to take in (as received), less what this side
    gave out, plus its own energy still gathering (:func:`port_energy`) and what its
    controller has dissipated (Ryu, Artigas and Preusche 2010, eqs. (12)-(13))."""
    return e_in_other - e_out + pending + e_pc


@njit(cache=True)
def damper(u, v, W, T, u_max):
    """The impedance-type passivity controller at one motor port: (u', dissipated).

    While W < 0 [J] and the device moves (v [m/s] nonzero), a damper alpha = -W / (T v^2)
    in series with the force command u [N] (|u| <= u_max): u' = u - alpha v, clipped to
    +-u_max, and the energy T (u - u') v >= 0 it took out this period, which the caller
    credits to the observer (Hannaford and Ryu 2002, eqs. (11)-(13)). Unclipped, the
    credit is exactly -W."""
    if W >= 0.0 or v == 0.0:
        return u, 0.0
    out = u + W / (T * v)  # u - alpha v with alpha = -W / (T v^2)
    if out > u_max:
        out = u_max
    elif out < -u_max:
        out = -u_max
    return out, T * (u - out) * v


@njit(cache=True)
def wave_master(v_m, v_w, b, sqrt_2b):
    """(F_m, u_w): the force the master displays against v_m and the wave it sends."""
    return b * v_m - sqrt_2b * v_w, sqrt_2b * v_m - v_w


@njit(cache=True)
def wave_slave(u_w, f_s, b, sqrt_2b):
    """(v_sd, v_w): the velocity command decoded at the slave and the wave it returns,
    for a returned force f_s."""
    return (sqrt_2b * u_w - f_s) / b, u_w - sqrt_2b / b * f_s


def wave_rest(v: float, b: float) -> float:
    """Both waves of a channel at rest with the master at velocity v and no force:
    u_w = v_w = sqrt(b/2) v (F_m = 0, v_sd = v): where switching wave mode on starts."""
    return math.sqrt(0.5 * b) * v
