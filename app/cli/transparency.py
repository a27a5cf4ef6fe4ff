"""``yanksim transparency``: core.transparency headless, its plots and numbers in a folder.

    yanksim transparency --architecture four-channel --set delay_s=0.005 --environment wall --out tr

writes ``DIR/transparency.json`` (frequencies, |Z_t| and |Z_e| in dB, phases, H, Llewellyn's
eta and verdict per frequency, the linearisation's report), ``DIR/transparency.csv`` (one
row per frequency) and ``DIR/transparency.png`` (the Bode chart of Z_t against Z_e and the
hybrid parameters), and prints a summary. A refused parameter is an error naming it (exit 2).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

MAX_POINTS = 10_000  # frequencies of one chart (each a 2x2 solve of the linearised loop)


def add_parser(sub) -> None:
    """Add the ``transparency`` subcommand to yanksim's subparsers."""
    import core
    from core import plugin_table

    from .options import add_plugin_option

    p = sub.add_parser("transparency", help="Z_t, the hybrid matrix and Llewellyn's criterion, headless",
                       description=__doc__)
    p.add_argument("--architecture", default=None, choices=list(plugin_table.architectures()))
    add_plugin_option(p)
    p.add_argument("--force-control", default=None, choices=list(core.FORCE_CONTROL_MODES))
    p.add_argument("--environment", default="wall", choices=["free", "spring", "wall"],
                   help="closes the slave's port: the stiffness (and damping) of params.environment")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a parameter, e.g. --set w2=10")
    p.add_argument("--fmin", type=float, default=0.5, help="lowest frequency [Hz]")
    p.add_argument("--fmax", type=float, default=1000.0, help="highest frequency [Hz]")
    p.add_argument("--points", type=int, default=200, help="log-spaced frequencies")
    p.add_argument("--out", default="transparency", help="folder for the json, csv and png")
    p.set_defaults(fn=run)


def _figure(tr, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = tr.frequencies_hz
    fig, ax = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    ax[0, 0].semilogx(f, tr.magnitude_db("Z_t"), label="Z_t (operator feels)")
    ax[0, 0].semilogx(f, tr.magnitude_db("Z_e"), "k:", label="Z_e (environment)")
    ax[0, 0].set_ylabel("|Z| [dB re 1 N s/m]")
    ax[0, 0].legend(fontsize=8)
    ax[1, 0].semilogx(f, tr.phase_deg("Z_t"))
    ax[1, 0].semilogx(f, tr.phase_deg("Z_e"), "k:")
    ax[1, 0].set_ylabel("phase [deg]")
    for (i, j), lab in (((0, 0), "h11"), ((0, 1), "h12"), ((1, 0), "h21"), ((1, 1), "h22")):
        with np.errstate(divide="ignore"):
            ax[0, 1].semilogx(f, 20 * np.log10(np.abs(tr.H[:, i, j])), label=lab)
    ax[0, 1].set_ylabel("|h_ij| [dB]")
    ax[0, 1].legend(fontsize=8)
    ax[1, 1].semilogx(f, tr.eta, label="Llewellyn eta")
    ax[1, 1].axhline(1.0, color="k", lw=0.5)
    ax[1, 1].set_ylim(-2, 5)
    ax[1, 1].set_ylabel("eta (absolutely stable: >= 1, Re h11, Re h22 >= 0)")
    for a in ax[1]:
        a.set_xlabel("frequency [Hz]")
    fig.suptitle(f"{tr.architecture}, {tr.force_control}, delay {1e3 * tr.delay_s:g} ms, "
                 f"{tr.environment.kind} k={tr.environment.stiffness_Npm:g} N/m "
                 f"d={tr.environment.damping_Nspm:g} N s/m", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run(a) -> int:
    """Compute, write the three files, print a summary; 0, or 1 if the linearisation failed."""
    import core
    from core.analysis.transparency import frequency_grid, transparency

    from .options import check_out_path, parse_sets

    # every argument checked before any work (the linearisation, the files)
    if not 2 <= a.points <= MAX_POINTS:
        raise ValueError(f"--points {a.points}: must be an integer in [2, {MAX_POINTS}]")
    for flag, v in (("--fmin", a.fmin), ("--fmax", a.fmax)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"--fmin {a.fmin:g}, --fmax {a.fmax:g}: {flag} must be a finite number > 0")
    if not a.fmin < a.fmax:
        raise ValueError(f"--fmin {a.fmin:g}, --fmax {a.fmax:g}: --fmin must be below --fmax")
    check_out_path("--out", a.out, directory=True)
    changes = parse_sets(a.set)
    if a.architecture:
        changes["architecture"] = a.architecture
    if a.force_control:
        changes["force_control"] = a.force_control
    params = core.SimParams().replace(**changes)
    f = frequency_grid(a.fmin, a.fmax, a.points)
    tr = transparency(params, f, a.environment)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "transparency.json").write_text(json.dumps(tr.to_dict(), indent=1))
    cols = np.column_stack([f, tr.magnitude_db("Z_t"), tr.phase_deg("Z_t"), tr.magnitude_db("Z_e"),
                            tr.phase_deg("Z_e"), tr.eta, tr.llewellyn.astype(float)])
    np.savetxt(out / "transparency.csv", cols, delimiter=",", fmt="%.6g",
               header="frequency_hz,Z_t_db,Z_t_deg,Z_e_db,Z_e_deg,llewellyn_eta,absolutely_stable",
               comments="")
    _figure(tr, out / "transparency.png")
    stable = int(np.sum(tr.llewellyn))
    print(f"{tr.architecture} {tr.force_control}, delay {1e3 * tr.delay_s:g} ms, {tr.environment.kind}: "
          f"|Z_t| {np.nanmin(tr.magnitude_db()):.1f} to {np.nanmax(tr.magnitude_db()):.1f} dB over "
          f"{f[0]:g}-{f[-1]:g} Hz; absolutely stable at {stable} of {len(f)} frequencies; linearisation "
          f"{'ok' if tr.ok else 'FAILED'} (residual {tr.residual:.2g}); wrote {out}/transparency.json, "
          f".csv, .png",
          file=sys.stderr)
    return 0 if tr.ok else 1
