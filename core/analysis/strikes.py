"""Strikes: contact onsets grouped into strikes, and what each strike did.

A *strike* is a contact onset (the true contact force f_env becomes > 0) after at least
``STRIKE_GAP_S`` without contact; bounces within a strike belong to it. :func:`score_strike` gives, on
the samples from a strike's onset to a given end (the live impact view, app.gui.impact,
scores ``SCORE_S`` = 0.5 s or up to the next strike):

- peak force: max f_env over the strike [N];
- settling time (:data:`SETTLING_NAME`, defined in :data:`SETTLING_DEF`): from the
  onset until the force stays within +-5 % of the step from its value at the onset to
  its final value (the mean of the last tenth of the span; core.metrics.settling_time),
  or of its largest excursion when it returns to where it started, as a hammer that
  bounces off. The force is the slave's RFOB estimate f_s when it is given (as
  docs/results/results.md's force settling time, whose clock also starts at the first
  contact), else f_env;
- oscillations: full swings of f_env about its final value beyond that band
  (sign changes of the excursion / 2);
- nail depth gained by the strike [mm].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import metrics

STRIKE_GAP_S = 0.05
BAND = 0.05
SETTLING_NAME = "force settling (f_s, 5 %)"  # the one name the page gives it (scoreboard, verdicts)
SETTLING_DEF = ("force settling (f_s, 5 %): from the first contact until the slave's RFOB force "
                "estimate f_s stays within +-5 % of its step to its final value (the mean of the last "
                "10 % of the span), as in docs/results/results.md")


@dataclass(frozen=True)
class StrikeScore:
    """What one strike did in one run (see the module docstring)."""

    peak_N: float
    settling_s: float  # nan: not settled within the scored span
    oscillations: int
    depth_gain_m: float


def strike_onsets(t: np.ndarray, f_env: np.ndarray, gap_s: float = STRIKE_GAP_S,
                  before: float | None = None) -> np.ndarray:
    """Times of strike onsets in (t, f_env): contact onsets after >= ``gap_s`` of no
    contact. ``before``: the time contact was last seen before t[0] (None: long ago)."""
    touch = f_env > 1e-9
    if not len(t):
        return np.empty(0)
    idx = np.nonzero(touch[1:] & ~touch[:-1])[0] + 1
    last = -math.inf if before is None else before
    out = []
    k_prev = 0
    for i in idx:
        seen = np.nonzero(touch[k_prev:i])[0]
        if len(seen):
            last = t[k_prev + seen[-1]]
        if t[i] - last >= gap_s:
            out.append(t[i])
        last = t[i]
        k_prev = i
    return np.array(out)


def force_settling(t: np.ndarray, f: np.ndarray, t0: float, band: float = BAND) -> float:
    """:data:`SETTLING_DEF` on the samples ``t`` (from the onset ``t0`` to the span's end)
    of the force ``f``; NaN if it is still outside the band at the end."""
    n = max(1, len(f) // 10)
    final = float(np.mean(f[-n:]))
    step = abs(final - float(f[0]))
    swing = float(np.max(np.abs(f - final)))
    # a strike that bounces off (final ~ where it started) is judged against its largest excursion
    scale = step if step > band * swing else swing
    return metrics.settling_time(t, f, band=band, t0=t0, final=final, scale=scale or 1.0)


def score_strike(t: np.ndarray, f: np.ndarray, depth: np.ndarray, t0: float, t1: float,
                 band: float = BAND, f_s: np.ndarray | None = None) -> StrikeScore:
    """Score the strike at ``t0`` on samples up to ``t1`` (see the module docstring);
    ``f_s``: the slave's RFOB estimate at the same samples, the force settling is timed on."""
    sel = (t >= t0) & (t < t1)
    if sel.sum() < 2:
        return StrikeScore(math.nan, math.nan, 0, math.nan)
    ts, fs, ds = t[sel], f[sel], depth[sel]
    n = max(1, len(fs) // 10)
    final = float(np.mean(fs[-n:]))
    peak = float(np.max(fs))
    # the step is from no contact (0 N) to the final force; a strike that bounces off
    # (final ~ 0) is judged against its largest excursion
    scale = abs(final) if abs(final) > band * peak else float(np.max(np.abs(fs - final)))
    if f_s is not None:
        settle = force_settling(ts, f_s[sel], t0, band)
    else:
        settle = metrics.settling_time(ts, fs, band=band, t0=t0, final=final, scale=scale)
    e = fs - final
    s = np.sign(e) * (np.abs(e) > band * scale)
    s = s[s != 0]
    swings = int(np.count_nonzero(np.diff(s))) // 2 if len(s) > 1 else 0
    return StrikeScore(peak, settle, swings, float(ds[-1] - ds[0]))
