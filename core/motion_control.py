"""Fig. 2's motion-control system: one DOB plant pressing a spring, for the yank SNR (eq. 43).

One 1-DOF plant (eqs. 1-6) made acceleration-controllable by a DOB (eqs. 5-8), a PD
position controller on it, and a pure spring environment (eq. 11) from x_e on:

    a_des = kp (x_ref - x_enc) - kd v_hat          (PD on the DOB plant, eq. 8)
    u     = m_n a_des + f_dis_hat                  (current reference as a force)
    f_hat = RFOB (eq. 9),  f_env = k_e (x - x_e)   (eq. 11, so d f_env/dt = k_e x', eq. 12)

The RFOB force is differentiated two ways inside the loop (neither is fed back):
the alpha-beta-gamma filter (eqs. 34-39, its rate state) and backward Euler followed
by a 3rd-order low-pass (core.filters.euler_lp_step). The reference may carry white
noise; :func:`snr` is eq. (43). Sensors, observers and filters are core's own
(core.plant, core.observers, core.filters), integrated the way core.kernel does it:
``substeps`` semi-implicit Euler sub-steps per control period with the force held.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .environments import contact
from .filters import abg_step, check_alpha_beta_gamma, euler_lp_step
from .observers import observer_step
from .plant import acceleration, encoder, pseudo_derivative

# rows of the output array
ROWS = ("x", "v", "f_env", "f_hat", "yank_abg", "yank_lp", "yank_true")
R_X, R_V, R_FENV, R_FHAT, R_YABG, R_YLP, R_YTRUE = range(len(ROWS))
FAR = 1e9  # m: end stops out of reach


@njit(cache=True)
def _run(x_ref, out, T, nsub, m, b, kp, kd, g_dis, g_reac, g_v, enc, k_e, x_e,
         alpha, beta, gamma, wc):
    inv_T = 1.0 / T
    dt = T / nsub
    a_v = math.exp(-g_v * T)
    a_dis = 1.0 - math.exp(-g_dis * T)
    a_reac = 1.0 - math.exp(-g_reac * T)
    a_lp = math.exp(-wc * T)
    x = x_ref[0]
    v = 0.0
    x_prev = encoder(x, enc)
    v_hat = 0.0
    u = 0.0
    z_dis = 0.0
    z_reac = 0.0
    q = qd = qdd = 0.0
    lp_prev = lp1 = lp2 = lp3 = 0.0
    for k in range(x_ref.shape[0]):
        # sensors, DOB, RFOB (friction identified exactly: b_n = b), yank filters
        x_enc = encoder(x, enc)
        v_hat = pseudo_derivative(v_hat, x_enc, x_prev, inv_T, a_v)
        x_prev = x_enc
        z_dis, f_dis = observer_step(z_dis, u, v_hat, g_dis * m, a_dis)
        z_reac, f_hat = observer_step(z_reac, u - b * v_hat, v_hat, g_reac * m, a_reac)
        q, qd, qdd = abg_step(q, qd, qdd, f_hat, T, alpha, beta, gamma)
        if k == 0:
            lp_prev = f_hat  # no derivative kick from the zero initial state
        lp_prev, lp1, lp2, lp3 = euler_lp_step(lp_prev, lp1, lp2, lp3, f_hat, inv_T, a_lp)
        # PD position control on the acceleration-controlled plant
        u = m * (kp * (x_ref[k] - x_enc) - kd * v_hat) + f_dis
        out[R_X, k] = x
        out[R_V, k] = v
        out[R_FENV, k] = contact(x - x_e, 0.0, k_e, 0.0)
        out[R_YTRUE, k] = k_e * v if x > x_e else 0.0  # eq. (12)
        out[R_FHAT, k] = f_hat
        out[R_YABG, k] = qd
        out[R_YLP, k] = lp3
        for _ in range(nsub):
            f_e = contact(x - x_e, 0.0, k_e, 0.0)
            v += dt * acceleration(x, v, u, f_e, m, b, 0.0, 0.0, -FAR, FAR, 1.0, 0.0)
            x += dt * v


def simulate_motion_control(x_ref, T: float = 1e-4, substeps: int = 10, mass_kg: float = 0.3,
                            viscous_Nspm: float = 1.0, kp: float = 3000.0, kd: float = 200.0,
                            g_dis_radps: float = 1000.0, g_reac_radps: float = 1000.0,
                            velocity_cutoff_radps: float = 2000.0, encoder_m: float = 500e-9,
                            k_env_Npm: float = 1000.0, x_env_m: float = 0.0, alpha: float = 0.5,
                            beta: float = 0.0005, gamma: float = 0.000002,
                            lp_cutoff_radps: float = 1000.0) -> dict[str, np.ndarray]:
    """Run the loop over the sampled reference ``x_ref`` [m]; returns {row: array} (ROWS).

    Defaults: the rig's plant (0.3 kg, 1 N s/m, 500 nm encoder), DOB/RFOB at 1000 rad/s,
    Table I's position gains as the PD (kp = y1, kd = w1) and Table I's filter.
    """
    check_alpha_beta_gamma(alpha, beta, gamma)
    ref = np.ascontiguousarray(x_ref, dtype=np.float64)
    if ref.ndim != 1 or not np.all(np.isfinite(ref)):
        raise ValueError("x_ref must be a finite one-dimensional array")
    for name, v in (("T", T), ("mass_kg", mass_kg), ("kp", kp), ("kd", kd),
                    ("g_dis_radps", g_dis_radps), ("g_reac_radps", g_reac_radps),
                    ("velocity_cutoff_radps", velocity_cutoff_radps), ("encoder_m", encoder_m),
                    ("k_env_Npm", k_env_Npm), ("lp_cutoff_radps", lp_cutoff_radps)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name}={v!r}: must be a finite number > 0")
    out = np.zeros((len(ROWS), ref.shape[0]))
    _run(ref, out, float(T), int(substeps), float(mass_kg), float(viscous_Nspm), float(kp),
         float(kd), float(g_dis_radps), float(g_reac_radps), float(velocity_cutoff_radps),
         float(encoder_m), float(k_env_Npm), float(x_env_m), float(alpha), float(beta),
         float(gamma), float(lp_cutoff_radps))
    return {name: out[i] for i, name in enumerate(ROWS)}


def snr(estimate, truth) -> float:
    """Eq. (43): rms(u) / rms(n) with u the noise-free signal and n = w - u the noise."""
    u = np.asarray(truth, float)
    n = np.asarray(estimate, float) - u
    return float(np.sqrt(np.mean(u * u)) / np.sqrt(np.mean(n * n)))
