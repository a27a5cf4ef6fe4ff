"""Force differentiators: the alpha-beta-gamma filter (eqs. 34-42) and the baseline.

The alpha-beta-gamma filter tracks a signal q with a constant-acceleration model:

    predict (34)-(36):  q_p  = q_h + T qd_h + T^2/2 qdd_h,  qd_p = qd_h + T qdd_h,
                        qdd_p = qdd_h
    update  (37)-(39):  r = q_o - q_p,  q_h = q_p + alpha r,  qd_h = qd_p + beta/T r,
                        qdd_h = qdd_p + gamma/(2 T^2) r

It is exact on polynomials up to degree 2 once the transient has died out: a
parabola is a fixed point of the prediction, so the residual r is zero there.

The baseline is backward Euler, (q[k] - q[k-1]) / T, followed by a 3rd-order low-pass
(wc/(s+wc))^3: three cascaded first-order stages, each discretised exactly for a
held input (pole exp(-wc T)), so the filter never overshoots.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .plant import flush

# Yank sources: the paper's alpha-beta-gamma filter, or its Fig. 2 baseline.
YANK_SOURCES = ("abg", "euler_lp")
ABG, EULER_LP = range(len(YANK_SOURCES))


def check_alpha_beta_gamma(alpha: float, beta: float, gamma: float) -> None:
    """Raise ValueError naming the violated Jury bound, eqs. (40)-(42)."""
    for name, v in (("alpha", alpha), ("beta", beta), ("gamma", gamma)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v):
            raise ValueError(f"{name}={v!r}: must be a finite real number")
    if not (0.0 < alpha < 2.0):
        raise ValueError(f"alpha={alpha!r}: must satisfy 0 < alpha < 2 (eq. 40)")
    if not (0.0 < beta < 4.0 - 2.0 * alpha):
        raise ValueError(
            f"beta={beta!r}: must satisfy 0 < beta < 4 - 2*alpha = {4.0 - 2.0 * alpha:g} (eq. 41)"
        )
    bound = 4.0 * alpha * beta / (2.0 - alpha)
    if not (0.0 < gamma < bound):
        raise ValueError(
            f"gamma={gamma!r}: must satisfy 0 < gamma < 4*alpha*beta/(2-alpha) = {bound:g} (eq. 42)"
        )


def gain_bounds(name: str, alpha: float, beta: float, gamma: float) -> tuple[float, float, str] | None:
    """(lo, hi, why): the open interval eqs. (40)-(42) leave to the gain ``name`` with the
    other two as they are, and the rule in words; None for a name that is not a gain.
    From 0 < alpha < 2 (40), 0 < beta < 4 - 2 alpha (41), 0 < gamma < 4 alpha beta/(2 - alpha) (42):

    - alpha: 2 gamma/(4 beta + gamma) < alpha < min(2, (4 - beta)/2)
    - beta:  gamma (2 - alpha)/(4 alpha) < beta < 4 - 2 alpha
    - gamma: 0 < gamma < 4 alpha beta/(2 - alpha)
    """
    a, b, g = alpha, beta, gamma
    if name == "alpha":
        lo, hi = 2 * g / (4 * b + g), min(2.0, (4 - b) / 2)
        return lo, hi, f"with beta = {b:g} and gamma = {g:g}, eqs. 40-42 need {lo:.6g} < alpha < {hi:.6g}"
    if name == "beta":
        lo, hi = g * (2 - a) / (4 * a), 4 - 2 * a
        return lo, hi, (f"with alpha = {a:g} and gamma = {g:g}, eq. 41 needs beta < 4 - 2 alpha = {hi:.6g} "
                         f"and eq. 42 (gamma < 4 alpha beta/(2 - alpha)) needs beta > {lo:.6g}")
    if name == "gamma":
        hi = 4 * a * b / (2 - a)
        return 0.0, hi, f"with alpha = {a:g} and beta = {b:g}, eq. 42 needs 0 < gamma < {hi:.6g}"
    return None


@njit(cache=True)
def abg_step(q, qd, qdd, meas, T, alpha, beta, gamma):
    """One predict (34)-(36) + update (37)-(39) step; returns the smoothed (q, qd, qdd)."""
    qp = q + T * qd + 0.5 * T * T * qdd  # (34)
    qdp = qd + T * qdd  # (35)
    qddp = qdd  # (36)
    r = meas - qp
    return (qp + alpha * r,  # (37)
            qdp + beta / T * r,  # (38)
            qddp + gamma / (2.0 * T * T) * r)  # (39)


@njit(cache=True)
def _abg_array(signal, T, alpha, beta, gamma, value, rate, accel):
    q = 0.0
    qd = 0.0
    qdd = 0.0
    for k in range(signal.shape[0]):
        q, qd, qdd = abg_step(q, qd, qdd, signal[k], T, alpha, beta, gamma)
        value[k] = q
        rate[k] = qd
        accel[k] = qdd


def alpha_beta_gamma(signal, T: float, alpha: float, beta: float, gamma: float):
    """Run the filter over ``signal`` from zero states; returns (value, rate, accel)."""
    check_alpha_beta_gamma(alpha, beta, gamma)
    x = np.ascontiguousarray(signal, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"signal has shape {x.shape}: must be one-dimensional")
    if not (T > 0 and math.isfinite(T)):
        raise ValueError(f"T={T!r}: must be a finite number > 0")
    value, rate, accel = np.empty_like(x), np.empty_like(x), np.empty_like(x)
    _abg_array(x, float(T), float(alpha), float(beta), float(gamma), value, rate, accel)
    return value, rate, accel


@njit(cache=True)
def euler_lp_step(prev, y1, y2, y3, meas, inv_T, a):
    """Backward Euler derivative then three first-order lags of pole ``a`` = exp(-wc T).

    Returns (meas, y1, y2, y3); y3 is the filtered derivative.
    """
    d = (meas - prev) * inv_T
    y1 = flush(a * y1 + (1.0 - a) * d)  # a decaying lag leaves subnormals: see plant.flush
    y2 = flush(a * y2 + (1.0 - a) * y1)
    y3 = flush(a * y3 + (1.0 - a) * y2)
    return meas, y1, y2, y3


@njit(cache=True)
def yank_step(ps, T, inv_T, alpha, beta, gamma, a_lp, use_lp):
    """Both differentiators of one plant's RFOB force ps.f; ps.yank takes the abg rate
    (the paper's proposal) or, with use_lp, the Euler + low-pass baseline."""
    ps.q, ps.qd, ps.qdd = abg_step(ps.q, ps.qd, ps.qdd, ps.f, T, alpha, beta, gamma)
    ps.lp_prev, ps.lp1, ps.lp2, ps.lp3 = euler_lp_step(ps.lp_prev, ps.lp1, ps.lp2, ps.lp3, ps.f,
                                                       inv_T, a_lp)
    ps.yank = ps.lp3 if use_lp else ps.qd


@njit(cache=True)
def _euler_lp_array(signal, inv_T, a, out):
    prev = signal[0] if signal.shape[0] > 0 else 0.0
    y1 = 0.0
    y2 = 0.0
    y3 = 0.0
    for k in range(signal.shape[0]):
        prev, y1, y2, y3 = euler_lp_step(prev, y1, y2, y3, signal[k], inv_T, a)
        out[k] = y3


def euler_lowpass_derivative(signal, T: float, cutoff_radps: float):
    """Baseline differentiator of Fig. 2: backward Euler + 3rd-order low-pass at wc."""
    x = np.ascontiguousarray(signal, dtype=np.float64)
    if not (cutoff_radps > 0 and math.isfinite(cutoff_radps)):
        raise ValueError(f"cutoff_radps={cutoff_radps!r}: must be a finite number > 0")
    out = np.empty_like(x)
    _euler_lp_array(x, 1.0 / T, math.exp(-cutoff_radps * T), out)
    return out
