"""Write the PD-vs-P study's report (pd_vs_p.md) and figure (pd_vs_p.png) from the
Dataset `yanksim sweep` made (pd_vs_p.nc); every number in the report comes from it.

    python docs/studies/pd_vs_p.py [--nc docs/studies/pd_vs_p.nc] [--out docs/studies]
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from core.studies.sweep import load  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
FASTER, SLOWER = 0.9, 1.1  # PD/P settling-time ratios called faster / slower


def _k(v: float) -> str:
    return f"{v:.3g}"


def _counts(ds, metric: str) -> dict:
    """PD/P ratio of a settling metric and its cells counted: faster, slower, never, by
    wall class (soft <= 1e4 N/m, hard >= 1e5 N/m) and filter class (x1, faster)."""
    s = ds[metric]
    p = s.sel(w2=0.0)
    p_same = all(np.array_equal(p.isel(filter_scale=0).values, p.isel(filter_scale=i).values, equal_nan=True)
                 for i in range(ds.sizes["filter_scale"]))
    p = p.isel(filter_scale=0)  # P does not use the yank filter (w2 = 0): one row
    pd = s.sel(w2=s.w2[s.w2 > 0])
    ratio = (pd / p).transpose("w2", "filter_scale", "wall_stiffness_Npm")
    r = ratio.values
    never = np.isnan(pd.transpose("w2", "filter_scale", "wall_stiffness_Npm").values)
    ks, fs = ds.wall_stiffness_Npm.values, ds.filter_scale.values
    walls = {"soft": ks <= 1e4, "hard": ks >= 1e5, "all": np.ones(len(ks), bool)}
    filters = {"x1": fs == 1.0, "faster": fs > 1.0, "all": np.ones(len(fs), bool)}
    counts = {}
    for wn, wm in walls.items():
        for fn, fm in filters.items():
            sel = np.zeros(r.shape, bool)
            sel[:, fm[:, None] & wm[None, :]] = True
            counts[wn, fn] = {"n": int(sel.sum()), "faster": int((r[sel] < FASTER).sum()),
                              "slower": int((r[sel] > SLOWER).sum()), "never": int(never[sel].sum())}
            counts[wn, fn]["alike"] = (counts[wn, fn]["n"] - counts[wn, fn]["faster"]
                                       - counts[wn, fn]["slower"] - counts[wn, fn]["never"])
    return {"p": p, "pd": pd, "ratio": ratio, "p_same": p_same, "counts": counts, "never": never}


def analyse(ds) -> dict:
    """Ratios of PD to P settling over the grid, and what the report says about them."""
    out = _counts(ds, "settling")
    out["env"] = _counts(ds, "settling_env")["counts"]
    r = out["ratio"].values
    pdv = out["pd"].transpose("w2", "filter_scale", "wall_stiffness_Npm").values
    w2s, ks = out["ratio"].w2.values, ds.wall_stiffness_Npm.values
    rows = []
    for j, fs in enumerate(ds.filter_scale.values):
        rj = np.where(np.isnan(r[:, j]), np.inf, r[:, j])  # (w2, k)
        best = rj.min(axis=0)
        iw, ik = np.unravel_index(np.argmin(rj), rj.shape)
        rows.append({"filter_scale": float(fs), "faster_at": ks[best < FASTER],
                     "never_at": ks[out["never"][:, j].any(axis=0)], "best_ratio": float(rj[iw, ik]),
                     "best_k": float(ks[ik]), "best_w2": float(w2s[iw]), "best_pd": float(pdv[iw, j, ik]),
                     "p_there": float(out["p"].values[ik])})
    out["rows"] = rows
    t1 = out["ratio"].sel(w2=5.0, filter_scale=1.0)
    out["table1"] = {"faster": int((t1 < FASTER).sum()), "slower": int((t1 > SLOWER).sum()),
                     "n": int(t1.size), "median": float(t1.median())}
    return out


def _verdict(c: dict, where: str) -> str:
    """The headline a count supports: PD faster in most cells, in few, or neither."""
    if c["faster"] > c["n"] / 2:
        return f"PD settles faster than P {where}, in most cells"
    if c["faster"] < c["n"] / 10:
        return f"PD does not settle faster than P {where}"
    return f"PD and P trade places {where}"


def _c(c: dict) -> str:
    return f"faster in {c['faster']} of {c['n']}, slower in {c['slower']}, never settles in {c['never']}"


def figure(ds, a: dict, png: str) -> None:
    ratio = a["ratio"]
    w2s = ratio.w2.values
    rows = -(-(len(w2s) + 1) // 3)
    fig, grid = plt.subplots(rows, 3, figsize=(14, 3.75 * rows), constrained_layout=True, squeeze=False)
    # the line plot top left, the heatmaps after it; a cell left over on the last row stays empty
    slots = [grid[0, 0]] + [grid[i, j] for i in range(rows) for j in range(3) if (i, j) != (0, 0)
                            and not (rows > 1 and j == 0)]
    if len(slots) < len(w2s) + 1:
        slots = [grid[i, j] for i in range(rows) for j in range(3)]
    axes = slots[:len(w2s) + 1]
    for extra in (g for g in grid.ravel() if all(g is not a for a in axes)):
        extra.axis("off")
    ax = axes[0]
    ks = ds.wall_stiffness_Npm.values
    ax.semilogx(ks, a["p"], "k.-", lw=2, label="P (w2 = 0)")
    for w2 in w2s:
        ax.semilogx(ks, a["pd"].sel(w2=w2, filter_scale=1.0), ".-", label=f"PD w2 = {w2:g}, filter x1")
    ax.set_xlabel("wall stiffness [N/m]")
    ax.set_ylabel("f_s settling from first contact [s]")
    ax.set_title("settling time, Table I's filter")
    ax.legend(fontsize=7)
    norm = matplotlib.colors.LogNorm(vmin=0.25, vmax=4.0)
    for ax, w2 in zip(axes[1:], w2s, strict=True):
        r = ratio.sel(w2=w2).transpose("filter_scale", "wall_stiffness_Npm").values
        im = ax.pcolormesh(np.arange(len(ks) + 1), np.arange(ratio.sizes["filter_scale"] + 1),
                           np.ma.masked_invalid(r), cmap="RdBu_r", norm=norm)
        for (i, j) in zip(*np.nonzero(np.isnan(r)), strict=True):
            ax.text(j + 0.5, i + 0.5, "x", ha="center", va="center", fontsize=8)
        ax.set_xticks(np.arange(len(ks))[::3] + 0.5, [f"{k:.0e}" for k in ks[::3]], fontsize=7)
        ax.set_yticks(np.arange(ratio.sizes["filter_scale"]) + 0.5,
                      [f"x{s:g}" for s in ratio.filter_scale.values])
        ax.set_xlabel("wall stiffness [N/m]")
        ax.set_ylabel("yank filter bandwidth")
        ax.set_title(f"PD / P settling time, w2 = {w2:g}")
    fig.colorbar(im, ax=axes[1:], shrink=0.8,
                 label="PD / P settling time (blue: PD faster; x: PD never settles)")
    fig.savefig(png, dpi=90, bbox_inches="tight")
    plt.close(fig)


def report(ds, a: dict, png_name: str) -> str:
    ks = ds.wall_stiffness_Npm.values
    p = a["p"].values
    lines = [
        "# Where does PD force control settle the contact faster than P?",
        "",
        "Generated by `python docs/studies/pd_vs_p.py` from `pd_vs_p.nc`, which this command made "
        f"({ds.attrs['n_runs']} runs of {ds.attrs['duration_s']:g} s, {ds.attrs['runs_done']} done, "
        f"{int((ds.fault > 0).sum())} faulted):",
        "",
        "```sh",
        ds.attrs.get("command", "(command not recorded)"),
        "```",
        "",
        f"Scenario `{ds.attrs['scenario']}`: experiment 1, the operator robot holding "
        f"{ds.attrs['param.operator.constant_force_N']:g} N on the master, the slave meeting a wall at "
        f"{ds.attrs['param.environment.wall_m']:g} m. Swept: the force D gain w2 "
        f"({', '.join(f'{v:g}' for v in ds.w2.values)} 1/s; w2 = 0 is P force control, the same code "
        "path), the yank filter's bandwidth (Table I's beta x s, gamma x s^2, s = "
        f"{', '.join(f'{v:g}' for v in ds.filter_scale.values)}; s = 1 is 2.3 Hz wide) and the wall's "
        f"stiffness ({_k(ks[0])} to {_k(ks[-1])} N/m, {len(ks)} values). Everything else is Table I "
        "and the simulator's defaults (the file's attributes list them).",
        "",
        f"Measured: **{ds.settling.attrs['long_name']}** (`settling`, s). A run whose force has not "
        f"settled by the end has no settling time (NaN, 'never' below). PD is called faster where its "
        f"settling time is below {FASTER:g} x P's at the same stiffness, slower above {SLOWER:g} x.",
        "",
        "## Answer",
        "",
        f"- P settles in {p.min():.2f} to {p.max():.2f} s: slowest on soft walls ({p[0]:.2f} s at "
        f"{_k(ks[0])} N/m), fastest on steel ({p[-1]:.2f} s at {_k(ks[-1])} N/m). P does not use the yank "
        f"filter, and its runs are identical at every filter bandwidth: {a['p_same']}.",
        f"- PD cells (w2 > 0, every filter and stiffness): {_c(a['counts']['all', 'all'])}.",
        f"- **Soft walls (<= 1e4 N/m): "
        f"{_verdict(a['counts']['soft', 'faster'], 'with a yank filter faster than Table I')}.** "
        f"With the filter x3 to x30, PD is {_c(a['counts']['soft', 'faster'])} soft cells; "
        f"with Table I's filter {_c(a['counts']['soft', 'x1'])}.",
        f"- **Hard walls (>= 1e5 N/m): {_verdict(a['counts']['hard', 'all'], 'at any filter')}.** PD is "
        f"{_c(a['counts']['hard', 'all'])} hard cells; the table shows which filters never settle, "
        "where the stiff contact rings (the damping map of `yanksim reproduce`, docs/results/results.md, "
        "shows the same loss of damping with a fast filter).",
        f"- With Table I (w2 = 5, filter x1) PD is faster than P at {a['table1']['faster']} of "
        f"{a['table1']['n']} stiffnesses and slower at {a['table1']['slower']} (median ratio "
        f"{a['table1']['median']:.2f}): the paper's own set-up is not where PD pays off in this model.",
        f"- The same counts on the true force (`settling_env`): soft walls, fast filters: "
        f"{_c(a['env']['soft', 'faster'])}; hard walls: {_c(a['env']['hard', 'all'])}.",
        "",
        "| yank filter | stiffnesses where the best PD is faster [N/m] | best PD/P (w2, wall) "
        "| never settles at [N/m] |",
        "|---|---|---|---|",
    ]
    for r in a["rows"]:
        faster = ", ".join(_k(k) for k in r["faster_at"]) or "none"
        never = ", ".join(_k(k) for k in r["never_at"]) or "none"
        lines.append(f"| x{r['filter_scale']:g} | {faster} | {r['best_ratio']:.2f}: {r['best_pd']:.2f} s vs "
                     f"{r['p_there']:.2f} s (w2 = {r['best_w2']:g}, {_k(r['best_k'])} N/m) | {never} |")
    lines += [
        "",
        f"![settling times and PD/P ratios]({png_name})",
        "",
        "Left: settling time against stiffness, P and PD with Table I's filter. Right: PD/P settling "
        "ratio per w2 over filter bandwidth and stiffness (blue: PD faster; x: PD never settles).",
        "",
        "Caveats: the settling time is read on the RFOB estimate f_s, whose encoder quantisation noise "
        "is a sizeable part of a 5 % band (docs/results/results.md measures it), so single cells jump; "
        "the pattern over neighbouring cells is the result, and `settling_env` (the true force) is in "
        "the file to check it. One operator (the force-controlled robot) and one push.",
        "",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--nc", default=os.path.join(HERE, "pd_vs_p.nc"))
    ap.add_argument("--out", default=HERE)
    a = ap.parse_args(argv)
    ds = load(a.nc)
    res = analyse(ds)
    png = os.path.join(a.out, "pd_vs_p.png")
    figure(ds, res, png)
    with open(os.path.join(a.out, "pd_vs_p.md"), "w") as f:
        f.write(report(ds, res, os.path.basename(png)))
    print(f"wrote {os.path.join(a.out, 'pd_vs_p.md')} and {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
