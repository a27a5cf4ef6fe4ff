"""Z-width (Colgate and Brown 1994): the range of environments the bilateral loop holds
stably, mapped over the environment's stiffness and damping, the yank filter's bandwidth,
the force-control mode, the architecture and the communication delay.

One *point* is a wall of stiffness k and damping d pressed by a pure force source
operator (``constant``, F_0 = 3 N: no hand damping helps the loop, the most demanding
operator). Its loop is linearised about the pressed equilibrium with the channel broken
(:func:`core.analysis.delay_analysis.broken_loop`: Newton from the slave at its static
penetration F_0/k) and the **linear critical delay** found exactly from
det(I - z^-d G(z)) = 0 (:func:`core.analysis.delay_analysis.linear_critical_delay`). The point is
stable for every one-way delay below it (0: unstable without delay; inf: the loop gain
stays below 1, stable for every delay). So the stable stiffness range at a delay D, the
Z-width, is {k : d_crit(k) > D}, read off one curve per (architecture, force control,
filter bandwidth, damping) instead of a root count per delay.

A point whose linearisation did not converge or whose root counts disagree is reported
unverified (``verified`` False); its critical delay is NaN, never a guess.

**Nonlinear check points** (:func:`check_points`): the full simulation (quantised
encoders, unilateral contact, saturation) settled at the point without delay, then
restarted with the delay and a 20 mm/s tap on the slave
(:func:`core.analysis.delay_analysis.nonlinear_critical_delay`): its first unstable delay,
against the linear one.
"""

from __future__ import annotations

import math

import numpy as np

from ..scenarios import Scenario
from .contact_modes import scaled_filter
from .delay_analysis import broken_loop, linear_critical_delay, nonlinear_critical_delay, unstable_roots

PRELOAD_N = 3.0
MAX_DELAY_S = 0.02  # the atlas's longest delay of interest (its columns go to 10 ms)
# (architecture, force control, yank-filter bandwidth scale): the filter matters only to
# the acceleration architecture in PD (the only law that reads the yank)
ROWS = (("acceleration", "PD", 1.0), ("acceleration", "PD", 3.0), ("acceleration", "PD", 10.0),
        ("acceleration", "P", 1.0), ("position-position", "PD", 1.0), ("force-position", "PD", 1.0),
        ("four-channel", "PD", 1.0))
STIFFNESSES_NPM = tuple(float(v) for v in np.logspace(2, 6, 9))
DAMPINGS_NSPM = (0.0, 20.0, 100.0)


def point_setup(params, architecture: str, force_control: str, scale: float, k: float, d: float):
    """(SimParams, Scenario) of one point: the wall of stiffness k, damping d at the
    params' wall_m, the filter's bandwidth scaled by ``scale``, the force source pushing
    F_0, both devices starting at the static penetration."""
    k, d = float(k), float(d)
    if not (math.isfinite(k) and k > 0) or not (math.isfinite(d) and d >= 0):
        raise ValueError(f"k={k!r}, d={d!r}: the wall needs a finite stiffness > 0 and damping >= 0")
    p = params.replace(architecture=architecture, force_control=force_control, passivity="off",
                       wall_stiffness_Npm=k, wall_damping_Nspm=d, constant_force_N=PRELOAD_N,
                       delay_s=0.0, jitter_s=0.0, loss=0.0, **scaled_filter(scale, params))
    x0 = p.environment.wall_m + PRELOAD_N / k
    return p, Scenario("zwidth", "wall", "constant", x_m0=x0, x_s0=x0)


def critical_delay(params, architecture="acceleration", force_control="PD", scale=1.0,
                   k=1e5, d=20.0, max_delay_s: float = MAX_DELAY_S) -> dict:
    """The linear critical one-way delay of one point [s] (module doc), with its report:
    {"delay_s", "periods", "omega_radps", "verified", "converged", "residual", "beyond"}.
    delay_s is 0.0 when unstable without delay, inf when the loop gain stays below 1 (stable
    for every delay), NaN if unverified; a first crossing beyond ``max_delay_s`` is
    reported as max_delay_s with ``beyond`` True (stable at every delay up to it, checked
    by the root count there), since the atlas asks nothing longer.

    The equilibrium: Newton from the static penetration; if that does not converge (a
    fast filter's states), again after the loop has run 0.3 s from it."""
    p, sc = point_setup(params, architecture, force_control, scale, k, d)
    T = p.T_s
    loop = broken_loop(p, sc, settle_s=5 * T)
    if not loop.converged:
        loop = broken_loop(p, sc, settle_s=0.3, iters=12)
    c = linear_critical_delay(loop, n_grid=1500)
    d_cap = int(math.floor(max_delay_s / T))
    beyond = False
    if c.d_int == 0:
        ok, delay = bool(c.verified), 0.0
    elif not math.isfinite(c.d_real):
        ok, delay = bool(c.verified), math.inf
    elif c.d_real > d_cap:
        n_cap, reliable = unstable_roots(loop, d_cap)
        ok, delay, beyond = bool(loop.converged and reliable and c.roots_below >= 0 and n_cap == 0), \
            d_cap * T, True
    else:
        ok, delay = bool(c.verified), c.d_real * T
    method = "crossing"
    if not ok and loop.converged:
        # the crossing search missed a narrow band of loop gain above 1 (its root counts
        # disagree): count the roots instead, bisecting on whole periods up to the cap
        method = "count"
        ok, first = _first_unstable(loop, d_cap)
        if ok:
            delay, beyond = (d_cap * T, True) if first < 0 else (first * T, False)
    if not ok:
        delay = math.nan
    return {"delay_s": delay, "method": method,
            "periods": delay / T if ok and math.isfinite(delay) else math.nan,
            "omega_radps": float(c.omega_radps), "verified": ok, "converged": bool(loop.converged),
            "residual": float(loop.residual), "beyond": beyond}


def _first_unstable(loop, d_cap: int) -> tuple[bool, int]:
    """(reliable, the first whole delay in [0, d_cap] with roots outside the unit circle,
    -1 if none was found): the argument principle's count at 0, 1, 2, 4, ... d_cap, then
    bisection between the last stable and the first unstable of those."""
    lo, d = -1, 0
    while True:
        n, ok = unstable_roots(loop, d)
        if not ok:
            return False, -1
        if n > 0:
            break
        if d >= d_cap:
            return True, -1
        lo, d = d, min(d_cap, max(1, 2 * d))
    if lo < 0:
        return True, 0
    hi = d
    while hi - lo > 1:
        mid = (lo + hi) // 2
        n, ok = unstable_roots(loop, mid)
        if not ok:
            return False, -1
        lo, hi = (lo, mid) if n > 0 else (mid, hi)
    return True, hi


def atlas(params=None, rows=ROWS, stiffnesses=STIFFNESSES_NPM, dampings=(20.0,)) -> list[dict]:
    """:func:`critical_delay` at every (row, stiffness, damping): one dict per point with
    the row's architecture, force_control, filter_scale, k_Npm, d_Nspm."""
    from ..params import SimParams

    base = params if params is not None else SimParams()
    out = []
    for arch, fc, sc in rows:
        for d in dampings:
            for k in stiffnesses:
                r = critical_delay(base, arch, fc, sc, k, d)
                out.append({"architecture": arch, "force_control": fc, "filter_scale": sc, "k_Npm": float(k),
                            "d_Nspm": float(d), **r})
    return out


def check_points(params=None, points=((("acceleration", "PD", 1.0), 1e5), (("acceleration", "P", 1.0), 1e5),
                                      (("force-position", "PD", 1.0), 1e3),
                                      (("four-channel", "PD", 1.0), 1e4), (("four-channel", "PD", 1.0), 1e5)),
                 d: float = 20.0) -> list[dict]:
    """At each ((architecture, force control, scale), k): the linear critical delay and the
    nonlinear simulation's bracket (last stable / first unstable delay, in periods). The
    four-channel loop on 1e4 N/m is one whose crossing search misses a narrow band of loop
    gain just above 1, so its root counts decide (``method`` "count")."""
    from ..params import SimParams

    base = params if params is not None else SimParams()
    out = []
    for (arch, fc, sc), k in points:
        lin = critical_delay(base, arch, fc, sc, k, d)
        p, scen = point_setup(base, arch, fc, sc, k, d)
        nl = nonlinear_critical_delay(p, scen, settle_s=2.0)
        T = p.T_s
        out.append({"architecture": arch, "force_control": fc, "filter_scale": sc, "k_Npm": float(k),
                    "d_Nspm": float(d), "linear_delay_s": lin["delay_s"], "linear_periods": lin["periods"],
                    "verified": lin["verified"], "method": lin["method"], "nonlinear_stable": nl.stable,
                    "nonlinear_unstable": nl.unstable,
                    "nonlinear_delay_s": nl.unstable * T if nl.unstable >= 0 else math.inf})
    return out
