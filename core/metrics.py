"""Performance figures of a run, with the normalisation of each percentage stated.

- settling_time: time after ``t0`` from which y stays within +-band*scale of its final
  value (``final`` defaults to the mean of the last 10 % of the run, ``scale`` to the
  step |final - y(t0)|; if y(t0) = final, to the largest excursion instead). The one
  settling-time routine of the project.
- steady_state_error_pct: 100 |mean(y + ref_sign*ref)| / |mean(ref)| over the last
  ``window`` fraction of the run: the residual of action = reaction when y = f_s and
  ref = f_m (e_f = f_m + f_s), relative to the force applied.
- overshoot_pct: 100 (peak - final) / |final - start|, in the direction of travel.
- phase_errors (Table II): per phase, the peak and mean of |e| / max|master signal|,
  in %, where e is the master-slave error of the channel (e_p, e_v, e_f, e_y, with
  the force sign convention of eqs. 18-19) and the normaliser is the largest
  magnitude of the master's signal over the whole run. Phases come from the true
  environment force: "moment of hard contact" is ``impact_window`` s from each
  contact onset; "in contact" the rest of the time the slave touches; "free motion"
  the rest.
"""

from __future__ import annotations

import numpy as np


def _final(y, final):
    if final is not None:
        return float(final)
    n = max(1, len(y) // 10)
    return float(np.mean(y[-n:]))


def settling_time(t, y, band: float = 0.05, final: float | None = None, t0: float | None = None,
                  scale: float | None = None) -> float:
    """Seconds from t0 (default t[0]) until y stays inside final +- band*scale; nan if it
    is still outside at the last sample (or there is no sample from t0 on).

    scale defaults to the step taken, |final - y(t0)|; a signal that starts at its final
    value (e.g. an error that returns to 0) is judged against its largest excursion."""
    t = np.asarray(t)
    y = np.asarray(y)
    t0 = float(t[0]) if t0 is None else float(t0)
    if not np.isfinite(t0):
        return float("nan")
    sel = t >= t0
    t, y = t[sel], y[sel]
    if len(y) == 0:
        return float("nan")
    yf = _final(y, final)
    if scale is None:
        scale = abs(yf - y[0]) or abs(yf) or float(np.max(np.abs(y - yf)))
    tol = band * float(scale)
    outside = np.nonzero(np.abs(y - yf) > tol)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(y) - 1:
        return float("nan")
    return float(t[last + 1] - t0)


def steady_state_error_pct(y, ref, window: float = 0.2, ref_sign: float = 1.0) -> float:
    """100 |mean(y + ref_sign*ref)| / |mean(ref)| over the last ``window`` of the run."""
    y = np.asarray(y)
    ref = np.asarray(ref)
    n = max(1, int(len(y) * window))
    r = float(np.mean(ref[-n:]))
    return float(100.0 * abs(np.mean(y[-n:] + ref_sign * ref[-n:])) / abs(r)) if r else float("nan")


def overshoot_pct(y, start: float | None = None, final: float | None = None) -> float:
    """100 (peak - final) / |final - start| in the direction of travel (0 if none; nan if no travel)."""
    y = np.asarray(y)
    y0 = float(y[0]) if start is None else float(start)
    yf = _final(y, final)
    span = yf - y0
    if span == 0:
        return float("nan")
    peak = np.max(y) if span > 0 else np.min(y)
    return float(max(0.0, 100.0 * (peak - yf) / span))


def contact_onsets(f_env, t, threshold: float = 1e-9) -> np.ndarray:
    """Times at which the true environment force becomes positive."""
    c = np.asarray(f_env) > threshold
    idx = np.nonzero(c[1:] & ~c[:-1])[0] + 1
    if len(c) and c[0]:
        idx = np.r_[0, idx]
    return np.asarray(t)[idx]


def phase_masks(t, f_env, impact_window: float = 0.05):
    """Boolean masks (free, impact, contact) over the samples."""
    t = np.asarray(t)
    touching = np.asarray(f_env) > 1e-9
    impact = np.zeros(len(t), bool)
    for tc in contact_onsets(f_env, t):
        impact |= (t >= tc) & (t < tc + impact_window)
    return ~touching & ~impact, impact, touching & ~impact


def phase_errors(r, impact_window: float = 0.05) -> dict:
    """Table II: {phase: {channel: (peak %, mean %)}} for a Result ``r``."""
    pairs = {
        "position": (r.x_m, r.x_m - r.x_s),
        "velocity": (r.v_m, r.v_m - r.v_s),
        "force": (r.f_m, r.f_m + r.f_s),
        "yank": (r.yank_m, r.yank_m + r.yank_s),
    }
    masks = dict(zip(("free", "impact", "contact"), phase_masks(r.t, r.f_env, impact_window), strict=False))
    out: dict = {}
    for phase, m in masks.items():
        out[phase] = {}
        for name, (master, err) in pairs.items():
            norm = float(np.max(np.abs(master))) or 1.0
            e = 100.0 * np.abs(err[m]) / norm
            out[phase][name] = (float(e.max()), float(e.mean())) if e.size else (float("nan"),) * 2
    return out
