"""Fits used by the physics tests (no scipy: a variable-projection grid search)."""

from __future__ import annotations

import numpy as np


def fit_two_exponentials(t, e, r1_range=(-40.0, -2.0), r2_range=(-600.0, -50.0)):
    """Least-squares (r1, r2) of e(t) = A exp(r1 t) + B exp(r2 t); A, B solved linearly."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)

    def cost(r1, r2):
        X = np.c_[np.exp(r1 * t), np.exp(r2 * t)]
        c, *_ = np.linalg.lstsq(X, e, rcond=None)
        return float(np.sum((X @ c - e) ** 2))

    grid = [(cost(a, b), a, b) for a in np.linspace(*r1_range, 39) for b in np.linspace(*r2_range, 56)]
    _, r1, r2 = min(grid)
    h1 = (r1_range[1] - r1_range[0]) / 38
    h2 = (r2_range[1] - r2_range[0]) / 55
    while h1 > 1e-4:
        best = min((cost(r1 + i * h1, r2 + j * h2), r1 + i * h1, r2 + j * h2)
                   for i in (-1, 0, 1) for j in (-1, 0, 1))
        if (best[1], best[2]) == (r1, r2):
            h1, h2 = h1 / 2, h2 / 2
        _, r1, r2 = best
    return r1, r2


def fit_damped_sine(t, e, sigma_range=(-20.0, 5.0), omega_range=(1.0, 30.0)):
    """Least-squares (sigma, omega) of e(t) = exp(sigma t)(a cos wt + b sin wt) + c."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)

    def cost(s, w):
        X = np.c_[np.exp(s * t) * np.cos(w * t), np.exp(s * t) * np.sin(w * t), np.ones_like(t)]
        c, *_ = np.linalg.lstsq(X, e, rcond=None)
        return float(np.sum((X @ c - e) ** 2))

    grid = [(cost(a, b), a, b) for a in np.linspace(*sigma_range, 51) for b in np.linspace(*omega_range, 59)]
    _, s, w = min(grid)
    hs = (sigma_range[1] - sigma_range[0]) / 50
    hw = (omega_range[1] - omega_range[0]) / 58
    while hs > 1e-4:
        best = min((cost(s + i * hs, w + j * hw), s + i * hs, w + j * hw)
                   for i in (-1, 0, 1) for j in (-1, 0, 1))
        if (best[1], best[2]) == (s, w):
            hs, hw = hs / 2, hw / 2
        _, s, w = best
    return s, w
