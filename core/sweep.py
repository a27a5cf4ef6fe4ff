"""Many independent simulations in parallel across cores (numba ``prange``).

>>> s = core.sweep("wall", {"w2": [0, 5, 20], "wall_stiffness_Npm": [1e4, 1e5, 1e6]},
...                duration=1.0, channels=("f_s",))
>>> s.data.shape           # (9 runs, 1 channel, 10000 samples)

Each run is the same fused kernel as :func:`core.simulate` (one code path); runs are
distributed over numba's threads (``numba.set_num_threads`` sets how many).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numba import get_num_threads, get_thread_id, njit, prange

from .kernel import advance_scripted
from .params import SimParams, resolve_name
from .records import CHANNELS, new_params, new_samples, new_state
from .scenarios import get_scenario
from .simulation import Simulation

_CHUNK = 2048


@njit(nogil=True, cache=True, parallel=True)
def _run_many(S, P, keep, decimate, n, out, event_steps, event_targets, bufs, flats):
    # bufs[k] (records, for the kernel) and flats[k] (the same memory as float64 rows,
    # to pick channels by index) are thread k's chunk buffer
    for r in prange(S.shape[0]):
        k_thread = get_thread_id()
        buf = bufs[k_thread]
        flat = flats[k_thread]
        done = 0
        while done < n:
            m = min(_CHUNK, n - done)
            got = advance_scripted(S[r:r + 1], P[r:r + 1], buf, 0, m, event_steps, event_targets)
            for i in range(got):
                k = done + i
                if k % decimate == 0:
                    for c in range(keep.shape[0]):
                        out[r, c, k // decimate] = flat[i, keep[c]]
            done += got
            if got < m:  # fault: the rest of this run stays NaN
                break


@dataclass
class SweepResult:
    """runs[i] is the dict of grid values of run i; data[i, c, k] is channel
    ``channels[c]`` of run i at sample k*decimate (NaN after a fault); faults[i] is its
    fault code (0: none, see core.guard.FAULTS)."""

    runs: list[dict]
    channels: tuple[str, ...]
    t: np.ndarray
    data: np.ndarray
    faults: np.ndarray

    def channel(self, name: str) -> np.ndarray:
        """(runs, samples) array of one channel."""
        return self.data[:, self.channels.index(name), :]


def sweep(scenario, grid: dict, force_control: str = "PD", duration: float = 1.0,
          params: SimParams | None = None, channels=CHANNELS, decimate: int = 1) -> SweepResult:
    """Run the Cartesian product of ``grid`` (parameter name -> values, names as
    SimParams.replace) in parallel; returns the chosen channels of every run."""
    base = (params or SimParams()).replace(force_control=force_control)
    sc = get_scenario(scenario)
    for c in channels:
        if c not in CHANNELS:
            raise ValueError(f"channel {c!r}: must be one of {CHANNELS}")
    if not isinstance(decimate, int) or decimate < 1:
        raise ValueError(f"decimate={decimate!r}: must be an integer >= 1")
    names = list(grid)
    runs = [dict(zip(names, vals, strict=False)) for vals in itertools.product(*(grid[k] for k in names))]
    n = int(round(duration / base.T_s))
    if any(resolve_name(k) == "T_s" for k in names):
        raise ValueError("T_s: cannot be swept (the runs share one clock); give params=SimParams(T_s=...)")
    S = new_state(len(runs))
    P = new_params(len(runs))
    for i, kw in enumerate(runs):
        sim = Simulation(base.replace(**kw), sc, buffer=1)
        S[i] = sim.S[0]
        P[i] = sim.P[0]
    steps, targets = Simulation(base, sc, buffer=1).script  # the events Simulation.step applies
    keep = np.array([CHANNELS.index(c) for c in channels], dtype=np.int64)
    n_out = (n + decimate - 1) // decimate
    out = np.full((len(runs), len(keep), n_out), np.nan)
    bufs = new_samples(get_num_threads() * _CHUNK).reshape(-1, _CHUNK)
    flats = bufs.view(np.float64).reshape(bufs.shape[0], _CHUNK, len(CHANNELS))
    _run_many(S, P, keep, decimate, n, out, steps, targets, bufs, flats)
    t = np.arange(n_out) * decimate * base.T_s
    return SweepResult(runs, tuple(channels), t, out, S["fault"].astype(int))
