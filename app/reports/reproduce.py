"""``yanksim reproduce``: the paper's figures and tables regenerated beside ours.

Writes PNG figures, ``results.json`` and ``results.md`` into the output directory and,
when given one, rewrites a README's Results block (between ``<!-- results:start -->``
and ``<!-- results:end -->``). Every number in the markdown is generated from
results.json (app.reports.markdown reads the saved file back), never copied. Sections, each
computed by core:

1. Fig. 2 / eq. (43): yank SNR of the Euler + low-pass baseline and of the abg filter
   (core.paper.motion_control).
2. Fig. 5: experiment 1 under several operator models, over wall positions shifted by
   fractions of an encoder count (core.paper.experiment1).
3. Fig. 6 / Table II: experiment 2, phase errors (core.paper.experiment2).
4. Where PD helps: the slave resting on a wall, linearised over wall stiffness x yank
   filter bandwidth, checked against the nonlinear kernel (core.analysis.contact_modes).
5. Mouse-like drags (core.analysis.drags).
6. Eqs. (27)-(28): designed error roots against fits, the linearisation and the
   reduced force loop (core.analysis.linearize, core.analysis.force_loop).
7. Communication delay, the four architectures, TDPA and wave variables
   (core.analysis.delay_analysis; presented by app.reports.delay).
8. Transparency: Z_t against the nonlinear simulation, and the Z-width atlas
   (core.transparency, core.analysis.zwidth; presented by app.reports.transparency).
"""

from __future__ import annotations

import inspect
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import core
from core.analysis import contact_modes, drags, force_loop
from core.analysis import linearize as L
from core.paper import experiment1, experiment2, motion_control
from core.physics.controller import error_roots

from . import delay as report_delay
from . import figures
from . import markdown as report
from . import transparency as report_transparency
from .section import jsonable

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
# the spring-spring set-up of eq. (28): hand 200 N/m = k_em, spring 100 N/m = k_es
SPRING_KW = dict(core.physics.operators.SOFT_HAND, hand_damping_Nspm=0.0, spring_stiffness_Npm=100.0)
SPRINGS = core.Scenario("springs", "spring", "hand", x_m0=0.04, x_s0=0.04)
FAST_FILTER = {"alpha": 0.5, "beta": 0.01, "gamma": 1e-4}  # fast enough for eq. (28)'s 8 rad/s
CONFIG = {
    "fig2_s": 8.0, "fig2_sigmas_m": [1e-4, 3e-4, 1e-3], "fig2_cutoffs_radps": [159.0, 1000.0, 2000 * math.pi],
    "exp1_s": experiment1.DURATION_S, "exp1_shifts": experiment1.SHIFTS, "exp2_s": 7.0,
    "map_log10_k": [1.0, 6.0, 0.25], "map_scales": [0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0],
    "check_k": [10.0, 100.0, 1e3, 1e4, 1e5, 1e6], "check_scales": [0.1, 1.0, 3.0, 10.0, 100.0],
    "check_large_step": 0.5,
    "drag_s": 1.5, "spring_s": 3.0, "roots_scales": [0.3, 100.0, 25],
}


class Progress:
    """A one-line progress bar on stderr (no dependency)."""

    def __init__(self, total: int, width: int = 30, stream=None):
        self.total, self.width, self.done = max(1, total), width, 0
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()

    def step(self, label: str) -> None:
        """Advance the bar by one step and redraw it with ``label``."""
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


# -- 1. Fig. 2 -----------------------------------------------------------------------------
def fig2(cfg, outdir: Path, prog: Progress) -> dict:
    """Fig. 2 / eq. (43): the noise calibration, the SNR grid and the figure."""
    T = core.SimParams().T_s
    f = core.SimParams().filter
    t, ref = motion_control.fig2_reference(cfg["fig2_s"], T)
    clean = motion_control.simulate_motion_control(ref, T=T)
    # The paper does not give the noise level: calibrate it (one number) so that the
    # baseline at the default reading wc = 1000 rad/s has the paper's SNR 1.428.
    cal = motion_control.calibrate_noise(ref, clean, PAPER["snr_euler"], f.lp_cutoff_radps, T)
    prog.step("Fig. 2: noise calibrated")
    cutoffs = tuple(cfg["fig2_cutoffs_radps"])
    grid = {}
    for sigma in (*cfg["fig2_sigmas_m"], cal["sigma_m"]):
        grid[f"{sigma:.3g}"], noisy = motion_control.yank_snrs(ref, clean, sigma, cutoffs, T)
    at_cal = grid[f"{cal['sigma_m']:.3g}"]
    ratio = {f"{wc:.0f}": at_cal["abg"] / at_cal[f"euler_{wc:.0f}"] for wc in cutoffs}
    z, s = L.abg_poles(f.alpha, f.beta, f.gamma, T)
    png = figures.fig2(outdir, t, clean, noisy, at_cal, f.lp_cutoff_radps)
    prog.step("Fig. 2: figure")
    sig = inspect.signature(motion_control.simulate_motion_control).parameters
    setup = {k: v.default for k, v in sig.items() if v.default is not inspect.Parameter.empty}
    return {"png": png, "setup": setup, "calibration": cal, "sigma_calibrated_m": cal["sigma_m"], "snr": grid,
            "snr_calibrated": at_cal, "ratio_abg_over_euler": ratio,
            "paper_ratio": PAPER["snr_abg"] / PAPER["snr_euler"],
            "abg_poles_s": [_c(v) for v in s], "abg_poles_z": [_c(v) for v in z],
            "warmup_s": motion_control.SNR_WARMUP_S}


# -- 2. Fig. 5: experiment 1 -----------------------------------------------------------------
def _held_check(p) -> dict:
    """The kernel with the master held on the soft link, 5 % below and above the closed-form
    K_f limit: the link force's peak-to-peak in the first and the last of ten windows."""
    q = p.replace(robot_link_stiffness_Npm=experiment1.SOFT_LINK[0],
                  robot_link_damping_Nspm=experiment1.SOFT_LINK[1])
    lim = experiment1.robot_gain_limit(q)
    out = {"duration_s": 2.0}
    for name, r in (("below", 0.95), ("above", 1.05)):
        env = experiment1.held_master_envelope(q.replace(robot_force_gain=r * lim), duration=2.0)
        out[name] = {"gain_ratio": r, "first_N": float(env[0]), "last_N": float(env[-1])}
    return out


def exp1(cfg, outdir: Path, prog: Progress) -> dict:
    """Fig. 5: experiment 1 under every operator model, force errors, the robot's loop, the figure."""
    table = experiment1.operator_table(shifts=cfg["exp1_shifts"], duration=cfg["exp1_s"])
    prog.step("Fig. 5: operator models")
    window = experiment1.window_map(shifts=cfg["exp1_shifts"], duration=cfg["exp1_s"])
    prog.step("Fig. 5: the robot's window map")
    runs = {m: core.simulate("wall", m, duration=cfg["exp1_s"]) for m in ("P", "PD")}
    errors = {m: experiment1.force_errors(m, duration=cfg["exp1_s"]) for m in ("P", "PD")}
    p = core.SimParams()
    png = figures.fig5(outdir, runs, table["robot"])
    prog.step("Fig. 5: figure")
    return {"png": png, "default_model": "robot", "operators": table, "force_errors": errors,
            "robot_force_loop": experiment1.robot_force_loop(),
            "window_map": window,
            "soft_link": {"k_l_Npm": experiment1.SOFT_LINK[0], "d_l_Nspm": experiment1.SOFT_LINK[1],
                          "gain_limit": experiment1.robot_gain_limit(p.replace(
                              robot_link_stiffness_Npm=experiment1.SOFT_LINK[0],
                              robot_link_damping_Nspm=experiment1.SOFT_LINK[1])),
                          "models": [f"robot_soft_{g:g}" for g in experiment1.SOFT_LINK_GAINS],
                          "held_check": _held_check(p)},
            "single_run": {m: experiment1.run_metrics(r.t, r.x_m, r.f_s, r.f_env) for m, r in runs.items()},
            "shifts": cfg["exp1_shifts"], "count_m": core.SimParams().slave.encoder_m,
            "wall": {"x_m": p.environment.wall_m, "k_Npm": p.environment.wall_stiffness_Npm,
                     "force_N": p.operator.constant_force_N},
            "fault": "".join(r.fault for r in runs.values())}


# -- 3. Fig. 6 / Table II: experiment 2 --------------------------------------------------------
def exp2(cfg, outdir: Path, prog: Progress) -> dict:
    """Fig. 6 / Table II: experiment 2's phase errors and figures."""
    runs = {m: core.simulate("nail", m, duration=cfg["exp2_s"]) for m in ("P", "PD")}
    res = {m: experiment2.metrics(r) for m, r in runs.items()}
    c = core.SimParams().controller
    res["virtual_mass_kg"] = 1.0 / (c.sigmas[2] * c.y2)  # what the free master feels: 1/(sigma3 y2)
    res["impact_window_s"] = inspect.signature(experiment2.metrics).parameters["impact_window"].default
    prog.step("Fig. 6: simulated")
    res["png"] = figures.fig6(outdir, runs)
    prog.step("Fig. 6: figures")
    return res


# -- 4. where PD helps ---------------------------------------------------------------------------
def _cells_json(cmap, mode):
    out = {}
    for name in ("zeta", "decay_rate", "settling_s", "stable", "converged", "residual", "condition",
                 "max_cond", "s_error", "spectral_radius"):
        out[name] = cmap.field(mode, name).tolist()
    s = cmap.field(mode, "s")
    out["s"] = [[_c(v) for v in row] for row in s] if s.ndim == 2 else [_c(v) for v in s]
    return out


def contact(cfg, outdir: Path, prog: Progress) -> dict:
    """The contact maps, their nonlinear check (small and large steps), regions, figure."""
    lo, hi, step = cfg["map_log10_k"]
    ks = 10.0 ** np.arange(lo, hi + 1e-9, step)
    scales = np.asarray(cfg["map_scales"], float)
    cmap = contact_modes.contact_map(ks, scales)
    prog.step("contact map: linearised")
    k_idx = [int(np.argmin(np.abs(np.log10(ks / k)))) for k in cfg["check_k"]]
    s_idx = [int(np.argmin(np.abs(np.log10(scales / s)))) for s in cfg["check_scales"]]
    points = contact_modes.check_points(cmap, k_idx, s_idx)
    large = contact_modes.check_points(cmap, k_idx, s_idx, cfg["check_large_step"])
    prog.step("contact map: nonlinear check")
    regions = contact_modes.regions(cmap)
    pngs = figures.contact_maps(outdir, cmap, points)
    prog.step("contact map: figures")
    inf2none = lambda v: None if not math.isfinite(v) else v  # noqa: E731  (inf: never settles)
    return {"png": pngs, "stiffness_Npm": ks.tolist(), "filter_scale": scales.tolist(),
            "rest_m": contact_modes.rest_position(), "encoder_m": L.FINE_ENCODER_M,
            "min_share": contact_modes.MIN_SHARE, "min_weight": contact_modes.MIN_WEIGHT,
            "max_s_error": contact_modes.MAX_S_ERROR, "hold_force_N": contact_modes.hold_force(),
            "step_N": contact_modes.STEP_FRACTION * contact_modes.hold_force(), "band": contact_modes.BAND,
            "P": _cells_json(cmap, "P"), "PD": _cells_json(cmap, "PD"),
            "pd_over_p": [[inf2none(v) for v in row] for row in cmap.pd_over_p()],
            "regions": regions,
            "check": _check_json(points, contact_modes.STEP_FRACTION),
            "check_large": _check_json(large, cfg["check_large_step"])}


def _check_json(points, step_fraction) -> dict:
    inf2none = lambda v: None if not math.isfinite(v) else v  # noqa: E731  (inf: never settles)
    return {"step_fraction": step_fraction, "agreement": contact_modes.agreement(points),
            "points": [{"k": p.k, "scale": p.scale, "linear_P": inf2none(p.linear_P),
                        "linear_PD": inf2none(p.linear_PD), "nonlinear_P": inf2none(p.nonlinear_P),
                        "nonlinear_PD": inf2none(p.nonlinear_PD), "linear_sign": p.linear_sign,
                        "nonlinear_sign": p.nonlinear_sign, "agrees": p.agrees} for p in points]}


# -- 5. drags ---------------------------------------------------------------------------------------
def drag(cfg, outdir: Path, prog: Progress) -> dict:
    """The free drag and the drag into the wall, P and PD."""
    runs = {(w, m): core.simulate(drags.DRAG_INTO_WALL if w else "drag", m, duration=cfg["drag_s"],
                                  **core.physics.operators.SOFT_HAND)
            for w in (False, True) for m in ("P", "PD")}
    res = {("wall_" if w else "free_") + m: (drags.wall_drag_metrics(r) if w else drags.free_drag_metrics(r))
           for (w, m), r in runs.items()}
    res["png"] = figures.drags(outdir, runs)
    prog.step("drags")
    return res


# -- 6. eqs. (27)-(28) ---------------------------------------------------------------------------------
def _modes_at(params, scenario, settle_steps):
    sim = core.Simulation(params, scenario, buffer=max(1, settle_steps))
    sim.step(settle_steps)
    eq = L.equilibrium(sim.S, sim.P)
    return L.modes(eq.jacobian, params.T_s, eq.idx), eq


def roots(cfg, outdir: Path, prog: Progress) -> dict:
    """Eqs. (27)-(28): fits, linearised modes, the reduced force loop and its continuation."""
    c = core.SimParams().controller
    res = {"designed_position": [float(r) for r in error_roots(c.y1, c.w1)]}
    traces = {}
    for m in ("P", "PD"):
        # the soft hand: the observers' lag lets a stiff hand's force leak into e_p
        r = core.simulate("free", m, duration=0.3, x_m0=0.01, x_s0=0.0, **core.physics.operators.SOFT_HAND)
        fit = L.fit_real_modes(r.t, r.x_m - r.x_s)
        res[f"position_fit_{m}"] = list(fit.rates)
        res[f"position_fit_{m}_rel_rms"] = fit.rel_rms
        traces[f"ep_{m}"] = r
    p0 = L.without_quantisation(core.SimParams())
    md, eq = _modes_at(p0, core.Scenario("rest", "free", "none"), 10)
    real = md.s[np.abs(md.s.imag) < 1e-6].real
    res["position_linearised"] = [float(real[np.argmin(np.abs(real - r))])
                                  for r in res["designed_position"]]  # the nearest real modes
    res["position_equilibrium"] = {"residual": eq.residual, "iterations": eq.iterations}
    prog.step("eq. 27: fits")
    fast = FAST_FILTER
    cases = (("P", "P", {}, complex(0, math.sqrt(c.y2))),
             ("PD_fast", "PD", fast, force_loop.designed_root()),
             ("PD_tableI", "PD", {}, force_loop.designed_root()))
    for name, m, kw, designed in cases:
        r = core.simulate(SPRINGS, m, duration=cfg["spring_s"], **SPRING_KW, **kw)
        fit = L.fit_damped_sine(r.t[::20], (r.f_m + r.f_s)[::20])
        sig, om = fit.rates
        p = L.without_quantisation(core.SimParams().replace(force_control=m, **SPRING_KW, **kw))
        md, _ = _modes_at(p, SPRINGS, 30000)
        with np.errstate(invalid="ignore"):
            osc = md.s[(md.share > 0.01) & (md.s.imag > 0.5) & (md.s.imag < 100)]
        lin = complex(osc[np.argmin(np.abs(osc - complex(sig, om)))]) if len(osc) else None
        res[f"force_{name}"] = {"designed": _c(designed), "fit": [sig, om], "fit_rel_rms": fit.rel_rms,
                                "linearised": _c(lin) if lin is not None else None}
        traces[f"ef_{name}"] = r
    lo, hi, n = cfg["roots_scales"]
    cont = force_loop.root_continuation(np.unique(np.r_[np.geomspace(lo, hi, int(n)), 1.0]))
    i1 = cont["scale"].index(1.0)  # Table I's filter: both pairs where the continuation has them
    res["force_PD_tableI"]["reduced_model"] = [_c(cont["force_root"][i1]), _c(cont["filter_root"][i1])]
    res["force_PD_tableI"]["reduced_model_converged"] = cont["converged"]
    res["force_root_vs_filter_scale"] = {"scale": cont["scale"], "converged": cont["converged"],
                                         "force_root": [_c(v) for v in cont["force_root"]],
                                         "filter_root": [_c(v) for v in cont["filter_root"]]}
    res["fast_filter"] = FAST_FILTER
    prog.step("eq. 28: fits")
    res["png"] = figures.roots(outdir, traces, res)
    prog.step("roots: figure")
    return res


# -- all --------------------------------------------------------------------------------------------
def compute(outdir: Path, prog: Progress | None = None) -> dict:
    """Every section's numbers and figures (figures written into outdir)."""
    prog = prog or Progress(STEPS)
    cfg = dict(CONFIG)
    R = {"config": cfg, "paper": PAPER}
    R["fig2"] = fig2(cfg, outdir, prog)
    R["exp1"] = exp1(cfg, outdir, prog)
    R["exp2"] = exp2(cfg, outdir, prog)
    R["contact"] = contact(cfg, outdir, prog)
    R["drag"] = drag(cfg, outdir, prog)
    R["roots"] = roots(cfg, outdir, prog)
    R["delay"] = report_delay.section(cfg, outdir)[0]
    prog.step("delay, architectures, passivity")
    R["transparency"] = report_transparency.section(cfg, outdir)[0]  # issue 13: Z_t check, Z-width
    prog.step("transparency, Z-width atlas")
    return R


STEPS = 17


def readme_path(out: Path) -> Path | None:
    """The README whose Results block a run into ``out`` rewrites: the repository's, if
    ``out`` is that repository's docs/results; else None."""
    cand = out.resolve().parent.parent / "README.md"
    if out.resolve() == (cand.parent / "docs" / "results").resolve() and cand.exists() \
            and report.README_START in cand.read_text():
        return cand
    return None


def run(out="reproduction", readme: str | None = "auto") -> int:
    """Write the figures, results.json and results.md into ``out`` and, with ``readme``
    (a path, or "auto": the repository's README when ``out`` is its docs/results), that
    README's Results block. Returns 0."""
    t0, c0 = time.perf_counter(), time.process_time()
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    prog = Progress(STEPS)
    R = compute(outdir, prog)
    R["runtime_s"] = time.perf_counter() - t0
    R["cpu_s"] = time.process_time() - c0  # all threads: the wall time depends on who else runs
    saved = json.loads(json.dumps(jsonable(R), allow_nan=False))  # everything below reads
    saved["main_table"] = [{"figure": f, "quantity": q, "paper": p, "ours": o}  # what the file holds
                           for f, q, p, o in report.main_rows(saved)]
    (outdir / "results.json").write_text(json.dumps(saved, indent=1, allow_nan=False))
    (outdir / "results.md").write_text(report.markdown(saved))
    target = readme_path(outdir) if readme == "auto" else (Path(readme) if readme else None)
    if target is not None:
        report.write_readme_block(target, saved, outdir)
    prog.step("results.json, results.md")
    for key, what in (("check", "small step"), ("check_large", "large step")):
        c = saved["contact"][key]
        print(f"linear map vs the nonlinear kernel, {what} ({100 * c['step_fraction']:g} %): "
              f"{report.agreement_words(c['agreement'])}", file=sys.stderr)
    print(f"wrote {outdir}/results.md, results.json and the figures in {R['runtime_s']:.1f} s"
          + (f"; the Results block of {target}" if target else ""), file=sys.stderr)
    return 0
