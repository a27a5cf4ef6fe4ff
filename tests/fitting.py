"""Fits used by the physics tests (no scipy: a variable-projection grid search)."""

from __future__ import annotations

import numpy as np


def _minimise(cost, a_range, b_range, na=39, nb=56):
    """Grid search over (a, b) then pattern search down to 1e-4 of the grid step."""
    _, a, b = min((cost(x, y), x, y) for x in np.linspace(*a_range, na) for y in np.linspace(*b_range, nb))
    ha = (a_range[1] - a_range[0]) / (na - 1)
    hb = (b_range[1] - b_range[0]) / (nb - 1)
    while ha > 1e-4:
        best = min((cost(a + i * ha, b + j * hb), a + i * ha, b + j * hb)
                   for i in (-1, 0, 1) for j in (-1, 0, 1))
        if (best[1], best[2]) == (a, b):
            ha, hb = ha / 2, hb / 2
        _, a, b = best
    return a, b


def _residual(X, e):
    c, *_ = np.linalg.lstsq(X, e, rcond=None)
    return float(np.sum((X @ c - e) ** 2))


def fit_two_exponentials(t, e, r1_range=(-40.0, -2.0), r2_range=(-600.0, -50.0)):
    """Least-squares (r1, r2) of e(t) = A exp(r1 t) + B exp(r2 t); A, B solved linearly."""
    t, e = np.asarray(t, float), np.asarray(e, float)
    return _minimise(lambda r1, r2: _residual(np.c_[np.exp(r1 * t), np.exp(r2 * t)], e),
                     r1_range, r2_range)


def fit_damped_sine(t, e, sigma_range=(-20.0, 5.0), omega_range=(1.0, 30.0)):
    """Least-squares (sigma, omega) of e(t) = exp(sigma t)(a cos wt + b sin wt) + c."""
    t, e = np.asarray(t, float), np.asarray(e, float)

    def cost(s, w):
        env = np.exp(s * t)
        return _residual(np.c_[env * np.cos(w * t), env * np.sin(w * t), np.ones_like(t)], e)

    return _minimise(cost, sigma_range, omega_range, 51, 59)
