"""Fig. 2's motion-control system: one DOB plant pressing a spring, for the yank SNR (eq. 43).

One 1-DOF plant (eqs. 1-6) made acceleration-controllable by a DOB (eqs. 5-8), a PD
position controller on it, and a pure spring environment (eq. 11) from x_e on:

    a_des = kp (x_ref - x_enc) - kd v_hat          (PD on the DOB plant, eq. 8)
    u     = m_n a_des + f_dis_hat                  (current reference as a force)
    f_hat = RFOB (eq. 9),  f_env = k_e (x - x_e)   (eq. 11, so d f_env/dt = k_e x', eq. 12)

The RFOB force is differentiated two ways inside the loop (neither is fed back):
the alpha-beta-gamma filter (eqs. 34-39, its rate state) and backward Euler followed
by a 3rd-order low-pass (core.physics.filters.euler_lp_step). The reference may carry white
noise; :func:`snr` is eq. (43). Sensors, observers and filters are core's own
(core.physics.plant, core.physics.observers, core.physics.filters), integrated the way
core.physics.kernel does it:
``substeps`` semi-implicit Euler sub-steps per control period with the force held.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import PlantParams
from ..physics.environments import contact
from ..physics.filters import check_alpha_beta_gamma, yank_step
from ..physics.observers import estimate_forces
from ..physics.plant import acceleration, encoder, motor_force, sense
from ..records import PLANT_STATE, plant_record

# rows of the output array
ROWS = ("x", "v", "f_env", "f_hat", "yank_abg", "yank_lp", "yank_true")
R_X, R_V, R_FENV, R_FHAT, R_YABG, R_YLP, R_YTRUE = range(len(ROWS))
FAR = 1e9  # m: end stops out of reach


@njit(cache=True)
def _run(x_ref, out, S, PP, T, nsub, kp, kd, g_dis, g_reac, k_e, x_e, alpha, beta, gamma, wc):
    inv_T = 1.0 / T
    dt = T / nsub
    ps, pp = S[0], PP[0]
    a_v = math.exp(-pp.velocity_cutoff_radps * T)
    a_dis = 1.0 - math.exp(-g_dis * T)
    a_reac = 1.0 - math.exp(-g_reac * T)
    a_lp = math.exp(-wc * T)
    for k in range(x_ref.shape[0]):
        # the kernel's own sensors, DOB, RFOB (friction identified exactly) and filters
        sense(ps, pp, inv_T, a_v)
        estimate_forces(ps, pp, g_dis, g_reac, a_dis, a_reac)
        if k == 0:
            ps.lp_prev = ps.f  # no derivative kick from the zero initial state
        yank_step(ps, T, inv_T, alpha, beta, gamma, a_lp, False)
        # PD position control on the acceleration-controlled plant (eq. 8)
        u = motor_force(ps, pp, kp * (x_ref[k] - ps.x_enc) - kd * ps.v_est)
        x, v = ps.x, ps.v
        out[R_X, k] = x
        out[R_V, k] = v
        out[R_FENV, k] = contact(x - x_e, 0.0, k_e, 0.0)
        out[R_YTRUE, k] = k_e * v if x > x_e else 0.0  # eq. (12)
        out[R_FHAT, k] = ps.f
        out[R_YABG, k] = ps.qd
        out[R_YLP, k] = ps.lp3
        for _ in range(nsub):
            v += dt * acceleration(x, v, u, contact(x - x_e, 0.0, k_e, 0.0), pp)
            x += dt * v
        ps.x, ps.v = x, v


def simulate_motion_control(x_ref, T: float = 1e-4, substeps: int = 10, mass_kg: float = 0.3,
                            viscous_Nspm: float = 1.0, kp: float = 3000.0, kd: float = 200.0,
                            g_dis_radps: float = 1000.0, g_reac_radps: float = 1000.0,
                            velocity_cutoff_radps: float = 2000.0, encoder_m: float = 500e-9,
                            k_env_Npm: float = 1000.0, x_env_m: float = 0.0, alpha: float = 0.5,
                            beta: float = 0.0005, gamma: float = 0.000002,
                            lp_cutoff_radps: float = 1000.0) -> dict[str, np.ndarray]:
    """Run the loop over the sampled reference ``x_ref`` [m]; returns {row: array} (ROWS).

    Defaults: the rig's plant (0.3 kg, 1 N s/m, 500 nm encoder), DOB/RFOB at 1000 rad/s,
    Table I's position gains as the PD (kp = y1, kd = w1) and Table I's filter. The
    actuator is not saturated here (Fig. 2 is about the differentiators).
    """
    check_alpha_beta_gamma(alpha, beta, gamma)
    ref = np.ascontiguousarray(x_ref, dtype=np.float64)
    if ref.ndim != 1 or not np.all(np.isfinite(ref)):
        raise ValueError("x_ref must be a finite one-dimensional array")
    for name, v in (("T", T), ("kp", kp), ("kd", kd), ("g_dis_radps", g_dis_radps),
                    ("g_reac_radps", g_reac_radps), ("k_env_Npm", k_env_Npm),
                    ("lp_cutoff_radps", lp_cutoff_radps)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name}={v!r}: must be a finite number > 0")
    plant = PlantParams(mass_kg=mass_kg, mass_n_kg=mass_kg, viscous_Nspm=viscous_Nspm,
                        viscous_n_Nspm=viscous_Nspm, force_limit_N=1e300, encoder_m=encoder_m,
                        velocity_cutoff_radps=velocity_cutoff_radps, x_min_m=-FAR, x_max_m=FAR,
                        stop_stiffness_Npm=1.0, stop_damping_Nspm=0.0)
    S = np.zeros(1, PLANT_STATE).view(np.recarray)
    S[0].x = ref[0]
    S[0].x_enc = encoder(ref[0], encoder_m)
    out = np.zeros((len(ROWS), ref.shape[0]))
    _run(ref, out, S, plant_record(plant), float(T), int(substeps), float(kp), float(kd),
         float(g_dis_radps), float(g_reac_radps), float(k_env_Npm), float(x_env_m), float(alpha),
         float(beta), float(gamma), float(lp_cutoff_radps))
    return {name: out[i] for i, name in enumerate(ROWS)}


def snr(estimate, truth) -> float:
    """Eq. (43): rms(u) / rms(n) with u the noise-free signal and n = w - u the noise
    (inf when there is no noise at all)."""
    u = np.asarray(truth, float)
    n = np.asarray(estimate, float) - u
    rn = float(np.sqrt(np.mean(n * n)))
    return float(np.sqrt(np.mean(u * u))) / rn if rn > 0 else math.inf


# -- Fig. 2: the yank SNR of both differentiators --------------------------------------------
SNR_WARMUP_S = 1.0  # the filters start from zero: the first second is not scored


def fig2_reference(duration: float, T: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """(t, x_ref): a smooth 'arbitrary' reference pressing the spring at x_e = 0,
    3 mm + 2 mm sin(pi t) + 1 mm sin(2.6 pi t) [m]."""
    t = np.arange(int(round(duration / T))) * T
    return t, 0.003 + 0.002 * np.sin(2 * np.pi * 0.5 * t) + 0.001 * np.sin(2 * np.pi * 1.3 * t)


def yank_snrs(ref, clean: dict, sigma: float, cutoffs=(1000.0,), T: float = 1e-4, seed: int = 1):
    """Eq. (43) SNRs of the yank estimates when white noise of std ``sigma`` [m] per sample
    is added to the reference; returns (snrs, noisy run).

    ``clean`` is the noise-free run (:func:`simulate_motion_control` of ``ref``). Keys:
    ``abg`` and ``euler_<wc>`` score the estimate against the *true* noise-free yank
    k_e x' (eq. 12); ``*_same_estimator`` against the same estimator in the noise-free
    run (only the noise counts, not the lag). Scored after SNR_WARMUP_S."""
    from ..physics.filters import euler_lowpass_derivative

    rng = np.random.default_rng(seed)
    noisy = simulate_motion_control(ref + sigma * rng.standard_normal(len(ref)), T=T)
    s = slice(int(round(SNR_WARMUP_S / T)), None)
    truth = clean["yank_true"][s]
    out = {"abg": snr(noisy["yank_abg"][s], truth),
           "abg_same_estimator": snr(noisy["yank_abg"][s], clean["yank_abg"][s])}
    for wc in cutoffs:
        y = euler_lowpass_derivative(noisy["f_hat"], T, wc)
        yc = euler_lowpass_derivative(clean["f_hat"], T, wc)
        out[f"euler_{wc:.0f}"] = snr(y[s], truth)
        out[f"euler_{wc:.0f}_same_estimator"] = snr(y[s], yc[s])
    return out, noisy


def calibrate_noise(ref, clean: dict, target_snr: float, cutoff: float = 1000.0, T: float = 1e-4,
                    bracket=(1e-6, 1e-2), rtol: float = 1e-3, max_iter: int = 40) -> dict:
    """The noise std sigma [m] at which the baseline (Euler + LP at ``cutoff``) has SNR
    ``target_snr``: bisection in log sigma on the bracket (the SNR falls as sigma grows).
    Returns {"sigma_m", "snr" at sigma, "converged": the bracket shrank below rtol
    relative, "iterations"}; ValueError if the target is not inside the bracket."""
    key = f"euler_{cutoff:.0f}"

    def f(sigma):
        return yank_snrs(ref, clean, sigma, (cutoff,), T)[0][key]

    lo, hi = bracket
    if not (f(lo) > target_snr > f(hi)):
        raise ValueError(f"target_snr={target_snr!r}: not between the SNRs at sigma = {lo:g} and {hi:g} m")
    it = 0
    while hi / lo - 1.0 > rtol and it < max_iter:
        mid = math.sqrt(lo * hi)
        if f(mid) > target_snr:
            lo = mid
        else:
            hi = mid
        it += 1
    sigma = math.sqrt(lo * hi)
    return {"sigma_m": sigma, "snr": f(sigma), "converged": hi / lo - 1.0 <= rtol, "iterations": it}
