"""The delay section of ``yanksim reproduce``: communication delay, the four
architectures, TDPA and wave variables (issue 12). Figures and markdown only; the
numbers come from core.delay_analysis.

    json_dict, markdown = section(cfg, outdir)

``cfg`` is the reproduction's configuration (a mapping; ``cfg.get("quick")`` selects
short runs); ``outdir`` receives ``delay_passivity.png``. ``yanksim reproduce`` runs it as its
last section (results.json's ``delay``, results.md's section of the same name). Run
alone with ``python -m app.report_delay --out DIR [--quick]`` (writes ``delay.md``,
``delay.json`` and the figure there).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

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
    for key, style, label in (("no delay", "k-", "no delay"), ("off", "r-", f"{d_ms:g} ms, plain"),
                              ("tdpa", "b-", f"{d_ms:g} ms, TDPA")):
        r = runs[key]
        k = slice(None, None, 10)
        ax[0, 0].plot(r.t[k], r.f_s[k], style, lw=0.8, label=label)
        ax[0, 1].plot(r.t[k], 1e3 * r.channel_energy[k], style, lw=0.8, label=label)
    ax[0, 0].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("slave force f_s [N]")
    ax[0, 0].set_title(f"(A) steel wall, paper's scheme, {d_ms:g} ms each way", loc="left", fontsize=9)
    ax[0, 0].legend(fontsize=7)
    ax[0, 1].axhline(-1e3 * tdpa["tolerance_J"], color="b", ls=":", lw=0.8, label="TDPA tolerance")
    ax[0, 1].set_xlabel("t [s]")
    ax[0, 1].set_ylabel("channel_energy min(W_m, W_s) [mJ]")
    ax[0, 1].set_ylim(bottom=max(-150.0, ax[0, 1].get_ylim()[0]))
    ax[0, 1].set_title("(B) passivity observer", loc="left", fontsize=9)
    ax[0, 1].legend(fontsize=7)
    for sc, mk in (("spring", "o-"), ("wall", "s-")):
        rows = [w for w in wave if w["scenario"] == sc]
        ax[1, 0].plot([1e3 * w["delay_s"] for w in rows], [1e3 * w["drift_m"] for w in rows], mk, ms=4,
                      label=f"{sc}: x_m - x_s")
    ax[1, 0].set_xlabel("one-way delay [ms]")
    ax[1, 0].set_ylabel("position drift, end of run [mm]")
    ax[1, 0].set_title("(C) wave variables (position-position): drift", loc="left", fontsize=9)
    ax[1, 0].legend(fontsize=7)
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
    """Run the delay analyses (core.delay_analysis), draw ``delay_passivity.png`` into
    ``outdir`` and return (results as a JSON-ready dict, the markdown section)."""
    import core
    from core import delay_analysis as DA

    t0 = time.perf_counter()
    quick = bool(cfg.get("quick", False)) if hasattr(cfg, "get") else False
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    rows = DA.ROWS[:1] + DA.ROWS[3:4] if quick else DA.ROWS
    table = DA.critical_delay_table(rows=rows)
    lags = DA.lag_table(delays=(0.0, 0.02, 0.05) if quick else (0.0, 0.005, 0.02, 0.05, 0.1),
                        architectures=("acceleration", "force-position") if quick else None)
    tdpa = DA.passivity_runs(duration=2.0 if quick else 4.0)
    tdpa_all = DA.tdpa_table(architectures=("acceleration",) if quick else None,
                             duration=2.0 if quick else 4.0)
    wave = DA.wave_sweep(delays=(0.0, 0.1, 0.3) if quick else (0.0, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5),
                         duration=2.0 if quick else 4.0)
    png = _figure(outdir, tdpa, wave, lags)
    fig = {k: v for k, v in tdpa.items() if k != "runs"}
    res = {"critical_delays": table, "lags": lags, "tdpa": fig, "tdpa_all": tdpa_all, "wave": wave,
           "png": png, "state_bytes": core.records.STATE_BYTES, "runtime_s": time.perf_counter() - t0}
    return res, markdown(res)


def _disagree(r, tol_periods: int = 3) -> bool:
    lin, nl = r["linear_d_int"], r["nonlinear_unstable"]
    if (lin < 0) != (nl < 0):  # one finds a critical delay, the other none
        return True
    return lin >= 0 and abs(lin - nl) > max(tol_periods, 0.1 * max(lin, nl))


def disagreements(rows) -> list[str]:
    """A paragraph naming every row where the linear and nonlinear critical delays differ
    by more than 3 periods or 10 % (or one finds none), with what the data say of it."""
    bad = [r for r in rows if _disagree(r)]
    if not bad:
        return ["The linearised and the nonlinear critical delays agree within 3 periods or 10 % "
                "in every row.", ""]
    parts = []
    for r in bad:
        name = f"{r['architecture']} {r['force_control']} on the {r['scenario']}"
        if r["linear_d_int"] < 0:
            parts.append(f"{name}: the linearised loop is stable for every delay (peak loop gain "
                         f"{r['peak_gain']:.2f}, {100 * (1 - r['peak_gain']):.0f} % short of 1), the "
                         f"simulation goes unstable at {1e3 * r['nonlinear_s']:.1f} ms")
        elif r["nonlinear_unstable"] < 0:
            parts.append(f"{name}: the linearised loop goes unstable at {1e3 * r['linear_s']:.1f} ms, "
                         f"the simulation stays stable to {1e3 * r['max_delay_s']:.0f} ms")
        else:
            ratio = r["nonlinear_unstable"] / max(1, r["linear_d_int"])
            parts.append(f"{name}: linearised {1e3 * r['linear_s']:.1f} ms, simulated "
                         f"{1e3 * r['nonlinear_s']:.1f} ms ({ratio:.1f}x)")
    return ["**Where the two disagree** (more than 3 periods or 10 %): " + "; ".join(parts) + ". "
            "The linearisation is about the resting contact and leaves out what the tapped "
            "simulation meets: the encoder's quantisation, the actuators' saturation and the contact's "
            "one-sidedness (a slave that leaves the surface). Which of them decides each of these rows "
            "has not been established; for the live app, the simulated column is the one that "
            "describes what a user will see.", ""]


def markdown(R: dict) -> str:
    """The section's markdown from its results (every number from ``R``)."""
    import core

    T = core.SimParams().T_s
    L = ["## Communication delay, architectures and passivity", "",
         "The link between the sides (core.channel): a one-way delay in each direction, optional "
         "jitter and loss, inside the fused kernel (a ring buffer of "
         f"{R['critical_delays'][0]['max_delay_s']:g} s of packets in the "
         f"state record, {R['state_bytes'] / 1024:.0f} KiB). Architectures: core.architectures; "
         "passivity: core.passivity; analysis: core.delay_analysis.", "",
         "### Critical delay of a contact, linearised vs nonlinear", "",
         "One-way delay (the same each way) at which the contact becomes unstable, passivity off. "
         "*Linear*: the kernel's one period linearised about the equilibrium with the channel broken "
         "(8 packet values in, 8 out) and closed through d periods of shift registers, solved as the "
         "exact characteristic equation det(I - z^-d G(z)) = 0 (no Pade approximation): the delay at "
         "which a root first reaches the unit circle (in periods, and the crossing frequency), checked "
         "by counting the roots outside the circle (argument principle) one period either side. "
         "*Nonlinear*: the full simulator (quantised encoders, saturation, unilateral contact), "
         "settled without delay, then restarted with the delay and a 20 mm/s tap on the slave; "
         "unstable if the slave force's deviation does not decay (last stable / first unstable "
         "period in brackets). Spring: 1000 N/m pressed by the hand; wall: steel 1e5 N/m, operator "
         "robot at 5.8 N.", "",
         "| architecture | force control | contact | linear [ms] | nonlinear [ms] | verified |",
         "|---|---|---|---|---|---|"]
    for r in R["critical_delays"]:
        L.append(f"| {r['architecture']} | {r['force_control']} | {r['scenario']} | {_lin_cell(r)} | "
                 f"{_nl_cell(r)} | {'yes' if r['verified'] else 'NO'} |")
    L += ["", "A loop gain below 1 at every frequency means no delay can destabilise the "
          f"linearised contact; the nonlinear runs then go up to the buffer's "
          f"{1e3 * R['critical_delays'][0]['max_delay_s']:.0f} ms. *Verified*: the linear "
          "result's root count checks out (it says nothing about the nonlinear column).", ""]
    L += disagreements(R["critical_delays"])
    tp = R["tdpa"]
    f = tp["figures"]
    d_ms = 1e3 * tp["delay_s"]
    L += [f"### TDPA at {d_ms:g} ms on the steel wall", "",
          f"At {d_ms:g} ms each way the paper's scheme rings against the wall (figure A); its "
          "passivity observer shows the energy it generates (figure B). With `passivity=\"tdpa\"` "
          "each side's observer W = (energy the other side took in, as delayed) - (energy given out "
          "here) is kept up by a variable damper that stops motion against the external force while "
          "W < 0. Last second of each run:", "",
          "| | no delay | plain | TDPA |", "|---|---|---|---|"]
    rows = (("slave force spread, std [N]", "std_f_s_N", "{:.3f}"),
            ("lowest observer reading [mJ]", "min_channel_energy_J", "{:.3f}"),
            ("force tracking error abs(mean(f_m + f_s)) [N]", "force_error_N", "{:.3f}"),
            ("force tracking error [% of the operator's]", "force_error_pct", "{:.1f}"),
            ("position error x_m - x_s [mm]", "position_error_m", "{:.3f}"))
    for label, key, fmt in rows:
        scale = 1e3 if key in ("min_channel_energy_J", "position_error_m") else 1.0
        cells = " | ".join(fmt.format(scale * f[k][key]) for k in ("no delay", "off", "tdpa"))
        L.append(f"| {label} | {cells} |")
    L += ["", f"The observers never read below {1e3 * f['tdpa']['min_channel_energy_J']:.2f} mJ "
          f"(tolerance {1e3 * tp['tolerance_J']:g} mJ: the outflow of the period or two the damper "
          "needs to reach the port). The price: the damper holds the master where the delayed impact "
          "left it, ahead of the slave, so the slave keeps pressing harder than the operator feels: "
          f"a force tracking error of {f['tdpa']['force_error_pct']:.0f} % (the plain delay-free loop: "
          f"{f['no delay']['force_error_pct']:.3g} %). TDPA removes the oscillation, not the delay's "
          "cost in transparency.", ""]
    d_all = 1e3 * R["tdpa_all"][0]["delay_s"]
    L += [f"Every architecture with TDPA at {d_all:g} ms each way (last second):", "",
          "| architecture | contact | lowest observer reading [mJ] | f_s spread [N] | force error [N] |",
          "|---|---|---|---|---|"]
    for t in R["tdpa_all"]:
        L.append(f"| {t['architecture']} | {t['scenario']} | {1e3 * t['min_channel_energy_J']:.2f} | "
                 f"{t['std_f_s_N']:.3f} | {t['force_error_N']:.3f} |")
    L += ["", "The observers hold within the tolerance except for force-position against the wall: "
          "its force-display master, flung by the stiff operator robot, moves faster than its RFOB "
          "estimate follows, and the observer (which measures the ports through those estimates) "
          "lags the truth by that much.", "",
          "### Wave variables (position-position): passive for any constant delay, with drift", "",
          "| contact | delay [ms] | lowest wave-channel energy [J] | drift x_m - x_s [mm] | "
          "force error [N] | fault |", "|---|---|---|---|---|---|"]
    for w in R["wave"]:
        L.append(f"| {w['scenario']} | {1e3 * w['delay_s']:g} | {w['min_wave_energy_J']:.3g} | "
                 f"{1e3 * w['drift_m']:.2f} | {w['force_error_N']:.3f} | {w['fault'] or 'none'} |")
    worst = min(w["min_wave_energy_J"] for w in R["wave"])
    L += ["", f"The wave channel's energy sum T (F_m v_m - F_s v_sd) never goes below {worst:.3g} J "
          "(zero up to rounding) at any delay: it stores, never creates, energy. The price is the "
          "drift (figure C): the slave tracks the integral of the velocity waves, so the positions "
          "part by what the waves in flight carried during the transients, more the longer the delay "
          "(the position-position coupling's own stretch is the delay-free value).", "",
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
    """`python -m app.report_delay --out DIR`: the delay section on its own."""
    from .reproduce import run_section_alone  # (reproduce imports this module: not at the top)

    return run_section_alone(section, "delay", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
