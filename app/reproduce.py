"""``yanksim reproduce``: the paper's figures and tables regenerated beside ours.

Writes PNG figures, ``results.json`` and ``results.md`` (one table, ours beside the
paper's, with the definitions used) into the output directory. Sections:

1. Fig. 2 / eq. (43): yank SNR of the Euler + low-pass baseline and of the abg filter.
2. Fig. 5: experiment 1 (operator robot 5.8 N, steel wall at 0.03 m), P vs PD.
3. Fig. 6 / Table II: experiment 2 (hammering a nail at 0.05 m), phase errors.
4. Beyond the paper: least-damped mode of the linearised loop over wall stiffness and
   yank-filter bandwidth; mouse-like drags in free space and into the wall.
5. Eqs. (27)-(28): designed error roots against those measured from simulation.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

T = 1e-4
NO_QUANT = {"master.encoder_m": 1e-12, "slave.encoder_m": 1e-12}
SPRING_KW = dict(hand_damping_Nspm=0.0, spring_stiffness_Npm=100.0)
FAST_FILTER = dict(alpha=0.5, beta=0.01, gamma=1e-4)
PAPER = {
    "snr_euler": 1.428, "snr_abg": 6.849,
    "settle_P": 0.76, "settle_PD": 0.33, "sse_P": 5.17, "sse_PD": 1.21,
    "overshoot_P": 11.2, "overshoot_PD": 8.2,
    "table2": {  # PD (the proposed controller): (peak %, mean %)
        "free": {"position": (0.49, 0.04), "velocity": (2.19, 0.22), "force": (3.45, 0.41),
                 "yank": (1.39, 0.22)},
        "impact": {"position": (1.77, 0.59), "velocity": (42.66, 28.26), "force": (21.23, 17.70),
                   "yank": (25.76, 21.91)},
        "contact": {"position": (0.49, 0.21), "velocity": (2.24, 0.61), "force": (0.33, 0.06),
                    "yank": (0.39, 0.06)},
    },
}


# -- small helpers ----------------------------------------------------------------------
class Progress:
    """A one-line progress bar on stderr (no dependency)."""

    def __init__(self, total: int, width: int = 30, stream=None):
        self.total, self.width, self.done = max(1, total), width, 0
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()

    def step(self, label: str) -> None:
        self.done = min(self.total, self.done + 1)
        n = self.width * self.done // self.total
        bar = "#" * n + "." * (self.width - n)
        dt = time.perf_counter() - self.t0
        self.stream.write(f"\r[{bar}] {self.done}/{self.total} {dt:5.1f} s  {label:<34}")
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def _c(z) -> list[float]:
    """A complex number as [re, im] for JSON."""
    return [float(np.real(z)), float(np.imag(z))]


def _fmt(v, nd=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, complex):
        return f"{v.real:.{nd}g} {'+' if v.imag >= 0 else '-'} {abs(v.imag):.{nd}g}j"
    return f"{v:.{nd}g}"


def _diff(ours, paper) -> str:
    if ours is None or paper is None or not math.isfinite(ours) or not paper:
        return "n/a"
    return f"{100.0 * (ours - paper) / abs(paper):+.0f} %"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 8, "axes.grid": True, "grid.alpha": 0.3,
                         "lines.linewidth": 0.9, "savefig.dpi": 80})
    return plt


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path.name


def _dec(t, *ys, n=3000):
    """Decimate to ~n points with a min/max envelope so short spikes survive."""
    k = max(1, len(t) // n)
    if k == 1:
        return (t, *ys)
    m = len(t) // k * k
    tt = t[:m].reshape(-1, k)[:, [0, -1]].ravel()
    out = [tt]
    for y in ys:
        b = y[:m].reshape(-1, k)
        lo, hi = b.min(axis=1), b.max(axis=1)
        first = np.argmin(b, axis=1) < np.argmax(b, axis=1)
        out.append(np.where(first[:, None], np.c_[lo, hi], np.c_[hi, lo]).ravel())
    return tuple(out)


# -- 1. Fig. 2 / eq. (43) ----------------------------------------------------------------
def fig2_reference(duration: float):
    """Smooth 'arbitrary' reference pressing the spring at x_e = 0: 3 mm + two tones."""
    t = np.arange(int(round(duration / T))) * T
    return t, 0.003 + 0.002 * np.sin(2 * np.pi * 0.5 * t) + 0.001 * np.sin(2 * np.pi * 1.3 * t)


def _fig2_snrs(ref, clean, sigma, cutoffs, skip, seed=1):
    from core.filters import euler_lowpass_derivative
    from core.motion_control import simulate_motion_control, snr

    rng = np.random.default_rng(seed)
    noisy = simulate_motion_control(ref + sigma * rng.standard_normal(len(ref)))
    s = slice(skip, None)
    truth = clean["yank_true"][s]
    out = {"abg": snr(noisy["yank_abg"][s], truth),
           "abg_same_estimator": snr(noisy["yank_abg"][s], clean["yank_abg"][s])}
    for wc in cutoffs:
        y = euler_lowpass_derivative(noisy["f_hat"], T, wc)
        yc = euler_lowpass_derivative(clean["f_hat"], T, wc)
        out[f"euler_{wc:.0f}"] = snr(y[s], truth)
        out[f"euler_{wc:.0f}_same_estimator"] = snr(y[s], yc[s])
    return out, noisy


def fig2(cfg, outdir: Path, prog: Progress) -> dict:
    from core.filters import euler_lowpass_derivative
    from core.linearize import abg_poles
    from core.motion_control import simulate_motion_control

    t, ref = fig2_reference(cfg["fig2_s"])
    skip = int(1.0 / T)  # filters start from zero: the first second is warm-up
    clean = simulate_motion_control(ref)
    cutoffs = (159.0, 1000.0, 2 * np.pi * 1000.0)
    # The paper does not give the noise level: calibrate it (one number) so that the
    # baseline at the default reading wc = 1000 rad/s has the paper's SNR 1.428.
    lo, hi = 1e-6, 1e-2
    for _ in range(cfg["bisect"]):
        mid = math.sqrt(lo * hi)
        if _fig2_snrs(ref, clean, mid, (1000.0,), skip)[0]["euler_1000"] > PAPER["snr_euler"]:
            lo = mid
        else:
            hi = mid
    sigma_cal = math.sqrt(lo * hi)
    prog.step("Fig. 2: noise calibrated")
    grid = {}
    for sigma in (1e-4, 3e-4, 1e-3, sigma_cal):
        grid[f"{sigma:.3g}"], noisy = _fig2_snrs(ref, clean, sigma, cutoffs, skip)
    cal = grid[f"{sigma_cal:.3g}"]
    ratio = {f"{wc:.0f}": cal["abg"] / cal[f"euler_{wc:.0f}"] for wc in cutoffs}
    z, s = abg_poles(0.5, 0.0005, 0.000002, T)
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(6, 5.4), sharex=True)
    sl = slice(skip, min(len(t), skip + int(3.0 / T)))
    ylp = euler_lowpass_derivative(noisy["f_hat"], T, 1000.0)
    ax[0].plot(*_dec(t[sl], noisy["f_hat"][sl]), label="RFOB estimate (noisy ref.)")
    ax[0].plot(t[sl], clean["f_env"][sl], "k--", label="true force, noise-free run")
    ax[0].set_ylabel("force [N]")
    ax[1].plot(*_dec(t[sl], ylp[sl]), label=f"Euler + 3rd-order LP, wc = 1000 rad/s: "
                                             f"SNR {cal['euler_1000']:.2f}")
    ax[2].plot(*_dec(t[sl], noisy["yank_abg"][sl]), label=f"alpha-beta-gamma (Table I): SNR {cal['abg']:.2f}")
    for a in ax[1:]:
        a.plot(t[sl], clean["yank_true"][sl], "k--", label="true yank, noise-free run")
        a.set_ylabel("yank [N/s]")
    for a, tag in zip(ax, "ABC", strict=True):
        a.legend(loc="upper right", fontsize=7)
        a.set_title(f"({tag})", loc="left", fontsize=8)
    ax[2].set_xlabel("t [s]")
    png = _save(fig, outdir / "fig2_yank_snr.png")
    prog.step("Fig. 2: figure")
    return {"png": png, "sigma_calibrated_m": sigma_cal, "snr": grid, "snr_calibrated": cal,
            "ratio_abg_over_euler": ratio, "paper_ratio": PAPER["snr_abg"] / PAPER["snr_euler"],
            "abg_poles_s": [_c(v) for v in s], "abg_poles_z": [_c(v) for v in z]}


# -- 2. Fig. 5: experiment 1 -------------------------------------------------------------
def _exp1_metrics(r) -> dict:
    from core import metrics as M

    on = M.contact_onsets(r.f_env, r.t)
    t0 = float(on[0]) if len(on) else float("nan")
    return {
        "first_contact_s": t0,
        "settling_5pct_s": M.settling_time(r.t, r.f_s, band=0.05, t0=t0),
        "settling_10pct_s": M.settling_time(r.t, r.f_s, band=0.10, t0=t0),
        "sse_pct": M.steady_state_error_pct(r.f_s, r.f_m),
        "overshoot_x_m_pct": M.overshoot_pct(r.x_m, start=0.0),
        "overshoot_x_s_pct": M.overshoot_pct(r.x_s, start=0.0),
        "peak_f_s_N": float(r.f_s.max()),
        "f_s_noise_std_N": float(np.std(r.f_s[-len(r.t) // 5:])),
        "fault": r.fault,
    }


def exp1(cfg, outdir: Path, prog: Progress) -> dict:
    import core

    runs = {m: core.simulate("wall", m, duration=cfg["exp1_s"]) for m in ("P", "PD")}
    res = {m: _exp1_metrics(r) for m, r in runs.items()}
    # Eq. (25): steady-state e_f = -d_f / y2 does not depend on w2. A 5 % force-constant
    # error on the slave (seen by its RFOB as external force) shows it.
    for m in ("P", "PD"):
        r = core.simulate("wall", m, duration=cfg["exp1_s"], **{"slave.force_constant_NpA": 10.5})
        res[m]["sse_kt5pct_pct"] = core.metrics.steady_state_error_pct(r.f_s, r.f_m)
        n = len(r) // 5  # the true forces: wall force vs the operator robot's push
        res[m]["sse_kt5pct_true_pct"] = float(100 * abs(np.mean(r.f_env[-n:] - r.f_op[-n:])) / 5.8)
    prog.step("Fig. 5: simulated")
    plt = _plt()
    fig, ax = plt.subplots(2, 2, figsize=(7.5, 5), sharex=True)
    for j, m in enumerate(("P", "PD")):
        r = runs[m]
        sel = r.t <= 1.5
        a = ax[0, j]
        a.plot(*_dec(r.t[sel], 1e3 * r.x_m[sel]), label="master x_m")
        a.plot(*_dec(r.t[sel], 1e3 * r.x_s[sel]), label="slave x_s")
        a.axhline(30.0, color="k", lw=0.6, ls=":")
        a.set_ylabel("position [mm]")
        a.set_title(f"({'AB'[j]}) {m}: overshoot {res[m]['overshoot_x_m_pct']:.1f} %", loc="left")
        a = ax[1, j]
        a.plot(*_dec(r.t[sel], -r.f_m[sel]), label="-f_m (master)")
        a.plot(*_dec(r.t[sel], r.f_s[sel]), label="f_s (slave)")
        a.set_ylim(-5, 30)
        a.set_ylabel("force [N]")
        a.set_xlabel("t [s]")
        a.set_title(f"({'CD'[j]}) {m}: settling {res[m]['settling_5pct_s']:.2f} s (5 %)", loc="left")
        for a in ax[:, j]:
            a.legend(fontsize=7, loc="lower right")
    res["png"] = _save(fig, outdir / "fig5_experiment1.png")
    prog.step("Fig. 5: figure")
    return res


# -- 3. Fig. 6 / Table II: experiment 2 ----------------------------------------------------
def exp2(cfg, outdir: Path, prog: Progress) -> dict:
    import core

    runs = {m: core.simulate("nail", m, duration=cfg["exp2_s"]) for m in ("P", "PD")}
    res = {m: core.metrics.phase_errors(r) for m, r in runs.items()}
    for m, r in runs.items():
        res[m]["nail_depth_mm"] = float(1e3 * r.nail_depth[-1])
        res[m]["contacts"] = int(len(core.metrics.contact_onsets(r.f_env, r.t)))
        res[m]["fault"] = r.fault
        i = int(np.argmax(np.abs(r.f_m)))
        res[m]["max_abs_f_m_at_s"] = float(r.t[i])
        res[m]["max_abs_f_m_in_contact"] = bool(r.f_env[i] > 0)
    prog.step("Fig. 6: simulated")
    plt = _plt()
    pngs = []
    for m in ("PD", "P"):
        r = runs[m]
        chans = (("position [mm]", 1e3 * r.x_m, 1e3 * r.x_s, 1e3 * (r.x_m - r.x_s), "e_p"),
                 ("velocity [m/s]", r.v_m, r.v_s, r.v_m - r.v_s, "e_v"),
                 ("force [N]", -r.f_m, r.f_s, r.f_m + r.f_s, "e_f"),
                 ("yank [N/s]", -r.yank_m, r.yank_s, r.yank_m + r.yank_s, "e_y"))
        fig, ax = plt.subplots(4, 2, figsize=(8, 7), sharex=True)
        for i, (lab, ym, ys, e, en) in enumerate(chans):
            t, ym_, ys_, e_ = _dec(r.t, ym, ys, e)
            ax[i, 0].plot(t, ym_, label="master" + (" (-f_m)" if "force" in lab else ""))
            ax[i, 0].plot(t, ys_, label="slave", alpha=0.8)
            ax[i, 0].set_ylabel(lab)
            ax[i, 0].set_title(f"({'ABCD'[i]}) {m}", loc="left")
            ax[i, 1].plot(t, e_, color="C3")
            ax[i, 1].set_ylabel(en)
        ax[0, 0].legend(fontsize=7)
        ax[3, 0].set_xlabel("t [s]")
        ax[3, 1].set_xlabel("t [s]")
        pngs.append(_save(fig, outdir / f"fig6_experiment2_{m}.png"))
    res["png"] = pngs
    prog.step("Fig. 6: figures")
    return res


# -- 4. beyond the paper ------------------------------------------------------------------
def _wall_params(mode, k, scale):
    import core

    x_eq = 0.03  # the slave rests here; the wall moves so that 5.8 N holds it there
    kw = dict(NO_QUANT, wall_stiffness_Npm=float(k), wall_m=x_eq - 5.8 / float(k),
              beta=0.0005 * scale, gamma=0.000002 * scale * scale)
    return core.SimParams().replace(force_control=mode, **kw), core.Scenario(
        "wall_eq", "wall", "constant", x_m0=x_eq, x_s0=x_eq)


def least_damped_wall(mode, k, scale=1.0):
    import core
    from core.linearize import least_damped

    p, sc = _wall_params(mode, k, scale)
    sim = core.Simulation(p, sc)
    S0 = sim.S.copy()
    sim.step(3000)
    S = sim.S if not sim.fault else S0
    return least_damped(S, sim.P)


def damping_map(cfg, outdir: Path, prog: Progress) -> dict:
    ks = np.geomspace(10.0, 1e6, cfg["n_k"])
    scales = np.geomspace(0.1, 200.0, cfg["n_scale"])
    p_line = [least_damped_wall("P", k) for k in ks]
    pd_line = [least_damped_wall("PD", k) for k in ks]
    fast_line = [least_damped_wall("PD", k, 20.0) for k in ks]
    prog.step("damping: P/PD lines")
    zmap = np.array([[least_damped_wall("PD", k, sc)[1] for k in ks] for sc in scales])
    prog.step("damping: PD map")
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    ax[0].semilogx(ks, [z for _, z in p_line], "o-", ms=3, label="P (w2 = 0)")
    ax[0].semilogx(ks, [z for _, z in pd_line], "s-", ms=3, label="PD, Table I filter")
    ax[0].semilogx(ks, [z for _, z in fast_line], "^-", ms=3, label="PD, filter x20 faster")
    ax[0].axvline(1e5, color="k", lw=0.6, ls=":")
    ax[0].set_xlabel("wall stiffness [N/m]")
    ax[0].set_ylabel("damping ratio of least-damped mode")
    ax[0].legend(fontsize=7)
    ax[0].set_title("(A) slave resting on the wall, 5.8 N", loc="left")
    pz = np.array([z for _, z in p_line])
    im = ax[1].pcolormesh(ks, scales, zmap - pz[None, :], cmap="RdBu", vmin=-0.3, vmax=0.3,
                          shading="nearest")
    ax[1].set_xscale("log")
    ax[1].set_yscale("log")
    ax[1].set_xlabel("wall stiffness [N/m]")
    ax[1].set_ylabel("filter bandwidth scale (beta x s, gamma x s^2)")
    ax[1].set_title("(B) zeta(PD) - zeta(P): blue = PD better damped", loc="left")
    ax[1].axhline(1.0, color="k", lw=0.6, ls=":")
    fig.colorbar(im, ax=ax[1])
    png = _save(fig, outdir / "damping_map.png")
    prog.step("damping: figure")
    row = lambda line: [{"s": _c(s), "zeta": z} for s, z in line]  # noqa: E731
    return {"png": png, "stiffness_Npm": ks.tolist(), "filter_scale": scales.tolist(),
            "P": row(p_line), "PD": row(pd_line), "PD_fast_x20": row(fast_line),
            "zeta_PD_map": zmap.tolist()}


def _drag_metrics(r, wall: bool) -> dict:
    from core import metrics as M

    i0 = int(np.searchsorted(r.t, 0.1))
    if wall:
        on = M.contact_onsets(r.f_env, r.t)
        t0 = float(on[0]) if len(on) else float("nan")
        return {"force_overshoot_pct": M.overshoot_pct(r.f_s, start=0.0),
                "force_settling_5pct_s": M.settling_time(r.t, r.f_s, band=0.05, t0=t0),
                "final_f_s_N": float(np.mean(r.f_s[-len(r) // 10:])),
                "peak_f_s_N": float(r.f_s.max()), "contacts": int(len(on))}
    f = -r.f_m[i0:]  # what the hand feels in free space: the virtual mass and damping
    peak = float(np.max(np.abs(f)))
    out = np.nonzero(np.abs(f) > 0.05 * peak)[0]
    return {"position_overshoot_pct": M.overshoot_pct(r.x_m, start=0.0),
            "position_settling_5pct_s": M.settling_time(r.t, r.x_m, band=0.05, t0=0.1),
            "peak_hand_force_N": peak,
            "force_settling_5pct_of_peak_s": _last_exit(r.t[i0:], out) - 0.1}


def _last_exit(t, outside) -> float:
    """Time of the first sample after the last one outside a band (nan if none)."""
    if len(outside) == 0:
        return float(t[0])
    return float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else float("nan")


def drags(cfg, outdir: Path, prog: Progress) -> dict:
    import core

    wall = core.Scenario("dragwall", "wall", "hand", events=((0.1, 0.05),))
    runs = {(w, m): core.simulate(wall if w else "drag", m, duration=cfg["drag_s"])
            for w in (False, True) for m in ("P", "PD")}
    res = {("wall_" if w else "free_") + m: _drag_metrics(r, w) for (w, m), r in runs.items()}
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(10, 3))
    for m in ("P", "PD"):
        r = runs[(False, m)]
        ax[0].plot(*_dec(r.t, 1e3 * r.x_m), label=f"x_m {m}")
        ax[1].plot(*_dec(r.t, -r.f_m), label=f"-f_m {m}")
        r = runs[(True, m)]
        ax[2].plot(*_dec(r.t, r.f_s), label=f"f_s {m}")
    for a, tl, yl in zip(ax, ("(A) free drag +20 mm", "(B) free drag: hand force",
                              "(C) drag into the wall (target 50 mm)"),
                         ("position [mm]", "force [N]", "force [N]"), strict=True):
        a.set_title(tl, loc="left")
        a.set_xlabel("t [s]")
        a.set_ylabel(yl)
        a.legend(fontsize=7)
    res["png"] = _save(fig, outdir / "drag.png")
    prog.step("drags")
    return res


# -- 5. eqs. (27)-(28) ---------------------------------------------------------------------
def _reduced_force_root(s0: complex, scale: float = 1.0) -> complex:
    """Root of s^2 + w2 s G(s) + y2 = 0 near s0, G the abg rate gain (eq. 28 with the
    yank filter's lag in it; observers taken as ideal). Secant iterations."""
    from core.linearize import abg_rate_gain

    def f(s):
        return s * s + 5.0 * s * abg_rate_gain(0.5, 0.0005 * scale, 0.000002 * scale ** 2, T, s)[0] + 75.0

    a, b = complex(s0), complex(s0) * 1.01
    for _ in range(60):
        fa, fb = f(a), f(b)
        if fb == fa:
            break
        a, b = b, b - fb * (b - a) / (fb - fa)
        if abs(b - a) < 1e-10:
            break
    return b


def _root_continuation(scales) -> dict:
    """Both oscillatory roots of the reduced eq. (28) loop, followed from the fastest filter
    (where they are eq. 28's pair and the filter's own poles) down to the slowest."""
    from core.linearize import abg_poles

    order = np.argsort(scales)[::-1]
    force, filt = complex(-2.5, 8.29), None
    out = {"scale": [], "force_root": [], "filter_root": []}
    for i in order:
        sc = float(scales[i])
        if filt is None:
            poles = abg_poles(0.5, 0.0005 * sc, 0.000002 * sc * sc, T)[1]
            filt = complex(max(poles, key=lambda v: v.imag))
        force = _reduced_force_root(force, sc)
        filt = _reduced_force_root(filt, sc)
        out["scale"].append(sc)
        out["force_root"].append(_c(force))
        out["filter_root"].append(_c(filt))
    return {k: v[::-1] for k, v in out.items()}


def _linearised_modes(params, scenario, settle_steps=3000):
    import core
    from core.linearize import equilibrium, jacobian, modes

    sim = core.Simulation(params, scenario)
    sim.step(settle_steps)
    J, idx = jacobian(equilibrium(sim.S, sim.P), sim.P)
    return modes(J, T, idx)


def roots(cfg, outdir: Path, prog: Progress) -> dict:
    import core
    from core.controller import error_roots
    from core.linearize import fit_damped_sine, fit_real_modes

    res = {"designed_position": [float(r) for r in error_roots(3000.0, 200.0)]}
    traces = {}
    for m in ("P", "PD"):
        r = core.simulate("free", m, duration=0.3, x_m0=0.01, x_s0=0.0)
        res[f"position_fit_{m}"] = list(fit_real_modes(r.t, r.x_m - r.x_s))
        traces[f"ep_{m}"] = r
    p0 = core.SimParams().replace(**NO_QUANT)
    z, s, zeta, share = _linearised_modes(p0, core.Scenario("rest", "free", "none"), 10)
    real = s[np.abs(s.imag) < 1e-6].real
    res["position_linearised"] = [float(real[np.argmin(np.abs(real - r))])
                                  for r in res["designed_position"]]  # the nearest real modes
    prog.step("eq. 27: fits")
    springs = core.Scenario("springs", "spring", "hand", x_m0=0.04, x_s0=0.04)
    cases = (("P", "P", {}, complex(0, math.sqrt(75.0))),
             ("PD_fast", "PD", FAST_FILTER, error_roots(75.0, 5.0)[0]),
             ("PD_tableI", "PD", {}, error_roots(75.0, 5.0)[0]))
    for name, m, kw, designed in cases:
        r = core.simulate(springs, m, duration=cfg["spring_s"], **SPRING_KW, **kw)
        sig, om = fit_damped_sine(r.t[::20], (r.f_m + r.f_s)[::20])
        p = core.SimParams().replace(force_control=m, **SPRING_KW, **kw, **NO_QUANT)
        z, s, zeta, share = _linearised_modes(p, springs, 30000)
        osc = s[(share > 0.01) & (s.imag > 0.5) & (s.imag < 100)]
        lin = complex(osc[np.argmin(np.abs(osc - complex(sig, om)))]) if len(osc) else None
        res[f"force_{name}"] = {"designed": _c(designed), "fit": [sig, om],
                                "linearised": _c(lin) if lin is not None else None}
        traces[f"ef_{name}"] = r
    res["force_PD_tableI"]["reduced_model"] = [_c(_reduced_force_root(complex(-2.5, 8.29))),
                                               _c(_reduced_force_root(complex(-5.0, 13.24)))]
    res["force_root_vs_filter_scale"] = _root_continuation(np.geomspace(0.3, 100.0, cfg["n_scale_roots"]))
    prog.step("eq. 28: fits")
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(10, 3))
    r = traces["ep_PD"]
    (r1, r2) = res["position_fit_PD"]
    ax[0].plot(r.t, 1e3 * (r.x_m - r.x_s), label="e_p, PD (sim)")
    ax[0].set_title(f"(A) eq. 27: fit {r1:.1f}, {r2:.1f} 1/s", loc="left")
    ax[0].set_ylabel("e_p [mm]")
    for name in ("P", "PD_fast", "PD_tableI"):
        r = traces[f"ef_{name}"]
        sig, om = res[f"force_{name}"]["fit"]
        ax[1].plot(*_dec(r.t, r.f_m + r.f_s), label=f"{name}: {sig:.2f} +- {om:.2f}j")
    ax[1].set_title("(B) eq. 28, spring-spring: e_f", loc="left")
    ax[1].set_ylabel("e_f [N]")
    cont = res["force_root_vs_filter_scale"]
    for key, lab in (("force_root", "eq. 28 pair"), ("filter_root", "filter's pair")):
        red = np.array(cont[key])
        ax[2].semilogx(cont["scale"], red[:, 1], label=f"{lab}: imag [rad/s]")
        ax[2].semilogx(cont["scale"], -red[:, 0], "--", label=f"{lab}: -real [1/s]")
    ax[2].axhline(0.0, color="k", lw=0.6)
    ax[2].axvline(1.0, color="k", lw=0.6, ls=":")
    ax[2].set_ylim(-2, 25)
    ax[2].set_xlabel("yank filter bandwidth scale")
    ax[2].set_title("(C) eq. 28 root with the filter's lag", loc="left")
    for a in ax:
        a.legend(fontsize=7)
    ax[0].set_xlabel("t [s]")
    ax[1].set_xlabel("t [s]")
    res["png"] = _save(fig, outdir / "roots.png")
    prog.step("roots: figure")
    return res


# -- report --------------------------------------------------------------------------------
def main_rows(R) -> list[tuple]:
    f2, e1, e2 = R["fig2"], R["exp1"], R["exp2"]
    cal = f2["snr_calibrated"]
    rows = [
        ("Fig. 2", "SNR, Euler + LP, wc = 1000 rad/s (calibrated)", PAPER["snr_euler"], cal["euler_1000"]),
        ("Fig. 2", "SNR, alpha-beta-gamma (Table I)", PAPER["snr_abg"], cal["abg"]),
    ]
    rows += [("Fig. 2", f"SNR ratio abg / Euler, wc = {wc} rad/s", f2["paper_ratio"],
              f2["ratio_abg_over_euler"][wc]) for wc in ("159", "1000", "6283")]
    for m in ("P", "PD"):
        rows += [("Fig. 5", f"force settling time {m} [s]", PAPER[f"settle_{m}"], e1[m]["settling_5pct_s"]),
                 ("Fig. 5", f"steady-state force error {m} [%]", PAPER[f"sse_{m}"], e1[m]["sse_pct"]),
                 ("Fig. 5", f"true-force error, slave k_t +5 % {m} [%] (sensitivity)", None,
                  e1[m]["sse_kt5pct_true_pct"]),
                 ("Fig. 5", f"master position overshoot {m} [%]", PAPER[f"overshoot_{m}"],
                  e1[m]["overshoot_x_m_pct"])]
    for ph, lab in (("free", "free motion"), ("impact", "hard contact"), ("contact", "in contact")):
        for ch in ("position", "velocity", "force", "yank"):
            pk, mn = PAPER["table2"][ph][ch]
            rows.append(("Table II", f"{lab}, {ch}, peak / mean [%] (PD)", (pk, mn), tuple(e2["PD"][ph][ch])))
    return rows


def _md_cell(v) -> str:
    if isinstance(v, tuple):
        return " / ".join(_fmt(x) for x in v)
    return _fmt(v)


def markdown(R, quick: bool) -> str:
    f2, e1, e2, dm, dr, ro = R["fig2"], R["exp1"], R["exp2"], R["damping"], R["drag"], R["roots"]
    L = ["# yanksim: the paper reproduced", "",
         f"Generated by `yanksim reproduce{' --quick' if quick else ''}` in {R['runtime_s']:.0f} s. "
         "Ours = this simulator with its documented defaults (core.SimParams); nothing tuned to "
         "the paper except the Fig. 2 noise level, calibrated as stated.", "",
         "## Main table", "", "| figure | quantity | paper | ours | ours vs paper |", "|---|---|---|---|---|"]
    for fig, q, p, o in main_rows(R):
        d = _diff(o, p) if not isinstance(o, tuple) else _diff(o[0], p[0]) + " (peak)"
        L.append(f"| {fig} | {q} | {_md_cell(p)} | {_md_cell(o)} | {d} |")
    s_poles = [complex(*v) for v in f2["abg_poles_s"]]
    slow = [v for v in s_poles if abs(v.imag) > 0][0]
    L += ["", "## Definitions", "",
          "- **SNR (eq. 43)**: rms(u) / rms(w - u) over t >= 1 s (the filters start from zero). "
          "w: the yank estimate in the run with the noisy reference; u: the *true* noise-free "
          "yank, d f_env/dt = k_e x' (eq. 12) of the same simulation run without the noise. "
          "Also given: u = the same estimator's output in the noise-free run "
          "(`*_same_estimator` in results.json), which counts only the noise, not the lag.",
          f"- **Fig. 2 set-up**: 0.3 kg DOB plant (observers 1000 rad/s, 500 nm encoder), PD "
          "a = 3000 (x_ref - x) - 200 v (Table I's position gains), pure spring 1000 N/m, reference "
          "3 mm + 2 mm sin(pi t) + 1 mm sin(2.6 pi t) plus white noise of std sigma per sample. "
          f"The paper gives no noise level: sigma = {1e6 * f2['sigma_calibrated_m']:.0f} um is "
          "calibrated so that the baseline at wc = 1000 rad/s has SNR 1.428; the abg SNR is then "
          "a prediction.",
          "- **Settling time (Fig. 5)**: f_s stays within +-5 % of |final - f_s(t0)| of its final "
          "value (mean of the last 10 % of the run); the clock starts at the first contact "
          "(true wall force > 0). A 2 % band is never reached: the encoder quantisation leaves "
          f"{e1['PD']['f_s_noise_std_N']:.2f} N rms of noise on the RFOB force (2 % of 5.8 N is 0.12 N).",
          "- **Steady-state force error**: 100 |mean(f_s + f_m)| / |mean(f_m)| over the last 20 % of "
          "the run (the residual of action = reaction, relative to the applied 5.8 N).",
          "- **Position overshoot**: 100 (max x_m - final) / (final - 0) for the master (the slave "
          "cannot pass the steel), start at 0, travel 30 mm.",
          "- **Table II**: core.metrics.phase_errors: per phase, peak and mean of |error| / "
          "max|master signal over the whole run|; phases from the true contact force, "
          "'hard contact' = 50 ms from each contact onset.",
          "- **Damping ratio**: zeta = -Re(s)/|s|, s = ln(z)/T, z the eigenvalues of the "
          "central-difference Jacobian of one 100 us control step (core.linearize) about the "
          "equilibrium, encoders at 1e-12 m (quantisation off in effect; floor() would make the "
          "map piecewise constant). Least-damped among modes with >= 1 % participation in the "
          "positions and velocities (filter modes that do not feed back are excluded).",
          "", "## Fig. 2: yank SNR", "",
          f"Table I's filter has poles s = {_fmt(s_poles[0], 4)} and {_fmt(slow, 4)} 1/s (exact, "
          f"from its transition matrix): the yank has a bandwidth of |s| = {abs(slow):.1f} rad/s "
          f"= {abs(slow) / 2 / math.pi:.1f} Hz, damping {-slow.real / abs(slow):.2f}.", "",
          "| noise sigma [m] | abg | Euler 159 | Euler 1000 | Euler 6283 | abg (same-est.) "
          "| Euler 1000 (same-est.) |",
          "|---|---|---|---|---|---|---|"]
    for sg, v in f2["snr"].items():
        L.append(f"| {sg} | {_fmt(v['abg'])} | {_fmt(v['euler_159'])} | {_fmt(v['euler_1000'])} | "
                 f"{_fmt(v['euler_6283'])} | {_fmt(v['abg_same_estimator'])} | "
                 f"{_fmt(v['euler_1000_same_estimator'])} |")
    L += ["", "## Fig. 5: experiment 1", "", "| | P | PD | paper P | paper PD |", "|---|---|---|---|---|"]
    for k, lab, pk in (("first_contact_s", "first contact [s]", None),
                       ("settling_5pct_s", "force settling, 5 % band [s]", "settle"),
                       ("settling_10pct_s", "force settling, 10 % band [s]", None),
                       ("sse_pct", "steady-state force error [%]", "sse"),
                       ("sse_kt5pct_pct", "same with slave k_t 5 % above nominal [%]", None),
                       ("sse_kt5pct_true_pct", "true-force error (f_env vs 5.8 N), k_t +5 % [%]", None),
                       ("overshoot_x_m_pct", "master position overshoot [%]", "overshoot"),
                       ("overshoot_x_s_pct", "slave position overshoot [%]", None),
                       ("peak_f_s_N", "peak slave force [N]", None)):
        pp = (PAPER[f"{pk}_P"], PAPER[f"{pk}_PD"]) if pk else ("", "")
        L.append(f"| {lab} | {_fmt(e1['P'][k])} | {_fmt(e1['PD'][k])} | {pp[0]} | {pp[1]} |")
    L += ["", "## Table II: experiment 2 (peak / mean, %)", "",
          "| phase | channel | paper (PD) | ours PD | ours P |", "|---|---|---|---|---|"]
    for ph in ("free", "impact", "contact"):
        for ch in ("position", "velocity", "force", "yank"):
            L.append(f"| {ph} | {ch} | {_md_cell(PAPER['table2'][ph][ch])} | "
                     f"{_md_cell(tuple(e2['PD'][ph][ch]))} | {_md_cell(tuple(e2['P'][ph][ch]))} |")
    L += ["", f"Nail depth after {R['config']['exp2_s']:.0f} s: P {e2['P']['nail_depth_mm']:.2f} mm, "
          f"PD {e2['PD']['nail_depth_mm']:.2f} mm; contact onsets P {e2['P']['contacts']}, "
          f"PD {e2['PD']['contacts']}. The largest |f_m| (the normaliser of the force rows) occurs "
          f"{'in contact' if e2['PD']['max_abs_f_m_in_contact'] else 'in free motion'} (PD).",
          "", "## Where PD helps: least-damped mode, slave resting on a wall", "",
          "| wall [N/m] | P: s, zeta | PD Table I: s, zeta | PD filter x20: s, zeta |", "|---|---|---|---|"]
    for i, k in enumerate(dm["stiffness_Npm"]):
        cells = []
        for key in ("P", "PD", "PD_fast_x20"):
            e = dm[key][i]
            cells.append(f"{_fmt(complex(*e['s']))}, {e['zeta']:.3f}")
        L.append(f"| {k:.3g} | " + " | ".join(cells) + " |")
    L += ["", "## Mouse-like drags", "", "| | P | PD |", "|---|---|---|"]
    for key in dr["free_P"]:
        L.append(f"| free drag: {key} | {_fmt(dr['free_P'][key])} | {_fmt(dr['free_PD'][key])} |")
    for key in dr["wall_P"]:
        L.append(f"| drag into wall: {key} | {_fmt(dr['wall_P'][key])} | {_fmt(dr['wall_PD'][key])} |")
    L += ["", "## Eqs. (27)-(28): designed vs measured roots", "",
          "| case | designed | fit to simulation | linearised |", "|---|---|---|---|",
          f"| e_p, P (eq. 27) | {ro['designed_position'][0]:.2f}, {ro['designed_position'][1]:.2f} | "
          f"{ro['position_fit_P'][0]:.2f}, {ro['position_fit_P'][1]:.2f} | "
          f"{ro['position_linearised'][0]:.2f}, {ro['position_linearised'][1]:.2f} |",
          f"| e_p, PD (eq. 27) | {ro['designed_position'][0]:.2f}, {ro['designed_position'][1]:.2f} | "
          f"{ro['position_fit_PD'][0]:.2f}, {ro['position_fit_PD'][1]:.2f} | (same) |"]
    for name, lab in (("P", "e_f, P (w2 = 0)"), ("PD_fast", "e_f, PD, fast filter (0.5, 0.01, 1e-4)"),
                      ("PD_tableI", "e_f, PD, Table I filter")):
        e = ro[f"force_{name}"]
        lin = _fmt(complex(*e["linearised"])) if e["linearised"] else "n/a"
        L.append(f"| {lab} | {_fmt(complex(*e['designed']))} | {_fmt(complex(*e['fit']))} | {lin} |")
    red = [complex(*v) for v in ro["force_PD_tableI"]["reduced_model"]]
    L += ["", "Reduced model of the PD force loop with the yank filter in it: s^2 + w2 s G(s) + y2 = 0, "
          "G = the Table I filter's exact rate gain qd/(s q) at z = exp(sT) (observers ideal). It is "
          f"5th order: eq. (28)'s pair moves to {_fmt(red[0])} and the filter's own resonance "
          f"(-4.99 +- 13.24j) to {_fmt(red[1])} (zeta {-red[1].real / abs(red[1]):.2f}), which is the "
          "lightly damped mode the e_f fit sees. roots.png (C) follows both pairs over the filter's "
          "bandwidth scale (beta x s, gamma x s^2).", ""]
    return "\n".join(L)


def config(quick: bool) -> dict:
    if quick:
        return {"fig2_s": 3.0, "bisect": 10, "exp1_s": 1.5, "exp2_s": 7.0, "n_k": 5, "n_scale": 3,
                "drag_s": 1.5, "spring_s": 2.0, "n_scale_roots": 5}
    return {"fig2_s": 8.0, "bisect": 16, "exp1_s": 3.0, "exp2_s": 7.0, "n_k": 21, "n_scale": 13,
            "drag_s": 1.5, "spring_s": 3.0, "n_scale_roots": 25}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def run(out="reproduction", quick: bool = False) -> int:
    """Write the figures, results.json and results.md into ``out``; 0 on success."""
    t0 = time.perf_counter()
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    cfg = config(quick)
    prog = Progress(14)
    R = {"config": cfg, "quick": quick}
    R["fig2"] = fig2(cfg, outdir, prog)
    R["exp1"] = exp1(cfg, outdir, prog)
    R["exp2"] = exp2(cfg, outdir, prog)
    R["damping"] = damping_map(cfg, outdir, prog)
    R["drag"] = drags(cfg, outdir, prog)
    R["roots"] = roots(cfg, outdir, prog)
    R["runtime_s"] = time.perf_counter() - t0
    R["main_table"] = [{"figure": f, "quantity": q, "paper": p, "ours": o} for f, q, p, o in main_rows(R)]
    (outdir / "results.json").write_text(json.dumps(_jsonable(R), indent=1, allow_nan=False))
    (outdir / "results.md").write_text(markdown(R, quick))
    prog.step("results.json, results.md")
    print(f"wrote {outdir}/results.md, results.json and the figures in {R['runtime_s']:.1f} s",
          file=sys.stderr)
    return 0
