"""The delay section of ``yanksim reproduce``: communication delay, the four
architectures, TDPA and wave variables (issue 12). Figures and markdown only; the
numbers come from core.analysis.delay_analysis.

    json_dict, markdown = section(cfg, outdir)

``cfg`` is the reproduction's configuration (a mapping; ``cfg.get("quick")`` selects
short runs); ``outdir`` receives ``delay_passivity.png``. ``yanksim reproduce`` runs it as its
last section (results.json's ``delay``, results.md's section of the same name). Run
alone with ``python -m app.reports.delay --out DIR [--quick]`` (writes ``delay.md``,
``delay.json`` and the figure there).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

PNG = "delay_passivity.png"


def _ms(s: float) -> str:
    return "stable to the buffer's limit" if not math.isfinite(s) else f"{1e3 * s:.1f}"


def _periods(d: int) -> str:
    return "-" if d < 0 else str(d)


def _nl_cell(row) -> str:
    if row["nonlinear_unstable"] < 0:
        return f"stable to {1e3 * row['max_delay_s']:.0f} ms"
    if row["nonlinear_unstable"] == 0:
        return "unstable without delay"
    return f"{1e3 * row['nonlinear_s']:.1f} ({row['nonlinear_stable']}/{row['nonlinear_unstable']})"


def _verdict(v) -> str:
    return "-" if not v else v["text"]


def _deciding(row):
    """The run whose nonlinearities a row reports: the first delay that does not decay,
    else the last that does."""
    return row.get("verdict_unstable") or row.get("verdict_stable")


def _fractions_cell(row) -> str:
    v = _deciding(row)
    if not v:
        return "-"
    f = v["fractions"]
    keys = ("saturation_s", "saturation_m", "contact_loss", "end_stop")
    return " / ".join(f"{100 * f[k]:.0f}" for k in keys)


def _lin_cell(row) -> str:
    if row["linear_d_int"] < 0:
        return f"none (peak loop gain {row['peak_gain']:.2f} < 1)"
    if row["linear_d_int"] == 0:
        return "unstable without delay"
    return (f"{1e3 * row['linear_s']:.1f} ({row['linear_d_real']:.2f} periods, "
            f"{row['omega_radps']:.0f} rad/s)")


def _figure(outdir: Path, tdpa: dict, wave: list[dict], lags: list[dict]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(10, 6.4))
    runs = tdpa["runs"]
    d_ms = 1e3 * tdpa["delay_s"]
    strong = f"{d_ms:g} ms, TDPA, {tdpa['strong_limit_N']:g} N motors"
    for key, style, label in (("no delay", "k-", "no delay"), ("off", "r-", f"{d_ms:g} ms, plain"),
                              ("tdpa", "b-", f"{d_ms:g} ms, TDPA"), ("tdpa, strong motors", "c-", strong)):
        r = runs[key]
        k = slice(None, None, 10)
        ax[0, 0].plot(r.t[k], r.f_s[k], style, lw=0.8, label=label)
        ax[0, 1].plot(r.t[k], 1e3 * r.channel_energy[k], style, lw=0.8, label=label)
    lim = tdpa["limit_N"]
    push = abs(float(np.mean(runs["no delay"].f_m[-10_000:])))
    ax[0, 0].axhline(lim, color="0.4", ls=":", lw=0.8, label=f"{lim:g} N: the motors' force limit")
    ax[0, 0].axhline(push, color="g", ls="--", lw=0.8, label=f"{push:.1f} N: the operator's push")
    ax[0, 0].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("slave force f_s [N]")
    ax[0, 0].set_title(f"(A) steel wall, paper's scheme, {d_ms:g} ms each way", loc="left", fontsize=9)
    ax[0, 0].legend(fontsize=6)
    ax[0, 1].set_yscale("symlog", linthresh=1e-3)  # mJ: TDPA's zero and plain's -100s both show
    ax[0, 1].axhline(0.0, color="0.4", lw=0.6)
    ax[0, 1].set_xlabel("t [s]")
    ax[0, 1].set_ylabel("channel_energy min(W_m, W_s) [mJ], symlog")
    ax[0, 1].set_title("(B) passivity observer (linear within +-1 uJ)", loc="left", fontsize=9)
    ax[0, 1].legend(fontsize=6)
    for sc, mk, col in (("spring", "o", "C0"), ("wall", "s", "C1")):
        rows = [w for w in wave if w["scenario"] == sc]
        d = [1e3 * w["delay_s"] for w in rows]
        ax[1, 0].plot(d, [1e3 * w["drift_m"] for w in rows], "-", color=col, lw=0.8)
        for w, x in zip(rows, d, strict=True):
            ax[1, 0].plot(x, 1e3 * w["drift_m"], mk, ms=5, color=col,
                          mfc=col if w["settled"] else "none")
        ax[1, 0].plot(d, [1e3 * w["predicted_drift_m"] for w in rows], ":", color=col, lw=1.0,
                      label=f"{sc}: F/k_c + D F/b")
        ax[1, 0].plot([], [], mk + "-", color=col, ms=4, label=f"{sc}: x_m - x_s, steady")
        stops = [(x, w) for w, x in zip(rows, d, strict=True) if w["end_stop"]]
        if stops:
            ax[1, 0].plot([x for x, _ in stops], [1e3 * w["drift_m"] for _, w in stops], "x", color="r", ms=9,
                          mew=1.5, label=f"{sc}: ends on the {stops[0][1]['end_stop']}'s end stop")
    ax[1, 0].set_xlabel("one-way delay [ms]")
    ax[1, 0].set_ylabel("position drift x_m - x_s, steady state [mm]")
    ax[1, 0].set_title("(C) wave variables (position-position): drift (open: did not settle)", loc="left",
                       fontsize=9)
    ax[1, 0].legend(fontsize=6)
    for arch in dict.fromkeys(r["architecture"] for r in lags):
        rows = [r for r in lags if r["architecture"] == arch]
        ax[1, 1].plot([1e3 * r["delay_s"] for r in rows], [1e3 * r["excess_s"] for r in rows], "o-", ms=3,
                      label=arch)
    dmax = 1e3 * max(r["delay_s"] for r in lags)
    ax[1, 1].plot([0, dmax], [0, dmax], "k:", lw=0.8, label="lag = delay")
    ax[1, 1].set_xlabel("one-way delay [ms]")
    ax[1, 1].set_ylabel("slave lag less the delay-free lag [ms]")
    ax[1, 1].set_title("(D) free drag: how far the slave trails", loc="left", fontsize=9)
    ax[1, 1].legend(fontsize=7)
    fig.tight_layout()
    path = outdir / PNG
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def section(cfg, outdir) -> tuple[dict, str]:
    """Run the delay analyses (core.analysis.delay_analysis), draw ``delay_passivity.png`` into
    ``outdir`` and return (results as a JSON-ready dict, the markdown section)."""
    import core
    from core.analysis import delay_analysis as DA

    t0 = time.perf_counter()
    quick = bool(cfg.get("quick", False)) if hasattr(cfg, "get") else False
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    rows = DA.ROWS[:1] + DA.ROWS[3:4] if quick else DA.ROWS
    t1 = time.perf_counter()
    table = DA.critical_delay_table(rows=rows, cap_s=10.0 if quick else 60.0)
    table_s = time.perf_counter() - t1
    lags = DA.lag_table(delays=(0.0, 0.02, 0.05) if quick else (0.0, 0.005, 0.02, 0.05, 0.1),
                        architectures=("acceleration", "force-position") if quick else None)
    tdpa = DA.passivity_runs(duration=3.0 if quick else 8.0)
    tdpa_all = DA.tdpa_table(architectures=("acceleration",) if quick else None,
                             duration=3.0 if quick else 8.0)
    t1 = time.perf_counter()
    wave = DA.wave_sweep(delays=(0.0, 0.1, 0.3) if quick else (0.0, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5),
                         cap_s=10.0 if quick else 60.0)
    wave_s = time.perf_counter() - t1
    png = _figure(outdir, tdpa, wave, lags)
    fig = {k: v for k, v in tdpa.items() if k != "runs"}
    res = {"critical_delays": table, "lags": lags, "tdpa": fig, "tdpa_all": tdpa_all, "wave": wave,
           "png": png, "state_bytes": core.records.STATE_BYTES, "runtime_s": time.perf_counter() - t0,
           "critical_delays_runtime_s": table_s, "wave_runtime_s": wave_s}
    return res, markdown(res)


def _disagree(r, tol_periods: int = 3) -> bool:
    lin, nl = r["linear_d_int"], r["nonlinear_unstable"]
    if (lin < 0) != (nl < 0):  # one finds a critical delay, the other none
        return True
    return lin >= 0 and abs(lin - nl) > max(tol_periods, 0.1 * max(lin, nl))


def _name(r) -> str:
    return f"{r['architecture']} {r['force_control']} on the {r['scenario']}"


def _causes(v, at_least: float = 0.01) -> str:
    """The nonlinearities active in run v (fraction of its second half above at_least),
    largest first, in words with their share."""
    from core.analysis.delay_analysis import NONLINEARITIES

    f = v["fractions"]
    on = sorted(((f[k], what) for k, what in NONLINEARITIES if f[k] > at_least), reverse=True)
    return ", ".join(f"{what} ({100 * x:.0f} % of the samples)" for x, what in on)


def disagreements(rows) -> list[str]:
    """A paragraph naming every row where the linear and nonlinear critical delays differ
    by more than 3 periods or 10 % (or one finds none), with the nonlinearity the runs
    show there: the fractions of the samples at an actuator's force limit, without
    contact, on an end stop (:func:`core.analysis.delay_analysis.nonlinearity_fractions`)."""
    bad = [r for r in rows if _disagree(r)]
    if not bad:
        return ["The linearised and the nonlinear critical delays agree within 3 periods or 10 % "
                "in every row.", ""]
    parts = []
    for r in bad:
        name = _name(r)
        if r["linear_d_int"] < 0:
            head = (f"{name}: the linearised loop is stable for every delay (peak loop gain "
                    f"{r['peak_gain']:.2f}), the simulation does not settle from "
                    f"{1e3 * r['nonlinear_s']:.1f} ms")
        elif r["nonlinear_unstable"] < 0:
            head = (f"{name}: the linearised loop goes unstable at {1e3 * r['linear_s']:.1f} ms, "
                    f"the simulation settles up to {1e3 * r['max_delay_s']:.0f} ms")
        else:
            ratio = r["nonlinear_unstable"] / max(1, r["linear_d_int"])
            head = (f"{name}: linearised {1e3 * r['linear_s']:.1f} ms, simulated "
                    f"{1e3 * r['nonlinear_s']:.1f} ms ({ratio:.1f}x)")
        # the run that shows the cause: where the simulation leaves the linear prediction
        v = r.get("verdict_unstable") if r["nonlinear_unstable"] >= 0 and (
            r["linear_d_int"] < 0 or r["nonlinear_unstable"] < r["linear_d_int"]) else (
            r.get("verdict_at_linear") or r.get("verdict_stable"))
        cause = _causes(v) if v else ""
        at = f"at {1e3 * v['d'] * r['T_s']:.1f} ms the run {v['text']}" if v else ""
        parts.append(f"{head}; {at}" + (f", with {cause}" if cause else
                                       ", with no actuator at its limit, no contact loss and no end "
                                       "stop in 1 % of the samples (the encoder's quantisation and the "
                                       "linearisation's small-signal assumption remain)"))
    return ["**Where the two disagree** (more than 3 periods or 10 %): " + "; ".join(parts) + ".", ""]


def user_sees(rows) -> str:
    """What a user of the live app meets at the delay where each row stops being stable,
    from the runs (every number from ``rows``)."""
    lc = [r for r in rows if r["nonlinear_unstable"] > 0 and r["verdict_unstable"]
          and r["verdict_unstable"]["outcome"] == "limit cycle"]
    gr = [r for r in rows if r["nonlinear_unstable"] > 0 and r["verdict_unstable"]
          and r["verdict_unstable"]["outcome"] == "grows"]
    zero = [r for r in rows if r["nonlinear_unstable"] == 0]
    ok = [r for r in rows if r["nonlinear_unstable"] < 0]
    slow = [r for r in ok if r["verdict_stable"] and not r["verdict_stable"]["settled"]]
    out = []
    if lc:
        out.append("a contact that keeps ringing at a steady amplitude once the delay reaches the simulated "
                   "critical delay (" + "; ".join(
                       f"{_name(r)}: {r['verdict_unstable']['amplitude_N']:.2g} N from "
                       f"{1e3 * r['nonlinear_s']:.1f} ms" for r in lc) + ")")
    if gr:
        out.append("a contact whose oscillation grows until the guard stops it (" + "; ".join(
            f"{_name(r)} from {1e3 * r['nonlinear_s']:.1f} ms" for r in gr) + ")")
    if zero:
        out.append("a contact that does not settle even without delay (" + "; ".join(_name(r) for r in zero)
                   + ")")
    if ok:
        out.append("a tapped contact that settles back at every delay the channel holds (" + "; ".join(
            _name(r) for r in ok) + ")" + (
            ", though slowly: " + "; ".join(f"{_name(r)} still {r['verdict_stable']['text']}" for r in slow)
            if slow else ""))
    return "What a user of the live app will see: " + "; ".join(out) + "."


def wave_text(wave) -> str:
    """The wave-variable paragraph from the sweep's rows (every number from them)."""
    worst = min(w["min_wave_energy_J"] for w in wave)
    L = [f"The wave channel's energy sum T (F_m v_m - F_s v_sd) never goes below {worst:.3g} J at any "
         "delay: it stores, never creates, energy. The price is the drift (figure C): the slave tracks "
         "the integral of the velocity waves, so with a force held the positions part by the servo's "
         "stretch plus what the waves in flight carry."]
    free = [w for w in wave if w["settled"] and not w["end_stop"] and not w["fault"]]
    if free:
        err = max(abs(w["drift_m"] - w["predicted_drift_m"]) for w in free)
        L.append(f"Where the run settles with both devices off their end stops the drift is the prediction "
                 f"within {1e3 * err:.1f} mm ({len(free)} of {len(wave)} runs).")
    for w in wave:
        if w["end_stop"]:
            L.append(f"On the {w['scenario']} at {1e3 * w['delay_s']:g} ms the {w['end_stop']} ends on its "
                     f"end stop: the drift stops at {1e3 * w['drift_m']:.1f} mm where the waves would carry "
                     f"{1e3 * w['predicted_drift_m']:.1f} mm, so that figure is the travel's limit, not the "
                     "waves'.")
    unsettled = [w for w in wave if not w["settled"]]
    if unsettled:
        L.append("Not settled within their runs: " + ", ".join(
            f"{w['scenario']} at {1e3 * w['delay_s']:g} ms ({w['run_s']:.0f} s)" for w in unsettled) + ".")
    return " ".join(L)


def markdown(R: dict) -> str:
    """The section's markdown from its results (every number from ``R``)."""
    import core

    T = core.SimParams().T_s
    L = ["## Communication delay, architectures and passivity", "",
         "The link between the sides (core.physics.channel): a one-way delay in each direction, optional "
         "jitter and loss, inside the fused kernel (a ring buffer of "
         f"{R['critical_delays'][0]['max_delay_s']:g} s of packets in the "
         f"state record, {R['state_bytes'] / 1024:.0f} KiB). Architectures: core.physics.architectures; "
         "passivity: core.physics.passivity; analysis: core.analysis.delay_analysis.", "",
         "### Critical delay of a contact, linearised vs nonlinear", "",
         "One-way delay (the same each way) at which the contact becomes unstable, passivity off. "
         "*Linear*: the kernel's one period linearised about the equilibrium with the channel broken "
         "(8 packet values in, 8 out) and closed through d periods of shift registers, solved as the "
         "exact characteristic equation det(I - z^-d G(z)) = 0 (no Pade approximation): the delay at "
         "which a root first reaches the unit circle (in periods, and the crossing frequency), checked "
         "by counting the roots outside the circle (argument principle) one period either side. "
         "*Nonlinear*: the full simulator (quantised encoders, saturation, unilateral contact), "
         "settled without delay, then restarted with the delay and a 20 mm/s tap on the slave, run for "
         "several time constants of the slowest mode of the linearised loop closed through that delay "
         f"(at most {R['critical_delays'][0]['cap_s']:g} s), and judged on the envelope of "
         "|f_s - f_s(start)| over windows against the sensors' noise floor: *decays*, *limit cycle* "
         "(a sustained oscillation of amplitude A) or *grows*; only *decays* is stable, and the search "
         "starts at the linear critical delay (last stable / first unstable period in brackets). "
         "Spring: 1000 N/m pressed by the hand; wall: steel 1e5 N/m, operator robot at 5.8 N. The last "
         "column: the share of the samples (second half of the first unstable run, else of the last "
         "stable one) with the slave's / the master's command at its force limit, the environment's "
         "force zero (contact lost), a device past its end stop.", "",
         "| architecture | force control | contact | linear [ms] | nonlinear [ms] | verdict, first unstable "
         "delay | verdict, last stable delay | saturation s / m, contact lost, end stop [%] | verified |",
         "|---|---|---|---|---|---|---|---|---|"]
    for r in R["critical_delays"]:
        L.append(f"| {r['architecture']} | {r['force_control']} | {r['scenario']} | {_lin_cell(r)} | "
                 f"{_nl_cell(r)} | {_verdict(r['verdict_unstable'])} | {_verdict(r['verdict_stable'])} | "
                 f"{_fractions_cell(r)} | {'yes' if r['verified'] else 'NO'} |")
    L += ["", "A loop gain below 1 at every frequency means no delay can destabilise the "
          f"linearised contact; the nonlinear runs then go up to the buffer's "
          f"{1e3 * R['critical_delays'][0]['max_delay_s']:.0f} ms. *Verified*: the linear "
          "result's root count checks out (it says nothing about the nonlinear column). "
          f"The table's runs took {R.get('critical_delays_runtime_s', math.nan):.0f} s.", ""]
    L += disagreements(R["critical_delays"])
    L += [user_sees(R["critical_delays"]), ""]
    tp = R["tdpa"]
    f = tp["figures"]
    d_ms = 1e3 * tp["delay_s"]
    cols = ("no delay", "off", "tdpa", "tdpa, strong motors")
    L += [f"### TDPA at {d_ms:g} ms on the steel wall", "",
          f"At {d_ms:g} ms each way the paper's scheme rings against the wall (figure A); its "
          "passivity observer shows the energy it generates (figure B). With `passivity=\"tdpa\"` "
          "each side observes, at its motor, W = (input energy of the other side, as received) - "
          "(energy its motor gave out) + (what its controller dissipated), and while W < 0 a damper "
          "alpha = -W / (T v^2) in series with the motor force takes the deficit out in the same "
          "period (Hannaford and Ryu 2002; Ryu, Artigas and Preusche 2010; core.physics.passivity). "
          f"Runs of {tp['duration_s']:g} s, figures over the last second, with Table I's "
          f"{tp['limit_N']:g} N motors and with {tp['strong_limit_N']:g} N ones:", "",
          f"| | no delay | plain | TDPA | TDPA, {tp['strong_limit_N']:g} N motors |", "|---|---|---|---|---|"]
    rows = (("slave force spread, std [N]", "std_f_s_N", "{:.3f}", 1.0),
            ("lowest observer reading [J]", "min_channel_energy_J", "{:.3g}", 1.0),
            ("observer below zero after the first contact [%]", "below_zero_pct", "{:.1f}", 1.0),
            ("slave's command at its force limit [% of the last s]", "slave_at_limit_pct", "{:.1f}", 1.0),
            ("force tracking error abs(mean(f_m + f_s)) [N]", "force_error_N", "{:.3f}", 1.0),
            ("force tracking error [% of the operator's]", "force_error_pct", "{:.1f}", 1.0),
            ("position error x_m - x_s [mm]", "position_error_m", "{:.3f}", 1e3))
    for label, key, fmt, scale in rows:
        cells = " | ".join(fmt.format(scale * f[k][key]) for k in cols)
        L.append(f"| {label} | {cells} |")
    t1, t2 = f["tdpa"], f["tdpa, strong motors"]
    low = min(t1["min_channel_energy_J"], t2["min_channel_energy_J"])
    L += ["", f"With TDPA the observers never read below {low:.2g} J "
          f"(round-off) and are below zero in {max(t1['below_zero_pct'], t2['below_zero_pct']):.1f} % of the "
          "samples at most: the periods where the motor's force limit or a device at rest leaves part "
          "of a deficit to the next. The slave's command is at its limit in "
          f"{max(t1['slave_at_limit_pct'], t2['slave_at_limit_pct']):.1f} % of the last second. The ringing "
          f"falls from {f['off']['std_f_s_N']:.2f} N to a ripple of {t1['std_f_s_N']:.2f} N: the controller "
          "cancels the motor's push in the periods where a side would give out energy it has not "
          "received. The price is transparency: a side can give back only what the other took in, so "
          "the master, carried ahead of the slave by the delayed impact, comes back only slowly, and "
          f"over the last second the force tracking error is {t1['force_error_pct']:.0f} % "
          f"({t2['force_error_pct']:.0f} % with the {tp['strong_limit_N']:g} N motors; the delay-free loop "
          f"{f['no delay']['force_error_pct']:.2g} %).", "",
          "The delay-free loop's observer reads below zero too "
          f"({f['no delay']['min_channel_energy_J']:.2g} J, in "
          f"{f['no delay']['below_zero_pct']:.0f} % of the "
          "samples after the first contact): at its motors the paper's scheme gives out more energy than "
          "it takes in even without delay, though it is stable, so TDPA acts on it at zero delay too.", ""]
    d_all = 1e3 * R["tdpa_all"][0]["delay_s"]
    L += [f"Every architecture TDPA applies to, at {d_all:g} ms each way (last second):", "",
          "| architecture | contact | lowest observer reading [J] | below zero [%] | slave at its limit [%] "
          "| f_s spread [N] | force error [N] |", "|---|---|---|---|---|---|---|"]
    for t in R["tdpa_all"]:
        L.append(f"| {t['architecture']} | {t['scenario']} | {t['min_channel_energy_J']:.2g} | "
                 f"{t['below_zero_pct']:.1f} | {t['slave_at_limit_pct']:.1f} | "
                 f"{t['std_f_s_N']:.3f} | {t['force_error_N']:.3f} |")
    from core.physics.architectures import ARCHITECTURES, TDPA_ARCHITECTURES

    left = [a for a in ARCHITECTURES if a not in TDPA_ARCHITECTURES]
    L += ["", f"{', '.join(left)} is refused with TDPA: its master only shows the slave's force, zero "
          "in free motion, so no energy enters at the master's motor, and a passive controller could "
          "never let the slave's servo move it.", "",
          "### Wave variables (position-position): passive for any constant delay, with drift", "",
          "Each run goes on until its drift and forces change by less than 0.1 mm and 0.01 N from one "
          "window (1 s, or a round trip) to the next. Predicted drift: F/k_c + D F/b (the slave servo's "
          "stretch and the waves in flight; F the operator's force, k_c the servo stiffness, D the one-way "
          "delay plus the period wave mode adds, b the wave impedance).", "",
          "| contact | delay [ms] | lowest wave-channel energy [J] | drift x_m - x_s [mm] | predicted [mm] | "
          "force error [N] | steady after [s] | end stop | fault |", "|---|---|---|---|---|---|---|---|---|"]
    for w in R["wave"]:
        steady = f"{w['run_s']:.0f}" if w["settled"] else f"not within {w['run_s']:.0f}"
        L.append(f"| {w['scenario']} | {1e3 * w['delay_s']:g} | {w['min_wave_energy_J']:.3g} | "
                 f"{1e3 * w['drift_m']:.2f} | {1e3 * w['predicted_drift_m']:.2f} | "
                 f"{w['force_error_N']:.3f} | "
                 f"{steady} | {w['end_stop'] or 'no'} | {w['fault'] or 'none'} |")
    L += ["", wave_text(R["wave"]), "",
          "### Free drag: how far the slave trails", "",
          "| architecture | delay [ms] | lag [ms] | lag less the delay-free lag [ms] |", "|---|---|---|---|"]
    for r in R["lags"]:
        L.append(f"| {r['architecture']} | {1e3 * r['delay_s']:g} | {1e3 * r['lag_s']:.2f} | "
                 f"{1e3 * r['excess_s']:.2f} |")
    fp = [r for r in R["lags"] if r["architecture"] == "force-position" and r["delay_s"] > 0]
    worst_fp = max(abs(r["excess_s"] - r["delay_s"]) for r in fp) if fp else math.nan
    L += ["", "Cross-correlation of the velocities. With force-position the slave follows only what "
          "it receives of the master, so it trails by exactly the delay plus the servo's own lag "
          f"(within {1e3 * worst_fp:.3f} ms, one control period being {1e3 * T:g} ms). Where the "
          "master is also pulled by the delayed slave the master's own motion changes with the delay: "
          "position-position trails by a little less than the delay; in acceleration and four-channel, "
          "whose force channel carries the operator's push to the slave, master and slave move together "
          "for delays short against the drag (lag about 0), and at long delays the drag becomes a train "
          "of echoes one delay apart, so the correlation peaks one delay away on either side "
          "(four-channel's slave appears to lead; figure D).", "",
          f"![delay and passivity]({R['png']})", ""]
    return "\n".join(L)


def main(argv=None) -> int:
    """`python -m app.reports.delay --out DIR`: the delay section on its own."""
    from .section import run_section_alone


    return run_section_alone(section, "delay", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
