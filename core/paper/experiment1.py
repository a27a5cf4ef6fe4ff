"""Experiment 1 (section 5.1, Fig. 5): an operator drives the master from rest at 0 until
the slave strikes a steel wall at 0.03 m; P against PD force control.

The paper's operator was a third LM2070 motor "physically connected to the master",
"controlled to apply a constant 5.8 N force" (the ``robot`` operator, the wall
scenario's default). :data:`OPERATOR_MODELS` are the operators the result is compared
under: the pure force source, the force-controlled robot with other link stiffnesses
and force-loop gains, a stiff position-controlled robot and a human-arm impedance.

The paper's gains are "pushed to the limits". :func:`robot_gain_limit` gives the robot's
own limit, the K_f past which its force loop with the master held grows, in closed form
from the kernel's control period written as a linear map (:func:`robot_loop_matrices`);
:func:`window_map` runs the experiment over link stiffness, link damping and K_f as a
multiple of that limit, and the soft, lightly damped link (SOFT_LINK, SOFT_LINK_GAINS)
joins the operator table: where PD settles faster, it is there.

Settling times hinge on the encoder: the contact equilibrium 0.03 m + 5.8 N / 1e5 N/m
lands on a 500 nm count edge, where the slave's RFOB force chatters by one count. So
each figure is taken over ``shifts`` runs with the wall moved by j/shifts of a count
(j = 0 .. shifts-1) and reported as the median and the range (:func:`compare`).

Definitions (:func:`run_metrics`): the clock starts at the first contact (true wall
force > 0); settling: the slave's RFOB force estimate f_s stays within +-band of
|final - f_s(t0)| around its final value (the mean of the last 10 % of the run);
overshoot: of the master's position, 100 (max x_m - final) / final (start 0); peak
forces: the *true* wall force f_env and the RFOB estimate f_s.

>>> from core.paper import experiment1 as e1
>>> c = e1.compare(e1.OPERATOR_MODELS["robot"])
>>> c["P"]["settling_5pct_s"]["median"], c["winner"]
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import metrics as M
from ..params import SimParams
from ..physics.operators import SOFT_HAND
from ..scenarios import get_scenario
from ..studies.sweep import sweep

DURATION_S = 3.0
SHIFTS = 8
BANDS = (0.02, 0.05, 0.10)
_CHANNELS = ("x_m", "x_s", "f_m", "f_s", "f_env", "f_op")


@dataclass(frozen=True)
class OperatorModel:
    """Who drives the master in experiment 1: ``operator`` (a name of core.OPERATORS),
    parameter overrides ``params`` (names as SimParams.replace) and hand-target events
    (time [s], target [m]); ``group`` names the family in the table."""

    name: str
    label: str
    group: str
    operator: str
    params: dict = dataclasses.field(default_factory=dict)
    events: tuple[tuple[float, float], ...] = ()

    def scenario(self):
        """The wall scenario with this operator and its events."""
        return dataclasses.replace(get_scenario("wall"), name=f"wall/{self.name}", operator=self.operator,
                                   events=self.events)

    def sim_params(self, base: SimParams | None = None) -> SimParams:
        """The parameters of the runs: base (default SimParams()) with the overrides."""
        return (base or SimParams()).replace(**self.params)


def _held_target(stiffness: float, base: SimParams | None = None) -> float:
    """Target that holds F = constant_force_N through a spring of ``stiffness`` once the
    slave rests in the wall: x_w + F/k_wall + F/stiffness."""
    p = base or SimParams()
    F = p.operator.constant_force_N
    return p.environment.wall_m + F / p.environment.wall_stiffness_Npm + F / stiffness


def _link_damping(k_link: float, gain: float = 1.0, zeta: float | None = None) -> float:
    """d_l giving the robot's force loop m s^2 + K_f d_l s + K_f k_l the damping ratio of
    the default link (zeta = K_f d_l / (2 sqrt(m K_f k_l)))."""
    p = SimParams()
    o, m = p.operator, p.robot.mass_kg
    if zeta is None:
        zeta = o.robot_force_gain * o.robot_link_damping_Nspm / (
            2.0 * math.sqrt(m * o.robot_force_gain * o.robot_link_stiffness_Npm))
    return 2.0 * zeta * math.sqrt(m * gain * k_link) / gain


# The soft, lightly damped link (k_l [N/m], d_l [N s/m]) and the force gains near the
# robot's limit at which the paper's claim shows (issue 20, item 6; :func:`window_map`).
SOFT_LINK = (1e4, 5.5)
SOFT_LINK_GAINS = (2.25, 2.3, 2.5)
# The window map's axes: link stiffness [N/m], link damping [N s/m], and K_f as a
# multiple of the cell's held-master limit (:func:`robot_gain_limit`).
MAP_STIFFNESSES_NPM = (5e3, 1e4, 2e4)
MAP_DAMPINGS_NSPM = (2.75, 5.5, 11.0)
MAP_GAIN_RATIOS = (0.5, 1.0, 1.25, 1.4, 1.5, 1.6)


def operator_models() -> dict[str, OperatorModel]:
    """The operator models of the experiment-1 table, by name (defaults from SimParams)."""
    p = SimParams()
    o = p.operator
    kl, kf = o.robot_link_stiffness_Npm, o.robot_force_gain
    models = [
        OperatorModel("force_source", f"force source, {o.constant_force_N:g} N", "force source", "constant"),
        OperatorModel("robot", f"force-controlled robot (default: link {kl:g} N/m, K_f = {kf:g})",
                      "force-controlled robot", "robot"),
    ]
    for k in (kl / 4.0, kl * 5.0):
        models.append(OperatorModel(f"robot_link_{k:g}", f"force-controlled robot, link {k:g} N/m",
                                    "force-controlled robot", "robot",
                                    {"robot_link_stiffness_Npm": k,
                                     "robot_link_damping_Nspm": _link_damping(k)}))
    for g in (0.3 * kf, 3.0 * kf):
        models.append(OperatorModel(f"robot_gain_{g:g}", f"force-controlled robot, K_f = {g:g}",
                                    "force-controlled robot", "robot",
                                    {"robot_force_gain": g, "robot_link_damping_Nspm": _link_damping(kl, g)}))
    ks, ds = SOFT_LINK
    lim = robot_gain_limit(p.replace(robot_link_stiffness_Npm=ks, robot_link_damping_Nspm=ds))
    for g in SOFT_LINK_GAINS:
        models.append(OperatorModel(
            f"robot_soft_{g:g}",
            f"force-controlled robot, soft light link {ks:g} N/m, {ds:g} N s/m, K_f = {g:g} "
            f"({g / lim:.2f} x its held-master limit {lim:.3g})", "force-controlled robot, soft light link",
            "robot", {"robot_link_stiffness_Npm": ks, "robot_link_damping_Nspm": ds, "robot_force_gain": g}))
    kp, kd = 1e4, 200.0  # 100 rad/s, critically damped: stiff beside the 4 kg virtual master
    models.append(OperatorModel(
        "position_robot", f"position-controlled robot (K_p = {kp:g} 1/s^2, K_d = {kd:g} 1/s)",
        "position-controlled robot", "robot",
        {"robot_force_gain": 0.0, "robot_position_gain_ps2": kp, "robot_velocity_gain_ps": kd},
        ((0.0, _held_target(kl)),)))
    for K, D in ((SOFT_HAND["hand_stiffness_Npm"], SOFT_HAND["hand_damping_Nspm"]), (1000.0, 20.0)):
        models.append(OperatorModel(
            f"arm_{K:g}", f"human arm, {K:g} N/m, {D:g} N s/m", "human-arm impedance", "hand",
            {"hand_stiffness_Npm": K, "hand_damping_Nspm": D}, ((0.0, _held_target(K)),)))
    return {m.name: m for m in models}



def run_metrics(t, x_m, f_s, f_env, bands=BANDS) -> dict:
    """Figures of one run (see the module docstring); nan where a band is never reached
    or there is no contact."""
    on = M.contact_onsets(f_env, t)
    t0 = float(on[0]) if len(on) else math.nan
    out = {"first_contact_s": t0}
    for b in bands:
        out[f"settling_{100 * b:g}pct_s"] = M.settling_time(t, f_s, band=b, t0=t0)
    out["overshoot_x_m_pct"] = M.overshoot_pct(x_m, start=0.0)
    out["peak_f_env_N"] = float(np.max(f_env))
    out["peak_f_s_N"] = float(np.max(f_s))
    out["contacts"] = int(len(on))
    return out


def wall_shifts(params: SimParams, shifts: int = SHIFTS) -> list[float]:
    """Wall positions x_w + j/shifts of the slave's encoder count, j = 0 .. shifts-1."""
    if not isinstance(shifts, int) or shifts < 1:
        raise ValueError(f"shifts={shifts!r}: must be an integer >= 1")
    e = params.environment
    return [e.wall_m + j / shifts * params.slave.encoder_m for j in range(shifts)]


def shifted_runs(model: OperatorModel, mode: str, shifts: int = SHIFTS, duration: float = DURATION_S,
                 base: SimParams | None = None):
    """The runs of one model and mode over the shifted walls (core.sweep, in parallel)."""
    p = model.sim_params(base)
    return sweep(model.scenario(), {"wall_m": wall_shifts(p, shifts)}, force_control=mode,
                 duration=duration, params=p, channels=_CHANNELS)


def _summary(values) -> dict:
    v = np.asarray(values, float)
    ok = v[np.isfinite(v)]
    return {"median": float(np.median(v)) if np.all(np.isfinite(v)) else math.nan,
            "min": float(ok.min()) if ok.size else math.nan, "max": float(ok.max()) if ok.size else math.nan,
            "reached": int(ok.size), "of": int(v.size)}


def summarise(sw) -> dict:
    """Median / min / max of every run figure over the shifted runs of one sweep; a
    median is nan unless every run gives a number ("reached" counts those that do)."""
    ch = {c: sw.channel(c) for c in _CHANNELS}
    per_run = [run_metrics(sw.t, ch["x_m"][i], ch["f_s"][i], ch["f_env"][i]) for i in range(len(sw.runs))]
    out = {k: _summary([r[k] for r in per_run]) for k in per_run[0]}
    out["faults"] = int(np.count_nonzero(sw.faults))
    return out


def compare(model: OperatorModel, shifts: int = SHIFTS, duration: float = DURATION_S,
            base: SimParams | None = None) -> dict:
    """P and PD under one operator model: {"P": summary, "PD": summary, "ratio_P_over_PD":
    median settling (5 %) of P over PD, "winner": the mode of lower median settling time
    ("" if either is nan), "clear": the two ranges do not overlap}."""
    res = {m: summarise(shifted_runs(model, m, shifts, duration, base)) for m in ("P", "PD")}
    sp, sd = res["P"]["settling_5pct_s"], res["PD"]["settling_5pct_s"]
    ratio = sp["median"] / sd["median"] if sd["median"] else math.nan
    winner = "" if not math.isfinite(ratio) else ("PD" if ratio > 1.0 else "P")
    clear = bool(winner and (sp["min"] > sd["max"] or sd["min"] > sp["max"]))
    return {"model": dataclasses.asdict(model), **res, "ratio_P_over_PD": ratio, "winner": winner,
            "clear": clear}


def operator_table(models=None, shifts: int = SHIFTS, duration: float = DURATION_S) -> dict:
    """:func:`compare` for every model (default: all of OPERATOR_MODELS), by name."""
    models = OPERATOR_MODELS if models is None else models
    return {name: compare(m, shifts, duration) for name, m in models.items()}


def force_errors(mode: str, duration: float = DURATION_S, base: SimParams | None = None,
                 kt_error: float = 0.05) -> dict:
    """Steady-state force errors of the default experiment (eq. 25: set by the
    disturbance residual d, not by w2): of the RFOB estimates, 100 |mean(f_s + f_m)| /
    |mean(f_m)| over the last 20 %; then with the slave's true k_t ``kt_error`` above
    nominal (a disturbance the RFOB attributes to the wall), the same and the *true*
    error 100 |mean(f_env - f_op)| / F between the wall's and the operator's forces."""
    from ..simulation import simulate

    p = base or SimParams()
    F = p.operator.constant_force_N
    r = simulate("wall", mode, duration=duration, params=p)
    kt = p.slave.force_constant_NpA * (1.0 + kt_error)
    q = simulate("wall", mode, duration=duration, params=p, **{"slave.force_constant_NpA": kt})
    n = len(q) // 5
    return {"sse_pct": M.steady_state_error_pct(r.f_s, r.f_m),
            "sse_kt_pct": M.steady_state_error_pct(q.f_s, q.f_m),
            "true_error_kt_pct": float(100.0 * abs(np.mean(q.f_env[-n:] - q.f_op[-n:])) / F),
            "f_s_noise_std_N": float(np.std(r.f_s[-n:])), "fault": r.fault or q.fault}


def robot_force_loop(params: SimParams | None = None) -> dict:
    """The operator robot's force loop with the master held, in closed form and measured.

    Closed form (ideal observers): m s^2 + K_f d_l s + K_f k_l = 0, so omega_n =
    sqrt(K_f k_l / m), zeta = K_f d_l / (2 m omega_n). Measured: the kernel with a master
    of 1e5 kg (held by its inertia) and the robot coupled at t = 0, a damped sine
    (core.analysis.linearize.fit_damped_sine) fitted to its link force f_op - F_ref over 60 ms.
    Returns {"omega_n", "zeta", "s_closed_form": the root, "s_measured", "fit_rel_rms",
    "final_N": the mean link force over the last 50 ms of 0.3 s}."""
    from ..analysis.linearize import fit_damped_sine
    from ..simulation import Simulation

    base = params or SimParams()
    o, m = base.operator, base.robot.mass_kg
    wn = math.sqrt(o.robot_force_gain * o.robot_link_stiffness_Npm / m)
    zeta = o.robot_force_gain * o.robot_link_damping_Nspm / (2.0 * m * wn)
    p = base.replace(**{"master.mass_kg": 1e5})
    n = int(round(0.3 / p.T_s))
    r = Simulation(p, "free", buffer=n, operator="robot").step(n)
    k = int(round(0.06 / p.T_s))
    fit = fit_damped_sine(r.t[:k], r.f_op[:k] - o.constant_force_N, sigma_range=(-3.0 * wn, 0.0),
                          omega_range=(0.2 * wn, 4.0 * wn))
    s_cf = complex(-zeta * wn, wn * math.sqrt(max(0.0, 1 - zeta ** 2)))
    return {"omega_n": wn, "zeta": zeta, "s_closed_form": s_cf,
            "s_measured": complex(*fit.rates), "fit_rel_rms": fit.rel_rms,
            "final_N": float(np.mean(r.f_op[-int(round(0.05 / p.T_s)):]))}



def robot_loop_matrices(params: SimParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The operator robot's force loop with the master held, one control period of the
    kernel as a linear map: state_{k+1} = (M0 + K_f M1) state_k.

    State (x_r, v_r, v_hat, x_prev, z_dob, z_rfob, u_prev): the robot's true position and
    velocity, its velocity estimate, its last position reading, the two observers' states
    and its last force command. One period (core.physics.kernel.control_period, encoder counts and
    the force limit left out, F_ref = 0 since only the homogeneous loop matters):

        v_hat_k = a_v v_hat_{k-1} + (1 - a_v)(x_k - x_{k-1}) / T    (pseudo-derivative)
        z_k = z_{k-1} + (1 - a)(u_{k-1} + g m_n v_hat_k - z_{k-1}),
        f_dis_hat = z_dob - g m_n v_hat       (eqs. 5-8, with u the command; DOB)
        f_hat = z_rfob - g m_n v_hat          (eq. 9, with u - b_n v_hat; RFOB)
        u_k = m_n a_ref + f_dis_hat,  a_ref = -K_f f_hat / m_n        (eq. 8, the robot)

    with a_v = exp(-g_v T), a = exp(-g T) (g_dis, g_reac for each observer); then the
    physics sub-steps with u_k held (k_t/k_n of it reaching the robot), the link f_l =
    k_l x_r + d_l v_r on the robot (master at rest at 0), semi-implicit Euler as the kernel
    does: v += dt (u - b v - f_l) / m, x += dt v. Every step is linear and u_k is affine in
    K_f, so the map is M0 + K_f M1.
    """
    p = params or SimParams()
    r, o, ob, T = p.robot, p.operator, p.observers, p.T_s
    mn, bn, m, b = r.mass_n_kg, r.viscous_n_Nspm, r.mass_kg, r.viscous_Nspm
    kl, dl = o.robot_link_stiffness_Npm, o.robot_link_damping_Nspm
    av, ad, ar = (math.exp(-w * T) for w in (r.velocity_cutoff_radps, ob.g_dis_radps, ob.g_reac_radps))
    e = np.eye(7)
    vhat = av * e[2] + (1.0 - av) / T * (e[0] - e[3])
    zd = e[4] + (1.0 - ad) * (e[6] + ob.g_dis_radps * mn * vhat - e[4])
    zr = e[5] + (1.0 - ar) * (e[6] - bn * vhat + ob.g_reac_radps * mn * vhat - e[5])
    f_dis = zd - ob.g_dis_radps * mn * vhat
    f_hat = zr - ob.g_reac_radps * mn * vhat
    dt, kt = T / p.substeps, r.force_constant_NpA / r.force_constant_n_NpA

    def substeps(x, v, u):
        for _ in range(p.substeps):
            v = v + dt * (kt * u - (b + dl) * v - kl * x) / m
            x = x + dt * v
        return x, v

    z = np.zeros(7)
    M0 = np.vstack([*substeps(e[0], e[1], f_dis), vhat, e[0], zd, zr, f_dis])
    M1 = np.vstack([*substeps(z, z, -f_hat), z, z, z, z, -f_hat])
    return M0, M1


def held_master_envelope(params: SimParams | None = None, duration: float = 2.0,
                         windows: int = 10) -> np.ndarray:
    """Measured: the peak-to-peak link force f_op of the kernel in ``windows`` equal windows
    of a run of ``duration`` with the master held (a 1e5 kg master barely moves) and the
    force-controlled robot coupled at t = 0 (as :func:`robot_force_loop`)."""
    from ..simulation import Simulation

    p = (params or SimParams()).replace(**{"master.mass_kg": 1e5})
    n = int(round(duration / p.T_s))
    r = Simulation(p, "free", buffer=n, operator="robot").step(n)
    w = n // windows
    return np.array([np.ptp(r.f_op[i * w:(i + 1) * w]) for i in range(windows)])


def robot_loop_polynomial(params: SimParams | None = None, gain: float | None = None) -> np.ndarray:
    """Characteristic polynomial in z of :func:`robot_loop_matrices` at K_f = ``gain``
    (default the parameters' own), highest power first: det(z I - M0 - K_f M1) =
    A(z) + K_f B(z), affine in K_f since M1 has rank one (K_f enters only through u_k)."""
    p = params or SimParams()
    M0, M1 = robot_loop_matrices(p)
    K = p.operator.robot_force_gain if gain is None else float(gain)
    return np.poly(M0 + K * M1)


def robot_loop_rate(params: SimParams | None = None, gain: float | None = None) -> float:
    """ln(max |z|) / T of :func:`robot_loop_polynomial` [1/s]: the growth (> 0) or decay
    (< 0) rate of the least damped mode of the robot's loop with the master held."""
    p = params or SimParams()
    return float(math.log(max(abs(np.roots(robot_loop_polynomial(p, gain))))) / p.T_s)


def robot_gain_limit(params: SimParams | None = None, gain_max: float = 1e3) -> float:
    """The force gain K_f above which the operator robot's force loop with the master held
    turns unstable (:func:`robot_loop_matrices`), in closed form; inf if none up to
    ``gain_max``.

    On the stability boundary a root of A(z) + K_f B(z) lies on the unit circle, z =
    e^(j theta), so K_f = -A(z) / B(z) must be real: Im(A(z) conj B(z)) = 0 (with real
    coefficients, the unit-circle roots of A(z) z^n B(1/z) - z^n A(1/z) B(z)). Each root
    theta in (0, pi) gives a crossing gain; the limit is the least positive one
    past which the loop grows (K_f = 0 is the free robot's marginal root at z = 1). The
    link's stiffness and damping, the observers' and the velocity estimate's cut-offs and
    the robot's true and nominal mass and friction come from ``params``; its K_f does not.
    """
    p = params or SimParams()
    M0, M1 = robot_loop_matrices(p)
    A = np.poly(M0)
    B = np.poly(M0 + M1) - A
    while abs(A[-1]) < 1e-12 and abs(B[-1]) < 1e-12:  # the common roots z = 0 (states the
        A, B = A[:-1], B[:-1]                        # loop overwrites) cross nothing

    def im(theta):  # Im(A(z) conj B(z)) on the unit circle
        z = np.exp(1j * theta)
        return (np.polyval(A, z) * np.conj(np.polyval(B, z))).imag

    # its zeros in 0 < theta < pi: sign changes on a fine grid, refined by bisection (the
    # polynomial's roots cluster near z = 1 at 10 kHz, too close for numpy.roots to keep
    # them on the circle)
    th = np.linspace(0.0, math.pi, 20001)[1:-1]
    h = im(th)
    gains = []
    for i in np.nonzero(np.sign(h[:-1]) * np.sign(h[1:]) < 0)[0]:
        lo, hi = th[i], th[i + 1]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if np.sign(im(mid)) == np.sign(h[i]) else (lo, mid)
        z = np.exp(0.5j * (lo + hi))
        k = -np.polyval(A, z) / np.polyval(B, z)
        if 1e-9 < k.real <= gain_max:
            gains.append(float(k.real))
    for k in sorted(gains):
        if max(abs(np.linalg.eigvals(M0 + k * (1.0 + 1e-4) * M1))) > 1.0:
            return k
    return math.inf


def _cell_figures(c: dict) -> dict:
    """What the window map keeps of a :func:`compare`."""
    keep = ("settling_5pct_s", "overshoot_x_m_pct", "peak_f_env_N")
    return {**{m: {**{k: c[m][k] for k in keep}, "faults": c[m]["faults"]} for m in ("P", "PD")},
            "ratio_P_over_PD": c["ratio_P_over_PD"], "winner": c["winner"], "clear": c["clear"]}


def window_map(stiffnesses=MAP_STIFFNESSES_NPM, dampings=MAP_DAMPINGS_NSPM, gain_ratios=MAP_GAIN_RATIOS,
               shifts: int = SHIFTS, duration: float = DURATION_S, base: SimParams | None = None) -> dict:
    """Experiment 1 over the operator robot's link and force gain: for every link stiffness
    k_l, damping d_l and K_f = r K_f_lim (r in ``gain_ratios``, K_f_lim the held-master
    limit of :func:`robot_gain_limit`, in closed form), P against PD as :func:`compare`.

    Returns {"cells": [{"k_l_Npm", "d_l_Nspm", "gain_limit", "gain_ratio", "gain", "P",
    "PD" (settling 5 %, overshoot and peak wall force summaries, faults),
    "ratio_P_over_PD", "winner", "clear"}, ...], "axes": the three axes}."""
    b = base or SimParams()
    cells = []
    for k in stiffnesses:
        for d in dampings:
            lim = robot_gain_limit(b.replace(robot_link_stiffness_Npm=k, robot_link_damping_Nspm=d))
            for r in gain_ratios:
                g = r * lim
                m = OperatorModel(f"map_{k:g}_{d:g}_{r:g}", "", "window map", "robot",
                                  {"robot_link_stiffness_Npm": k, "robot_link_damping_Nspm": d,
                                   "robot_force_gain": g})
                cells.append({"k_l_Npm": float(k), "d_l_Nspm": float(d), "gain_limit": lim,
                              "gain_ratio": float(r), "gain": g,
                              **_cell_figures(compare(m, shifts, duration, b))})
    return {"cells": cells, "axes": {"k_l_Npm": list(map(float, stiffnesses)),
                                     "d_l_Nspm": list(map(float, dampings)),
                                     "gain_ratio": list(map(float, gain_ratios))}}


OPERATOR_MODELS = operator_models()  # after robot_gain_limit, which the soft-link labels use
