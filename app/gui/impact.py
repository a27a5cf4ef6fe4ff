"""The impact view: every strike captured at the full 10 kHz rate and frozen until the
next, the compare twin overlaid, and a scoreboard per mode.

A *strike* and its score (peak force, settling time, oscillations, nail depth gained)
are defined in core.analysis.strikes. Each strike is shown from ``BEFORE_S`` before to ``AFTER_S``
after its onset, every sample (no decimation: 1700 points, sent once per strike); the
twin's curve is aligned on the twin's own onset (P and PD reach the wall at different
times). ``SCORE_S`` after the onset (or at the next strike, if sooner) the scoreboard
gets each mode's score. Every strike's score is kept, per mode (a small bounce that
counts as a strike never hides the strikes before it): the scoreboard gives each mode's
medians and totals over all of them, the newest strikes one line each, and one plain
sentence saying which mode settled faster and struck softer (the definitions of
docs/results/results.md: force settling of f_s, 5 % band, from the first contact;
peak true contact force f_env). A restart of the run (Set it up, Reset, a scenario
switch) clears all of it; the twin's curve is drawn only where the twin has samples.
"""

from __future__ import annotations

import math

import numpy as np
import viser.uplot as uplot

from core.analysis.strikes import SETTLING_NAME, StrikeScore, score_strike, strike_onsets

from .charts import MAIN, PADDING, TWIN

BEFORE_S, AFTER_S = 0.02, 0.15
SCORE_S = 0.5
TWIN_SEARCH_S = 0.3  # P and PD strike at different times; strikes of a swing are >= 0.5 s apart
CHANNELS = ("t", "f_env", "nail_depth", "f_s")
HISTORY_LINES = 8  # the newest strikes listed one line each
WAITING = "**Impact view**: waiting for the first contact"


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
        self._twin_until: float | None = None  # the shown twin curve ends here [ms]; None: complete
        self._scenario = runner.view.scenario.name
        self._clear_requested = False
        self._cursor = None  # its own cursor on the runner's tap, when no frame hands it samples
        self.scores: dict[str, list[StrikeScore]] = {}
        self.history: list[tuple[float, dict[str, StrikeScore]]] = []  # (onset, {mode: score}) per strike
        with container:
            self.md_title = gui.add_markdown(WAITING, order=order)
            self.chart = gui.add_uplot(
                (np.zeros(2), np.zeros(2), np.zeros(2)),
                (uplot.Series(label="t - onset [ms]"),
                 uplot.Series(label="f_env", stroke=MAIN, width=1.5),
                 uplot.Series(label="f_env twin", stroke=TWIN, width=1.5, dash=(5.0, 3.0))),
                title="Impact: true contact force f_env [N], each run from its own onset",
                scales={"x": uplot.Scale(time=False, range=(-1e3 * BEFORE_S, 1e3 * AFTER_S))},
                axes=(uplot.Axis(label="t - onset [ms]", size=34, labelSize=16),
                      uplot.Axis(label="[N]", size=62, labelSize=16)),
                aspect=2.0, order=order + 1, padding=PADDING)
            self.board = gui.add_markdown("", order=order + 2)

    def request_clear(self) -> None:
        """Clear at the next frame, on the frame thread (for GUI callbacks on other threads)."""
        self._clear_requested = True

    def clear(self) -> None:
        """Forget the strikes and blank the chart, its title and the scoreboard (the run
        restarted: nothing of the previous run is shown)."""
        self.strikes = 0
        self.scores = {}
        self.history = []
        self._pending = []
        self._touch_t = None
        self._shown = self._twin_until = None
        self._last_t, self._last_f = -1.0, 0.0
        self.chart.data = (np.array([-1e3 * BEFORE_S, 1e3 * AFTER_S]), np.full(2, np.nan), np.full(2, np.nan))
        self.md_title.content = WAITING
        self.board.content = ""

    def frame(self, t: np.ndarray | None = None, f_env: np.ndarray | None = None) -> None:
        """Look for new strikes in the newest samples (``t``, ``f_env``: those since the
        last frame, as the viewer's frame read them from the runner's tap; None: read
        them here, from the view's own cursor); show and score the due ones."""
        r = self.runner
        v = r.view
        if self._clear_requested or v.t < self._last_t or v.scenario.name != self._scenario:  # restarted
            self._clear_requested = False
            self._scenario = v.scenario.name
            self.clear()
        if t is None or f_env is None:
            if self._cursor is None:
                self._cursor = r.cursor(("t", "f_env"))
            new = self._cursor.read(int(round(1.05 / v.params.T_s))).main
            t, f_env = new[0], new[1]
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
        # the twin struck later than the main run: draw more of its curve as its samples come
        if self._shown is not None and self._twin_until is not None \
                and now < self._shown + AFTER_S + TWIN_SEARCH_S + 0.1:
            self._show(self._shown, v.compare)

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
        yt = np.full_like(y, np.nan)  # no twin (or no samples of it yet): nothing drawn
        self._twin_until = None
        if compare:
            tw = self._window(True, t0, BEFORE_S + AFTER_S)
            t1 = _own_onset(tw[0], tw[1], t0)
            if t1 is not None and tw.shape[1]:
                xt = 1e3 * (tw[0] - t1)
                yt = np.interp(x, xt, tw[1], left=np.nan, right=np.nan)  # never a 0 it did not have
                if xt[-1] < x[-1] - 1e-6:
                    self._twin_until = float(xt[-1])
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
        got = {}
        s = score_strike(d[0], d[1], d[2], t0, end, f_s=d[3])
        if math.isfinite(s.peak_N):  # a strike with no samples left (a restart) is not scored
            got[mode] = s
        if v.compare:
            other = "P" if mode == "PD" else "PD"
            tw = self._window(True, t0, end - t0 + BEFORE_S)
            t1 = _own_onset(tw[0], tw[1], t0)
            if t1 is not None:
                s = score_strike(tw[0], tw[1], tw[2], t1, t1 + (end - t0), f_s=tw[3])
                if math.isfinite(s.peak_N):
                    got[other] = s
        for m, s in got.items():
            self.scores.setdefault(m, []).append(s)
        if got:
            self.history.append((t0, got))
        self._render_board(v)

    def _render_board(self, v) -> None:
        self.board.content = board_text(self.scores, self.history, v.force_control,
                                        v.scenario.environment == "nail")


def _fmt(x: float, scale: float, digits: int, never: str = "n/a") -> str:
    """``x * scale`` with ``digits`` decimals, or ``never`` when it is not finite (no "nan")."""
    return f"{x * scale:.{digits}f}" if math.isfinite(x) else never


def _median(values) -> float:
    a = np.array([x for x in values if math.isfinite(x)], float)
    return float(np.median(a)) if a.size else math.nan


def _settled(scores: list[StrikeScore]) -> tuple[float, int]:
    """(median force settling [s] of the strikes that settled, how many did)."""
    done = [s.settling_s for s in scores if math.isfinite(s.settling_s)]
    return _median(done), len(done)


def verdict_line(scores: dict[str, list[StrikeScore]], main: str) -> str:
    """One plain sentence: which mode settled faster (lower median force settling over its
    strikes that settled: results.md's definition) and which struck softer (lower median
    peak f_env), or "" with fewer than one strike scored in each mode."""
    other = "P" if main == "PD" else "PD"
    if not scores.get(main) or not scores.get(other):
        return ""
    (sa, na), (sb, nb) = _settled(scores[main]), _settled(scores[other])
    pa, pb = _median(s.peak_N for s in scores[main]), _median(s.peak_N for s in scores[other])
    if na and nb:
        fast, tf, ts = (main, sa, sb) if sa < sb else (other, sb, sa)
        settle = (f"{fast} settled faster (median force settling {1e3 * tf:.0f} ms against {1e3 * ts:.0f} ms)"
                  if sa != sb else f"both settled alike (median force settling {1e3 * sa:.0f} ms)")
    elif na or nb:
        fast = main if na else other
        settle = f"only {fast} settled within {1e3 * SCORE_S:.0f} ms"
    else:
        settle = f"neither settled within {1e3 * SCORE_S:.0f} ms"
    soft, fs_, fh = (main, pa, pb) if pa < pb else (other, pb, pa)
    strike = (f"{soft} struck softer (median peak f_env {fs_:.0f} N against {fh:.0f} N)" if pa != pb
              else f"both struck alike ({pa:.0f} N median peak)")
    return f"**In short:** {settle}; {strike}."


def board_text(scores: dict[str, list[StrikeScore]], history: list, main: str, nail: bool) -> str:
    """The scoreboard (markdown): per mode, figures over every strike scored; the newest
    strikes one line each; the plain verdict line."""
    modes = [m for m in (main, "P" if main == "PD" else "PD") if scores.get(m)]
    if not modes:
        return ""
    cols = " | ".join(f"{m}{' (twin)' if m != main else ''}" for m in modes)
    rows = [f"| over every strike | {cols} |", "|---|" + "---|" * len(modes)]

    def row(name, fn):
        rows.append(f"| {name} | " + " | ".join(fn(scores[m]) for m in modes) + " |")

    row("strikes scored", lambda a: f"{len(a)}")
    row("median peak f_env [N]", lambda a: _fmt(_median(s.peak_N for s in a), 1, 1))
    row(f"median {SETTLING_NAME} [ms]", lambda a: (
        f"{_fmt(_settled(a)[0], 1e3, 0)} ({_settled(a)[1]} of {len(a)} settled)" if _settled(a)[1]
        else f"none in {1e3 * SCORE_S:.0f}"))
    row("median oscillations", lambda a: _fmt(_median(s.oscillations for s in a), 1, 0))
    if nail:
        row("nail depth gained [mm]", lambda a: _fmt(sum(s.depth_gain_m for s in a
                                                         if math.isfinite(s.depth_gain_m)), 1e3, 2))
    lines = []
    for k, (t0, got) in list(enumerate(history, 1))[-HISTORY_LINES:][::-1]:
        parts = [f"{m} {_fmt(s.peak_N, 1, 0)} N, "
                 f"{_fmt(s.settling_s, 1e3, 0, 'not settled')}{' ms' if math.isfinite(s.settling_s) else ''}"
                 + (f", +{_fmt(s.depth_gain_m, 1e3, 2)} mm" if nail else "")
                 for m, s in sorted(got.items(), key=lambda kv: kv[0] != main)]
        lines.append(f"strike {k} (t = {t0:.2f} s): " + "; ".join(parts))
    out = "\n".join(rows)
    if lines:
        what = "peak f_env, force settling" + (", depth" if nail else "")
        out += f"\n\n**Every strike**, newest first ({what}):  \n" + "  \n".join(lines)
    line = verdict_line(scores, main)
    return out + ("\n\n" + line if line else "")


def _own_onset(t: np.ndarray, f: np.ndarray, t0: float, search_s: float | None = None) -> float | None:
    """The twin's onset nearest ``t0`` (within +-search_s, default TWIN_SEARCH_S), or None."""
    search_s = TWIN_SEARCH_S if search_s is None else search_s
    on = strike_onsets(t, f)
    on = on[np.abs(on - t0) <= search_s] if len(on) else on
    if len(on):
        return float(on[np.argmin(np.abs(on - t0))])
    touch = f > 1e-9
    return t0 if np.any(touch & (np.abs(t - t0) < 0.01)) else None
