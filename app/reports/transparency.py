"""The transparency section of ``yanksim reproduce`` (issue 13): the transmitted
impedance of core.transparency against the nonlinear simulation, and the Z-width atlas
of core.analysis.zwidth. Figures and markdown only; the numbers come from core.

    json_dict, markdown = section(cfg, outdir)

``cfg`` is the reproduction's configuration (a mapping; ``cfg.get("quick")`` selects a
coarse atlas); ``outdir`` receives ``transparency_bode.png`` and ``zwidth_atlas.png``.
Run alone with ``python -m app.reports.transparency --out DIR [--quick]``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

BODE_PNG = "transparency_bode.png"
ATLAS_PNG = "zwidth_atlas.png"
CHECK_DELAY_S = 0.001  # the non-zero delay of the agreement check
CHECK_WALL = {"wall_stiffness_Npm": 2000.0, "wall_damping_Nspm": 20.0}
ATLAS_DELAYS_S = (0.0, 0.002, 0.005, 0.01)
ENCODER_COUNTS_MIN = 1.0  # "above the encoder's resolution": an amplitude of at least one count
DENSE_HZ = np.geomspace(0.5, 100.0, 100)  # the model's curve in the figure


def _f(v):
    return None if v is None or not math.isfinite(v) else float(v)


def agreement_rows(params=None) -> list[dict]:
    """Per architecture and delay (0, CHECK_DELAY_S): core.transparency against the
    nonlinear measurement (core.analysis.impedance_measurement) on a 2000 N/m, 20 N s/m wall."""
    import core
    from core.analysis.impedance_measurement import measure
    from core.analysis.transparency import transparency, two_port

    base = (params or core.SimParams()).replace(**CHECK_WALL)
    rows = []
    for arch in core.ARCHITECTURES:
        for d in (0.0, CHECK_DELAY_S):
            p = base.replace(architecture=arch, delay_s=d)
            m = measure(p, "wall")
            port = two_port(p)
            tr = transparency(p, m.frequencies_hz, "wall", port=port)
            dense = transparency(p, DENSE_HZ, "wall", port=port)  # the model's curve, for the figure
            ratio = m.Z_t / tr.Z_t
            above = m.counts >= ENCODER_COUNTS_MIN
            db = np.abs(20 * np.log10(np.abs(ratio)))
            deg = np.abs(np.degrees(np.angle(ratio)))
            rows.append({
                "architecture": arch, "delay_s": d, "frequencies_hz": m.frequencies_hz.tolist(),
                "model_db": tr.magnitude_db().tolist(), "model_deg": tr.phase_deg().tolist(),
                "measured_db": (20 * np.log10(np.abs(m.Z_t))).tolist(),
                "measured_deg": np.degrees(np.angle(m.Z_t)).tolist(),
                "Z_e_db": tr.magnitude_db("Z_e").tolist(),
                "dense_hz": DENSE_HZ.tolist(), "dense_db": dense.magnitude_db().tolist(),
                "dense_deg": dense.phase_deg().tolist(), "dense_Z_e_db": dense.magnitude_db("Z_e").tolist(),
                "counts": m.counts.tolist(), "above": above.tolist(), "n_above": int(np.sum(above)),
                "max_db": _f(float(np.max(db[above]))) if above.any() else None,
                "max_deg": _f(float(np.max(deg[above]))) if above.any() else None,
                "ok": bool(tr.ok), "fault": m.fault, "contact_lost": m.contact_lost,
                "residual": tr.residual, "accel_cutoff_radps": _f(tr.accel_cutoff_radps)})
    return rows


def _intervals(points, delay_s):
    """Runs of consecutive grid stiffnesses stable at delay_s: [(lo, hi)]; a NaN point
    (unverified) breaks a run and is listed as None."""
    out, run = [], None
    for p in points:
        v = p["delay_s"]
        if v is None or (isinstance(v, float) and math.isnan(v)):
            if run:
                out.append(run)
            out.append(None)
            run = None
        elif v > delay_s:
            run = (run[0], p["k_Npm"]) if run else (p["k_Npm"], p["k_Npm"])
        else:
            if run:
                out.append(run)
            run = None
    if run:
        out.append(run)
    return out


def _k(k: float) -> str:
    from ..prose import fmt_k


    return fmt_k(k)


def _range_cell(points, delay_s) -> str:
    iv = _intervals(points, delay_s)
    if not iv:
        return "none"
    return ", ".join("?" if r is None else (_k(r[0]) if r[0] == r[1] else f"{_k(r[0])}-{_k(r[1])}")
                     for r in iv)


def _bode_figure(outdir: Path, rows) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 4, figsize=(13, 5.6), sharex=True)
    archs = list(dict.fromkeys(r["architecture"] for r in rows))
    for j, arch in enumerate(archs):
        for r in (r for r in rows if r["architecture"] == arch):
            f = np.array(r["frequencies_hz"])
            ls, c = ("-", "C0") if r["delay_s"] == 0 else ("--", "C3")
            lab = f"{1e3 * r['delay_s']:g} ms"
            fd = np.array(r["dense_hz"])
            ax[0, j].semilogx(fd, r["dense_db"], ls, color=c, label=f"core.transparency, {lab}")
            ax[0, j].semilogx(f, r["measured_db"], "o", color=c, mfc="none", label=f"simulation, {lab}")
            ax[1, j].semilogx(fd, r["dense_deg"], ls, color=c)
            ax[1, j].semilogx(f, r["measured_deg"], "o", color=c, mfc="none")
        z = next(r for r in rows if r["architecture"] == arch)
        ax[0, j].semilogx(z["dense_hz"], z["dense_Z_e_db"], "k:", label="Z_e (wall)")
        ax[0, j].set_title(arch)
        ax[1, j].set_xlabel("frequency [Hz]")
    ax[0, 0].set_ylabel("|Z_t| [dB re 1 N s/m]")
    ax[1, 0].set_ylabel("phase [deg]")
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outdir / BODE_PNG, dpi=90)
    plt.close(fig)
    return BODE_PNG


def _row_label(r) -> str:
    if r["architecture"] == "acceleration":
        return f"acceleration {r['force_control']}" + (f", filter x{r['filter_scale']:g}"
                                                        if r["force_control"] == "PD" else "")
    return r["architecture"]


def _atlas_figure(outdir: Path, atlas, checks) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    cap = 0.55
    labels = list(dict.fromkeys(_row_label(p) for p in atlas if p["d_Nspm"] == 20.0))
    for i, lab in enumerate(labels):
        pts = [p for p in atlas if _row_label(p) == lab and p["d_Nspm"] == 20.0]
        k = np.array([p["k_Npm"] for p in pts])
        d = np.array([np.nan if p["delay_s"] is None else p["delay_s"] for p in pts], float)
        d = np.where(np.isinf(d), cap, d)
        ax.loglog(k, 1e3 * np.maximum(d, 1e-5), "o-", color=f"C{i}", label=lab)
    for c in checks:
        lab = _row_label(c)
        i = labels.index(lab) if lab in labels else 0
        v = c["nonlinear_delay_s"]
        ax.loglog([c["k_Npm"]], [1e3 * (cap if v is None or not math.isfinite(v) else max(v, 1e-5))], "x",
                  color=f"C{i}", ms=11, mew=2)
    ax.axhline(1e3 * cap, color="grey", lw=0.5)
    ax.set_xlabel("wall stiffness k [N/m] (damping 20 N s/m)")
    ax.set_ylabel("critical one-way delay [ms] (stable below)")
    ax.set_title("Z-width atlas: linear critical delay (lines), nonlinear check points (x);\n"
                 "top line: stable for every delay; bottom: unstable without delay", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(outdir / ATLAS_PNG, dpi=90)
    plt.close(fig)
    return ATLAS_PNG


def section(cfg, outdir) -> tuple[dict, str]:
    """Run the agreement check and the Z-width atlas, draw both figures into ``outdir``
    and return (results as a JSON-ready dict, the markdown section)."""
    from core.analysis import zwidth

    t0 = time.perf_counter()
    quick = bool(cfg.get("quick", False)) if hasattr(cfg, "get") else False
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    rows = agreement_rows()
    ks = (1e2, 1e3, 1e4, 1e5, 1e6) if quick else zwidth.STIFFNESSES_NPM
    arows = zwidth.ROWS[:1] + zwidth.ROWS[3:] if quick else zwidth.ROWS
    atlas = zwidth.atlas(rows=arows, stiffnesses=ks, dampings=(20.0,))
    damp = [] if quick else zwidth.atlas(rows=arows, stiffnesses=(1e5,), dampings=(0.0, 100.0))
    checks = zwidth.check_points()
    res = {"agreement": rows, "atlas": atlas + damp, "checks": checks, "atlas_delays_s": list(ATLAS_DELAYS_S),
           "check_delay_s": CHECK_DELAY_S, "check_wall": CHECK_WALL, "preload_N": zwidth.PRELOAD_N,
           "counts_min": ENCODER_COUNTS_MIN}
    res["png"] = [_bode_figure(outdir, rows), _atlas_figure(outdir, atlas, checks)]
    res["runtime_s"] = time.perf_counter() - t0
    res = json.loads(json.dumps(res, default=float).replace("Infinity", "1e999"))  # plain floats
    return _jsonable(res), markdown(res)


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else None)
    return x


def _delay(v) -> float:
    """A saved delay: a number, "inf" or None (NaN)."""
    if v == "inf":
        return math.inf
    return math.nan if v is None else float(v)


def four_channel_limit(rows, wall) -> list[str]:
    """The paragraph on the four-channel's transparency limit, from its delay-free row: the
    acceleration estimate's cut-off g_a and the frequency below which the model's |Z_t| is
    within 1 dB of |Z_e| on the check wall (core.analysis.transparency.band_edge_hz on the dense
    curve). Nothing for results saved before the row carried g_a."""
    from core.analysis.transparency import band_edge_hz

    r = next((r for r in rows if r["architecture"] == "four-channel" and r["delay_s"] == 0), None)
    if r is None or r.get("accel_cutoff_radps") is None:
        return []
    g = r["accel_cutoff_radps"]
    f = np.array(r["dense_hz"])
    err = np.array(r["dense_db"], float) - np.array(r["dense_Z_e_db"], float)
    edge = band_edge_hz(f, err, 1.0)
    where = (f"below {edge:.3g} Hz" if math.isfinite(edge) else
             f"up to {f[-1]:g} Hz, the whole curve" if math.isinf(edge) else
             f"at no frequency from {f[0]:g} Hz")
    return [f"The four-channel's transparency is limited by its acceleration estimate "
            f"(core.physics.architectures), a lag of g_a = {g:.3g} rad/s ({g / (2 * math.pi):.2g} Hz, "
            f"`channel.accel_cutoff_radps`): the devices' mass is hidden only below g_a, "
            f"Z_t = Z_e + 2 m_n s^2/(s + g_a) without delay, and on this "
            f"{wall['wall_stiffness_Npm']:g} N/m wall |Z_t| is within 1 dB of |Z_e| {where}. A higher g_a "
            "widens that band and narrows the stiffness range the hand holds stably.", ""]


def markdown(R: dict) -> str:
    """The section's markdown from its results (every number from ``R``)."""
    rows = R["agreement"]
    wall = R["check_wall"]
    n_f = len(rows[0]["frequencies_hz"])
    f = rows[0]["frequencies_hz"]
    worst_db = max(r["max_db"] for r in rows)
    worst_deg = max(r["max_deg"] for r in rows)
    L = ["## Transparency: the impedance the operator feels", "",
         "`core.transparency(params, frequencies, environment)` linearises the kernel's control period "
         "(observers, filters, sub-stepped plants, the architecture) with the channel broken and the "
         "external loads of master and slave (`PlantParams.load_N`) as inputs, closes the channel with "
         "z^-d exactly, and gives the admittance, the hybrid matrix H of the two-port [F_h, -V_e] = "
         "H [V_h, F_e] (Lawrence 1993), the transmitted impedance Z_t = h11 - h12 h21 Z_e / (1 + h22 Z_e) "
         "and Llewellyn's absolute-stability criterion per frequency.", "",
         "### Against the nonlinear simulation", "",
         f"The 10 kHz simulation (quantised encoders, unilateral contact, saturation, the channel's "
         f"ring buffer) pressed by a pure force source of {R['preload_N']:g} N against a wall of "
         f"{wall['wall_stiffness_Npm']:g} N/m and {wall['wall_damping_Nspm']:g} N s/m, driven by a "
         f"Schroeder multisine of {n_f} frequencies ({f[0]:g}-{f[-1]:g} Hz, "
         f"{', '.join(f'{v:g}' for v in f)} Hz); Z_t identified from the DFT of the recorded true "
         "operator force `f_op` and the master's encoder position `x_m` (V = jw X), compared with "
         "`core.transparency` at the same frequencies. Frequencies count where the master's amplitude "
         f"is at least {R['counts_min']:g} encoder count.", "",
         "| architecture | delay [ms] | frequencies above the encoder's resolution | max abs error [dB] | "
         "max abs error [deg] | smallest amplitude [counts] |", "|---|---|---|---|---|---|"]
    for r in rows:
        L.append(f"| {r['architecture']} | {1e3 * r['delay_s']:g} | {r['n_above']} of {len(r['counts'])} | "
                 f"{r['max_db']:.2f} | {r['max_deg']:.2f} | {min(r['counts']):.1f} |")
    L += ["", f"Worst over every architecture and both delays: {worst_db:.2f} dB and {worst_deg:.2f} degrees "
          "(tolerance 1 dB, 5 degrees).", ""]
    L += four_channel_limit(rows, wall)
    L += [f"![Z_t model against simulation]({R['png'][0]})", ""]
    # the atlas
    atlas = R["atlas"]
    delays = R["atlas_delays_s"]
    main = [p for p in atlas if p["d_Nspm"] == 20.0]
    ks = sorted({p["k_Npm"] for p in main})
    labels = list(dict.fromkeys(_row_label(p) for p in main))
    L += ["### Z-width atlas", "",
          f"For each architecture and force-control mode (and, for the acceleration scheme in PD, the yank "
          f"filter's bandwidth: Table I's beta, gamma scaled by s, s^2) a wall of stiffness k and "
          f"20 N s/m pressed by a {R['preload_N']:g} N force source (no operator damping): the linear "
          "critical one-way delay (`core.analysis.zwidth`, the exact discrete characteristic equation of "
          "`core.analysis.delay_analysis`). The Z-width at a delay is the set of stiffnesses whose "
          "critical delay "
          f"lies above it; grid {', '.join(_k(k) for k in ks)} N/m (\"?\": a point whose root count "
          "could not be verified).", "",
          "| row | " + " | ".join(f"stable k at {1e3 * d:g} ms [N/m]" for d in delays) + " |",
          "|---|" + "---|" * len(delays)]
    for lab in labels:
        pts = sorted((p for p in main if _row_label(p) == lab), key=lambda p: p["k_Npm"])
        pts = [{**p, "delay_s": _delay(p["delay_s"])} for p in pts]
        L.append(f"| {lab} | " + " | ".join(_range_cell(pts, d) for d in delays) + " |")
    damp = [p for p in atlas if p["d_Nspm"] != 20.0]
    if damp:
        L += ["", "Damping at k = 1e5 N/m, critical delay [ms] (inf: every delay; 0: unstable "
              "without delay):",
              "", "| row | " + " | ".join(f"d = {d:g} N s/m" for d in (0.0, 20.0, 100.0)) + " |",
              "|---|---|---|---|"]
        for lab in labels:
            cells = []
            for d in (0.0, 20.0, 100.0):
                p = next((p for p in atlas if _row_label(p) == lab and p["d_Nspm"] == d
                          and p["k_Npm"] == 1e5), None)
                v = math.nan if p is None else _delay(p["delay_s"])
                cells.append("?" if math.isnan(v) else ("inf" if math.isinf(v) else f"{1e3 * v:.2f}"))
            L.append(f"| {lab} | " + " | ".join(cells) + " |")
    L += ["", "Nonlinear check points (the full simulation settled, then restarted with the delay and a "
          "20 mm/s tap on the slave; last stable / first unstable delay in periods):", "",
          "| row | k [N/m] | linear critical delay [ms] | nonlinear: first unstable [ms] "
          "(stable/unstable periods) |",
          "|---|---|---|---|"]
    for c in R["checks"]:
        lin = _delay(c["linear_delay_s"])
        L.append(f"| {_row_label(c)} | {_k(c['k_Npm'])} | {1e3 * lin:.2f} | "
                 f"{1e3 * _delay(c['nonlinear_delay_s']):.1f} "
                 f"({c['nonlinear_stable']}/{c['nonlinear_unstable']}) |")
    L += ["", f"![Z-width atlas]({R['png'][1]})", ""]
    return "\n".join(L)


def main(argv=None) -> int:
    """`python -m app.reports.transparency --out DIR`: the transparency section on its own."""
    from .section import run_section_alone


    return run_section_alone(section, "transparency", argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    sys.exit(main())
