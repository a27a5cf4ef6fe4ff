"""What a constant communication delay does to the bilateral loop: measured lag, and the
critical delay of a contact from the linearised model and from the nonlinear simulation.

**Lag.** :func:`velocity_lag` is the shift that maximises the cross-correlation of the
slave's velocity with the master's (parabolic interpolation between samples).

**The loop with the channel broken.** One control period of the kernel is a map of its
memory x (core.linearize.memory_fields, plus the architecture's own states) and of the
packets the two sides receive, r, to the next memory and to the packets they send, s:

    x[k+1] = A x[k] + B r[k],     s[k] = C x[k] + D r[k],

found by central differences of one period with the channel set to a delay of one
period, so that r[k] is the packet sent in the period before: those 8 ring-buffer slots
(position, velocity, force and the extra signal, each way) are perturbed like states,
the thousands of other slots are never touched. A delay of d periods each way closes
the loop with r[k] = s[k - d]; the exact characteristic equation of the sampled system
with those d x 8 shift registers is

    det(z I - A - z^-d B C) = det(z I - A) det(I - z^-d G(z)) = 0,    G(z) = C (zI - A)^-1 B + D

(Sylvester's determinant identity), so the registers never need to be built. A root
crosses the unit circle at z = exp(j theta) exactly when an eigenvalue mu of
G(exp(j theta)) has |mu| = 1 and d theta = arg mu (mod 2 pi). :func:`linear_critical_delay`
finds every such crossing frequency and takes the smallest delay it gives (a real number
of periods: the delay margin); :func:`unstable_roots` counts the closed loop's roots
outside the unit circle for an integer d by the argument principle (the winding of
det(I - z^-d G(z)) around 0 on a circle just outside the unit circle, plus A's own
unstable eigenvalues), which checks the periods on either side of it. No Pade
approximation is involved.

**Nonlinear.** :func:`nonlinear_critical_delay` settles the scenario without delay, then
for a delay d restarts from that state with a 20 mm/s tap on the slave and judges the
envelope of the slave force's deviation (:func:`tapped_run`: a limit cycle, or growth
above the sensors' noise floor, is unstable); delays are doubled until a run is
unstable, then bisected to one period.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

import numpy as np

from .channel import AUX, CAPACITY_STEPS, N_COLS, N_SLOTS, F, V, X
from .kernel import advance
from .linearize import memory_fields
from .records import LINK, LINK_DIR, STATE, flat_index, new_samples
from .simulation import Simulation

# encoders far below any perturbation: floor() would make the map piecewise constant
NO_QUANT = {"master.encoder_m": 1e-15, "slave.encoder_m": 1e-15, "robot.encoder_m": 1e-15}
_PACKET = (X, V, F, AUX)  # the columns that feed back with passivity off
_ARCH_MEMORY = {"four-channel": ("link.acc_m", "link.vprev_m", "link.acc_s", "link.vprev_s")}


# -- lag ------------------------------------------------------------------------------------
def velocity_lag(t, v_m, v_s, max_lag_s: float) -> float:
    """Lag [s] of v_s behind v_m (negative: v_s leads): the argmax of their
    cross-correlation over lags in [-max_lag_s, max_lag_s], refined by a parabola through
    the peak and its neighbours."""
    t = np.asarray(t, float)
    T = float(t[1] - t[0])
    a = np.asarray(v_m, float) - np.mean(v_m)
    b = np.asarray(v_s, float) - np.mean(v_s)
    n = len(a)
    kmax = min(n - 2, int(math.ceil(max_lag_s / T)) + 1)
    lags = np.arange(-kmax, kmax + 1)
    c = np.array([np.dot(a[: n - k], b[k:]) if k >= 0 else np.dot(a[-k:], b[: n + k]) for k in lags])
    i = int(np.argmax(c))
    k = float(lags[i])
    if 0 < i < len(c) - 1:
        den = c[i - 1] - 2.0 * c[i] + c[i + 1]
        k += 0.5 * (c[i - 1] - c[i + 1]) / den if den != 0.0 else 0.0
    return float(k * T)


# -- the loop with the channel broken -------------------------------------------------------
def _ring_index(direction: str, slot: int, col: int) -> int:
    off = STATE.fields["link"][1] + LINK.fields[direction][1] + LINK_DIR.fields["ring"][1]
    return (off + 8 * (slot * N_COLS + col)) // 8


@dataclass
class BrokenLoop:
    """The kernel's one period about an equilibrium, channel broken (see module doc).

    A, B, C, D: the blocks; packets ordered (master -> slave: x, v, f, aux; slave ->
    master: the same), so r = s closes the delay-free loop and r[k] = s[k - d] the loop
    with d periods of delay each way. fields: the memory, by name. converged: Newton
    found the equilibrium (residual below ``tol``); residual: max |F(x) - x| / (1 + |x|).

    G on a root count's base circle (:meth:`circle_gain`) is kept, keyed by the matrices'
    bytes, so that the counts at several delays of one loop solve it once."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    T: float
    fields: list[str]
    converged: bool
    residual: float
    state: np.ndarray
    _circles: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def gain(self, theta) -> np.ndarray:
        """G(exp(j theta)) = C (zI - A)^-1 B + D for an array of theta: shape
        (len(theta), 8, 8), by a linear solve at each z: exact for the repeated and
        defective modes that identical master and slave plants give, where a modal sum
        would lose digits."""
        return self.gain_z(np.exp(1j * np.atleast_1d(np.asarray(theta, float))))

    def gain_z(self, z) -> np.ndarray:
        """G(z) for an array of complex z."""
        z = np.atleast_1d(np.asarray(z, complex))
        n = self.A.shape[0]
        out = np.empty((len(z), self.C.shape[0], self.B.shape[1]), complex)
        diag = np.arange(n)
        for i0 in range(0, len(z), 2048):
            zz = z[i0:i0 + 2048]
            M = np.empty((len(zz), n, n), complex)
            M[:] = -self.A
            M[:, diag, diag] += zz[:, None]  # zI - A, the numbers of zz * I - A without its n^2 products
            X = np.linalg.solve(M, np.broadcast_to(self.B, (len(zz),) + self.B.shape))
            out[i0:i0 + 2048] = self.C[None] @ X + self.D
        return out

    def circle_gain(self, theta, rho: float) -> tuple[np.ndarray, np.ndarray]:
        """(z, G(z)) at z = rho exp(j theta): the numbers ``gain_z`` gives for that z,
        computed once per (theta, rho, matrices) and kept (the last four)."""
        theta = np.asarray(theta, float)
        h = hashlib.blake2b(digest_size=16)
        for a in (self.A, self.B, self.C, self.D, theta):
            h.update(np.ascontiguousarray(a).tobytes())
        key = (h.digest(), float(rho))
        if key not in self._circles:
            if len(self._circles) >= 4:
                self._circles.clear()
            z = rho * np.exp(1j * theta)
            self._circles[key] = (z, self.gain_z(z))
        return self._circles[key]


def _io_indices(sim: Simulation):
    p = sim.params
    names = memory_fields(sim.P) + list(_ARCH_MEMORY.get(p.channel.architecture, ()))
    mem = [flat_index(STATE, n) for n in names]
    rin, sout = [], []
    for d in ("m2s", "s2m"):
        k = int(sim.S[0]["link"][d]["sent"])  # the number of the packet sent next period
        rin += [_ring_index(d, (k - 1) % N_SLOTS, c) for c in _PACKET]
        sout += [_ring_index(d, k % N_SLOTS, c) for c in _PACKET]
    return names, np.asarray(mem + rin), np.asarray(mem + sout)


def period_map(S, P, idx_in, idx_out, x):
    """One control period of the kernel from state S with the slots ``idx_in`` set to
    ``x``: the slots ``idx_out`` after it (the map the linearisations differentiate)."""
    s = S.copy()
    flat = s.view(np.ndarray).view(np.float64)
    flat[idx_in] = x
    s[0].fault = 0
    advance(s, P, new_samples(1), 0, 1)
    return flat[idx_out].copy()


def period_jacobian(S, P, idx_in, idx_out, rel_eps=1e-6, abs_eps=1e-8):
    """d(period_map at idx_out)/d(state at idx_in) at S, central differences with steps
    abs_eps + rel_eps |x_j|."""
    x0 = np.asarray(S).view(np.float64)[idx_in].copy()
    J = np.empty((len(idx_out), len(idx_in)))
    for j in range(len(idx_in)):
        h = abs_eps + rel_eps * abs(x0[j])
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (period_map(S, P, idx_in, idx_out, xp) - period_map(S, P, idx_in, idx_out, xm)) / (2 * h)
    return J


def broken_loop(params, scenario, settle_s: float = 2.0, iters: int = 8, tol: float = 1e-7) -> BrokenLoop:
    """Linearise the loop of ``params`` in ``scenario`` about its equilibrium, channel
    broken (passivity off, quantisation off, a one-period delay to expose the packets).

    The equilibrium: the simulation settled for settle_s, then Newton's method on the
    map x -> F(x) of memory and packets (the packet received next period is the one
    sent now)."""
    T = params.T_s
    p1 = params.replace(delay_s=T, jitter_s=0.0, loss=0.0, passivity="off", **NO_QUANT)
    sim = Simulation(p1, scenario, buffer=1)
    sim.step(int(round(settle_s / T)))
    sim.clear_fault()
    names, idx_in, idx_out = _io_indices(sim)
    S = sim.S.copy()
    flat = S.view(np.ndarray).view(np.float64)
    res = math.inf
    for _ in range(iters):
        x = flat[idx_in].copy()
        r = period_map(S, sim.P, idx_in, idx_out, x) - x
        res = float(np.max(np.abs(r) / (1.0 + np.abs(x))))
        if res < tol:
            break
        J = period_jacobian(S, sim.P, idx_in, idx_out)
        flat[idx_in] = x - np.linalg.solve(J - np.eye(len(x)), r)
    J = period_jacobian(S, sim.P, idx_in, idx_out)
    n = len(names)
    return BrokenLoop(A=J[:n, :n], B=J[:n, n:], C=J[n:, :n], D=J[n:, n:], T=T, fields=names,
                      converged=bool(res < tol), residual=res, state=S)


def unstable_roots(loop: BrokenLoop, d: int, max_points: int = 2 ** 20,
                   rho: float = 1.0 + 1e-10) -> tuple[int, bool]:
    """(number of closed-loop roots with |z| > rho with d periods of delay each way,
    reliable). Argument principle on the circle |z| = rho, just outside the unit circle
    so that a marginal mode of the broken loop (z = 1: a device free to drift while the
    channel is open) lies inside it: the winding W of f = det(I - z^-d G(z)) and A's P
    eigenvalues beyond rho give P - W (a root between 1 and rho grows by less than 1e-10
    per period). The circle is sampled on a grid refined wherever the phase of f steps
    by more than pi/4; ``reliable`` is False if that needed more than max_points or f
    vanished on it. The base grid's lower half is the upper half mirrored (a real loop
    has f(conj z) = conj f(z)), its G solved once per loop for every d."""
    lam = np.linalg.eigvals(loop.A)
    P_ol = int(np.sum(np.abs(lam) > rho))
    eye = np.eye(loop.B.shape[1])

    def det(z, G):
        return np.linalg.det(eye[None] - (z ** -d)[:, None, None] * G)

    def f(th):
        z = rho * np.exp(1j * th)
        return det(z, loop.gain_z(z))

    n = max(4096, 16 * (d + 1))  # even: theta[n // 2] is 0
    theta = np.linspace(-math.pi, math.pi, n + 1)
    upper = det(*loop.circle_gain(theta[n // 2:], rho))
    vals = np.concatenate([np.conj(upper[:0:-1]), upper])
    while True:
        step = np.angle(vals[1:] / vals[:-1])
        bad = np.nonzero(np.abs(step) > math.pi / 4)[0]
        if len(bad) == 0 or len(theta) > max_points or not np.all(np.abs(vals) > 0):
            break
        new = (theta[bad, None] + (theta[bad + 1] - theta[bad])[:, None] * np.arange(1, 16) / 16).ravel()
        theta = np.concatenate([theta, new])
        order = np.argsort(theta)
        theta = theta[order]
        vals = np.concatenate([vals, f(new)])[order]
    ok = len(bad) == 0 and bool(np.all(np.abs(vals) > 0))
    W = int(round(np.sum(step) / (2 * math.pi)))
    return P_ol - W, bool(ok)


@dataclass
class CriticalDelay:
    """The linear critical delay: d_real [periods] where the first root reaches the unit
    circle (inf if none up to d_max), at theta (rad/period; omega = theta/T rad/s); the
    first unstable integer delay d_int (d_real rounded up; 0 if unstable without delay),
    checked by the root count: unstable roots at d_int - 1 and d_int. verified: Newton
    converged, the counts are reliable and say stable below and unstable at d_int (for
    d_real = inf: stable without delay). peak_gain: the largest |mu| over theta; below 1
    no delay can reach the unit circle (stable for every delay; d_int = -1)."""

    d_real: float
    d_int: int
    omega_radps: float
    roots_below: int
    roots_at: int
    verified: bool
    converged: bool
    peak_gain: float

    def seconds(self, T: float) -> float:
        """The critical delay in seconds at control period T [s] (d_int periods)."""
        return self.d_int * T


def _crossings(loop: BrokenLoop, n_grid: int):
    """([(theta, mu)] where an eigenvalue of G(exp(j theta)) has modulus 1, theta in
    (0, pi]; the largest eigenvalue modulus on the grid)."""
    theta = np.geomspace(1e-6, math.pi, n_grid)

    def sorted_eigs(th):
        mu = np.linalg.eigvals(loop.gain(th))
        order = np.argsort(-np.abs(mu), axis=1)
        return np.take_along_axis(mu, order, axis=1)

    mu = sorted_eigs(theta)
    g = np.abs(mu) - 1.0
    out = []
    for k in range(mu.shape[1]):
        for i in np.nonzero(np.sign(g[:-1, k]) * np.sign(g[1:, k]) < 0)[0]:
            lo, hi = theta[i], theta[i + 1]
            glo = g[i, k]
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if mid == lo or mid == hi:  # one ulp apart: the steps left would change nothing
                    break
                gm = abs(sorted_eigs(np.array([mid]))[0, k]) - 1.0
                if np.sign(gm) == np.sign(glo):
                    lo, glo = mid, gm
                else:
                    hi = mid
            th = 0.5 * (lo + hi)
            out.append((th, sorted_eigs(np.array([th]))[0, k]))
    return out, float(np.max(np.abs(mu)))


def linear_critical_delay(loop: BrokenLoop, d_max: int = 20_000, n_grid: int = 4000) -> CriticalDelay:
    """The smallest delay (periods each way) at which the linearised loop has a root on
    the unit circle, and the integer delay from which it is unstable (see module doc)."""
    n0, ok0 = unstable_roots(loop, 0)
    if n0 > 0:
        return CriticalDelay(0.0, 0, math.nan, n0, n0, ok0 and loop.converged, loop.converged, math.nan)
    best, w = math.inf, math.nan
    cross, peak = _crossings(loop, n_grid)
    for th, mu in cross:
        # every eigenvalue on the circle at this frequency: a loop whose two directions
        # couple only through each other has them in pairs +-mu of equal modulus, and the
        # bisection's branch may be either
        mus = np.linalg.eigvals(loop.gain(np.array([th]))[0])
        for m in mus[np.abs(np.abs(mus) - abs(mu)) < 1e-6]:
            d = (np.angle(m) % (2 * math.pi)) / th
            if d < best:
                best, w = float(d), th / loop.T
    if not math.isfinite(best) or best > d_max:
        return CriticalDelay(math.inf, -1, math.nan, 0, 0, ok0 and loop.converged, loop.converged, peak)
    d_int = max(1, int(math.ceil(best - 1e-9)))
    below, ok1 = unstable_roots(loop, d_int - 1)
    at, ok2 = unstable_roots(loop, d_int)
    verified = loop.converged and ok0 and ok1 and ok2 and below == 0 and at > 0
    return CriticalDelay(best, d_int, w, below, at, verified, loop.converged, peak)


# -- nonlinear --------------------------------------------------------------------------------
@dataclass
class NonlinearDelay:
    """Largest delay found stable and smallest found unstable [periods] (-1: none found
    up to d_max), the noise floor [N] and every run tried: {d: tapped_run(...)}."""

    stable: int
    unstable: int
    noise: float
    runs: dict

    @property
    def bracket(self) -> tuple[int, int]:
        """(last stable, first unstable) delay in control periods."""
        return self.stable, self.unstable


def settled(params, scenario, settle_s: float = 3.0) -> np.ndarray:
    """The state of ``scenario`` under ``params`` without delay after settle_s."""
    sim = Simulation(params.replace(delay_s=0.0, jitter_s=0.0, loss=0.0), scenario,
                     buffer=int(round(settle_s / params.T_s)))
    sim.step(int(round(settle_s / params.T_s)))
    sim.clear_fault()
    return sim.snapshot()


def _envelope(dev, n_win):
    k = len(dev) // n_win
    return np.array([float(np.max(dev[i * n_win:(i + 1) * n_win])) for i in range(k)])


def noise_floor(params, scenario, S0, seconds: float = 1.0) -> float:
    """The sensors' own noise on f_s [N]: the larger of what one encoder count does to the
    slave's RFOB (g_reac m_n (1 - exp(-g_v T)) encoder / T: the velocity estimate's jump,
    0.27 N with the defaults) and the largest |f_s - f_s(start)| of the settled state S0
    left alone (no delay, no tap) for ``seconds``."""
    T = params.T_s
    sl = params.slave
    count = (params.observers.g_reac_radps * sl.mass_n_kg * (1.0 - math.exp(-sl.velocity_cutoff_radps * T))
             * sl.encoder_m / T)
    sim = Simulation(params.replace(delay_s=0.0), scenario, buffer=int(round(seconds / T)))
    sim.restore(S0)
    f0 = float(sim.record.slave.f)
    r = sim.step(int(round(seconds / T)))
    return max(count, float(np.max(np.abs(r.f_s - f0))) if len(r) else math.inf)


def tapped_run(params, scenario, S0, d: int, noise: float = 0.0, run_s: float | None = None,
               tap_mps: float = 0.02):
    """Restart from state S0 with d periods of delay each way and a tap on the slave
    (its velocity changed by tap_mps). The envelope a_i of |f_s - f_s(start)| over 0.25 s
    windows decides: unstable if the guard fired, if the last window still holds half of
    the first (a limit cycle), or if the envelope grows over the second half of the run
    (log-linear slope >= 0) and ends above 2.5 times the noise floor. Returns (unstable,
    first, last window's envelope [N], slope [1/s]). The run lasts run_s, by default
    3 s + 6 delays (a few round trips even of the longest delays)."""
    T = params.T_s
    run_s = 3.0 + 6.0 * d * T if run_s is None else run_s
    n_run = int(round(run_s / T))
    sim = Simulation(params.replace(delay_s=d * T), scenario, buffer=n_run)
    sim.restore(S0)
    f0 = float(sim.record.slave.f)
    sim.record.slave.v += tap_mps
    r = sim.step(n_run)
    if r.fault or len(r) < n_run:
        return True, math.inf, math.inf, math.inf
    a = _envelope(np.abs(r.f_s - f0), int(round(0.25 / T)))
    half = a[len(a) // 2:]
    slope = float(np.polyfit(np.arange(len(half)) * 0.25, np.log(half + 1e-12), 1)[0])
    unstable = a[-1] >= 0.5 * a[0] or (slope >= 0.0 and a[-1] > 2.5 * noise)
    return bool(unstable), float(a[0]), float(a[-1]), slope


def nonlinear_critical_delay(params, scenario, d_max: int = CAPACITY_STEPS,
                             settle_s: float = 3.0) -> NonlinearDelay:
    """The first integer delay (periods each way) at which the tapped contact does not
    settle: delays 0, 1, 2, 4, ... (and d_max) until one is unstable, then bisection to
    one period. ``unstable`` is -1 if every delay up to d_max settled."""
    S0 = settled(params, scenario, settle_s)
    noise = noise_floor(params, scenario, S0)
    runs = {}

    def bad(d):
        runs[d] = tapped_run(params, scenario, S0, d, noise)
        return runs[d][0]

    if bad(0):
        return NonlinearDelay(-1, 0, noise, runs)
    lo, hi = 0, 1
    while not bad(hi):
        if hi == d_max:
            return NonlinearDelay(d_max, -1, noise, runs)
        lo, hi = hi, min(2 * hi, d_max)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if bad(mid):
            hi = mid
        else:
            lo = mid
    return NonlinearDelay(lo, hi, noise, runs)


# -- the summaries `yanksim reproduce` reports (app.report_delay draws them) ---------------
CONTACTS = ("spring", "wall")
ROWS = (("acceleration", "PD"), ("acceleration", "P"), ("position-position", "PD"),
        ("force-position", "PD"), ("four-channel", "PD"))  # force control matters only to the first


def critical_delay_table(rows=ROWS, contacts=CONTACTS, params=None) -> list[dict]:
    """For each (architecture, force control) and contact scenario, passivity off: the
    linear critical delay (:func:`linear_critical_delay`) and the nonlinear one
    (:func:`nonlinear_critical_delay`), in control periods and seconds."""
    base = params if params is not None else _default_params()
    T = base.T_s
    out = []
    for arch, fc in rows:
        p = base.replace(architecture=arch, force_control=fc, passivity="off")
        for sc in contacts:
            lin = linear_critical_delay(broken_loop(p, sc))
            nl = nonlinear_critical_delay(p, sc)
            out.append({
                "architecture": arch, "force_control": fc, "scenario": sc,
                "linear_d_real": lin.d_real, "linear_d_int": lin.d_int,
                "linear_s": lin.d_int * T if lin.d_int >= 0 else math.inf,
                "omega_radps": lin.omega_radps, "peak_gain": lin.peak_gain,
                "verified": lin.verified, "converged": lin.converged,
                "nonlinear_stable": nl.stable, "nonlinear_unstable": nl.unstable,
                "nonlinear_s": nl.unstable * T if nl.unstable >= 0 else math.inf,
                "noise_N": nl.noise, "max_delay_s": CAPACITY_STEPS * T,
            })
    return out


def _default_params():
    """Table I with the soft hand the hand-pressed spring rows were built on."""
    from .operators import SOFT_HAND
    from .params import SimParams

    return SimParams().replace(**SOFT_HAND)


def lag_table(delays=(0.0, 0.005, 0.02, 0.05, 0.1), architectures=None, duration: float = 1.5) -> list[dict]:
    """Free drag: the slave's velocity lag behind the master's (:func:`velocity_lag`) for
    each architecture and one-way delay, and that lag less the delay-free one."""
    from .simulation import simulate

    out = []
    for arch in architectures or ("acceleration", "position-position", "force-position", "four-channel"):
        base = None
        for d in delays:
            r = simulate("drag", duration=duration, params=_default_params(), architecture=arch, delay_s=d)
            lag = velocity_lag(r.t, r.v_m, r.v_s, max_lag_s=d + 0.05)
            base = lag if base is None else base
            out.append({"architecture": arch, "delay_s": d, "lag_s": lag, "excess_s": lag - base,
                        "fault": r.fault})
    return out


def passivity_runs(delay_s: float = 0.02, scenario: str = "wall", duration: float = 4.0, params=None) -> dict:
    """The paper's scheme at a delay where it is unstable, without and with TDPA: each run's
    samples and its figures over the last second: the slave force's spread (std), the
    lowest observer reading, the force tracking error |mean(f_m + f_s)| (absolute and
    relative to the operator's |mean f_m|), the position error, and the same for the
    delay-free loop (the transparency TDPA gives up)."""
    from .passivity import TOLERANCE_J
    from .simulation import simulate

    base = params if params is not None else _default_params()
    runs = {"no delay": simulate(scenario, duration=duration, params=base),
            "off": simulate(scenario, duration=duration, params=base.replace(delay_s=delay_s)),
            "tdpa": simulate(scenario, duration=duration, params=base.replace(delay_s=delay_s,
                                                                               passivity="tdpa"))}
    n = int(round(1.0 / base.T_s))
    figures = {}
    for k, r in runs.items():
        fm, fs = r.f_m[-n:], r.f_s[-n:]
        figures[k] = {
            "std_f_s_N": float(np.std(fs)), "min_channel_energy_J": float(np.min(r.channel_energy)),
            "force_error_N": float(abs(np.mean(fm + fs))),
            "force_error_pct": float(100.0 * abs(np.mean(fm + fs)) / abs(np.mean(fm))),
            "position_error_m": float(np.mean(r.x_m[-n:] - r.x_s[-n:])),
            "max_abs_v_s_mps": float(np.max(np.abs(r.v_s[-n:]))), "fault": r.fault,
        }
    return {"delay_s": delay_s, "scenario": scenario, "tolerance_J": TOLERANCE_J, "figures": figures,
            "runs": runs}


def wave_sweep(delays=(0.0, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5), scenarios=("spring", "wall"),
               duration: float = 4.0, chunk: int = 100) -> list[dict]:
    """position-position with wave variables over constant delays: the wave channel's
    lowest energy (it must never be negative), the final position drift x_m - x_s and
    force error, and whether the run stayed bounded."""

    out = []
    for sc in scenarios:
        for d in delays:
            sim = Simulation(_default_params().replace(architecture="position-position",
                                                       passivity="wave", delay_s=d), sc)
            e_min, parts = math.inf, []
            for _ in range(int(round(duration / (chunk * sim.params.T_s)))):
                parts.append(sim.step(chunk))
                e_min = min(e_min, float(sim.record.link.e_wave))
            xm = np.concatenate([q.x_m for q in parts[-10:]])
            xs = np.concatenate([q.x_s for q in parts[-10:]])
            fm = np.concatenate([q.f_m for q in parts[-10:]])
            fs = np.concatenate([q.f_s for q in parts[-10:]])
            out.append({"scenario": sc, "delay_s": d, "min_wave_energy_J": e_min,
                        "drift_m": float(np.mean(xm - xs)), "force_error_N": float(abs(np.mean(fm + fs))),
                        "fault": parts[-1].fault})
    return out


def tdpa_table(delay_s: float = 0.1, architectures=None, contacts=CONTACTS,
               duration: float = 4.0) -> list[dict]:
    """Every architecture with TDPA at one delay: the lowest observer reading, the slave
    force's spread and the force tracking error over the last second."""
    from .simulation import simulate

    out = []
    for arch in architectures or ("acceleration", "position-position", "force-position", "four-channel"):
        for sc in contacts:
            r = simulate(sc, duration=duration, params=_default_params(), architecture=arch,
                         delay_s=delay_s, passivity="tdpa")
            n = int(round(1.0 / (r.t[1] - r.t[0])))
            out.append({"architecture": arch, "scenario": sc, "delay_s": delay_s,
                        "min_channel_energy_J": float(np.min(r.channel_energy)),
                        "std_f_s_N": float(np.std(r.f_s[-n:])),
                        "force_error_N": float(abs(np.mean(r.f_m[-n:] + r.f_s[-n:]))), "fault": r.fault})
    return out
