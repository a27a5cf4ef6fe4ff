"""A sweep with a plot: force settling time against the wall's stiffness for P (w2 = 0)
and two PD gains, from one core.study call, drawn with matplotlib into a PNG.

    python examples/02_sweep_plot.py [OUT_DIR]      (default: a temporary directory)
"""

import os
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402

import core  # noqa: E402

QUICK = bool(os.environ.get("YANKSIM_EXAMPLE_QUICK"))
out_dir = sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="yanksim-")

stiffness = core.studies.designs.log_range(1e3, 1e6, 4 if QUICK else 13)
ds = core.study("wall", {"w2": [0.0, 5.0, 20.0], "wall_stiffness_Npm": stiffness},
                metrics=("settling",), duration=0.8 if QUICK else 2.0)

fig, ax = plt.subplots(figsize=(6, 3.5))
for w2 in ds.w2.values:
    label = "P (w2 = 0)" if w2 == 0 else f"PD, w2 = {w2:g}"
    ax.semilogx(ds.wall_stiffness_Npm, ds.settling.sel(w2=w2), "o-", label=label)
ax.set_xlabel(f"wall stiffness [{ds.wall_stiffness_Npm.attrs['units']}]")
ax.set_ylabel(f"f_s settling, 5 % band [{ds.settling.attrs['units']}]")
ax.legend()
fig.tight_layout()
png = os.path.join(out_dir, "settling_vs_stiffness.png")
fig.savefig(png, dpi=100)
print(f"{ds.attrs['n_runs']} runs; figure: {png}")
