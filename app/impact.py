"""The impact view: every strike captured at the full 10 kHz rate and frozen until the
next, the compare twin overlaid, and a scoreboard per mode.

A *strike* and its score (peak force, settling time, oscillations, nail depth gained)
are defined in core.strikes. Each strike is shown from ``BEFORE_S`` before to ``AFTER_S``
after its onset, every sample (no decimation: 1700 points, sent once per strike); the
twin's curve is aligned on the twin's own onset (P and PD reach the wall at different
times). ``SCORE_S`` after the onset (or at the next strike, if sooner) the scoreboard
gets each mode's score.
"""

from __future__ import annotations

import math

import numpy as np
import viser.uplot as uplot

from core.strikes import StrikeScore, score_strike, strike_onsets

from .charts import MAIN, TWIN

BEFORE_S, AFTER_S = 0.02, 0.15
SCORE_S = 0.5
TWIN_SEARCH_S = 0.3  # P and PD strike at different times; strikes of a swing are >= 0.5 s apart
CHANNELS = ("t", "f_env", "nail_depth")


class ImpactView:
    """The impact chart and scoreboard in one GUI container; ``frame()`` at screen rate."""

    def __init__(self, gui, container, runner, order: float = 90):
        self.gui, self.runner = gui, runner
        self.strikes = 0
        self._last_t, self._last_f = -1.0, 0.0
        self._touch_t: float | None = None  # when contact was last seen
        self._pending: list[float] = []  # onsets whose view or score is due
        self._shown: float | None = None  # onset shown in the chart
        self._scored: float | None = None
        self._epoch = None
        self.scores: dict[str, list[StrikeScore]] = {}
        with container:
            self.md_title = gui.add_markdown("**Impact view**: waiting for the first contact", order=order)
            self.chart = gui.add_uplot(
                (np.zeros(2), np.zeros(2), np.zeros(2)),
                (uplot.Series(label="t - onset [ms]"),
                 uplot.Series(label="f_env", stroke=MAIN, width=1.5),
                 uplot.Series(label="f_env twin", stroke=TWIN, width=1.5, dash=(5.0, 3.0))),
                title="Impact: true contact force f_env [N], each run from its own onset",
                scales={"x": uplot.Scale(time=False, range=(-1e3 * BEFORE_S, 1e3 * AFTER_S))},
                axes=(uplot.Axis(label="t - onset [ms]", size=34, labelSize=16),
                      uplot.Axis(label="[N]", size=62, labelSize=16)),
                aspect=2.0, order=order + 1)
            self.board = gui.add_markdown("", order=order + 2)

    def clear(self) -> None:
        """Forget the strikes (the run restarted)."""
        self.strikes = 0
        self.scores = {}
        self._pending = []
        self._touch_t = None
        self._last_t, self._last_f = -1.0, 0.0

    def frame(self, t: np.ndarray | None = None, f_env: np.ndarray | None = None) -> None:
        """Look for new strikes in the newest samples (``t``, ``f_env``: those since the
        last frame, as the viewer already copied them; None: copy them here); show and
        score the due ones."""
        r = self.runner
        v = r.view
        if v.t < self._last_t:  # the run restarted
            self.clear()
        if t is None or f_env is None:
            new = r.samples(min(max(v.t - self._last_t, 0.0), 1.0) + 0.05, channels=("t", "f_env"))
            keep = new[0] > self._last_t
            t, f_env = new[0, keep], new[1, keep]
        else:
            keep = t > self._last_t
            t, f_env = t[keep], f_env[keep]
        if len(t):
            # the last sample seen goes first, so an onset at the seam counts
            tt, ff = np.r_[self._last_t, t], np.r_[self._last_f, f_env]
            onsets = strike_onsets(tt, ff, before=self._touch_t)
            touching = np.nonzero(f_env > 1e-9)[0]
            if len(touching):
                self._touch_t = float(t[touching[-1]])
            self._last_t, self._last_f = float(t[-1]), float(f_env[-1])
            for t0 in onsets:
                self._pending.append(float(t0))
                self.strikes += 1
        now = self._last_t
        for t0 in list(self._pending):
            later = [p for p in self._pending if p > t0]
            end = min([t0 + SCORE_S] + later)
            if self._shown != t0 and (now >= t0 + AFTER_S or later):
                self._show(t0, v.compare)
            if now >= end:
                self._score(t0, end, v)
                self._pending.remove(t0)

    def _window(self, twin: bool, t0: float, span: float) -> np.ndarray:
        # the twin's own onset may come up to TWIN_SEARCH_S before the main run's
        back = max(0.0, self._last_t - t0) + BEFORE_S + 0.05 + (TWIN_SEARCH_S if twin else 0.0)
        return self.runner.samples(max(back, span), twin=twin, channels=CHANNELS)

    def _show(self, t0: float, compare: bool) -> None:
        d = self._window(False, t0, BEFORE_S + AFTER_S)
        t, f = d[0], d[1]
        sel = (t >= t0 - BEFORE_S) & (t <= t0 + AFTER_S)
        x = 1e3 * (t[sel] - t0)
        y = f[sel]
        yt = np.zeros_like(y)
        if compare:
            tw = self._window(True, t0, BEFORE_S + AFTER_S)
            t1 = _own_onset(tw[0], tw[1], t0)
            if t1 is not None:
                yt = np.interp(x, 1e3 * (tw[0] - t1), tw[1], left=0.0, right=0.0)
        if len(x) < 2:
            return
        self.chart.data = (x, y, yt)
        self._shown = t0
        v = self.runner.view
        self.md_title.content = (f"**Impact view**: strike {self.strikes} at t = {t0:.3f} s "
                                 f"({v.force_control} solid" + (", twin dashed)" if compare else ")"))

    def _score(self, t0: float, end: float, v) -> None:
        mode = v.force_control
        d = self._window(False, t0, end - t0 + BEFORE_S)
        self.scores.setdefault(mode, []).append(score_strike(d[0], d[1], d[2], t0, end))
        if v.compare:
            other = "P" if mode == "PD" else "PD"
            tw = self._window(True, t0, end - t0 + BEFORE_S)
            t1 = _own_onset(tw[0], tw[1], t0)
            if t1 is not None:
                self.scores.setdefault(other, []).append(score_strike(tw[0], tw[1], tw[2], t1,
                                                                      t1 + (end - t0)))
        self._render_board(v)

    def _render_board(self, v) -> None:
        nail = v.scenario.environment == "nail"
        modes = [m for m in (v.force_control, "P" if v.force_control == "PD" else "PD") if m in self.scores]
        if not modes:
            self.board.content = ""
            return
        cols = " | ".join(f"{m}{' (twin)' if m != v.force_control else ''}" for m in modes)
        rows = [f"| last strike | {cols} |", "|---|" + "---|" * len(modes)]

        def row(name, fn):
            cells = " | ".join(fn(self.scores[m][-1], self.scores[m]) for m in modes)
            rows.append(f"| {name} | {cells} |")

        row("peak force [N]", lambda s, a: f"{s.peak_N:.1f}")
        row("settling, 5 % [ms]", lambda s, a: f"not in {1e3 * SCORE_S:.0f}" if math.isnan(s.settling_s)
            else f"{1e3 * s.settling_s:.0f}")
        row("oscillations", lambda s, a: f"{s.oscillations}")
        if nail:
            row("depth gained [mm]", lambda s, a: f"{1e3 * s.depth_gain_m:.2f}")
            row("mean per strike [mm]", lambda s, a: f"{1e3 * np.mean([x.depth_gain_m for x in a]):.2f}")
        row("strikes scored", lambda s, a: f"{len(a)}")
        self.board.content = "\n".join(rows)


def _own_onset(t: np.ndarray, f: np.ndarray, t0: float, search_s: float | None = None) -> float | None:
    """The twin's onset nearest ``t0`` (within +-search_s, default TWIN_SEARCH_S), or None."""
    search_s = TWIN_SEARCH_S if search_s is None else search_s
    on = strike_onsets(t, f)
    on = on[np.abs(on - t0) <= search_s] if len(on) else on
    if len(on):
        return float(on[np.argmin(np.abs(on - t0))])
    touch = f > 1e-9
    return t0 if np.any(touch & (np.abs(t - t0) < 0.01)) else None
