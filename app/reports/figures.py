"""The figures of ``yanksim reproduce`` (matplotlib, Agg): presentation only, every number
comes computed from core. Each function writes one or two PNGs and returns their names."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from core.analysis.envelope import minmax_envelope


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


def envelope(t, *ys, n=3000):
    """(t, y1, y2, ...) decimated to ~n points by core.analysis.envelope.minmax_envelope, so
    short spikes survive in the figures as in the live charts."""
    td, yd = minmax_envelope(t, np.vstack(ys), max(1, n // 2))
    return (td, *yd)


def fig2(outdir: Path, t, clean, noisy, snr, cutoff) -> str:
    """Fig. 2: RFOB force, the Euler + LP yank and the abg yank against the true yank."""
    from core.paper.motion_control import SNR_WARMUP_S
    from core.physics.filters import euler_lowpass_derivative

    plt = _plt()
    T = t[1] - t[0]
    skip = int(round(SNR_WARMUP_S / T))
    fig, ax = plt.subplots(3, 1, figsize=(6, 5.4), sharex=True)
    sl = slice(skip, min(len(t), skip + int(3.0 / T)))
    ylp = euler_lowpass_derivative(noisy["f_hat"], T, cutoff)
    ax[0].plot(*envelope(t[sl], noisy["f_hat"][sl]), label="RFOB estimate (noisy ref.)")
    ax[0].plot(t[sl], clean["f_env"][sl], "k--", label="true force, noise-free run")
    ax[0].set_ylabel("force [N]")
    ax[1].plot(*envelope(t[sl], ylp[sl]), label=f"Euler + 3rd-order LP, wc = {cutoff:g} rad/s: "
                                                 f"SNR {snr[f'euler_{cutoff:.0f}']:.2f}")
    ax[2].plot(*envelope(t[sl], noisy["yank_abg"][sl]),
               label=f"alpha-beta-gamma (Table I): SNR {snr['abg']:.2f}")
    for a in ax[1:]:
        a.plot(t[sl], clean["yank_true"][sl], "k--", label="true yank, noise-free run")
        a.set_ylabel("yank [N/s]")
    for a, tag in zip(ax, "ABC", strict=True):
        a.legend(loc="upper right", fontsize=7)
        a.set_title(f"({tag})", loc="left", fontsize=8)
    ax[2].set_xlabel("t [s]")
    return _save(fig, outdir / "fig2_yank_snr.png")


def fig5(outdir: Path, runs: dict, summary: dict) -> str:
    """Fig. 5: positions and forces of experiment 1, P and PD (one run each); titles give
    the medians over the shifted walls."""
    plt = _plt()
    fig, ax = plt.subplots(2, 2, figsize=(7.5, 5), sharex=True)
    for j, m in enumerate(("P", "PD")):
        r = runs[m]
        sel = r.t <= 1.5
        a = ax[0, j]
        a.plot(*envelope(r.t[sel], 1e3 * r.x_m[sel]), label="master x_m")
        a.plot(*envelope(r.t[sel], 1e3 * r.x_s[sel]), label="slave x_s")
        a.axhline(30.0, color="k", lw=0.6, ls=":")
        a.set_ylabel("position [mm]")
        a.set_title(f"({'AB'[j]}) {m}: overshoot {summary[m]['overshoot_x_m_pct']['median']:.1f} % "
                    "(median)", loc="left")
        a = ax[1, j]
        a.plot(*envelope(r.t[sel], -r.f_m[sel]), label="-f_m (master, RFOB est.)")
        a.plot(*envelope(r.t[sel], r.f_s[sel]), label="f_s (slave, RFOB est.)")
        a.plot(*envelope(r.t[sel], r.f_env[sel]), lw=0.6, color="k", alpha=0.5, label="f_env (true)")
        a.set_ylim(-5, 30)
        a.set_ylabel("force [N]")
        a.set_xlabel("t [s]")
        a.set_title(f"({'CD'[j]}) {m}: settling {summary[m]['settling_5pct_s']['median']:.2f} s "
                    "(5 %, median)", loc="left")
        for a in ax[:, j]:
            a.legend(fontsize=7, loc="lower right")
    return _save(fig, outdir / "fig5_experiment1.png")


def fig6(outdir: Path, runs: dict) -> list[str]:
    """Fig. 6: master and slave positions, velocities, forces, yanks and their errors."""
    plt = _plt()
    pngs = []
    for m in ("PD", "P"):
        r = runs[m]
        chans = (("position [mm]", 1e3 * r.x_m, 1e3 * r.x_s, 1e3 * (r.x_m - r.x_s), "e_p"),
                 ("velocity [m/s]", r.v_m, r.v_s, r.v_m - r.v_s, "e_v"),
                 ("force (RFOB est.) [N]", -r.f_m, r.f_s, r.f_m + r.f_s, "e_f"),
                 ("yank [N/s]", -r.yank_m, r.yank_s, r.yank_m + r.yank_s, "e_y"))
        fig, ax = plt.subplots(4, 2, figsize=(8, 7), sharex=True)
        for i, (lab, ym, ys, e, en) in enumerate(chans):
            t, ym_, ys_, e_ = envelope(r.t, ym, ys, e)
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
    return pngs


def _log_edges(v):
    """Cell edges of values on a log grid: geometric midpoints, the ends mirrored."""
    lv = np.log10(np.asarray(v, float))
    mid = 0.5 * (lv[1:] + lv[:-1])
    return 10.0 ** np.r_[lv[0] - (mid[0] - lv[0]), mid, lv[-1] + (lv[-1] - mid[-1])]


def contact_maps(outdir: Path, cmap, points) -> str:
    """The slave resting on a wall, over stiffness x filter bandwidth: (A) damping ratio,
    (B) contact-mode decay rate, (C) small-step settling time, lines for P and PD at
    three filters, the nonlinear check as markers; (D) t_PD / t_P over the whole map
    (blank: not computed, x: PD unstable), the check points circled."""
    plt = _plt()
    from matplotlib.colors import LogNorm

    ks, scales = cmap.ks, cmap.scales
    rows = [(1.0, "PD, Table I filter", "s-"), (10.0, "PD, filter x10", "^-")]
    fig, ax = plt.subplots(2, 2, figsize=(9.5, 7))
    a = ax.ravel()
    for panel, (name, ylab, title) in enumerate((
            ("zeta", "damping ratio, least-damped mode", "(A) damping ratio of the least-damped mode"),
            ("decay_rate", "contact-mode decay rate -Re(s) [1/s]", "(B) contact-mode decay rate"),
            ("settling", "small-step settling time [s]", "(C) small-step settling of the true force"))):
        def get(m, i=None, n=name):
            a = cmap.settling(m) if n == "settling" else cmap.field(m, n)
            return a if i is None else a[i]
        y = get("P").astype(float)
        a[panel].semilogx(ks, np.where(np.isfinite(y), y, np.nan), "o-", ms=3, color="k", label="P (w2 = 0)")
        for (sc, lab, sty), col in zip(rows, ("C0", "C3"), strict=True):
            i = int(np.argmin(np.abs(np.log(scales / sc))))
            y = get("PD", i).astype(float)
            a[panel].semilogx(ks, np.where(np.isfinite(y), y, np.nan), sty, ms=3, color=col, label=lab)
            if name == "settling":
                bad = np.isinf(y)
                a[panel].semilogx(ks[bad], np.full(bad.sum(), np.nanmax(cmap.settling("P"))), "x", color=col,
                                  ms=6, label=f"{lab}: unstable")
        a[panel].set_xlabel("wall stiffness [N/m]")
        a[panel].set_ylabel(ylab)
        a[panel].set_title(title, loc="left")
        a[panel].axvline(1e5, color="k", lw=0.6, ls=":")
    a[2].set_yscale("log")
    for p in points:
        for val, col in ((p.nonlinear_P, "k"), (p.nonlinear_PD if p.scale in (1.0, 10.0) else math.nan,
                                                "C0" if p.scale == 1.0 else "C3")):
            if math.isfinite(val):
                a[2].plot(p.k, val, "o", mfc="none", mec=col, ms=7)
    a[2].plot([], [], "o", mfc="none", mec="k", ms=7, label="nonlinear kernel (check)")
    for x in a[:3]:
        x.legend(fontsize=6)
    r = cmap.pd_over_p()
    shown = np.where(np.isfinite(r) & (r > 0), r, np.nan)
    im = a[3].pcolormesh(_log_edges(ks), _log_edges(scales), np.ma.masked_invalid(shown), cmap="RdBu_r",
                         norm=LogNorm(vmin=0.25, vmax=4.0), shading="flat")
    ui, uj = np.nonzero(np.isinf(r))
    a[3].plot(ks[uj], scales[ui], "x", color="k", ms=5, label="PD unstable")
    for p in points:
        a[3].plot(p.k, p.scale, "o", mfc="none", mec="g" if p.agrees else "m", ms=8)
    a[3].plot([], [], "o", mfc="none", mec="g", label="check: linear = nonlinear sign")
    a[3].set_xscale("log")
    a[3].set_yscale("log")
    a[3].set_xlabel("wall stiffness [N/m]")
    a[3].set_ylabel("yank filter bandwidth scale (beta x s, gamma x s^2)")
    a[3].set_title("(D) t_settle(PD) / t_settle(P): blue = PD faster", loc="left")
    a[3].axhline(1.0, color="k", lw=0.6, ls=":")
    a[3].legend(fontsize=6, loc="lower left")
    fig.colorbar(im, ax=a[3])
    return _save(fig, outdir / "contact_maps.png")


def drags(outdir: Path, runs: dict) -> str:
    """Free drag and drag into the wall, P and PD."""
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(10, 3))
    for m in ("P", "PD"):
        r = runs[(False, m)]
        ax[0].plot(*envelope(r.t, 1e3 * r.x_m), label=f"x_m {m}")
        ax[1].plot(*envelope(r.t, r.f_op), label=f"f_op (true) {m}")
        r = runs[(True, m)]
        ax[2].plot(*envelope(r.t, r.f_s), label=f"f_s (RFOB est.) {m}")
    for a, tl, yl in zip(ax, ("(A) free drag +20 mm", "(B) free drag: hand force",
                              "(C) drag into the wall (target 50 mm)"),
                         ("position [mm]", "force [N]", "force [N]"), strict=True):
        a.set_title(tl, loc="left")
        a.set_xlabel("t [s]")
        a.set_ylabel(yl)
        a.legend(fontsize=7)
    return _save(fig, outdir / "drag.png")


def roots(outdir: Path, traces: dict, res: dict) -> str:
    """Eq. (27)'s e_p fit, eq. (28)'s e_f in the spring-spring set-up, and the reduced
    force loop's roots over the filter bandwidth."""
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(10, 3))
    r = traces["ep_PD"]
    r1, r2 = res["position_fit_PD"]
    ax[0].plot(r.t, 1e3 * (r.x_m - r.x_s), label="e_p, PD (sim)")
    ax[0].set_title(f"(A) eq. 27: fit {r1:.1f}, {r2:.1f} 1/s", loc="left")
    ax[0].set_ylabel("e_p [mm]")
    for name in ("P", "PD_fast", "PD_tableI"):
        r = traces[f"ef_{name}"]
        sig, om = res[f"force_{name}"]["fit"]
        ax[1].plot(*envelope(r.t, r.f_m + r.f_s), label=f"{name}: {sig:.2f} +- {om:.2f}j")
    ax[1].set_title("(B) eq. 28, spring-spring: e_f (RFOB est.)", loc="left")
    ax[1].set_ylabel("e_f [N]")
    cont = res["force_root_vs_filter_scale"]
    for key, lab in (("force_root", "eq. 28 pair"), ("filter_root", "filter's pair")):
        red = np.array([[v.real, v.imag] if isinstance(v, complex) else v for v in cont[key]], float)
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
    return _save(fig, outdir / "roots.png")
