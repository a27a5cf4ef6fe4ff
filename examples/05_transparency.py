"""The impedance the operator feels (core.transparency), for every architecture.

For each bilateral architecture: the transmitted impedance Z_t against a 1e4 N/m wall
with 20 N s/m of damping, at 1 Hz and 50 Hz, without and with 5 ms of delay, and where
Llewellyn's absolute-stability criterion holds. Runs in a few seconds (the first run
compiles the kernel).
"""

import numpy as np

import core
from core.analysis.transparency import transparency

params = core.SimParams().replace(wall_stiffness_Npm=1e4, wall_damping_Nspm=20.0)
freqs = [1.0, 50.0]
print(f"{'architecture':>18} {'delay':>6} {'|Z_t|/|Z_e| @1 Hz':>18} {'@50 Hz':>8}  absolutely stable at")
for arch in core.ARCHITECTURES:
    for delay in (0.0, 0.005):
        tr = transparency(params.replace(architecture=arch, delay_s=delay), freqs, "wall")
        assert tr.ok, tr.notes
        ratio = np.abs(tr.Z_t / tr.Z_e)
        where = ", ".join(f"{f:g} Hz" for f, ok in zip(tr.frequencies_hz, tr.llewellyn, strict=True) if ok)
        print(f"{arch:>18} {1e3 * delay:4.0f}ms {ratio[0]:18.3f} {ratio[1]:8.3f}  {where or 'neither'}")
