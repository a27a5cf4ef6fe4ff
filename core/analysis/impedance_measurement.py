"""The transmitted impedance measured on the nonlinear 10 kHz simulation, to check
:func:`core.transparency` against.

The operator is a pure force source (``constant``) whose force is set every control
period to a preload plus a multisine,

    F_h[k] = F_0 + sum_i a_i sin(w_i k T + phi_i),    phi_i = -pi i (i - 1) / n     (Schroeder)

with every w_i a whole number of cycles in the record window (so each sits on one DFT
bin, no leakage) and Schroeder's phases keeping the peak low (the contact must never
open, the motors never saturate). The loop is settled under F_0 first, then driven for
``lead_s`` before the window is recorded. From the window's DFT at each w_i,

    Z_t(w_i) = F_h(w_i) / (j w_i X_m(w_i)),

with F_h the recorded true operator force ``f_op`` (held over each period, as the
linearisation's input is) and X_m the master's encoder reading ``x_m`` (the true position
quantised to ``encoder_m``). The master's amplitude at w_i, in encoder counts, says
whether the response is above the encoder's resolution.

Everything the simulation runs is the real kernel (quantised encoders, unilateral
contact, saturation, the channel's ring buffer); only the force is written between
periods, by a numba loop so it costs no Python call per period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..physics.kernel import advance
from ..records import new_samples
from ..scenarios import Scenario
from ..simulation import Simulation

DEFAULT_FREQUENCIES_HZ = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 35.0, 50.0, 70.0, 100.0)


@njit(cache=True)
def _drive(S, P, out, force):
    """One period per sample of ``force``: the operator's force set, then the kernel
    advanced (stops at a fault; returns the periods run)."""
    for i in range(force.shape[0]):
        P[0].operator.constant_force_N = force[i]
        if advance(S, P, out, i, 1) != 1 or S[0].fault != 0:
            return i + 1
    return force.shape[0]


@dataclass
class Measurement:
    """frequencies_hz; Z_t: the measured transmitted impedance [N s/m]; counts: the
    master's amplitude at each frequency in encoder counts; amplitude_N: the force
    amplitude per frequency; fault: the guard's report ("" if none); contact_lost:
    whether the slave ever left the environment (wall, spring) during the window."""

    frequencies_hz: np.ndarray
    Z_t: np.ndarray
    counts: np.ndarray
    amplitude_N: np.ndarray
    fault: str
    contact_lost: bool


def measure(params, environment: str = "wall", frequencies_hz=DEFAULT_FREQUENCIES_HZ,
            preload_N: float = 3.0, amplitude_N: float = 0.25, window_s: float = 2.0,
            settle_s: float = 1.0, lead_s: float = 1.0) -> Measurement:
    """Measure Z_t on the nonlinear simulation of ``params`` (module doc).

    environment: "wall" or "spring" (the slave starts at its surface, pressed by the
    preload) or "free" (no preload). frequencies_hz: each a whole number of cycles in
    window_s (ValueError otherwise). amplitude_N: each sinusoid's amplitude; the
    multisine's peak must stay below the preload in contact (ValueError otherwise)."""
    T = params.T_s
    f = np.asarray(frequencies_hz, float)
    cycles = f * window_s
    if f.ndim != 1 or len(f) == 0 or np.any(f <= 0) or np.any(np.abs(cycles - np.round(cycles)) > 1e-9):
        raise ValueError(f"frequencies_hz={frequencies_hz!r}: each must be > 0 and a whole number of "
                         f"cycles in window_s={window_s!r}")
    if environment not in ("free", "wall", "spring"):
        raise ValueError(f"environment={environment!r}: must be 'free', 'wall' or 'spring'")
    n_f = len(f)
    phases = -math.pi * np.arange(n_f) * (np.arange(n_f) - 1) / n_f
    n_win = int(round(window_s / T))
    t_all = np.arange(int(round((lead_s) / T)) + n_win) * T
    wave = amplitude_N * np.sin(2 * math.pi * f[None, :] * t_all[:, None] + phases[None, :]).sum(axis=1)
    pre = 0.0 if environment == "free" else float(preload_N)
    if pre and np.max(np.abs(wave)) >= pre:
        raise ValueError(f"amplitude_N={amplitude_N!r}: the multisine's peak {np.max(np.abs(wave)):.3g} N "
                         f"must stay below preload_N={preload_N!r} to keep the contact closed")
    e = params.environment
    x0 = {"wall": e.wall_m, "spring": e.spring_m, "free": 0.0}[environment]
    sim = Simulation(params.replace(constant_force_N=pre), Scenario("impedance", environment, "constant",
                                                                    x_m0=x0, x_s0=x0), buffer=1)
    n_settle = int(round(settle_s / T))
    out = new_samples(max(n_settle, len(t_all)))
    done = _drive(sim.S, sim.P, out, np.full(n_settle, pre))
    force = pre + wave
    if done == n_settle:
        done = _drive(sim.S, sim.P, out, force)
    fault = sim.fault
    nan = np.full(n_f, np.nan)
    if fault or done < len(force):
        return Measurement(f, nan + 0j, nan, np.full(n_f, amplitude_N), fault or "stopped", False)
    w = out[len(force) - n_win:len(force)]
    F = np.fft.rfft(w["f_op"])
    X = np.fft.rfft(w["x_m"])
    k = np.round(f * window_s).astype(int)
    omega = 2 * math.pi * f
    Z = F[k] / (1j * omega * X[k])
    counts = 2.0 * np.abs(X[k]) / n_win / params.master.encoder_m
    lost = bool(environment != "free" and np.any(w["f_env"] <= 0.0))
    return Measurement(f, Z, counts, np.full(n_f, amplitude_N), "", lost)
