"""What a constant communication delay does to the bilateral loop: measured lag, and the
critical delay of a contact from the linearised model and from the nonlinear simulation.

**Lag.** :func:`velocity_lag` is the shift that maximises the cross-correlation of the
slave's velocity with the master's (parabolic interpolation between samples).

**The loop with the channel broken.** One control period of the kernel is a map of its
memory x (core.analysis.linearize.memory_fields, plus the architecture's own states) and of the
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
envelope of |f_s - f_s(start)| over windows against the sensors' noise floor
(:func:`tapped_run`, :func:`classify`): *decays*, *limit cycle* (a sustained oscillation,
with its amplitude) or *grows*; only *decays* is stable. Each run lasts several time
constants of the slowest mode of the linearised loop closed through that delay
(:func:`slowest_mode`), at most a cap (60 s), and says when the cap cut it. The search
starts at the linear critical delay and steps away from it by 1, 2, 4, ... periods to a
bracket, then bisects to one period. :func:`nonlinearity_fractions` gives what the
linearisation leaves out in each run: actuator saturation, contact loss, end stops.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

import numpy as np

from ..physics.channel import AUX, CAPACITY_STEPS, N_COLS, N_SLOTS, F, V, X
from ..physics.kernel import advance
from ..records import LINK, LINK_DIR, STATE, flat_index, new_samples
from ..scenarios import SCENARIOS
from ..simulation import Simulation
from .linearize import memory_fields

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


def io_indices(sim: Simulation):
    """(field names, state slots in, state slots out) of the broken loop of ``sim``: its
    memory fields, then the packet the channel delivers next period (in) and the one it
    sends (out), as flat float64 indices of its state (:func:`period_map`'s slots)."""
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
    names, idx_in, idx_out = io_indices(sim)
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


# -- the slowest mode of the loop closed through a delay -------------------------------------
def closed_loop_matrix(loop: BrokenLoop, d: int) -> np.ndarray:
    """The state matrix of the loop closed through d periods each way: state
    [x; s[k-1]; ...; s[k-d]] (the broken loop's memory and d shift registers of the 8
    packets), x[k+1] = A x[k] + B s[k-d], s[k] = C x[k] + D s[k-d]; for d = 0 the packet
    is handed over in the same period, r = s = (I - D)^-1 C x. Size n + 8 d."""
    n, m = loop.A.shape[0], loop.B.shape[1]
    if d == 0:
        return loop.A + loop.B @ np.linalg.solve(np.eye(m) - loop.D, loop.C)
    N = n + m * d
    M = np.zeros((N, N))
    M[:n, :n] = loop.A
    M[:n, N - m:] = loop.B
    M[n:n + m, :n] = loop.C
    M[n:n + m, N - m:] = loop.D
    M[n + m:, n:N - m] = np.eye(m * (d - 1))
    return M


@dataclass
class SlowMode:
    """The closed-loop root nearest the unit circle at a delay of d periods each way:
    z, its rate sigma = ln|z| / T [1/s] (negative: decays), time constant tau = -1/sigma
    [s] (inf if sigma >= 0) and how it was found ("eig": the eigenvalues of
    :func:`closed_loop_matrix`; "count": root counts on circles, see
    :func:`slowest_mode`)."""

    z: complex
    sigma_1ps: float
    tau_s: float
    method: str


def slowest_mode(loop: BrokenLoop, d: int, n_max: int = 400, sigma_min_1ps: float = 50.0,
                 sigma_tol: float = 1.15, enough_1ps: float = 0.0) -> SlowMode:
    """The closed-loop mode nearest the unit circle with d periods of delay each way.

    Up to n_max states (n + 8 d) the eigenvalues of :func:`closed_loop_matrix` give it
    exactly. Beyond, its rate sigma = ln|z| / T [1/s] is bracketed by root counts: the
    number of roots of det(zI - A - z^-d B C) = 0 outside the circle |z| = exp(sigma T)
    (:func:`unstable_roots` on that circle: the argument principle) is >= 1 exactly when
    the slowest mode's rate exceeds sigma; geometric bisection of sigma in
    [-sigma_min_1ps, 0) to a factor sigma_tol. A loop with a root outside the unit circle
    gives sigma = +inf (it grows; no time constant); one whose every mode is faster than
    sigma_min_1ps gives -sigma_min_1ps. z is then exp(sigma T) on the real axis (the count
    gives the modulus, not the frequency)."""
    T = loop.T
    n = loop.A.shape[0]
    if n + loop.B.shape[1] * d <= n_max:
        lam = np.linalg.eigvals(closed_loop_matrix(loop, d))
        return _slow(complex(lam[int(np.argmax(np.abs(lam)))]), T, "eig")

    def outside(sigma):
        return unstable_roots(loop, d, rho=math.exp(sigma * T) * (1.0 + 1e-10))[0] > 0

    if outside(0.0):
        return SlowMode(complex(math.nan), math.inf, math.inf, "count")
    if not outside(-sigma_min_1ps):
        return _slow(complex(math.exp(-sigma_min_1ps * T)), T, "count")
    # |sigma| bracket: a mode slower than -hi_s exists, none slower than -lo_s
    hi_s, lo_s = sigma_min_1ps, max(1e-3, enough_1ps)
    if outside(-lo_s):
        return _slow(complex(math.exp(-lo_s * T)), T, "count (bound)" if enough_1ps > 0 else "count")
    while hi_s / lo_s > sigma_tol:
        mid = math.sqrt(hi_s * lo_s)
        if outside(-mid):
            hi_s = mid
        else:
            lo_s = mid
    sigma = -math.sqrt(hi_s * lo_s)
    return _slow(complex(math.exp(sigma * T)), T, "count")


def _slow(z: complex, T: float, method: str) -> SlowMode:
    sigma = math.log(abs(z)) / T if abs(z) > 0 else -math.inf
    return SlowMode(complex(z), sigma, -1.0 / sigma if sigma < 0 else math.inf, method)


# -- nonlinear --------------------------------------------------------------------------------
OUTCOMES = ("decays", "limit cycle", "grows")
FLOOR_FACTOR = 2.5   # an envelope below this many noise floors is the noise itself
REST_FACTOR = 4.0   # a rest state moving more than this many encoder-count floors is not at rest
STEADY_TOL = 0.25    # envelope change between the last two segments that still counts as steady


def settled(params, scenario, settle_s: float = 3.0) -> np.ndarray:
    """The state of ``scenario`` under ``params`` without delay after settle_s."""
    sim = Simulation(params.replace(delay_s=0.0, jitter_s=0.0, loss=0.0), scenario,
                     buffer=int(round(settle_s / params.T_s)))
    sim.step(int(round(settle_s / params.T_s)))
    sim.clear_fault()
    return sim.snapshot()


def window_envelope(dev, n_win: int) -> np.ndarray:
    """a_i = max |dev| over consecutive windows of n_win samples (the incomplete last
    window dropped)."""
    dev = np.abs(np.asarray(dev, float))
    k = len(dev) // n_win
    return dev[:k * n_win].reshape(k, n_win).max(axis=1) if k else np.zeros(0)


def classify(dev_N, T_s: float, noise_N: float, window_s: float = 0.25) -> dict:
    """The verdict on a deviation signal dev (f_s - f_s(start) of a tapped run) [N].

    With a_i the envelope over windows of ``window_s`` (:func:`window_envelope`), the last
    fifth of the windows (at least two) the tail and the middle fifth (two fifths
    earlier) the reference, A = median(tail) and A' = median(reference), the noise floor n:

    - *decays* if A <= FLOOR_FACTOR n (back at the noise floor: ``settled``), or if
      (A - n) / (A' - n) < 1 / (1 + STEADY_TOL) (still shrinking: decaying, not settled);
    - *grows* if (A - n) / (A' - n) > 1 + STEADY_TOL;
    - otherwise *limit cycle*: a sustained oscillation of amplitude A, above the floor.

    The noise floor is taken off before the ratio because an envelope measures signal
    plus noise. The rate (ln of that ratio over the two segments' distance, 1/s) is reported,
    never used for the sign. Returns {outcome, amplitude_N, first_N, ratio, rate_1ps,
    settled, windows}."""
    n_win = max(1, int(round(window_s / T_s)))
    a = window_envelope(dev_N, n_win)
    if len(a) < 6:
        raise ValueError(f"{len(a)} windows of {window_s} s: the run is too short to judge")
    seg = max(2, len(a) // 5)
    A, Ap = float(np.median(a[-seg:])), float(np.median(a[-3 * seg:-2 * seg]))
    ratio = (A - noise_N) / (Ap - noise_N) if Ap > noise_N else (math.inf if A > noise_N else 1.0)
    span_s = 2 * seg * n_win * T_s
    rate = math.log(ratio) / span_s if 0 < ratio < math.inf else math.copysign(math.inf, ratio - 1)
    if A <= FLOOR_FACTOR * noise_N:
        outcome, steady = "decays", True
    elif ratio < 1.0 / (1.0 + STEADY_TOL):
        outcome, steady = "decays", False
    elif ratio > 1.0 + STEADY_TOL:
        outcome, steady = "grows", False
    else:
        outcome, steady = "limit cycle", True
    return {"outcome": outcome, "amplitude_N": A, "first_N": float(a[0]), "ratio": float(ratio),
            "rate_1ps": float(rate), "settled": steady, "windows": len(a)}


def noise_floor(params, scenario, S0, seconds: float = 1.0) -> float:
    """The sensors' own noise on f_s [N]: the larger of what one encoder count does to the
    slave's RFOB (g_reac m_n (1 - exp(-g_v T)) encoder / T: the velocity estimate's jump,
    0.27 N with the defaults) and the largest |f_s - f_s(start)| of the settled state S0
    left alone (no delay, no tap) for ``seconds``; the latter only if within REST_FACTOR
    counts (a state that rings by itself, a loop unstable without delay, is not noise)."""
    T = params.T_s
    sl = params.slave
    count = (params.observers.g_reac_radps * sl.mass_n_kg * (1.0 - math.exp(-sl.velocity_cutoff_radps * T))
             * sl.encoder_m / T)
    sim = Simulation(params.replace(delay_s=0.0), scenario, buffer=int(round(seconds / T)))
    sim.restore(S0)
    f0 = float(sim.record.slave.f)
    r = sim.step(int(round(seconds / T)))
    rest = float(np.max(np.abs(r.f_s - f0))) if len(r) else math.inf
    # a "settled" state that still oscillates by itself is no floor: the verdicts must see it
    return max(count, rest) if rest <= REST_FACTOR * count else count


def nonlinearity_fractions(r, params, start: int = 0) -> dict:
    """What the linearisation leaves out, as fractions of the samples of run ``r`` from
    index ``start`` on: ``saturation_s`` / ``saturation_m``: the slave's / master's motor
    command at its force limit (|u| >= force_limit_N); ``contact_loss``: the
    environment's force exactly zero (the slave off the wall or the spring);
    ``end_stop``: the master or the slave beyond its x_min_m / x_max_m."""
    def at_limit(u, lim):
        return float(np.mean(np.abs(u[start:]) >= lim * (1.0 - 1e-9)))

    m, s = params.master, params.slave
    xm, xs = r.x_m[start:], r.x_s[start:]
    stop = (xm > m.x_max_m) | (xm < m.x_min_m) | (xs > s.x_max_m) | (xs < s.x_min_m)
    return {"saturation_s": at_limit(r.u_s, s.force_limit_N),
            "saturation_m": at_limit(r.u_m, m.force_limit_N),
            "contact_loss": float(np.mean(r.f_env[start:] == 0.0)), "end_stop": float(np.mean(stop))}


NONLINEARITIES = (("saturation_s", "the slave's actuator saturation"),
                  ("saturation_m", "the master's actuator saturation"),
                  ("contact_loss", "contact loss"), ("end_stop", "the end stop"))


@dataclass
class Verdict:
    """A tapped run's verdict (:func:`tapped_run`): ``outcome`` one of OUTCOMES,
    ``amplitude_N`` the tail's envelope A of |f_s - f_s(start)| and ``first_N`` the first
    window's, ``ratio`` / ``rate_1ps`` the tail's change from the middle of the run (noise
    taken off), ``settled`` (decays: back at the floor; limit cycle: steady), the run's
    length ``run_s``, ``capped`` (the length the slowest linear mode asked for was cut at
    the cap), the mode ``tau_s`` it was sized on, the guard's ``fault`` and the
    :func:`nonlinearity_fractions` of the run's second half."""

    d: int
    outcome: str
    amplitude_N: float
    first_N: float
    noise_N: float
    ratio: float
    rate_1ps: float
    settled: bool
    run_s: float
    capped: bool
    tau_s: float
    fault: str
    fractions: dict

    @property
    def stable(self) -> bool:
        """Only a decaying run is stable: a limit cycle is not."""
        return self.outcome == "decays"

    def text(self) -> str:
        """The verdict in words, e.g. "limit cycle, amplitude 5.3 N (20x the noise floor)"."""
        if self.fault:
            return f"grows (guard: {self.fault} after {self.run_s:.3g} s)"
        if self.outcome == "limit cycle":
            return (f"limit cycle, amplitude {self.amplitude_N:.2g} N "
                    f"({self.amplitude_N / self.noise_N:.0f}x the noise floor)")
        if self.outcome == "grows":
            return f"grows ({self.amplitude_N:.2g} N at {self.run_s:.3g} s, still growing)"
        if self.settled:
            return f"decays (to the noise floor within {self.run_s:.3g} s)"
        how = f"marginal, did not settle within {self.run_s:.3g} s" if self.capped else \
            f"decaying, not settled within {self.run_s:.3g} s"
        return f"decays ({how}: {self.amplitude_N:.2g} N left, rate {self.rate_1ps:.3f} 1/s)"

    def as_dict(self) -> dict:
        """JSON-ready fields, with the text."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["text"] = self.text()
        return out


def run_length(params, d: int, loop: BrokenLoop | None, n_tau: float = 5.0, cap_s: float = 60.0,
               base_s: float = 4.0) -> tuple[float, bool, float]:
    """(run length [s], capped, tau [s]) for a tapped run at d periods: n_tau time
    constants of the slowest linear mode at that delay (:func:`slowest_mode`), at least
    base_s + 24 delays (growth, and a dozen of :func:`tapped_run`'s windows of two delays
    for :func:`classify`), at most cap_s."""
    T = params.T_s
    floor_s = base_s + 24.0 * d * T
    tau = slowest_mode(loop, d, enough_1ps=n_tau / cap_s).tau_s if loop is not None else math.nan
    want = n_tau * tau if math.isfinite(tau) else floor_s
    run_s = max(floor_s, want)
    return min(run_s, max(cap_s, floor_s)), run_s >= max(cap_s, floor_s) and run_s > floor_s, tau


def tapped_run(params, scenario, S0, d: int, noise: float = 0.0, run_s: float | None = None,
               tap_mps: float = 0.02, loop: BrokenLoop | None = None, cap_s: float = 60.0,
               keep: bool = False):
    """Restart from state S0 with d periods of delay each way and a tap on the slave
    (its velocity changed by tap_mps), run it and judge |f_s - f_s(start)| by
    :func:`classify` over windows of max(0.25 s, 2 delays) (an echo's round trip).
    The run lasts run_s if given, else :func:`run_length` from the linearised ``loop``'s
    slowest mode at that delay. A guard fault is *grows*. Returns a :class:`Verdict`
    (and the samples, if ``keep``)."""
    T = params.T_s
    capped, tau = False, math.nan
    if run_s is None:
        run_s, capped, tau = run_length(params, d, loop, cap_s=cap_s)
    n_run = int(round(run_s / T))
    sim = Simulation(params.replace(delay_s=d * T), scenario, buffer=n_run)
    sim.restore(S0)
    f0 = float(sim.record.slave.f)
    sim.record.slave.v += tap_mps
    r = sim.step(n_run)
    fr = nonlinearity_fractions(r, params, len(r) // 2)
    if r.fault or len(r) < n_run:
        v = Verdict(d, "grows", math.inf, math.inf, noise, math.inf, math.inf, False, len(r) * T, capped,
                    tau, r.fault or "stopped", fr)
    else:
        c = classify(r.f_s - f0, T, noise, window_s=max(0.25, 2 * d * T))
        v = Verdict(d, c["outcome"], c["amplitude_N"], c["first_N"], noise, c["ratio"], c["rate_1ps"],
                    c["settled"], run_s, capped, tau, "", fr)
    return (v, r) if keep else v


@dataclass
class NonlinearDelay:
    """Largest delay found stable and smallest found not stable [periods] (-1: none
    found in [0, d_max]), the noise floor [N] and every run tried: {d: Verdict}."""

    stable: int
    unstable: int
    noise: float
    runs: dict

    @property
    def bracket(self) -> tuple[int, int]:
        """(last stable, first unstable) delay in control periods."""
        return self.stable, self.unstable

    @property
    def first_unstable(self) -> Verdict | None:
        """The verdict at the first delay that does not decay (None if every one did)."""
        return self.runs.get(self.unstable)

    @property
    def last_stable(self) -> Verdict | None:
        """The verdict at the last delay that decays (None if none did)."""
        return self.runs.get(self.stable)


def nonlinear_critical_delay(params, scenario, d_max: int = CAPACITY_STEPS, settle_s: float = 3.0,
                             loop: BrokenLoop | None = None, start: int | None = None,
                             cap_s: float = 60.0) -> NonlinearDelay:
    """The first integer delay (periods each way) whose tapped run does not decay
    (:func:`tapped_run`: a limit cycle counts as not stable).

    The search starts at the linear critical delay (``start``; by default
    :func:`linear_critical_delay` of ``loop``, d_max when it finds none) and assumes one
    boundary: from a run that decays it steps up by 1, 2, 4, ... periods until one does
    not (or d_max decays: ``unstable`` = -1); from one that does not it steps down the
    same way until one decays (or 0 does not: ``stable`` = -1); then bisection to one
    period. No delay is run twice. Each run lasts several time constants of the
    linearised loop's slowest mode at its delay (:func:`run_length`, at most cap_s)."""
    loop = loop if loop is not None else broken_loop(params, scenario)
    if start is None:
        lin = linear_critical_delay(loop)
        start = lin.d_int if lin.d_int >= 0 else d_max
    start = int(min(max(start, 0), d_max))
    S0 = settled(params, scenario, settle_s)
    noise = noise_floor(params, scenario, S0)
    runs = {}

    def bad(d):
        if d not in runs:
            runs[d] = tapped_run(params, scenario, S0, d, noise, loop=loop, cap_s=cap_s)
        return not runs[d].stable

    step = 1
    if bad(start):
        hi = start
        while True:
            if hi == 0:
                return NonlinearDelay(-1, 0, noise, runs)
            cand = max(0, hi - step)
            if not bad(cand):
                lo = cand
                break
            hi, step = cand, 2 * step
    else:
        lo = start
        while True:
            if lo == d_max:
                return NonlinearDelay(d_max, -1, noise, runs)
            cand = min(d_max, lo + step)
            if bad(cand):
                hi = cand
                break
            lo, step = cand, 2 * step
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if bad(mid):
            hi = mid
        else:
            lo = mid
    return NonlinearDelay(lo, hi, noise, runs)

# -- the summaries `yanksim reproduce` reports (app.reports.delay draws them) ---------------
CONTACTS = ("spring", "wall")
ROWS = (("acceleration", "PD"), ("acceleration", "P"), ("position-position", "PD"),
        ("force-position", "PD"), ("four-channel", "PD"))  # force control matters only to the first


def critical_delay_table(rows=ROWS, contacts=CONTACTS, params=None, cap_s: float = 60.0) -> list[dict]:
    """For each (architecture, force control) and contact scenario, passivity off: the
    linear critical delay (:func:`linear_critical_delay`) and the nonlinear one
    (:func:`nonlinear_critical_delay`, its search started at the linear one), in control
    periods and seconds, with the verdicts of the nonlinear runs either side of it
    (``verdict_unstable``, ``verdict_stable``: :meth:`Verdict.as_dict`, with the
    :func:`nonlinearity_fractions`), the run at the linear critical delay
    (``verdict_at_linear``, when it was run) and every run tried (``runs``)."""
    base = params if params is not None else _default_params()
    T = base.T_s
    out = []
    for arch, fc in rows:
        p = base.replace(architecture=arch, force_control=fc, passivity="off")
        for sc in contacts:
            loop = broken_loop(p, sc)
            lin = linear_critical_delay(loop)
            nl = nonlinear_critical_delay(p, sc, loop=loop, start=lin.d_int if lin.d_int >= 0 else None,
                                          cap_s=cap_s)
            at_lin = nl.runs.get(lin.d_int) if lin.d_int >= 0 else None
            out.append({
                "architecture": arch, "force_control": fc, "scenario": sc,
                "linear_d_real": lin.d_real, "linear_d_int": lin.d_int,
                "linear_s": lin.d_int * T if lin.d_int >= 0 else math.inf,
                "omega_radps": lin.omega_radps, "peak_gain": lin.peak_gain,
                "verified": lin.verified, "converged": lin.converged,
                "nonlinear_stable": nl.stable, "nonlinear_unstable": nl.unstable,
                "nonlinear_s": nl.unstable * T if nl.unstable >= 0 else math.inf,
                "noise_N": nl.noise, "max_delay_s": CAPACITY_STEPS * T, "cap_s": cap_s, "T_s": T,
                "verdict_unstable": nl.first_unstable.as_dict() if nl.first_unstable else None,
                "verdict_stable": nl.last_stable.as_dict() if nl.last_stable else None,
                "verdict_at_linear": at_lin.as_dict() if at_lin else None,
                "runs": [nl.runs[d].as_dict() for d in sorted(nl.runs)],
            })
    return out


def _default_params():
    """Table I with the soft hand the hand-pressed spring rows were built on."""
    from ..params import SimParams
    from ..physics.operators import SOFT_HAND

    return SimParams().replace(**SOFT_HAND)


def lag_table(delays=(0.0, 0.005, 0.02, 0.05, 0.1), architectures=None, duration: float = 1.5) -> list[dict]:
    """Free drag: the slave's velocity lag behind the master's (:func:`velocity_lag`) for
    each architecture and one-way delay, and that lag less the delay-free one."""
    from ..simulation import simulate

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


def _tdpa_figures(r, n: int, limit_N: float) -> dict:
    """The TDPA figures of one run: over the last n samples the slave force's spread, the
    force tracking error |mean(f_m + f_s)| (absolute and relative to the operator's
    |mean f_m|), the position error, the share of samples with the slave's command at its
    limit; over the run, the lowest observer reading and the share of samples below zero
    after the first contact (all of it without contact)."""
    fm, fs = r.f_m[-n:], r.f_s[-n:]
    touch = np.nonzero(np.abs(r.f_env) > 0.1)[0]
    after = r.channel_energy[int(touch[0]):] if len(touch) else r.channel_energy
    return {
        "std_f_s_N": float(np.std(fs)), "min_channel_energy_J": float(np.min(r.channel_energy)),
        "below_zero_pct": float(100.0 * np.mean(after < 0.0)),
        "force_error_N": float(abs(np.mean(fm + fs))),
        "force_error_pct": float(100.0 * abs(np.mean(fm + fs)) / abs(np.mean(fm))) if np.mean(fm) else 0.0,
        "position_error_m": float(np.mean(r.x_m[-n:] - r.x_s[-n:])),
        "slave_at_limit_pct": float(100.0 * np.mean(np.abs(r.u_s[-n:]) >= limit_N - 1e-9)),
        "max_abs_v_s_mps": float(np.max(np.abs(r.v_s[-n:]))), "fault": r.fault,
    }


def passivity_runs(delay_s: float = 0.02, scenario: str = "wall", duration: float = 8.0, params=None,
                   strong_limit_N: float = 40.0) -> dict:
    """The paper's scheme at a delay where it is unstable, without and with TDPA (with the
    actuators of Table I and with ``strong_limit_N`` ones, so a figure that is the force
    limit shows as one), and the delay-free loop: each run's samples and its figures over
    the last second (:func:`_tdpa_figures`). The runs last ``duration`` (8 s: the drift
    the impact leaves takes a few seconds to come back)."""
    from ..simulation import simulate

    base = params if params is not None else _default_params()
    strong = base.replace(**{"master.force_limit_N": strong_limit_N, "slave.force_limit_N": strong_limit_N})
    runs = {"no delay": (base, simulate(scenario, duration=duration, params=base)),
            "off": (base, simulate(scenario, duration=duration, params=base.replace(delay_s=delay_s))),
            "tdpa": (base, simulate(scenario, duration=duration,
                                    params=base.replace(delay_s=delay_s, passivity="tdpa"))),
            "tdpa, strong motors": (strong, simulate(
                scenario, duration=duration, params=strong.replace(delay_s=delay_s, passivity="tdpa")))}
    n = int(round(1.0 / base.T_s))
    figures = {k: _tdpa_figures(r, n, p.slave.force_limit_N) for k, (p, r) in runs.items()}
    return {"delay_s": delay_s, "scenario": scenario, "duration_s": duration,
            "limit_N": base.slave.force_limit_N, "strong_limit_N": strong_limit_N,
            "figures": figures, "runs": {k: r for k, (_, r) in runs.items()}}


def wave_drift_prediction(params, force_N: float, delay_s: float, k_c_Npm: float) -> float:
    """The steady drift x_m - x_s [m] of position-position with wave variables holding a
    constant contact force F: F / k_c (the slave servo's stretch, k_c its position
    stiffness) + D F / b (the waves in flight: with the master at rest the slave's
    command velocity v_sd = (sqrt(2b) u_w - F)/b carries -F/b for the D seconds a wave
    takes to come back, D = the one-way delay plus the period wave mode adds; b the wave
    impedance)."""
    b = params.channel.wave_impedance
    D = delay_s + params.T_s
    return force_N / k_c_Npm + D * force_N / b


def wave_sweep(delays=(0.0, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5), scenarios=("spring", "wall"),
               window_s: float = 1.0, min_s: float = 4.0, cap_s: float = 60.0, drift_tol_m: float = 1e-4,
               force_tol_N: float = 0.01, chunk: int = 100, duration: float | None = None,
               stop_margin_m: float = 1e-3) -> list[dict]:
    """position-position with wave variables over constant delays, each run to steady
    state: windows of max(window_s, 2 delays) (a round trip), settled once, after
    min_s + 4 delays, the mean drift x_m - x_s of a window differs from the last window's
    by less than drift_tol_m and its mean slave force and force error (f_m + f_s) by less
    than force_tol_N; at most cap_s (``settled`` False then). Per run: the wave channel's
    lowest energy (it must never be negative), the final window's drift, force error and
    slave force, the drift :func:`wave_drift_prediction` gives for the operator's force
    (the operator robot's set force constant_force_N, what it holds with the master free;
    for the hand, the slave force it holds), the run's length, and
    ``end_stop``: "master" / "slave" if that device ends within stop_margin_m of its
    x_min_m / x_max_m or beyond (held by its end stop: the drift is then the stop's, not
    the waves'). ``duration`` (if given)
    replaces cap_s (a quick run)."""
    cap_s = cap_s if duration is None else duration
    out = []
    for sc in scenarios:
        for d in delays:
            p = _default_params().replace(architecture="position-position", passivity="wave", delay_s=d)
            sim = Simulation(p, sc)
            T = p.T_s
            k_c = float(sim.P[0]["derived"]["pp_s"]) * p.slave.mass_n_kg * p.controller.y1
            n_chunks = max(1, int(round(max(window_s, 2.0 * d) / (chunk * T))))
            e_min, prev, t, ok, last = math.inf, None, 0.0, False, None
            while t < cap_s - 1e-9:
                parts = []
                for _ in range(n_chunks):
                    parts.append(sim.step(chunk))
                    e_min = min(e_min, float(sim.record.link.e_wave))
                t += n_chunks * chunk * T
                xm = np.concatenate([q.x_m for q in parts])
                xs = np.concatenate([q.x_s for q in parts])
                fs = np.concatenate([q.f_s for q in parts])
                fe = np.concatenate([q.f_m for q in parts]) + fs
                f_op = float(np.mean(np.concatenate([q.f_op for q in parts])))
                last = (float(np.mean(xm - xs)), float(np.mean(fs)), float(np.mean(fe)), xm[-1], xs[-1],
                        parts[-1].fault, f_op)
                if last[5]:
                    break
                if prev is not None and t >= min_s + 4.0 * d and abs(last[0] - prev[0]) < drift_tol_m \
                        and abs(last[1] - prev[1]) < force_tol_N and abs(last[2] - prev[2]) < force_tol_N:
                    ok = True
                    break
                prev = last
            drift, f_s, f_err, xm_end, xs_end, fault, f_op = last
            # the force the waves carry: the operator robot's set force, or what the hand holds
            F = p.operator.constant_force_N if SCENARIOS[sc].operator == "robot" else abs(f_s)
            m, sl = p.master, p.slave
            stop = "master" if not (m.x_min_m + stop_margin_m < xm_end < m.x_max_m - stop_margin_m) else \
                "slave" if not (sl.x_min_m + stop_margin_m < xs_end < sl.x_max_m - stop_margin_m) else ""
            out.append({"scenario": sc, "delay_s": d, "min_wave_energy_J": e_min, "drift_m": drift,
                        "predicted_drift_m": wave_drift_prediction(p, F, d, k_c), "f_s_N": f_s,
                        "prediction_force_N": F,
                        "f_op_N": f_op,
                        "force_error_N": abs(f_err), "settled": ok, "run_s": t, "end_stop": stop,
                        "x_m_end_m": float(xm_end), "x_s_end_m": float(xs_end), "k_c_Npm": k_c,
                        "fault": fault})
    return out


def tdpa_table(delay_s: float = 0.1, architectures=None, contacts=CONTACTS,
               duration: float = 8.0) -> list[dict]:
    """Every architecture TDPA applies to (core.physics.architectures.TDPA_ARCHITECTURES) at one
    delay: the figures of :func:`_tdpa_figures` over the last second."""
    from ..physics.architectures import TDPA_ARCHITECTURES
    from ..simulation import simulate

    out = []
    for arch in architectures or TDPA_ARCHITECTURES:
        for sc in contacts:
            p = _default_params().replace(architecture=arch, delay_s=delay_s, passivity="tdpa")
            r = simulate(sc, duration=duration, params=p)
            row = {"architecture": arch, "scenario": sc, "delay_s": delay_s}
            row.update(_tdpa_figures(r, int(round(1.0 / p.T_s)), p.slave.force_limit_N))
            out.append(row)
    return out
