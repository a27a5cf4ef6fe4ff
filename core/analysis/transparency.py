"""Transparency of the bilateral loop: the hybrid matrix of the teleoperator as a
two-port, the impedance it transmits to the operator, and Llewellyn's absolute
stability, all from the linearised sampled-data loop the kernel runs.

**The two-port** (Lawrence 1993). Port 1 is the operator's: F_h the operator's force on
the master, + in +x, V_h the master's velocity. Port 2 the environment's: F_e the
slave's force on the environment, + in +x, V_e the slave's velocity. The hybrid matrix
H relates them (DESIGN's signs; power F_h V_h flows in at port 1, F_e (-V_e) at port 2):

    [F_h, -V_e]^T = H [V_h, F_e]^T,      ideal transparency H = [[0, 1], [-1, 0]].

An environment F_e = Z_e V_e closes port 2; the operator then feels

    Z_t = F_h / V_h = h11 - h12 h21 Z_e / (1 + h22 Z_e)                         (Lawrence)

and ideal transparency is Z_t = Z_e. For the wall, Z_e(jw) = d + k / (jw); for the
spring d = 0; free, Z_e = 0 and Z_t = h11. The Hunt-Crossley contact
f = k d^n (1 + lambda v) is linearised where a static force F0 holds it
(:func:`hunt_crossley_linearised`): d0 = (F0/k)^(1/n), stiffness n k d0^(n-1), damping
lambda k d0^n = lambda F0.

**From the kernel.** One control period is a map of the loop's memory x
(core.analysis.linearize.memory_fields and the architecture's states) and of the packets each side
receives, r, as :mod:`core.analysis.delay_analysis` breaks the channel; to it this module adds two
inputs, the constant external loads of the master and the slave
(``PlantParams.load_N``, part of f_e in eq. (6), so the RFOBs see them as the real
reaction force they are): u = [F_h, F_e] = [-load_m, load_s], held over the period as a
DAC holds a force. Central differences of one period of ``core.physics.kernel.advance`` give

    x[k+1] = A x + B r + E u,    s[k] = C x + D r + F u,    y[k] = [x_m, x_s] = C_y x

with s the packets sent. With d periods of delay each way the channel is r = z^-d s
exactly (no Pade approximation, no shift registers built), so the positions answer u as

    Y_x(z) = G_yu + z^-d G_yr (I - z^-d G_sr)^-1 G_su,   G_ab(z) = C_a (zI - A)^-1 B_b + D_ab

at z = exp(jwT), and the admittance [V_h, V_e] = Y [F_h, F_e] is Y = jw Y_x (the
velocity of the sinusoid the true positions sample). From Y,

    h11 = 1/y11,  h12 = -y12/y11,  h21 = -y21/y11,  h22 = -det(Y)/y11.

The two-port is linearised at rest in free space (operator ``none``, environment
``free``); it holds for any operating point of the loop's linear region (no contact
switching, saturation or Coulomb friction), which is how Z_t for a contact is formed
from it. The linearisation reports whether it worked (:class:`Transparency` fields
``residual``, ``condition``, ``ok``); a frequency where a solve is singular is NaN.

**Absolute stability** (Llewellyn 1952; Haykin, *Active network theory*, 1970): the
two-port is stable coupled to every passive operator and environment at w iff

    Re h11 >= 0,   Re h22 >= 0,   eta = (2 Re h11 Re h22 - Re(h12 h21)) / |h12 h21| >= 1.

**Z-width** (Colgate and Brown 1994): the range of environments a haptic loop renders
stably; :mod:`core.analysis.zwidth` maps it over the environment's stiffness and damping.

References: D. A. Lawrence, "Stability and transparency in bilateral teleoperation",
IEEE T-RA 9(5), 1993. F. B. Llewellyn, "Some fundamental properties of transmission
systems", Proc. IRE 40, 1952. S. S. Haykin, *Active Network Theory*, 1970. J. E. Colgate
and J. M. Brown, "Factors affecting the Z-width of a haptic display", ICRA 1994.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..physics.native import CONTACT_STATE
from ..plugin_table import contact, contacts
from ..records import PARAMS, flat_index
from ..scenarios import Scenario
from ..simulation import Simulation
from .delay_analysis import NO_QUANT, io_indices, period_jacobian, period_map

ENVIRONMENT_KINDS = ("free", "spring", "wall")
# the names environment_of takes: the kinds and the nonlinear contacts it linearises
ENVIRONMENT_NAMES = ENVIRONMENT_KINDS + ("nail", "hunt_crossley")  # and any contact plugin
# a linearisation point whose one-period residual max |F(x) - x| / (1 + |x|) exceeds this
# is no equilibrium (gravity, a load or friction acting at rest): the response is NaN
MAX_RESIDUAL = 1e-9
# a frequency whose solves have a condition number above this is NaN
MAX_CONDITION = 1e13
_LOADS = ("master.load_N", "slave.load_N")
_LOAD_SIGN = np.array([-1.0, 1.0])  # u = [F_h, F_e] = [-load_m, +load_s]
_LOAD_STEP_N = 1e-3


@dataclass(frozen=True)
class Environment:
    """A linear environment at the slave: Z_e(jw) = damping + stiffness / (jw).

    kind: "free" (Z_e = 0), "spring" (a pure spring, no damping) or "wall" (spring and
    damper); stiffness_Npm, damping_Nspm >= 0."""

    kind: str = "free"
    stiffness_Npm: float = 0.0
    damping_Nspm: float = 0.0

    def __post_init__(self):
        if self.kind not in ENVIRONMENT_KINDS:
            raise ValueError(f"environment kind={self.kind!r}: must be one of {ENVIRONMENT_KINDS}")
        for n in ("stiffness_Npm", "damping_Nspm"):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"{n}={v!r}: must be a finite number >= 0")
        if self.kind == "free" and (self.stiffness_Npm or self.damping_Nspm):
            raise ValueError(f"kind='free' with stiffness_Npm={self.stiffness_Npm!r}, damping_Nspm="
                             f"{self.damping_Nspm!r}: free space has neither")
        if self.kind == "spring" and self.damping_Nspm:
            raise ValueError(f"kind='spring' with damping_Nspm={self.damping_Nspm!r}: a pure spring "
                             f"has none (use kind='wall')")

    def impedance(self, omega) -> np.ndarray:
        """Z_e(jw) = d + k/(jw) [N s/m] at angular frequencies omega [rad/s]."""
        w = np.asarray(omega, float)
        return self.damping_Nspm + self.stiffness_Npm / (1j * w) + 0.0 * w


def hunt_crossley_linearised(params, force_N: float | None = None) -> Environment:
    """The Hunt-Crossley contact of ``params.environment``, f = k d^n (1 + lambda v),
    linearised where a static force F0 = ``force_N`` [N] holds it (default: the operator
    robot's push ``operator.constant_force_N``, what experiment 1 holds on it): penetration
    d0 = (F0/k)^(1/n), stiffness df/dd = n k d0^(n-1), damping df/dv = lambda k d0^n
    = lambda F0. A "wall" Environment (a spring-damper); F0 = 0 gives the free contact
    (zero stiffness for n > 1)."""
    e = params.environment
    f0 = params.operator.constant_force_N if force_N is None else force_N
    if isinstance(f0, bool) or not isinstance(f0, (int, float)) or not math.isfinite(f0) or f0 < 0:
        raise ValueError(f"force_N={f0!r}: must be a finite force >= 0 pressing the contact")
    k, n, lam = e.hc_stiffness_Npmn, e.hc_exponent, e.hc_damping_spm
    d0 = (f0 / k) ** (1.0 / n)
    return Environment("wall", n * k * d0 ** (n - 1.0), lam * k * d0 ** n)


def contact_linearised(params, name: str, force_N: float | None = None,
                       x_range=(-0.1, 0.2)) -> Environment:
    """A contact plugin (core.plugins) linearised where a static force F0 = ``force_N`` [N]
    holds it (default: the operator robot's push ``operator.constant_force_N``): the first
    position x0 in ``x_range`` [m] (a 10 um scan, then bisection) where f(x0, 0) = F0,
    then stiffness df/dx and damping df/dv there, by central differences of the plugin's
    force at its parameters in ``params``. A "wall" Environment; F0 = 0 or a force that
    never reaches F0: ValueError."""
    pl = contact(name)
    par = np.asarray(params.plugin_vector(pl), float)
    f0 = params.operator.constant_force_N if force_N is None else force_N
    if isinstance(f0, bool) or not isinstance(f0, (int, float)) or not math.isfinite(f0) or f0 <= 0:
        raise ValueError(f"force_N={f0!r}: must be a finite force > 0 pressing the contact")
    dt = params.T_s / params.substeps

    def force(x, v):
        return float(pl.force(float(x), float(v), dt, par, np.zeros(CONTACT_STATE)))

    xs = np.arange(x_range[0], x_range[1], 1e-5)
    fs = np.array([force(x, 0.0) for x in xs])
    above = np.nonzero(fs >= f0)[0]
    if len(above) == 0 or above[0] == 0:
        raise ValueError(f"contact plugin {name!r}: its static force never crosses {f0:g} N within "
                         f"x in {tuple(x_range)} m, so it has no operating point to linearise at")
    lo, hi = xs[above[0] - 1], xs[above[0]]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if force(mid, 0.0) < f0 else (lo, mid)
    x0 = hi
    hx, hv = 1e-7, 1e-5
    k = (force(x0 + hx, 0.0) - force(x0 - hx, 0.0)) / (2 * hx)
    d = (force(x0, hv) - force(x0, -hv)) / (2 * hv)
    return Environment("wall", max(k, 0.0), max(d, 0.0))


def environment_of(params, environment) -> Environment:
    """An :class:`Environment` from a name ("free"; "spring" and "wall" with the stiffness
    and damping of ``params.environment``; "nail" its face-head contact spring-damper;
    "hunt_crossley" linearised under the operator robot's push,
    :func:`hunt_crossley_linearised`; a registered contact plugin likewise,
    :func:`contact_linearised`), a (kind, k[, d]) tuple or an Environment."""
    if isinstance(environment, Environment):
        return environment
    e = params.environment
    if isinstance(environment, str):
        if environment == "free":
            return Environment("free")
        if environment == "spring":
            return Environment("spring", e.spring_stiffness_Npm)
        if environment == "wall":
            return Environment("wall", e.wall_stiffness_Npm, e.wall_damping_Nspm)
        if environment == "nail":
            return Environment("wall", e.nail_stiffness_Npm, e.nail_damping_Nspm)
        if environment == "hunt_crossley":
            return hunt_crossley_linearised(params)
        if environment in contacts():
            return contact_linearised(params, environment)
        raise ValueError(f"environment={environment!r}: must be one of {ENVIRONMENT_NAMES}, a contact "
                         f"plugin's name, a "
                         f"(kind, stiffness_Npm, damping_Nspm) tuple or an Environment "
                         f"(from core.transparency import Environment)")
    if isinstance(environment, (tuple, list)) and 1 <= len(environment) <= 3:
        return Environment(*environment)
    raise ValueError(f"environment={environment!r}: must be a name, a (kind, k, d) tuple or an Environment")


@dataclass
class TwoPort:
    """The loop's one period linearised with the channel broken and the loads as inputs
    (see the module doc): the blocks over memory x, packets r / s and loads u = [F_h, F_e]
    (already signed), the delay d [periods], and the linearisation's report."""

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    C: np.ndarray
    D: np.ndarray
    F: np.ndarray
    Cy: np.ndarray
    T: float
    delay_steps: int
    fields: list[str]
    residual: float
    notes: tuple[str, ...] = ()

    def positions(self, omega):
        """Y_x(exp(j w T)): the 2x2 response of the true positions [x_m, x_s] to [F_h, F_e]
        (m/N), shape (len(omega), 2, 2), and the largest condition number of the solves
        at each frequency (NaN rows where it exceeds MAX_CONDITION)."""
        w = np.atleast_1d(np.asarray(omega, float))
        z = np.exp(1j * w * self.T)
        n, nr = self.A.shape[0], self.B.shape[1]
        rhs = np.hstack([self.B, self.E])
        out = np.full((len(z), 2, 2), np.nan + 0j)
        cond = np.full(len(z), np.nan)
        eye_r = np.eye(nr)
        for i0 in range(0, len(z), 512):
            zz = z[i0:i0 + 512]
            M = zz[:, None, None] * np.eye(n)[None] - self.A[None]
            # solved equilibrated (rows, then columns to unit max-norm): the states' units
            # differ by 1e8 (m against the filters' N/s^2), which is scaling, not singularity
            R = 1.0 / np.maximum(np.max(np.abs(M), axis=2), 1e-300)
            M = R[:, :, None] * M
            Cs = 1.0 / np.maximum(np.max(np.abs(M), axis=1), 1e-300)
            M = M * Cs[:, None, :]
            X = Cs[:, :, None] * np.linalg.solve(M, R[:, :, None] * rhs[None])
            G_s = self.C[None] @ X + np.hstack([self.D, self.F])[None]
            G_y = self.Cy[None] @ X
            q = (zz ** -self.delay_steps)[:, None, None]
            L = eye_r[None] - q * G_s[:, :, :nr]
            sol = np.linalg.solve(L, G_s[:, :, nr:])
            Yx = G_y[:, :, nr:] + q * (G_y[:, :, :nr] @ sol)
            c = np.maximum(np.linalg.cond(M), np.linalg.cond(L))
            cond[i0:i0 + 512] = c
            Yx[~(c <= MAX_CONDITION)] = np.nan
            out[i0:i0 + 512] = Yx
        return out, cond


def _jacobians(S, P, idx_in, idx_out, rel_eps=1e-6, abs_eps=1e-8):
    """d(next state at idx_out)/d(state at idx_in) and d/d(loads), central differences."""
    x0 = np.asarray(S).view(np.float64)[idx_in].copy()
    J = period_jacobian(S, P, idx_in, idx_out, rel_eps, abs_eps)
    Ju = np.empty((len(idx_out), len(_LOADS)))
    for j, name in enumerate(_LOADS):
        k = flat_index(PARAMS, name)
        cols = []
        for du in (_LOAD_STEP_N, -_LOAD_STEP_N):
            Pd = np.array(P, copy=True)
            Pd.view(np.ndarray).view(np.float64)[k] += du
            cols.append(period_map(S, Pd, idx_in, idx_out, x0))
        Ju[:, j] = _LOAD_SIGN[j] * (cols[0] - cols[1]) / (2 * _LOAD_STEP_N)
    return J, Ju


def two_port(params, settle_periods: int = 20) -> TwoPort:
    """Linearise the teleoperator of ``params`` as a two-port (module doc) at rest in free
    space. Jitter, loss and passivity control are left out (they are not linear: the
    report's ``notes`` say which were set); the encoders are unquantised."""
    T = params.T_s
    notes = []
    ch = params.channel
    if ch.jitter_s or ch.loss:
        notes.append(f"jitter_s={ch.jitter_s:g}, loss={ch.loss:g} left out: the linearisation "
                     f"holds the delay constant")
    if ch.passivity != "off":
        notes.append(f"passivity={ch.passivity!r} left out: the loop without it")
    d = int(round(ch.delay_s / T))
    p1 = params.replace(delay_s=T, jitter_s=0.0, loss=0.0, passivity="off", **NO_QUANT)
    sc = Scenario("two-port", "free", "none", x_m0=0.0, x_s0=0.0)
    sim = Simulation(p1, sc, buffer=max(1, settle_periods))
    sim.step(settle_periods)  # the channel in steady operation (packets in flight at rest)
    sim.clear_fault()
    names, idx_in, idx_out = io_indices(sim)
    S = sim.S.copy()
    x0 = S.view(np.ndarray).view(np.float64)[idx_in]
    r = period_map(S, sim.P, idx_in, idx_out, x0) - x0
    residual = float(np.max(np.abs(r) / (1.0 + np.abs(x0))))
    J, Ju = _jacobians(S, sim.P, idx_in, idx_out)
    n = len(names)
    Cy = np.zeros((2, n))
    Cy[0, names.index("master.x")] = 1.0
    Cy[1, names.index("slave.x")] = 1.0
    return TwoPort(A=J[:n, :n], B=J[:n, n:], E=Ju[:n], C=J[n:, :n], D=J[n:, n:], F=Ju[n:], Cy=Cy,
                   T=T, delay_steps=d, fields=names, residual=residual, notes=tuple(notes))


def hybrid_from_admittance(Y) -> np.ndarray:
    """H from the admittance Y ([V_h, V_e] = Y [F_h, F_e]), shape (..., 2, 2):
    h11 = 1/y11, h12 = -y12/y11, h21 = -y21/y11, h22 = -det(Y)/y11."""
    Y = np.asarray(Y, complex)
    y11, y12, y21, y22 = Y[..., 0, 0], Y[..., 0, 1], Y[..., 1, 0], Y[..., 1, 1]
    H = np.empty_like(Y)
    with np.errstate(divide="ignore", invalid="ignore"):
        H[..., 0, 0] = 1.0 / y11
        H[..., 0, 1] = -y12 / y11
        H[..., 1, 0] = -y21 / y11
        H[..., 1, 1] = -(y11 * y22 - y12 * y21) / y11
    return H


def transmitted_impedance(H, Z_e) -> np.ndarray:
    """Z_t = h11 - h12 h21 Z_e / (1 + h22 Z_e) (Lawrence 1993) [N s/m]."""
    H = np.asarray(H, complex)
    Z_e = np.asarray(Z_e, complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        return H[..., 0, 0] - H[..., 0, 1] * H[..., 1, 0] * Z_e / (1.0 + H[..., 1, 1] * Z_e)


def llewellyn_eta(H) -> np.ndarray:
    """Llewellyn's (Haykin's) stability parameter eta = (2 Re h11 Re h22 - Re(h12 h21)) /
    |h12 h21| per frequency; absolutely stable iff also Re h11 >= 0 and Re h22 >= 0."""
    H = np.asarray(H, complex)
    p = H[..., 0, 1] * H[..., 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (2.0 * H[..., 0, 0].real * H[..., 1, 1].real - p.real) / np.abs(p)


def absolutely_stable(H) -> np.ndarray:
    """Llewellyn's criterion per frequency: Re h11 >= 0, Re h22 >= 0 and eta >= 1
    (False where H is NaN)."""
    H = np.asarray(H, complex)
    with np.errstate(invalid="ignore"):
        return (H[..., 0, 0].real >= 0) & (H[..., 1, 1].real >= 0) & (llewellyn_eta(H) >= 1.0)


@dataclass
class Transparency:
    """What :func:`transparency` returns.

    frequencies_hz: the frequencies; H: hybrid matrix, (len, 2, 2), complex; Z_e: the
    environment's impedance, Z_t: the transmitted impedance (operator force over master
    velocity, both + in +x) [N s/m]; llewellyn: absolute stability per frequency (bool),
    eta: Llewellyn's parameter; environment: the Environment; architecture,
    force_control, delay_s: the loop (delay in whole periods); accel_cutoff_radps: the
    four-channel's acceleration-estimate cut-off g_a in use (NaN for the others);
    residual: the one-period residual at the linearisation point (an equilibrium:
    rounding, ~1e-16); condition: the largest condition number of the frequency
    response's solves, per frequency; ok: the linearisation worked (residual <=
    MAX_RESIDUAL, every condition <= MAX_CONDITION; rows beyond it are NaN); notes: what
    the linearisation left out.
    """

    frequencies_hz: np.ndarray
    H: np.ndarray
    Z_e: np.ndarray
    Z_t: np.ndarray
    llewellyn: np.ndarray
    eta: np.ndarray
    environment: Environment
    architecture: str
    force_control: str
    delay_s: float
    residual: float
    condition: np.ndarray
    ok: bool
    notes: tuple[str, ...] = ()
    Y: np.ndarray = field(repr=False, default=None)
    accel_cutoff_radps: float = math.nan

    def band_edge_hz(self, tol_db: float = 1.0, scale: float = 1.0) -> float:
        """The frequency [Hz] below which |Z_t| is within ``tol_db`` of |scale Z_e| at every
        computed frequency (:func:`band_edge_hz`; ``scale``: kappa = position_scale
        force_scale, the ideal Z_t = kappa Z_e of a scaled teleoperator)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            err = self.magnitude_db("Z_t") - self.magnitude_db("Z_e") - 20.0 * math.log10(scale)
        return band_edge_hz(self.frequencies_hz, err, tol_db)

    def magnitude_db(self, which: str = "Z_t") -> np.ndarray:
        """20 log10 |Z| [dB re 1 N s/m] of "Z_t" or "Z_e"."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(getattr(self, which)))

    def phase_deg(self, which: str = "Z_t") -> np.ndarray:
        """Phase of "Z_t" or "Z_e" [degrees]."""
        return np.degrees(np.angle(getattr(self, which)))

    def to_dict(self) -> dict:
        """JSON-ready: magnitudes [dB], phases [deg], H as real and imaginary parts."""
        def nums(a):
            return [None if not np.isfinite(v) else float(v) for v in np.ravel(a)]
        return {"frequencies_hz": nums(self.frequencies_hz), "Z_t_db": nums(self.magnitude_db("Z_t")),
                "Z_t_deg": nums(self.phase_deg("Z_t")), "Z_e_db": nums(self.magnitude_db("Z_e")),
                "Z_e_deg": nums(self.phase_deg("Z_e")),
                "H_re": [nums(self.H[:, i, j].real) for i in range(2) for j in range(2)],
                "H_im": [nums(self.H[:, i, j].imag) for i in range(2) for j in range(2)],
                "llewellyn": [bool(v) for v in self.llewellyn], "eta": nums(self.eta),
                "environment": {"kind": self.environment.kind,
                                "stiffness_Npm": self.environment.stiffness_Npm,
                                "damping_Nspm": self.environment.damping_Nspm},
                "architecture": self.architecture, "force_control": self.force_control,
                "delay_s": self.delay_s, "residual": self.residual, "ok": self.ok,
                "max_condition": (float(np.nanmax(self.condition))
                                  if np.any(np.isfinite(self.condition)) else None),
                "notes": list(self.notes)}


def band_edge_hz(frequencies_hz, error_db, tol_db: float = 1.0) -> float:
    """The band of transparency: the frequency [Hz] where |error_db| (20 log10 |Z_t| / |Z_e|
    per frequency, the grid increasing) first exceeds ``tol_db``, interpolated linearly in
    log f between the grid points around the crossing. inf: within it over the whole grid;
    NaN: not within it at the lowest frequency, or no finite error there (free space)."""
    f = np.asarray(frequencies_hz, float)
    e = np.abs(np.asarray(error_db, float))
    if not np.isfinite(e[0]) or e[0] > tol_db:
        return math.nan
    out = np.nonzero(~(e <= tol_db))[0]
    if out.size == 0:
        return math.inf
    i = int(out[0])
    if not np.isfinite(e[i]):
        return float(f[i - 1])
    u = (tol_db - e[i - 1]) / (e[i] - e[i - 1])
    return float(np.exp(np.log(f[i - 1]) + u * (np.log(f[i]) - np.log(f[i - 1]))))


def four_channel_closed_form(params, frequencies_hz, environment="spring") -> np.ndarray:
    """The four-channel's transmitted impedance with exact plants and no delay, its only
    imperfection the acceleration estimate's lag (core.physics.architectures): the common motion
    obeys m_n (1 + kappa) s/(s + g_a) s x = F_h - alpha_f F_e, so

        Z_t(s) = kappa Z_e(s) + m_n,m (1 + kappa) s^2 / (s + g_a),   s = j 2 pi f

    [N s/m] at ``frequencies_hz``, with g_a = ``params.accel_cutoff_in_use_radps``,
    kappa = position_scale force_scale and Z_e of ``environment`` (:func:`environment_of`).
    Unscaled (kappa = 1, 0.3 kg) that is Z_e + 0.6 s^2/(s + g_a): within 1 dB of a 1000 N/m
    spring below ~3.8 Hz at the default 30 rad/s, ~12 Hz at 300 rad/s."""
    ch = params.channel
    kappa = ch.position_scale * ch.force_scale
    w = 2.0 * math.pi * np.asarray(frequencies_hz, float)
    s = 1j * w
    g = params.accel_cutoff_in_use_radps
    return (kappa * environment_of(params, environment).impedance(w)
            + params.master.mass_n_kg * (1.0 + kappa) * s * s / (s + g))


def frequency_grid(lo_hz: float = 0.5, hi_hz: float = 1000.0, n: int = 200) -> np.ndarray:
    """n log-spaced frequencies [Hz] (ValueError unless 0 < lo < hi and n >= 2)."""
    if not (0 < lo_hz < hi_hz and math.isfinite(hi_hz)) or int(n) < 2:
        raise ValueError(f"frequency grid lo_hz={lo_hz!r}, hi_hz={hi_hz!r}, n={n!r}: needs "
                         f"0 < lo < hi, n >= 2")
    return np.geomspace(lo_hz, hi_hz, int(n))


def transparency(params, frequencies=None, environment="wall", port: TwoPort | None = None) -> Transparency:
    """The hybrid matrix, transmitted impedance and absolute stability of the loop of
    ``params`` (its architecture, force control, gains, filter, delay) at ``frequencies``
    [Hz] (default :func:`frequency_grid`), closed by ``environment`` (see
    :func:`environment_of`). The equations are in the module doc. ``port``: a
    :func:`two_port` of the same params, to reuse (the linearisation is most of the cost).

    Frequencies must be finite, > 0 and below the Nyquist frequency 1/(2T)."""
    f = frequency_grid() if frequencies is None else np.atleast_1d(np.asarray(frequencies, float))
    nyq = 0.5 / params.T_s
    if f.ndim != 1 or len(f) == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0) or np.any(f >= nyq):
        raise ValueError(f"frequencies={frequencies!r}: must be a non-empty 1-D array of finite "
                         f"frequencies in (0, {nyq:g}) Hz")
    env = environment_of(params, environment)
    port = two_port(params) if port is None else port
    w = 2.0 * math.pi * f
    Yx, cond = port.positions(w)
    Y = 1j * w[:, None, None] * Yx
    ok_point = port.residual <= MAX_RESIDUAL
    if not ok_point:
        Y[:] = np.nan
    H = hybrid_from_admittance(Y)
    Z_e = env.impedance(w)
    Z_t = transmitted_impedance(H, Z_e)
    ok = bool(ok_point and np.all(cond <= MAX_CONDITION))
    return Transparency(frequencies_hz=f, H=H, Z_e=Z_e, Z_t=Z_t, llewellyn=absolutely_stable(H),
                        eta=llewellyn_eta(H), environment=env, architecture=params.channel.architecture,
                        force_control=params.controller.force_control,
                        delay_s=port.delay_steps * params.T_s, residual=port.residual, condition=cond,
                        ok=ok, notes=port.notes, Y=Y,
                        accel_cutoff_radps=(params.accel_cutoff_in_use_radps
                                            if params.channel.architecture == "four-channel" else math.nan))
