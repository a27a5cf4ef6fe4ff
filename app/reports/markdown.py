"""The markdown of ``yanksim reproduce``: results.md, the README's Results block and the
wall-stiffness hint of the GUI, each a function of the saved results.json alone (so a
test can regenerate them from the committed file and compare). One function per
section; every number in the prose is formatted from the data here, never typed."""

from __future__ import annotations

import math
import os
from pathlib import Path

from ..prose import fmt_k, scale_index
from . import blocks
from . import delay as report_delay
from . import transparency as report_transparency

README_START, README_END = blocks.markers("results")
CHS = ("position", "velocity", "force", "yank")  # Table II's channels


# -- formatting -----------------------------------------------------------------------------
def _num(v) -> float:
    return math.nan if v is None else float(v)


def fmt(v, nd: int = 3) -> str:
    """A number or complex to nd digits; None or NaN: "n/a"."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, complex):
        if not (math.isfinite(v.real) and math.isfinite(v.imag)):
            return "n/a"
        return f"{v.real:.{nd}g} {'+' if v.imag >= 0 else '-'} {abs(v.imag):.{nd}g}j"
    if isinstance(v, bool):
        return str(v)
    return f"{v:.{nd}g}"


def fmt_c(v, nd: int = 3) -> str:
    """A complex number saved as [re, im] (None: "n/a")."""
    return "n/a" if v is None else fmt(complex(_num(v[0]), _num(v[1])), nd)


def _k_range(lo: float, hi: float) -> str:
    return f"{fmt_k(lo)} N/m" if lo == hi else f"{fmt_k(lo)}-{fmt_k(hi)} N/m"


def _diff(ours, paper) -> str:
    if paper is None:
        return ""  # the paper gives no number to compare with
    if ours is None or not math.isfinite(_num(ours)) or not paper:
        return "n/a"
    return f"{100.0 * (ours - paper) / abs(paper):+.0f} %"


def _cell(v) -> str:
    """A number, or a (peak, mean) pair as "peak / mean"."""
    return " / ".join(fmt(x) for x in v) if isinstance(v, (list, tuple)) else fmt(v)


def _med(s: dict, nd: int = 3) -> str:
    """median [min, max] of a shifted-runs summary; when a band is not reached in every
    run, how many reach it and their range."""
    if s["median"] is None:
        if not s["reached"]:
            return f"not reached in any of {s['of']} runs"
        return f"reached in {s['reached']} of {s['of']} runs [{fmt(s['min'], nd)}, {fmt(s['max'], nd)}]"
    return f"{fmt(s['median'], nd)} [{fmt(s['min'], nd)}, {fmt(s['max'], nd)}]"


def _abg(f: dict) -> str:
    return f"alpha {f['alpha']:g}, beta {f['beta']:g}, gamma {f['gamma']:g}"


def _mode_pair(e: dict) -> str:
    return f"{fmt_c(e['s'])}, {fmt(e['zeta'])}"


# -- the main table ----------------------------------------------------------------------------
def main_rows(R) -> list[tuple]:
    """(figure, quantity, paper, ours) rows of the main table."""
    f2, e1, e2, P = R["fig2"], R["exp1"], R["exp2"], R["paper"]
    cal = f2["snr_calibrated"]
    rows = [
        ("Fig. 2", "SNR, Euler + LP, wc = 1000 rad/s (calibrated)", P["snr_euler"], cal["euler_1000"]),
        ("Fig. 2", "SNR, alpha-beta-gamma (Table I)", P["snr_abg"], cal["abg"]),
    ]
    rows += [("Fig. 2", f"SNR ratio abg / Euler, wc = {wc} rad/s", f2["paper_ratio"],
              f2["ratio_abg_over_euler"][wc]) for wc in f2["ratio_abg_over_euler"]]
    ops = e1["operators"][e1["default_model"]]
    for m in ("P", "PD"):
        rows += [("Fig. 5", f"force settling time {m}, median over wall shifts [s]", P[f"settle_{m}"],
                  ops[m]["settling_5pct_s"]["median"]),
                 ("Fig. 5", f"steady-state force error {m} (RFOB est.) [%]", P[f"sse_{m}"],
                  e1["force_errors"][m]["sse_pct"]),
                 ("Fig. 5", f"true-force error, slave k_t +5 % {m} [%] (sensitivity)", None,
                  e1["force_errors"][m]["true_error_kt_pct"]),
                 ("Fig. 5", f"master position overshoot {m}, median [%]", P[f"overshoot_{m}"],
                  ops[m]["overshoot_x_m_pct"]["median"])]
    for ph, lab in (("free", "free motion"), ("impact", "hard contact"), ("contact", "in contact")):
        for ch in ("position", "velocity", "force", "yank"):
            rows.append(("Table II", f"{lab}, {ch}, peak / mean [%] (PD)", list(P["table2"][ph][ch]),
                         list(e2["PD"][ph][ch])))
    return rows


def section_main_table(R) -> list[str]:
    """The main table: ours beside the paper's."""
    L = ["## Main table", "", "| figure | quantity | paper | ours | ours vs paper |", "|---|---|---|---|---|"]
    for fig, q, p, o in main_rows(R):
        d = _diff(o[0], p[0]) + " (peak)" if isinstance(o, list) else _diff(o, p)
        L.append(f"| {fig} | {q} | {_cell(p) if p is not None else ''} | {_cell(o)} | {d} |")
    return L


# -- sections ------------------------------------------------------------------------------------
def section_header(R) -> list[str]:
    """Title and provenance."""
    return ["# yanksim: the paper reproduced", "",
            f"Generated by `yanksim reproduce` in {R['runtime_s']:.0f} s ({R['cpu_s']:.0f} s of CPU). Ours = "
            "this simulator with its "
            "documented defaults (core.SimParams); nothing tuned to the paper except the Fig. 2 noise "
            "level, calibrated as stated. Every number below is formatted from results.json.", ""]


def section_definitions(R) -> list[str]:
    """How every quantity is defined, with the set-ups' numbers from the data."""
    f2, e1, e2, c = R["fig2"], R["exp1"], R["exp2"], R["contact"]
    n, count, w = e1["shifts"], e1["count_m"], e1["wall"]
    su = f2["setup"]
    return [
        "## Definitions", "",
        f"- **SNR (eq. 43)**: rms(u) / rms(w - u) over t >= {f2['warmup_s']:g} s (the filters start from "
        "zero). w: the yank estimate in the run with the noisy reference; u: the *true* noise-free yank, "
        "d f_env/dt = k_e x' (eq. 12) of the same simulation run without the noise. Also given: u = the "
        "same estimator's output in the noise-free run (`*_same_estimator` in results.json), which counts "
        "only the noise, not the lag.",
        f"- **Fig. 2 set-up** (core.paper.motion_control): {su['mass_kg']:g} kg DOB plant (observers "
        f"{su['g_dis_radps']:g} rad/s, {1e9 * su['encoder_m']:.0f} nm encoder), PD a = {su['kp']:g} (x_ref "
        f"- x) "
        f"- {su['kd']:g} v (Table I's position gains), pure spring {su['k_env_Npm']:g} N/m, reference "
        "3 mm + 2 mm sin(pi t) + 1 mm sin(2.6 pi t) plus white noise of std sigma per sample. The paper "
        f"gives no noise level: sigma = {1e6 * f2['sigma_calibrated_m']:.0f} um is calibrated (bisection, "
        f"{f2['calibration']['iterations']} steps, converged: {f2['calibration']['converged']}) so that the "
        f"baseline at wc = {su['lp_cutoff_radps']:g} rad/s has SNR {R['paper']['snr_euler']}; the abg SNR is "
        "then a prediction.",
        "- **Settling time (Fig. 5)**: the slave's RFOB force estimate f_s stays within +-5 % of "
        "|final - f_s(t0)| of its final value (mean of the last 10 % of the run); the clock starts at the "
        f"first contact (true wall force > 0). The contact equilibrium {w['x_m']:g} m + {w['force_N']:g} N "
        f"/ {fmt_k(w['k_Npm'])} N/m lies on an encoder count edge, so every experiment-1 figure is the "
        f"**median [min, max] over {n} runs with the wall moved by j/{n} of a count** "
        f"({1e9 * count:.0f} nm), "
        f"j = 0..{n - 1}.",
        "- **Steady-state force error**: 100 |mean(f_s + f_m)| / |mean(f_m)| over the last 20 % of the run, "
        "of the RFOB estimates (the residual of action = reaction, relative to the applied "
        f"{w['force_N']:g} N); the *true* error compares the true wall force f_env with the true operator "
        "force f_op.",
        "- **Position overshoot**: 100 (max x_m - final) / (final - 0) for the master (the slave cannot pass "
        f"the steel), start at 0, travel {1e3 * w['x_m']:g} mm. **Peak force**: the largest *true* wall "
        f"force "
        "f_env (the impact) unless marked RFOB estimate.",
        "- **Table II**: core.metrics.phase_errors: per phase, peak and mean of |error| / max|master signal "
        "over the whole run|; phases from the true contact force, 'hard contact' = "
        f"{1e3 * e2['impact_window_s']:g} ms from each contact onset; forces are RFOB estimates.",
        f"- **Contact maps** (core.analysis.contact_modes): master and slave rest at {c['rest_m']:g} m, "
        f"the slave "
        f"pressing a wall of stiffness k placed so that a {c['hold_force_N']:g} N force source holds it "
        "there; yank filter Table I's with beta x s, gamma x s^2 (s: bandwidth scale). Linearised about the "
        f"equilibrium (Newton, relative residual <= 1e-10 required; encoders at {c['encoder_m']:g} m, "
        "continuous in effect). Modes: z eigenvalues of the Jacobian of one control period, s = ln(z)/T; "
        "left and right eigenvectors from the SVD of J - zI (no inverse of the eigenvector matrix), "
        f"condition numbers reported; a mode that moves by more than {100 * c['max_s_error']:g} % when the "
        "difference steps grow 10x is not reported. **Damping ratio** zeta = -Re(s)/|s| of the least-damped "
        f"mode with >= {100 * c['min_share']:g} % participation in the positions and velocities. "
        "**Contact-mode decay rate**: -Re(s) of the slowest mode whose amplitude in the contact force's step "
        f"response is >= {100 * c['min_weight']:g} % of the step. **Small-step settling time**: the force "
        f"source steps by {c['step_N']:.2g} N at t = 0; the time after which the *true* contact force stays "
        f"within +-{100 * c['band']:g} % of the step around its final value, from the linearised loop; "
        "**checked** against the 10 kHz nonlinear kernel started at the same equilibrium. Unstable "
        "(spectral radius >= 1): never settles. A cell that cannot be computed is left blank (NaN in "
        "results.json), never given a fallback value.", ""]


def section_fig2(R) -> list[str]:
    """Fig. 2: the filter's poles and the SNR grid."""
    f2 = R["fig2"]
    s_poles = [complex(*v) for v in f2["abg_poles_s"]]
    slow = max(s_poles, key=lambda v: v.imag)
    fast = min(s_poles, key=lambda v: abs(v.imag) if abs(v.imag) > 0 else -abs(v))
    cut = [k.split("_")[1] for k in f2["snr_calibrated"] if k.startswith("euler_") and "same" not in k]
    L = ["## Fig. 2: yank SNR", "",
         f"Table I's filter has poles s = {fmt(fast, 4)} and {fmt(slow, 4)} 1/s (exact, from its transition "
         f"matrix): the yank has a bandwidth of |s| = {abs(slow):.1f} rad/s = {abs(slow) / 2 / math.pi:.1f} "
         f"Hz, "
         f"damping {-slow.real / abs(slow):.2f}.", "",
         "| noise sigma [m] | abg | " + " | ".join(f"Euler {c}" for c in cut)
         + " | abg (same-est.) | Euler 1000 (same-est.) |",
         "|---|" + "---|" * (len(cut) + 3)]
    for sg, v in f2["snr"].items():
        L.append(f"| {sg} | {fmt(v['abg'])} | " + " | ".join(fmt(v[f'euler_{c}']) for c in cut)
                 + f" | {fmt(v['abg_same_estimator'])} | {fmt(v['euler_1000_same_estimator'])} |")
    return L + [""]


def _winner(c: dict) -> str:
    if not c["winner"]:
        return "n/a"
    return c["winner"] + ("" if c["clear"] else " (ranges overlap)")


def section_exp1(R) -> list[str]:
    """Fig. 5: experiment 1, the operator robot, the operator-model table and its verdicts."""
    e1, P = R["exp1"], R["paper"]
    d = e1["operators"][e1["default_model"]]
    fe = e1["force_errors"]
    L = ["## Fig. 5: experiment 1", "",
         f"Operator: {d['model']['label']} (the wall scenario's default). Median [min, max] over the "
         f"{e1['shifts']} shifted walls.", "",
         "| | P | PD | paper P | paper PD |", "|---|---|---|---|---|"]
    for k, lab, pk in (("first_contact_s", "first contact [s]", None),
                       ("settling_5pct_s", "force settling (RFOB est.), 5 % band [s]", "settle"),
                       ("settling_10pct_s", "force settling (RFOB est.), 10 % band [s]", None),
                       ("settling_2pct_s", "force settling (RFOB est.), 2 % band [s]", None),
                       ("overshoot_x_m_pct", "master position overshoot [%]", "overshoot"),
                       ("peak_f_env_N", "peak wall force, true f_env [N]", None),
                       ("peak_f_s_N", "peak slave force, RFOB estimate f_s [N]", None)):
        pp = (P[f"{pk}_P"], P[f"{pk}_PD"]) if pk else ("", "")
        L.append(f"| {lab} | {_med(d['P'][k])} | {_med(d['PD'][k])} | {pp[0]} | {pp[1]} |")
    for k, lab, pk in (("sse_pct", "steady-state force error, RFOB est. [%]", "sse"),
                       ("sse_kt_pct", "same with slave k_t 5 % above nominal [%]", None),
                       ("true_error_kt_pct", "true-force error (f_env vs f_op), k_t +5 % [%]", None),
                       ("f_s_noise_std_N", "rms of f_s (RFOB est.) at rest, last 20 % [N]", None)):
        pp = (P[f"{pk}_P"], P[f"{pk}_PD"]) if pk else ("", "")
        L.append(f"| {lab} | {fmt(fe['P'][k])} | {fmt(fe['PD'][k])} | {pp[0]} | {pp[1]} |")
    rl = e1["robot_force_loop"]
    L += ["", "The operator robot as built (section 5.1): a third LM2070-class motor with its own DOB and "
          "RFOB on a spring-damper link to the master, under force control. With the master held its force "
          "loop "
          f"is m s^2 + K_f d_l s + K_f k_l = 0: omega_n = {rl['omega_n']:.0f} rad/s, zeta = "
          f"{rl['zeta']:.2f}, "
          f"s = {fmt_c(rl['s_closed_form'])} 1/s in closed form; the kernel gives {fmt_c(rl['s_measured'])} "
          f"(a fit to its link force, relative rms residual {rl['fit_rel_rms']:.1g}) and holds "
          f"{rl['final_N']:.3g} N.", "",
          "### Experiment 1 under other operator models", "",
          "Settling of the slave's RFOB force estimate (5 % band, from first contact), master overshoot "
          "and the peak *true* wall force f_env; median [min, max] over the shifted walls. Winner: the mode "
          f"of lower median settling time. The paper: P {P['settle_P']} s, PD {P['settle_PD']} s "
          f"(t_P / t_PD = {P['settle_P'] / P['settle_PD']:.1f}), overshoot {P['overshoot_P']} -> "
          f"{P['overshoot_PD']} %.", "",
          "| operator | settling P [s] | settling PD [s] | t_P / t_PD | overshoot P / PD [%] "
          "| peak f_env P / PD [N] | winner |", "|---|---|---|---|---|---|---|"]
    for c in e1["operators"].values():
        L.append(f"| {c['model']['label']} | {_med(c['P']['settling_5pct_s'])} | "
                 f"{_med(c['PD']['settling_5pct_s'])} | {fmt(c['ratio_P_over_PD'])} | "
                 f"{fmt(c['P']['overshoot_x_m_pct']['median'])} / "
                 f"{fmt(c['PD']['overshoot_x_m_pct']['median'])} | "
                 f"{fmt(c['P']['peak_f_env_N']['median'])} / {fmt(c['PD']['peak_f_env_N']['median'])} | "
                 f"{_winner(c)} |")
    L += ["", *exp1_verdicts(R), "", "Models (overrides of core.SimParams; hand-target events as (time [s], "
          "target [m]), through the hand's 30 ms lag):", ""]
    for c in e1["operators"].values():
        m = c["model"]
        over = ", ".join(f"{k} = {fmt(v)}" for k, v in m["params"].items()) or "defaults"
        ev = ", ".join(f"({fmt(t)}, {fmt(x, 4)})" for t, x in m["events"])
        ev = f"; events {ev}" if ev else ""
        L.append(f"- {m['label']}: operator `{m['operator']}`, {over}{ev}.")
    if "window_map" in e1:
        L += ["", *section_exp1_window(R)]
    return L + [""]


def _map_ratio(c: dict) -> str:
    """t_P / t_PD of a window-map cell, or which mode does not settle within the run."""
    if _finite(c["ratio_P_over_PD"]):
        return fmt(c["ratio_P_over_PD"])
    p, d = (c[m]["settling_5pct_s"]["median"] is not None for m in ("P", "PD"))
    return "neither settles" if not (p or d) else ("P does not settle" if not p else "PD does not settle")


def _finite(v) -> bool:
    return v is not None and math.isfinite(float(v))


def _span(vals, nd: int = 3) -> str:
    lo, hi = min(vals), max(vals)
    return fmt(lo, nd) if fmt(lo, nd) == fmt(hi, nd) else f"{fmt(lo, nd)}-{fmt(hi, nd)}"


def section_exp1_window(R) -> list[str]:
    """The window map (core.paper.experiment1.window_map): where, over the operator robot's link
    and force gain, the paper's claims (PD settles faster, by t_P / t_PD about the paper's;
    PD overshoots less) hold and where they do not; every figure from the data."""
    e1 = R["exp1"]
    w, sl = e1["window_map"], e1["soft_link"]
    cells = w["cells"]
    hc = sl["held_check"]
    dur = R["config"]["exp1_s"]
    L = ["### Where the paper's claim holds: the operator robot near its own limit", "",
         "Section 5.1: the gains are \"pushed to the limits\". The operator robot's own force loop, with the "
         "master held, is stable up to a force gain K_f_lim that depends on its link: the closed form "
         "(core.paper.experiment1.robot_gain_limit) is the root-locus crossing of the kernel's own "
         "control period "
         "(observers, pseudo-derivative velocity, sub-steps) written as a linear map whose characteristic "
         "polynomial is A(z) + K_f B(z). For the soft, lightly damped link "
         f"({fmt_k(sl['k_l_Npm'])} N/m, {fmt(sl['d_l_Nspm'])} N s/m) K_f_lim = {fmt(sl['gain_limit'])}; the "
         f"kernel with the master held agrees: at {fmt(hc['below']['gain_ratio'])} K_f_lim the link force's "
         f"oscillation falls from {fmt(hc['below']['first_N'])} to {fmt(hc['below']['last_N'])} N (peak to "
         f"peak) over {fmt(hc['duration_s'])} s, at {fmt(hc['above']['gain_ratio'])} K_f_lim it goes from "
         f"{fmt(hc['above']['first_N'])} to {fmt(hc['above']['last_N'])} N.", "",
         f"The map: experiment 1 (the wall, {e1['shifts']} shifted walls, {fmt(dur)} s runs) with the robot "
         "on each link at K_f = r K_f_lim. Settling (5 % band) median [min, max] over the shifted walls; "
         "winner as in the operator table.", "",
         "| k_l [N/m] | d_l [N s/m] | K_f_lim (master held) | r = K_f / K_f_lim | K_f | settling P [s] "
         "| settling PD [s] | t_P / t_PD | overshoot P / PD [%] | winner |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        win = _winner(c) if c["winner"] else "none"
        L.append(f"| {fmt_k(c['k_l_Npm'])} | {fmt(c['d_l_Nspm'])} | {fmt(c['gain_limit'])} | "
                 f"{fmt(c['gain_ratio'])} | {fmt(c['gain'])} | {_med(c['P']['settling_5pct_s'])} | "
                 f"{_med(c['PD']['settling_5pct_s'])} | {_map_ratio(c)} | "
                 f"{fmt(c['P']['overshoot_x_m_pct']['median'])} / "
                 f"{fmt(c['PD']['overshoot_x_m_pct']['median'])} | {win} |")
    L += ["", *window_verdicts(R)]
    return L


def _cell_name(c: dict) -> str:
    return f"{fmt_k(c['k_l_Npm'])} N/m, {fmt(c['d_l_Nspm'])} N s/m, K_f = {fmt(c['gain'])}"


def window_verdicts(R) -> list[str]:
    """The window map's findings in words (see :func:`section_exp1_window`)."""
    e1, P = R["exp1"], R["paper"]
    cells = e1["window_map"]["cells"]
    paper_ratio = P["settle_P"] / P["settle_PD"]
    dur = R["config"]["exp1_s"]
    wins = [c for c in cells if c["winner"] == "PD" and c["clear"]]
    inside = [c for c in cells if c["gain_ratio"] <= 1.0]
    p_inside = [c for c in inside if c["winner"] == "P"]
    unsettled = [c for c in cells if not _finite(c["ratio_P_over_PD"])]
    out = [f"- **Where the robot's own loop is stable** (r <= 1, {len(inside)} cells): P settles faster in "
           f"{len(p_inside)} of them (t_P / t_PD = {_span([c['ratio_P_over_PD'] for c in p_inside], 2)})."
           if p_inside else f"- **Where the robot's own loop is stable** (r <= 1, {len(inside)} cells): P "
           "settles faster in none of them."]
    if wins:
        rs = [c["gain_ratio"] for c in wins]
        ratios = [c["ratio_P_over_PD"] for c in wins]
        near = [c for c in wins if abs(c["ratio_P_over_PD"] - paper_ratio) <= 0.25 * paper_ratio]
        holds = "the paper's t_P / t_PD lies " + ("inside" if min(ratios) <= paper_ratio <= max(ratios)
                                                  else "outside") + " that range"
        nr = (f"within 25 % of it ({fmt(paper_ratio, 2)}) in {len(near)}: "
              + "; ".join(_cell_name(c) + f" ({fmt(c['ratio_P_over_PD'])})" for c in near)
              if near else f"none within 25 % of it ({fmt(paper_ratio, 2)})")
        less = [c for c in wins if _order(c, "overshoot_x_m_pct") == "less"]
        out += [f"- **PD settles faster, clearly (the ranges over the wall shifts apart)** in {len(wins)} of "
                f"{len(cells)} cells, all at r = {_span(rs)}: "
                + ("above" if min(rs) > 1.0 else "reaching below") + " the robot's held-master limit, where "
                "the robot alone would oscillate against a held master and the yielding master keeps the "
                f"coupled loop stable. There t_P / t_PD = {_span(ratios)}; {holds}, {nr}.",
                "- **The overshoot claim** (PD overshoots less) holds in "
                + (f"{len(less)} of those cells: " + "; ".join(_cell_name(c) for c in less) if less else
                   "none of those cells") + f": PD's master overshoot there is "
                f"{_span([c['PD']['overshoot_x_m_pct']['median'] for c in wins])} % against P's "
                f"{_span([c['P']['overshoot_x_m_pct']['median'] for c in wins])} % (the paper: "
                f"{P['overshoot_P']} -> {P['overshoot_PD']} %)."]
    else:
        out.append(f"- **PD settles faster, clearly, in none of the {len(cells)} cells.**")
    if unsettled:
        out.append(f"- **Past the window** ({len(unsettled)} cells, r = "
                   f"{_span([c['gain_ratio'] for c in unsettled])}): P, or both, do not settle within the "
                   f"{fmt(dur)} s run.")
    return out


def _order(c: dict, key: str, tol: float = 0.05) -> str:
    """PD's median figure against P's: "more", "less" or "alike" (within tol)."""
    p, d = _num(c["P"][key]["median"]), _num(c["PD"][key]["median"])
    return "more" if d > (1 + tol) * p else "less" if d < (1 - tol) * p else "alike"


def exp1_verdicts(R) -> list[str]:
    """Which operator models reproduce the paper's direction (PD settles faster, with less
    overshoot) and size (t_P / t_PD), in words."""
    e1, P = R["exp1"], R["paper"]
    paper_ratio = P["settle_P"] / P["settle_PD"]
    groups: dict[str, list] = {}
    for c in e1["operators"].values():
        groups.setdefault(c["model"]["group"], []).append(c)
    out = []
    for g, cs in groups.items():
        ratios = [c["ratio_P_over_PD"] for c in cs if c["ratio_P_over_PD"] is not None]
        pd_wins = [c for c in cs if c["winner"] == "PD"]
        ov = {_order(c, "overshoot_x_m_pct") for c in cs}
        imp = {_order(c, "peak_f_env_N") for c in cs}
        rr = f"{min(ratios):.2f}" if len(ratios) == 1 else f"{min(ratios):.2f}-{max(ratios):.2f}"
        if len(pd_wins) == len(cs):
            clear = all(c["clear"] for c in cs)
            dirn = "PD settles faster, the paper's direction"
            dirn += "" if clear else " (the ranges over the wall shifts overlap)"
            size = ("and about its size" if min(ratios) > 0.75 * paper_ratio
                    else f"and its size inside the family's range (t_P / t_PD = {rr}, the paper's "
                         f"{paper_ratio:.1f})" if min(ratios) <= paper_ratio <= max(ratios)
                    else f"yet not its size (t_P / t_PD = {rr} against {paper_ratio:.1f})")
        elif not pd_wins:
            dirn = f"P settles faster (t_P / t_PD = {rr}): the paper's direction is not reproduced"
            size = ""
        else:
            dirn = f"the winner depends on the parameters (t_P / t_PD = {rr})"
            size = ""
        ov = {"less": "PD overshoots less, as in the paper", "more": "PD overshoots more, unlike the paper",
              "alike": "both overshoot alike (within 5 %)"}.get(*ov) if len(ov) == 1 else \
            "the overshoot order varies"
        imp = {"more": "PD's impact is harder (peak true wall force)", "less": "PD's impact is softer",
               "alike": "both strike alike (within 5 %)"}.get(*imp) if len(imp) == 1 else \
            "the impact order varies"
        n = f"{len(cs)} model{'s' if len(cs) > 1 else ''}"
        out.append(f"- **{g}** ({n}): {dirn}{(' ' + size) if size else ''}; {ov}; {imp}.")
    return out


def section_exp2(R) -> list[str]:
    """Table II: experiment 2's phase errors."""
    e2, P = R["exp2"], R["paper"]
    L = ["## Table II: experiment 2 (peak / mean, %)", "",
         "| phase | channel | paper (PD) | ours PD | ours P |", "|---|---|---|---|---|"]
    for ph in ("free", "impact", "contact"):
        for ch in ("position", "velocity", "force", "yank"):
            L.append(f"| {ph} | {ch} | {_cell(P['table2'][ph][ch])} | {_cell(e2['PD'][ph][ch])} | "
                     f"{_cell(e2['P'][ph][ch])} |")
    L += ["", f"Nail depth after {R['config']['exp2_s']:.0f} s: P {e2['P']['nail_depth_mm']:.2f} mm, "
          f"PD {e2['PD']['nail_depth_mm']:.2f} mm; contact onsets P {e2['P']['contacts']}, "
          f"PD {e2['PD']['contacts']}. The largest |f_m| (RFOB est., the normaliser of the force rows) "
          f"occurs "
          f"{'in contact' if e2['PD']['max_abs_f_m_in_contact'] else 'in free motion'} (PD).", ""]
    return L


def region_words(R, scale: float, short: bool = False) -> str:
    """The contact map's row at filter ``scale`` in words: where PD settles a small step
    faster, slower, alike (within 5 %), or is unstable; with ``short``, without the
    percentages."""
    c = R["contact"]
    rows = [r for r in c["regions"] if r["scale"] == c["filter_scale"][scale_index(c, scale)]]
    words = {"PD faster": "PD faster", "P faster": "PD slower", "alike": "alike",
             "PD unstable": "PD unstable", "P unstable": "P unstable", "both unstable": "both unstable",
             "not computed": "not computed"}
    parts = []
    for word in words:
        rs = [r for r in rows if r["verdict"] == word]
        if not rs:
            continue
        spans = []
        for r in rs:
            span = _k_range(r["k_lo"], r["k_hi"])
            lo, hi = r["ratio_min"], r["ratio_max"]
            if not short and lo is not None and word in ("PD faster", "P faster"):
                span += f" (t_PD = {lo:.2f} t_P)" if f"{lo:.2f}" == f"{hi:.2f}" else \
                    f" (t_PD = {lo:.2f}-{hi:.2f} t_P)"
            spans.append(span)
        parts.append(f"{words[word]} on {', '.join(spans)}")
    return "; ".join(parts)


def section_contact(R) -> list[str]:
    """Where PD helps: regions, the nonlinear check, Table I's row, the check points."""
    c = R["contact"]
    a = c["check"]["agreement"]
    i1 = scale_index(c, 1.0)
    L = ["## Where PD helps: the slave resting on a wall", "",
         "Small-step settling time of the true contact force, PD (t_PD) against P (t_P), per filter "
         "bandwidth scale ('alike': within 5 %):", ""]
    for sc in c["filter_scale"]:
        L.append(f"- filter x{sc:g}{' (Table I)' if sc == 1.0 else ''}: {region_words(R, sc)}.")
    L += ["", f"**Check against the nonlinear kernel** at {a['points']} points "
          f"({len(R['config']['check_k'])} "
          f"stiffnesses x {len(R['config']['check_scales'])} filters, P and PD at each), the same "
          f"{c['step_N']:.2g} N step: {agreement_words(a)}", "",
          f"With a {100 * c['check_large']['step_fraction']:g} % step "
          f"({c['check_large']['step_fraction'] * c['hold_force_N']:.2g} N), where the linear picture may "
          f"end: "
          f"{agreement_words(c['check_large']['agreement'])}", "",
          "Table I's filter (x1), every stiffness of the map:", "",
          "| k [N/m] | P: t_settle [s] | P: decay [1/s] | P: s, zeta | PD x1: t_settle [s] "
          "| PD x1: decay [1/s] | PD x1: s, zeta | t_PD / t_P |", "|---|---|---|---|---|---|---|---|"]
    for j, k in enumerate(c["stiffness_Npm"]):
        p = {n: c["P"][n][j] for n in ("settling_s", "decay_rate", "s", "zeta", "stable")}
        d = {n: c["PD"][n][i1][j] for n in ("settling_s", "decay_rate", "s", "zeta", "stable")}
        ts = lambda e: fmt(e["settling_s"]) if e["stable"] else "never (unstable)"  # noqa: E731
        ratio = c["pd_over_p"][i1][j]
        ratio = "PD never settles" if ratio is None and not d["stable"] else fmt(ratio)
        L.append(f"| {k:.3g} | {ts(p)} | {fmt(p['decay_rate'])} | {_mode_pair(p)} | {ts(d)} | "
                 f"{fmt(d['decay_rate'])} | {_mode_pair(d)} | {ratio} |")
    L += ["", "### Check points", "", "| k [N/m] | filter x | P: linear / nonlinear [s] | PD: linear / "
          "nonlinear [s] | PD faster? linear / nonlinear |", "|---|---|---|---|---|"]
    yn = {1.0: "yes", -1.0: "no", 0.0: "tie"}
    ts = lambda v: "never" if v is None else fmt(v)  # noqa: E731  (saved inf: it never settles)
    for p in c["check"]["points"]:
        L.append(f"| {fmt_k(p['k'])} | {p['scale']:g} | {ts(p['linear_P'])} / {ts(p['nonlinear_P'])} | "
                 f"{ts(p['linear_PD'])} / {ts(p['nonlinear_PD'])} | "
                 f"{yn.get(p['linear_sign'], 'n/a')} / {yn.get(p['nonlinear_sign'], 'n/a')} |")
    return L + ["", "(never: the loop is unstable, the force never settles.)", ""]


def _pct(v) -> str:
    v = 100 * _num(v)
    return "n/a" if not math.isfinite(v) else ("0 % (to the sample)" if v == 0 else f"{v:.2g} %")


def agreement_words(a: dict) -> str:
    """The linear-vs-nonlinear agreement figures in a sentence."""
    return (f"{a['sign_agree']} of {a['compared']} agree on whether PD settles faster than P; over the "
            f"{a['settling_runs_compared']} runs that settle in both, the settling-time error |linear - "
            f"nonlinear| / nonlinear has median {_pct(a['settling_rel_error_median'])} and maximum "
            f"{_pct(a['settling_rel_error_max'])} ({a['settling_within_10pct']} within 10 %); "
            f"{a['both_never_settle']} runs never settle in both, {a['one_never_settles']} in only one.")


def section_drag(R) -> list[str]:
    """The drags' figures."""
    from core.physics.operators import SOFT_HAND as hand

    dr = R["drag"]
    L = ["## Mouse-like drags", "", f"The drags use the soft hand ({hand['hand_stiffness_Npm']:g} N/m, "
         f"{hand['hand_damping_Nspm']:g} N s/m, limited to {hand['hand_force_limit_N']:g} N; the live "
         "app's default hand is firmer, see core.params.OperatorParams).", "",
         "| | P | PD |", "|---|---|---|"]
    for key in dr["free_P"]:
        L.append(f"| free drag: {key} | {fmt(dr['free_P'][key])} | {fmt(dr['free_PD'][key])} |")
    for key in dr["wall_P"]:
        L.append(f"| drag into wall: {key} | {fmt(dr['wall_P'][key])} | {fmt(dr['wall_PD'][key])} |")
    return L + [""]


def section_roots(R) -> list[str]:
    """Eqs. (27)-(28): designed, fitted, linearised and reduced-model roots."""
    ro = R["roots"]
    L = ["## Eqs. (27)-(28): designed vs measured roots", "",
         "| case | designed | fit to simulation | fit's relative rms residual | linearised |",
         "|---|---|---|---|---|",
         f"| e_p, P (eq. 27) | {ro['designed_position'][0]:.2f}, {ro['designed_position'][1]:.2f} | "
         f"{ro['position_fit_P'][0]:.2f}, {ro['position_fit_P'][1]:.2f} | "
         f"{ro['position_fit_P_rel_rms']:.2g} | "
         f"{ro['position_linearised'][0]:.2f}, {ro['position_linearised'][1]:.2f} |",
         f"| e_p, PD (eq. 27) | {ro['designed_position'][0]:.2f}, {ro['designed_position'][1]:.2f} | "
         f"{ro['position_fit_PD'][0]:.2f}, {ro['position_fit_PD'][1]:.2f} | "
         f"{ro['position_fit_PD_rel_rms']:.2g} | (same) |"]
    from core.physics.operators import SOFT_HAND as hand
    ep_note = (f"The e_p fits start 10 mm apart in free motion, held by a soft hand "
               f"({hand['hand_stiffness_Npm']:g} N/m, {hand['hand_damping_Nspm']:g} N s/m): eq. (27) has "
               "no force in it only while the observers follow the operator's force exactly, and a "
               "stiff hand's force leaks in through their lag.")
    for name, lab in (("P", "e_f, P (w2 = 0)"),
                      ("PD_fast", f"e_f, PD, fast filter ({_abg(ro['fast_filter'])})"),
                      ("PD_tableI", "e_f, PD, Table I filter")):
        e = ro[f"force_{name}"]
        L.append(f"| {lab} | {fmt_c(e['designed'])} | {fmt_c(e['fit'])} | {e['fit_rel_rms']:.2g} | "
                 f"{fmt_c(e['linearised'])} |")
    red = [complex(*v) for v in ro["force_PD_tableI"]["reduced_model"]]
    ef = [ro[f"force_{n}"]["fit_rel_rms"] for n in ("P", "PD_fast", "PD_tableI")]
    rr = f"{min(ef):.2f}-{max(ef):.2f}"
    fp = [complex(*v) for v in R["fig2"]["abg_poles_s"]]
    slow = max(fp, key=lambda v: v.imag)
    L += ["", ep_note, "",
          "Reduced model of the PD force loop with the yank filter in it: s^2 + w2 s G(s) + y2 = 0, "
          "G = the Table I filter's exact rate gain qd/(s q) at z = exp(sT) (observers ideal; "
          f"secant iterations converged: {ro['force_PD_tableI']['reduced_model_converged']}). It is 5th "
          f"order: "
          f"eq. (28)'s pair moves to {fmt(red[0])} and the filter's own resonance ({fmt(slow)}) to "
          f"{fmt(red[1])} (zeta {-red[1].real / abs(red[1]):.2f}), which is the lightly damped mode the e_f "
          f"fit "
          "sees. roots.png (C) follows both pairs over the filter's bandwidth scale "
          f"(beta x s, gamma x s^2). The e_f fits leave {rr} of the signal's rms as residual: the encoder's "
          "counts make the RFOB forces chatter around the decaying oscillation.", ""]
    return L


def section_delay(R) -> list[str]:
    """Delay, architectures and passivity (app.reports.delay writes it)."""
    return report_delay.markdown(R["delay"]).splitlines()


def section_transparency(R) -> list[str]:
    """Transparency and the Z-width atlas (app.reports.transparency writes it)."""
    return report_transparency.markdown(R["transparency"]).splitlines()


def markdown(R) -> str:
    """results.md from the saved results."""
    L = []
    for sec in (section_header, section_main_table, section_findings, section_definitions, section_fig2,
                section_exp1, section_exp2, section_contact, section_drag, section_roots, section_delay,
                section_transparency):
        L += sec(R)
        if L[-1] != "":
            L.append("")
    return "\n".join(L)


# -- the README block and the GUI hint ------------------------------------------------------------
def conclusions(R) -> list[str]:
    """The findings in plain words (results.md in full; the README their headlines)."""
    ro, f2, e1, c = R["roots"], R["fig2"], R["exp1"], R["contact"]
    big = c["check_large"]
    dp = ro["designed_position"]
    ep = max(abs(ro[f"position_fit_{m}"][i] - dp[i]) / abs(dp[i]) for m in ("P", "PD") for i in (0, 1))
    df = complex(*ro["force_PD_fast"]["designed"])
    ff = complex(*ro["force_PD_fast"]["fit"])
    ef = max(abs(ff.real - df.real) / abs(df.real), abs(ff.imag - df.imag) / abs(df.imag))
    fp = max((complex(*v) for v in f2["abg_poles_s"]), key=lambda v: v.imag)
    red = complex(*ro["force_PD_tableI"]["reduced_model"][1])
    fit_t = complex(*ro["force_PD_tableI"]["fit"])
    r = f2["ratio_abg_over_euler"]
    d = e1["operators"][e1["default_model"]]
    a = c["check"]["agreement"]
    reached = {m: d[m]["settling_2pct_s"]["reached"] for m in ("P", "PD")}
    tc = {m: d[m]["first_contact_s"]["median"] for m in ("P", "PD")}
    sooner = (f": it reaches the wall sooner (first contact {fmt(tc['PD'])} s against {fmt(tc['P'])} s), its "
              "yank term giving the master an extra push while the operator's force builds up"
              if _num(tc["PD"]) < _num(tc["P"]) else "")
    ops = list(e1["operators"].values())
    hard = [c["model"]["label"] for c in ops if _order(c, "peak_f_env_N") == "more"]
    harder = ("under every operator model" if len(hard) == len(ops)
              else f"under {len(hard)} of {len(ops)} operator models ({', '.join(hard)}), by more than 5 %")
    n = d["P"]["settling_2pct_s"]["of"]
    return [
        f"**What reproduces: the controller design itself.** The measured position-error roots match "
        f"eq. (27) within {100 * ep:.0f} %, and with a fast yank filter ({_abg(ro['fast_filter'])}) the "
        f"force-error roots match eq. (28) within {100 * ef:.0f} %. Table I's alpha-beta-gamma filter is "
        f"only "
        f"{abs(fp) / 2 / math.pi:.1f} Hz wide (poles s = {fmt(fp)}); in the PD force loop that resonance "
        f"becomes the dominant mode at {fmt(red)}, which is why the force error rings at "
        f"{fit_t.imag:.1f} rad/s instead of eq. (28)'s {df.imag:.2f}. The abg filter beats the Euler "
        f"baseline "
        f"on SNR only under the 1000 rad/s reading of the paper's \"159 rad/s (~1000 Hz)\" (ratio "
        f"{r['1000']:.1f} against the paper's {f2['paper_ratio']:.1f}); at 159 rad/s the baseline wins "
        f"({r['159']:.2f}). The absolute SNRs depend on a noise level the paper does not give.",
        f"**Experiment 1 does not reproduce.** With the force-controlled operator robot (section 5.1) P "
        f"settles in {_med(d['P']['settling_5pct_s'])} s and PD in {_med(d['PD']['settling_5pct_s'])} s "
        f"(paper: {R['paper']['settle_P']} and {R['paper']['settle_PD']} s); PD overshoots more "
        f"({fmt(d['P']['overshoot_x_m_pct']['median'])} -> {fmt(d['PD']['overshoot_x_m_pct']['median'])} %) "
        f"and strikes harder (peak true wall force {fmt(d['P']['peak_f_env_N']['median'])} -> "
        f"{fmt(d['PD']['peak_f_env_N']['median'])} N){sooner}. By operator model:",
        *exp1_verdicts(R),
        f"A 2 % band is reached in {reached['P']} of {n} shifted-wall runs (P) and {reached['PD']} of {n} "
        f"(PD): "
        "whether it is reached depends on where the wall sits within an encoder count. The steady-state "
        "force errors cannot differ between P and PD: by eq. (25) they are set by the disturbance residual "
        "d alone, not by w2, and in our model the DOB removes d.",
        "**Where PD helps: how fast a small step of the contact force settles** (the slave resting on a "
        "wall, contact_maps.png; PD's settling time against P's). With Table I's filter: "
        f"{region_words(R, 1.0)}. With a 10x faster filter: {region_words(R, 10.0)}. With a 10x slower "
        f"one: {region_words(R, 0.1)}. The linear maps are what the 10 kHz nonlinear kernel does: "
        f"{a['sign_agree']} of {a['compared']} check points agree on whether PD is faster, settling-time "
        f"error "
        f"median {_pct(a['settling_rel_error_median'])}; with a {100 * big['step_fraction']:g} % step, "
        f"where saturation and the end stops come in, {big['agreement']['sign_agree']} of "
        f"{big['agreement']['compared']} still agree (median error "
        f"{_pct(big['agreement']['settling_rel_error_median'])}). The damping ratio alone would mislead: "
        "the settling time follows the contact mode's decay rate, not zeta (contact_maps.png A-C). The "
        f"impact, a large nonlinear event, is another matter: in experiment 1 PD strikes harder {harder}.",
        "The large Table II errors come mostly from normalisation. In free motion f_s = 0, so e_f = f_m: "
        f"the operator's whole force on the {R['exp2']['virtual_mass_kg']:.3g} kg virtual master "
        "(1/(sigma3 y2)) counts as error.",
    ]


def _findings_figures(R) -> list[str]:
    """The figures the findings speak of, in their order."""
    f2, e1, ro = R["fig2"], R["exp1"], R["roots"]
    return [f2["png"], e1["png"], *R["exp2"]["png"], R["contact"]["png"], R["drag"]["png"], ro["png"]]


def section_findings(R) -> list[str]:
    """The findings in plain words with the figures they speak of (figures beside results.md)."""
    L = ["## Findings", ""]
    for para in conclusions(R):
        if para.startswith("- "):
            L.append(para)
        else:
            if L[-1].startswith("- "):
                L.append("")  # a paragraph after a list is not part of its last item
            L += [para, ""]
    L += [f"![{p}]({p})" for p in _findings_figures(R)]
    return L + [""]


def readme_block(R, figdir: str) -> str:
    """The README's Results section (between the markers) from the saved results: the main
    table and the findings' headlines, linked into results.md (``figdir``: the results
    folder relative to the README), where the findings are in full."""
    f2, e1, ro = R["fig2"], R["exp1"], R["roots"]
    P = R["paper"]
    d = e1["operators"][e1["default_model"]]
    cal = f2["snr_calibrated"]
    r = f2["ratio_abg_over_euler"]
    fe = e1["force_errors"]
    L = ["## Results", "",
         f"`yanksim reproduce --out docs/results` ({R['cpu_s']:.0f} s of CPU; it also rewrites this block) "
         f"writes the figures, [results.md]({figdir}/results.md) (all tables, the findings with their "
         f"figures, the definitions used) and [results.json]({figdir}/results.json). Main figures, ours "
         "beside the paper's:", "",
         "| figure | quantity | paper | ours |", "|---|---|---|---|",
         f"| Fig. 2 | yank SNR, Euler + 3rd-order LP, wc = 1000 rad/s | {P['snr_euler']} | "
         f"{cal['euler_1000']:.2f} "
         "(noise level calibrated to this) |",
         f"| Fig. 2 | yank SNR, alpha-beta-gamma (Table I) | {P['snr_abg']} | {cal['abg']:.2f} |",
         f"| Fig. 2 | SNR ratio abg/Euler at wc = {' / '.join(r)} rad/s | {f2['paper_ratio']:.1f} | "
         f"{' / '.join(fmt(v, 2) for v in r.values())} |",
         f"| Fig. 5 | force settling time (RFOB est., 5 %, from first contact; median [range] over wall "
         f"shifts), P / PD | {P['settle_P']} / {P['settle_PD']} s | {_med(d['P']['settling_5pct_s'], 2)} / "
         f"{_med(d['PD']['settling_5pct_s'], 2)} s |",
         f"| Fig. 5 | steady-state force error (RFOB est.), P / PD | {P['sse_P']} / {P['sse_PD']} % | "
         f"{fmt(fe['P']['sse_pct'], 1)} / {fmt(fe['PD']['sse_pct'], 1)} % |",
         f"| Fig. 5 | master position overshoot, P / PD (median) | {P['overshoot_P']} / {P['overshoot_PD']} "
         f"% | "
         f"{fmt(d['P']['overshoot_x_m_pct']['median'])} / {fmt(d['PD']['overshoot_x_m_pct']['median'])} % |",
         f"| Fig. 5 | peak true wall force, P / PD (median) | | {fmt(d['P']['peak_f_env_N']['median'])} / "
         f"{fmt(d['PD']['peak_f_env_N']['median'])} N |",
         "| Table II | PD mean errors in free motion: position / velocity / force / yank | "
         + " / ".join(f"{P['table2']['free'][ch][1]:g}" for ch in CHS)
         + " % | " + " / ".join(fmt(R["exp2"]["PD"]["free"][ch][1], 2) for ch in CHS) + " % |",
         f"| eq. 27 | position-error roots (P; PD the same) | {ro['designed_position'][0]:.1f}, "
         f"{ro['designed_position'][1]:.1f} (designed) | {ro['position_fit_P'][0]:.1f}, "
         f"{ro['position_fit_P'][1]:.1f} (fit) |",
         "| eq. 28 | force-error roots, P / PD fast filter / PD Table I filter | "
         f"{fmt_c(ro['force_P']['designed'])} / {fmt_c(ro['force_PD_fast']['designed'])} (designed) | "
         f"{fmt_c(ro['force_P']['fit'])} / {fmt_c(ro['force_PD_fast']['fit'])} / "
         f"{fmt_c(ro['force_PD_tableI']['fit'])} |",
         "", f"The findings, each in full with its figures in [results.md]({figdir}/results.md#findings):",
         ""]
    L += [f"- {para[2:].split('**', 1)[0].rstrip('.')}" for para in conclusions(R) if para.startswith("**")]
    return "\n".join(L)


def write_readme_block(readme: Path, R, outdir: Path) -> None:
    """Replace the text between README_START and README_END in ``readme`` by
    :func:`readme_block`; ValueError naming the file and the missing marker."""
    figdir = os.path.relpath(Path(outdir).resolve(), Path(readme).resolve().parent)
    blocks.replace_block(readme, "results", readme_block(R, figdir))


def readme_block_of(text: str) -> str:
    """The text between the markers of a README (without them)."""
    return blocks.block_of(text, "results", "README")
