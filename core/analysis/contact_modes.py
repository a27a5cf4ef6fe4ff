"""The slave resting on a wall: the contact's modes, and how fast its force settles.

One *cell* is a wall stiffness k and a yank-filter bandwidth scale sc, in P or PD force
control. Master and slave rest at x_eq (the wall scenario's wall position, 0.03 m),
the slave pressing a wall of stiffness k whose surface sits at x_eq - F/k, so that the
operator's force F (experiment 1's 5.8 N, ``OperatorParams.constant_force_N``), a pure
force source, holds it there. The yank filter is Table I's with beta x sc and
gamma x sc^2 (its poles scale by sc; sc = 1 is Table I, 2.3 Hz wide). In P (w2 = 0)
the filter does not feed back, so P does not depend on sc.

For each cell, about the equilibrium (:func:`core.analysis.linearize.equilibrium`, encoders
continuous in effect, :func:`core.analysis.linearize.without_quantisation`):

- the least-damped mechanical mode (s, zeta: the damping map);
- the decay rate -Re(s) of the **contact mode**: the slowest mode whose amplitude in
  the contact force's step response is at least 5 % of the step (the settling band;
  :meth:`core.analysis.linearize.Modes.step_weights`): the transient dies no faster than
  exp(-decay t), so the settling time is about ln(amplitude / 5 %) / decay;
- ``s_error``: how far those two modes move when the Jacobian is taken with 10x larger
  difference steps (the map is affine between its kinks, so only rounding moves them);
  a cell whose modes move by more than 1 % of |s| has them NaN;
- the **small-step settling time**: the operator's force steps by dF = 10 % of F at
  t = 0; the time after which the *true* contact force f_env stays within
  +-5 % of dF of its final value F + dF. Linear: the step response of the linearised
  sampled loop (:func:`core.analysis.linearize.step_response`). Nonlinear
  (:func:`nonlinear_settling`): the 10 kHz kernel itself from the equilibrium state,
  with the force raised by dF (or a larger step, to see where the linear picture
  ends); the contact's one-sidedness, the damper that never pulls and the actuators'
  saturation are in it, the encoders are continuous as in the linearisation.

A cell whose equilibrium does not converge is NaN; a cell whose linearised loop is
unstable (spectral radius >= 1) never settles (``stable`` False, settling NaN).

>>> import core.analysis.contact_modes as cm
>>> c = cm.linearise("PD", 1e5)
>>> c.settling_s, c.decay_rate, c.zeta
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..metrics import settling_time
from ..params import SimParams
from ..scenarios import Scenario
from ..simulation import Simulation
from . import linearize as L

BAND = 0.05            # settling band, fraction of the step
STEP_FRACTION = 0.10   # dF / F
MIN_SHARE = 0.01       # mechanical participation of a mode that counts
MIN_WEIGHT = BAND      # step-response amplitude (of the step) of a contact mode: a smaller
                       # one cannot hold the force outside the settling band by itself
MAX_S_ERROR = 0.01     # relative change of a reported mode between two difference steps
MAX_HORIZON_S = 30.0   # longest linear response computed
_DEFAULTS = SimParams()


def hold_force() -> float:
    """F: the operator's force that holds the slave on the wall [N] (experiment 1's)."""
    return _DEFAULTS.operator.constant_force_N


def rest_position() -> float:
    """x_eq: where the slave rests [m] (the wall scenario's wall position)."""
    return _DEFAULTS.environment.wall_m


def scaled_filter(scale: float, params: SimParams | None = None) -> dict:
    """beta, gamma of the (Table I) filter with its bandwidth scaled by ``scale``."""
    f = (params or _DEFAULTS).filter
    return {"beta": f.beta * scale, "gamma": f.gamma * scale * scale}


def rest_setup(mode: str, k: float, scale: float = 1.0, params: SimParams | None = None):
    """(SimParams, Scenario) of one cell: the wall moved so that F holds the slave at x_eq,
    a force-source operator, encoders continuous in effect."""
    k = float(k)
    if not (math.isfinite(k) and k > 0):
        raise ValueError(f"k={k!r}: the wall stiffness must be a finite number > 0")
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale={scale!r}: the filter bandwidth scale must be a finite number > 0")
    base = params or _DEFAULTS
    x_eq, F = base.environment.wall_m, base.operator.constant_force_N
    p = L.without_quantisation(base).replace(force_control=mode, wall_stiffness_Npm=k,
                                             wall_m=x_eq - F / k, **scaled_filter(scale, base))
    return p, Scenario("wall_rest", "wall", "constant", x_m0=x_eq, x_s0=x_eq)


def _at_rest(ps, x: float, load: float) -> None:
    """A plant record at rest at x under a constant load force (against +x): its motor
    holds the load, both observers estimate it, the filters have settled on it."""
    ps.x = ps.x_enc = x
    ps.v = ps.v_est = 0.0
    ps.u = ps.f_dis = ps.f = ps.z_dob = ps.z_rfob = load  # f_hat = z - g m_n v, v = 0
    ps.q = ps.lp_prev = load
    ps.qd = ps.qdd = ps.lp1 = ps.lp2 = ps.lp3 = ps.yank = 0.0


def rest_guess(sim: Simulation) -> np.ndarray:
    """The statics of a cell as a state (Newton starts here): the master holds -F, the
    slave presses the wall with F, both at x_eq."""
    S = sim.S.copy()
    x_eq, F = sim.scenario.x_m0, sim.params.operator.constant_force_N
    _at_rest(S[0].master, x_eq, -F)
    _at_rest(S[0].slave, x_eq, F)
    return S


@dataclass(frozen=True)
class Cell:
    """One linearised cell (see the module docstring). s, zeta: least-damped mechanical
    mode; decay_rate: -Re(s) of the contact mode [1/s]; settling_s: linear
    small-step settling time of the true contact force [s]; stable: spectral radius < 1;
    converged, residual, condition: the equilibrium's report; max_cond: the largest
    condition number among the mechanical modes; s_error: the relative change of s and
    of the contact mode with 10x larger difference steps; horizon_s: the length of the
    step response computed (:func:`horizon_s`)."""

    mode: str
    k: float
    scale: float
    converged: bool
    residual: float
    condition: float
    s: complex
    zeta: float
    decay_rate: float
    settling_s: float
    stable: bool
    spectral_radius: float
    max_cond: float
    s_error: float
    horizon_s: float
    equilibrium: L.Equilibrium | None = dataclasses.field(default=None, repr=False)
    params: SimParams | None = dataclasses.field(default=None, repr=False)
    scenario: Scenario | None = dataclasses.field(default=None, repr=False)


def _nan_cell(mode, k, scale, eq, p, sc) -> Cell:
    return Cell(mode, float(k), float(scale), False, eq.residual, eq.condition, complex(math.nan, math.nan),
                math.nan, math.nan, math.nan, False, math.nan, math.nan, math.nan, math.nan, eq, p, sc)


def horizon_s(md: L.Modes, b, c) -> float:
    """How long a step response must be computed for its settling time: until the modes'
    summed amplitudes (:meth:`core.analysis.linearize.Modes.step_weights`; an untrusted mode
    counts as the whole step) are below a quarter of the band, at least 1 s, at most
    MAX_HORIZON_S."""
    w = np.nan_to_num(md.step_weights(b, c), nan=1.0)
    rate = -md.s.real
    keep = w * len(w) * 4.0 / BAND > 1.0
    if np.any(rate[keep] <= 0):
        return MAX_HORIZON_S
    t = np.log(w[keep] * len(w) * 4.0 / BAND) / rate[keep]
    return float(min(MAX_HORIZON_S, max(1.0, t.max() if t.size else 0.0)))


def linearise(mode: str, k: float, scale: float = 1.0, params: SimParams | None = None) -> Cell:
    """Linearise one cell and compute its modes and small-step settling time."""
    p, sc = rest_setup(mode, k, scale, params)
    sim = Simulation(p, sc, buffer=1)
    eq = L.equilibrium(rest_guess(sim), sim.P, strict=False)
    if not eq.converged:
        return _nan_cell(mode, k, scale, eq, p, sc)
    T = p.T_s
    J, idx = eq.jacobian, eq.idx
    md = L.modes(J, T, idx)
    s, zeta = md.least_damped(MIN_SHARE)
    mech = md.mechanical(MIN_SHARE)
    rho = md.spectral_radius
    stable = rho < 1.0
    settle = t_end = math.nan
    b = L.input_jacobian(eq.state, sim.P, "operator.constant_force_N", idx)
    c = L.output_jacobian(eq.state, sim.P, "f_env", idx)
    slow = md.slowest_in(b, c, MIN_WEIGHT)
    # the same modes from a Jacobian with 10x the steps: what rounding does to them
    z_alt = np.linalg.eigvals(L.jacobian(eq.state, sim.P, idx, scale=100.0)[0]).astype(complex)
    s_alt = np.log(z_alt[np.abs(z_alt) > 1e-9]) / T
    err = max((float(np.min(np.abs(s_alt - v))) / abs(v) for v in (s, slow) if np.isfinite(v)), default=0.0)
    if err > MAX_S_ERROR:
        s, zeta, slow = complex(math.nan, math.nan), math.nan, complex(math.nan, math.nan)
    if stable:
        dF = STEP_FRACTION * p.operator.constant_force_N
        final = dF * L.dc_gain(J, b, c)
        t_end = horizon_s(md, b, c)
        while True:  # the bound is from the modal amplitudes: if it was short, go longer
            n = int(round(t_end / T))
            y = dF * L.step_response(J, b, c, n)
            settle = settling_time(np.arange(n) * T, y, BAND, final=final, scale=abs(dF))
            if not math.isnan(settle) or t_end >= MAX_HORIZON_S:
                break
            t_end = min(MAX_HORIZON_S, 2.0 * t_end)
    return Cell(mode, float(k), float(scale), True, eq.residual, eq.condition, s, zeta,
                float(-slow.real), settle, bool(stable), rho,
                float(np.max(md.cond[mech])) if mech.any() else math.nan, err, t_end, eq, p, sc)


def nonlinear_response(cell: Cell, step_fraction: float = STEP_FRACTION, duration: float | None = None):
    """The 10 kHz kernel from the cell's equilibrium with the operator's force raised by
    step_fraction x F at t = 0, for ``duration`` (default: the cell's linear horizon, or
    MAX_HORIZON_S if it is unstable): returns the Result (f_env is the true contact force)."""
    if not cell.converged:
        raise ValueError(f"cell (k={cell.k:g}, scale={cell.scale:g}, {cell.mode}): its equilibrium "
                         f"did not converge, there is no state to start from")
    p0 = cell.params
    F = p0.operator.constant_force_N
    p = p0.replace(constant_force_N=F * (1.0 + step_fraction))
    if duration is None:
        duration = cell.horizon_s if cell.stable else MAX_HORIZON_S
    n = int(round(duration / p.T_s))
    sim = Simulation(p, cell.scenario, buffer=n)
    sim.S[:] = cell.equilibrium.state
    return sim.step(n)


def nonlinear_settling(cell: Cell, step_fraction: float = STEP_FRACTION,
                       duration: float | None = None) -> float:
    """Settling time of the true contact force in the nonlinear run
    (:func:`nonlinear_response`), band BAND of the step; inf if it faults or is still
    outside the band at the end (it never settles)."""
    r = nonlinear_response(cell, step_fraction, duration)
    F = cell.params.operator.constant_force_N
    dF = step_fraction * F
    if r.fault:
        return math.inf
    ts = settling_time(r.t, r.f_env - F, BAND, final=dF, scale=dF)
    return math.inf if math.isnan(ts) else ts


def settling_or_inf(cell: Cell) -> float:
    """The cell's linear settling time, inf when its loop is unstable, nan if not computed."""
    if not cell.converged:
        return math.nan
    return cell.settling_s if cell.stable else math.inf


@dataclass(frozen=True)
class ContactMap:
    """Cells over stiffness x filter scale. Arrays are (len(scales), len(ks)) for PD and
    (len(ks),) for P (P does not depend on the filter); see :class:`Cell` for fields."""

    ks: np.ndarray
    scales: np.ndarray
    P: list
    PD: list

    def field(self, mode: str, name: str) -> np.ndarray:
        """One field of every cell of ``mode`` as an array (complex for ``s``)."""
        cells = self.P if mode == "P" else self.PD
        if mode == "P":
            return np.array([getattr(c, name) for c in cells])
        return np.array([[getattr(c, name) for c in row] for row in cells])

    def settling(self, mode: str) -> np.ndarray:
        """Settling times with inf where the loop is unstable, nan where not computed."""
        cells = self.P if mode == "P" else self.PD
        if mode == "P":
            return np.array([settling_or_inf(c) for c in cells])
        return np.array([[settling_or_inf(c) for c in row] for row in cells])

    def pd_over_p(self) -> np.ndarray:
        """t_settle(PD) / t_settle(P) per cell: below 1 PD settles faster (inf: PD
        unstable, 0: P unstable and PD stable, nan: not computed or both unstable)."""
        tp = self.settling("P")[None, :]
        tpd = self.settling("PD")
        with np.errstate(invalid="ignore", divide="ignore"):
            r = tpd / tp
        r = np.where(np.isinf(tpd) & np.isinf(tp), np.nan, r)
        return r


def contact_map(ks, scales, params: SimParams | None = None, progress=None) -> ContactMap:
    """Linearise every cell: P over ks, PD over scales x ks. ``progress(label)`` is called
    after each row if given."""
    ks = np.asarray(ks, float)
    scales = np.asarray(scales, float)
    P = [linearise("P", k, 1.0, params) for k in ks]
    if progress:
        progress("P")
    PD = []
    for sc in scales:
        PD.append([linearise("PD", k, sc, params) for k in ks])
        if progress:
            progress(f"PD x{sc:g}")
    return ContactMap(ks, scales, P, PD)


@dataclass(frozen=True)
class CheckPoint:
    """Linear against nonlinear small-step settling at one (k, scale): settling times
    [s] (inf: never settles), for P and PD."""

    k: float
    scale: float
    linear_P: float
    linear_PD: float
    nonlinear_P: float
    nonlinear_PD: float

    @staticmethod
    def _sign(tp: float, tpd: float) -> float:
        if math.isnan(tp) or math.isnan(tpd):
            return math.nan
        if math.isinf(tp) and math.isinf(tpd):
            return 0.0
        return float(np.sign(tp - tpd))  # +1: PD faster

    @property
    def linear_sign(self) -> float:
        """+1 if the linear model has PD settle faster than P, -1 slower, 0 equal."""
        return self._sign(self.linear_P, self.linear_PD)

    @property
    def nonlinear_sign(self) -> float:
        """The same from the nonlinear runs."""
        return self._sign(self.nonlinear_P, self.nonlinear_PD)

    @property
    def agrees(self) -> bool:
        """Linear and nonlinear agree on whether PD settles faster than P."""
        return self.linear_sign == self.nonlinear_sign


def check_points(cmap: ContactMap, k_idx, scale_idx,
                 step_fraction: float = STEP_FRACTION) -> list[CheckPoint]:
    """The linear map against nonlinear runs (a force step of step_fraction x F) at the
    cells cmap.ks[k_idx] x cmap.scales[scale_idx] (indices)."""
    out = []
    nl_P = {}  # P does not depend on the filter: one run per stiffness
    for i in scale_idx:
        for j in k_idx:
            cp, cpd = cmap.P[j], cmap.PD[i][j]
            if not (cp.converged and cpd.converged):
                out.append(CheckPoint(float(cmap.ks[j]), float(cmap.scales[i]), math.nan, math.nan,
                                      math.nan, math.nan))
                continue
            if j not in nl_P:
                nl_P[j] = nonlinear_settling(cp, step_fraction)
            out.append(CheckPoint(float(cmap.ks[j]), float(cmap.scales[i]), settling_or_inf(cp),
                                  settling_or_inf(cpd), nl_P[j], nonlinear_settling(cpd, step_fraction)))
    return out


def agreement(points: list[CheckPoint]) -> dict:
    """How the linear map and the nonlinear runs agree: points compared, points agreeing
    on the sign of "PD faster than P", and the settling-time errors |lin - nonlin| /
    nonlin over the points where both settle (median, max, count within 10 %)."""
    valid = [p for p in points if not math.isnan(p.linear_sign) and not math.isnan(p.nonlinear_sign)]
    errs = []
    for p in valid:
        for a, b in ((p.linear_P, p.nonlinear_P), (p.linear_PD, p.nonlinear_PD)):
            if math.isfinite(a) and math.isfinite(b) and b > 0:
                errs.append(abs(a - b) / b)
    never = sum((math.isinf(a) and math.isinf(b)) for p in valid
                for a, b in ((p.linear_P, p.nonlinear_P), (p.linear_PD, p.nonlinear_PD)))
    mixed = sum((math.isinf(a) != math.isinf(b)) for p in valid
                for a, b in ((p.linear_P, p.nonlinear_P), (p.linear_PD, p.nonlinear_PD)))
    e = np.asarray(errs)
    return {"points": len(points), "compared": len(valid), "sign_agree": sum(p.agrees for p in valid),
            "settling_runs_compared": len(errs),
            "settling_rel_error_median": float(np.median(e)) if e.size else math.nan,
            "settling_rel_error_max": float(np.max(e)) if e.size else math.nan,
            "settling_within_10pct": int(np.sum(e <= 0.10)),
            "both_never_settle": int(never), "one_never_settles": int(mixed)}


VERDICTS = ("PD faster", "alike", "P faster", "PD unstable", "P unstable", "both unstable", "not computed")


def verdict(ratio: float, tp: float, tpd: float, tol: float = 0.05) -> str:
    """One cell in words, from t_PD / t_P: within +-tol "alike"."""
    if math.isnan(tp) or math.isnan(tpd):
        return "not computed"
    if math.isinf(tp) and math.isinf(tpd):
        return "both unstable"
    if math.isinf(tpd):
        return "PD unstable"
    if math.isinf(tp):
        return "P unstable"
    if ratio < 1.0 - tol:
        return "PD faster"
    if ratio > 1.0 + tol:
        return "P faster"
    return "alike"


def regions(cmap: ContactMap, tol: float = 0.05) -> list[dict]:
    """The map in words: for each filter scale, the runs of adjacent stiffnesses with the
    same :func:`verdict`, as {"scale", "k_lo", "k_hi", "verdict", "ratio_min",
    "ratio_max"} (ratio: t_settle(PD) / t_settle(P) over the run, nan when unstable)."""
    tp = cmap.settling("P")
    tpd = cmap.settling("PD")
    ratio = cmap.pd_over_p()
    out = []
    for i, sc in enumerate(cmap.scales):
        words = [verdict(ratio[i, j], tp[j], tpd[i, j], tol) for j in range(len(cmap.ks))]
        j = 0
        while j < len(words):
            e = j
            while e + 1 < len(words) and words[e + 1] == words[j]:
                e += 1
            r = ratio[i, j:e + 1]
            fin = r[np.isfinite(r)]
            out.append({"scale": float(sc), "k_lo": float(cmap.ks[j]), "k_hi": float(cmap.ks[e]),
                        "verdict": words[j], "ratio_min": float(fin.min()) if fin.size else math.nan,
                        "ratio_max": float(fin.max()) if fin.size else math.nan})
            j = e + 1
    return out
