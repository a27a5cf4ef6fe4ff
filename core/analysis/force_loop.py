"""Eq. (28) with the yank filter in the loop: where the PD force loop's roots really are.

Eq. (28) designs e_f'' + w2 e_f' + y2 e_f = 0 with the true yank. The controller sees
the alpha-beta-gamma filter's rate estimate instead, G(s) times the true derivative
(:func:`core.analysis.linearize.abg_rate_gain`, exact at z = exp(sT)). With ideal observers the
force loop becomes

    s^2 + w2 s G(s) + y2 = 0                                     (eq. 28 with the filter)

which is 5th order: eq. (28)'s pair and the filter's own slow pair both move. It is
solved in polynomial form, multiplied by the filter's denominator, so that the filter's
own poles are no singularity for the search.
:func:`reduced_root` finds one root near a start by secant iterations and reports
whether they converged; :func:`root_continuation` follows both oscillatory pairs as
the filter's bandwidth is scaled (beta x sc, gamma x sc^2), from the fastest filter
(where they are eq. 28's designed pair and the filter's poles) down.

>>> from core.analysis import force_loop
>>> force_loop.reduced_root(complex(-2.5, 8.29)).root
"""
# the roots of the reduced loop at Table I's filter (scale 1) are those the continuation
# reaches there: the two pairs are followed from where each is known, so they never swap

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import SimParams
from ..physics.controller import error_roots
from .linearize import abg_poles, abg_transition


@dataclass(frozen=True)
class Root:
    """A root of the reduced loop: root (nan if not converged), converged, iterations and
    the relative residual of the loop's polynomial form at the root (see _loop)."""

    root: complex
    converged: bool
    iterations: int
    residual: float


def _loop(params: SimParams, scale: float):
    """f(s) = (s^2 + y2) det(zI - A) + w2 det(M), z = exp(sT), M = zI - A with its rate
    column replaced by z K: the reduced loop times the filter's denominator (Cramer's
    rule: s G(s) = qd / q = det(M) / det(zI - A)), so f has no pole at the filter's own
    poles; returns (f, its magnitude scale for a relative residual)."""
    c, f = params.controller, params.filter
    beta, gamma, T = f.beta * scale, f.gamma * scale * scale, params.T_s
    A = abg_transition(f.alpha, beta, gamma, T)
    K = np.array([f.alpha, beta / T, gamma / (2.0 * T * T)])

    def parts(s):
        z = np.exp(s * T)
        Mz = z * np.eye(3) - A
        M1 = Mz.copy()
        M1[:, 1] = z * K
        return (s * s + c.y2) * np.linalg.det(Mz), c.w2 * np.linalg.det(M1)

    def g(s):
        a, b = parts(s)
        return a + b

    def size(s):
        a, b = parts(s)
        return abs(a) + abs(b)

    return g, size


def reduced_root(s0: complex, scale: float = 1.0, params: SimParams | None = None, tol: float = 1e-10,
                 max_iter: int = 60) -> Root:
    """The root of s^2 + w2 s G(s) + y2 = 0 that secant iterations reach from s0, for the
    filter with its bandwidth scaled by ``scale`` (Table I's gains and filter by
    default). Converged when a step moves the root by less than tol |s| and the
    relative residual is below 1e-8."""
    p = params or SimParams()
    f, size = _loop(p, scale)
    a, b = complex(s0), complex(s0) * (1.0 + 1e-3)
    fa = f(a)
    for it in range(1, max_iter + 1):
        fb = f(b)
        if fb == fa or not np.isfinite(fb):
            break
        a, b, fa = b, b - fb * (b - a) / (fb - fa), fb
        if abs(b - a) <= tol * max(1.0, abs(b)):
            res = abs(f(b)) / size(b)
            if res < 1e-8:
                return Root(complex(b), True, it, float(res))
            break
    return Root(complex(math.nan, math.nan), False, max_iter, math.nan)


def designed_root(params: SimParams | None = None) -> complex:
    """Eq. (28)'s designed root with the positive imaginary part (Table I: -2.5 + 8.29j)."""
    c = (params or SimParams()).controller
    r = error_roots(c.y2, c.w2)[0]
    return complex(r)


def filter_pole(scale: float = 1.0, params: SimParams | None = None) -> complex:
    """The filter's own slow pole (positive imaginary part) at bandwidth scale ``scale``."""
    f = (params or SimParams()).filter
    T = (params or SimParams()).T_s
    poles = abg_poles(f.alpha, f.beta * scale, f.gamma * scale * scale, T)[1]
    return complex(max(poles, key=lambda v: v.imag))


def root_continuation(scales, params: SimParams | None = None) -> dict:
    """Both oscillatory roots of the reduced loop over the filter's bandwidth scales,
    each started from its value at the next faster scale (the fastest from eq. 28's
    designed pair and the filter's poles). Returns {"scale", "force_root",
    "filter_root": lists in the order of ``scales``, "converged": all converged}."""
    order = np.argsort(np.asarray(scales, float))[::-1]
    force, filt = designed_root(params), None
    rows = {}
    ok = True
    for i in order:
        sc = float(scales[i])
        if filt is None:
            filt = filter_pole(sc, params)
        rf, rp = reduced_root(force, sc, params), reduced_root(filt, sc, params)
        ok &= rf.converged and rp.converged
        rows[i] = (sc, rf.root, rp.root)
        if rf.converged:
            force = rf.root
        if rp.converged:
            filt = rp.root
    idx = sorted(rows)
    return {"scale": [rows[i][0] for i in idx], "force_root": [rows[i][1] for i in idx],
            "filter_root": [rows[i][2] for i in idx], "converged": bool(ok)}
