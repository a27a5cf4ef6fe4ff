"""The live charts (uPlot in viser's GUI): positions, forces, yanks, the position error
and the force error, each on one unit, against time before now.

- The window follows wall time: it shows the last ``WINDOW_WALL_S`` of *wall* time, so
  at 0.05x the charts show the last 0.2 s of simulated time and slow motion widens an
  impact.
- Each chart has a minimum y range (``ChartSpec.min_span``, about ten times the noise
  at rest: an encoder count is 0.5 um, the RFOB's noise ~0.1 N), so noise is drawn as
  noise; the range follows the data with hysteresis (it is resent only when the data
  leaves it or fills less than a quarter of it), since a new range rebuilds the chart.
- Every chart is decimated on the server to a min/max envelope of ``COLUMNS`` columns
  (core.analysis.envelope), so bandwidth is bounded and a 1 ms spike is never dropped; each
  update copies and decimates only the samples new since the last (measured: less
  than half the CPU of copying and decimating the whole window each time), read from
  the charts' own cursor on the runner's tap (app.live.tap), with no command.
- Axes: fixed width for the tick labels, the unit on each axis, time labelled.
  Double-click a chart (or "Reset chart zoom") to reset its zoom.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numpy as np
import viser.uplot as uplot

from core.analysis.envelope import RollingEnvelope

from ..live.runner import COPY_PIECE  # the most samples one read copies (4 s at 10 kHz)

CHART_CHANNELS = ("t", "x_m", "x_s", "target", "f_m", "f_s", "yank_m", "yank_s")
CH = {c: i for i, c in enumerate(CHART_CHANNELS)}
TWIN_CHANNELS = ("x_s", "f_s")
WINDOW_WALL_S = 4.0  # wall-clock seconds shown; simulated: WINDOW_WALL_S x speed
MIN_WINDOW_S = 0.04  # the shortest simulated window (at 0.01x)
COLUMNS = 250  # min/max pairs per chart (~1 per pixel column)
AXIS_PX = 62  # room for the y tick labels ("-10000" at 11 px)
# room [px] above the plot (half the top y tick label) and right of it (half the last x
# tick label, "1,000"), so no tick label is cut at the chart's edge: top, right, bottom, left
PADDING = (14, 20, 4, 4)
MAIN, OTHER, HAND, TWIN = "#e6553a", "#3a8ee6", "#f0d9a0", "#ff4fd8"


@dataclass(frozen=True)
class ChartSpec:
    """One chart: key, title, y unit, smallest y span drawn [unit], its series labels
    and colours (a twin series is added when the compare twin runs)."""

    key: str
    title: str
    unit: str
    min_span: float
    series: tuple[tuple[str, str], ...]
    twin_label: str = ""


SPECS = (
    ChartSpec("pos", "Position", "mm", 1.0, (("x_m", MAIN), ("x_s", OTHER), ("hand", HAND)), "x_s twin"),
    ChartSpec("force", "Force: f_m on -f_s = transparent", "N", 2.0, (("f_m", MAIN), ("-f_s", OTHER)),
              "-f_s twin"),
    ChartSpec("yank", "Yank", "N/s", 50.0, (("yank_m", MAIN), ("-yank_s", OTHER))),
    ChartSpec("e_p", "Position error e_p = x_m - x_s", "mm", 0.2, (("e_p", "#8fd14f"),)),
    ChartSpec("e_f", "Force error e_f = f_m + f_s", "N", 2.0, (("e_f", "#d14fc4"),)),
)


def window_s(speed: float) -> float:
    """Simulated seconds shown at ``speed``: the last WINDOW_WALL_S of wall time."""
    return max(MIN_WINDOW_S, WINDOW_WALL_S * float(speed))


def y_range(lo: float, hi: float, min_span: float, current: tuple[float, float] | None):
    """The y range to draw data in [lo, hi]: at least ``min_span`` wide, 10 % margin;
    ``current`` is kept while the data stays inside it and fills a quarter of it."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return current or (-min_span / 2, min_span / 2)
    if current is not None:
        c0, c1 = current
        if c0 <= lo and hi <= c1 and (hi - lo) >= 0.25 * (c1 - c0) - 1e-12:
            return current
        if c0 <= lo and hi <= c1 and (c1 - c0) <= min_span * 1.2 + 1e-12:
            return current  # already at the minimum span
    mid, half = 0.5 * (lo + hi), 0.5 * max(hi - lo, min_span) * 1.1
    return (mid - half, mid + half)


def _scales(window: float, yr: tuple[float, float]) -> dict:
    return {"x": uplot.Scale(time=False, range=(-window, 0.0)),
            "y": uplot.Scale(range=(float(yr[0]), float(yr[1]))),
            # the PD mark sits in the bottom tenth, clear of the data's top ticks
            "mode": uplot.Scale(range=(-0.05, 10.0))}


def _axes(unit: str) -> tuple:
    return (uplot.Axis(label="t - now [s]", size=34, labelSize=16),
            uplot.Axis(scale="y", label=f"[{unit}]", size=AXIS_PX, labelSize=16),
            uplot.Axis(scale="mode", side=1, show=False))


class LiveCharts:
    """The live charts in one GUI container (a tab); ``update()`` redraws them from the
    runner's recording (their own cursor on its tap)."""

    def __init__(self, gui, container, runner, atomic=contextlib.nullcontext):
        self.gui, self.container, self.runner = gui, container, runner
        self._atomic = atomic  # the server's: the charts' messages wake viser's loop once
        self.handles: dict = {}
        self._ranges: dict[str, tuple[float, float]] = {}
        self._built: tuple | None = None
        self._envs: dict[str, RollingEnvelope] = {}
        self._envs_T = 0.0
        self._cursor = runner.cursor(CHART_CHANNELS, TWIN_CHANNELS)
        self.build()

    def build(self) -> None:
        """(Re)build the charts for the current twin and speed."""
        v = self.runner.view
        twin, window = v.compare, window_s(v.speed)
        for h in self.handles.values():
            h.remove()
        self.handles = {}
        self._ranges = {}
        for i, spec in enumerate(SPECS):
            self.handles[spec.key] = self._chart(spec, twin, window, 100 + i,
                                                 (-spec.min_span / 2, spec.min_span / 2))
        self._built = (twin, window)
        self._envs = {}  # drawn again from the recording
        self._cursor.restart()

    def _chart(self, spec: ChartSpec, twin: bool, window: float, order: float, yr):
        series = [uplot.Series(label=label, stroke=colour, width=1.5, scale="y")
                  for label, colour in spec.series]
        if twin and spec.twin_label:
            mode = self.runner.view.force_control
            other = "P" if mode == "PD" else "PD"
            series.append(uplot.Series(label=f"{spec.twin_label} ({other})", stroke=TWIN, width=1.5,
                                       dash=(5.0, 3.0), scale="y"))
        series.append(uplot.Series(label="PD on", stroke="#aaaaaa", width=1, scale="mode", dash=(4.0, 4.0)))
        zeros = tuple(np.zeros(2) for _ in range(len(series) + 1))
        with self.container:
            return self.gui.add_uplot(zeros, (uplot.Series(label="t - now [s]"), *series),
                                      title=f"{spec.title} [{spec.unit}]", scales=_scales(window, yr),
                                      axes=_axes(spec.unit), aspect=2.0, order=order, padding=PADDING)

    def _set_range(self, key: str, yr: tuple[float, float]) -> None:
        if self._ranges.get(key) == yr:
            return
        self._ranges[key] = yr
        self.handles[key].scales = _scales(self._built[1], yr)

    def reset_zoom(self) -> None:
        """Rebuild the charts: every zoom back to the full window."""
        self.build()

    def update(self) -> None:
        """Redraw from the newest samples: only those new since the last update are
        copied and decimated (core.analysis.envelope.RollingEnvelope, one per chart)."""
        r = self.runner
        v = r.view
        if self._built != (v.compare, window_s(v.speed)):
            self.build()
        twin, window = self._built
        T = v.params.T_s
        got = self._cursor.read(min(int(round(window / T)), COPY_PIECE))
        data, tw = got.main, got.twin
        v = got.view or v  # the view these samples were published with
        if got.fresh or not self._envs or self._envs_T != T:
            self._envs = {s.key: RollingEnvelope.over(len(s.series) + (1 if twin and s.twin_label else 0) + 1,
                                                      window, T, COLUMNS) for s in SPECS}
            self._envs_T = T
        if data.shape[1]:
            t = data[CH["t"]]
            g = lambda k: data[CH[k]]  # noqa: E731
            rows = {
                "pos": [1e3 * g("x_m"), 1e3 * g("x_s"), 1e3 * g("target")],
                "force": [g("f_m"), -g("f_s")],
                "yank": [g("yank_m"), -g("yank_s")],
                "e_p": [1e3 * (g("x_m") - g("x_s"))],
                "e_f": [g("f_m") + g("f_s")],
            }
            if twin:
                k = 0 if tw is None else min(tw.shape[1], t.shape[0])
                for key, row, scale in (("pos", 0, 1e3), ("force", 1, -1.0)):
                    # the twin started later than the window: hold its first sample (no NaN gaps)
                    y = np.full(t.shape, scale * tw[row, -k] if k else 0.0)
                    if k:
                        y[-k:] = scale * tw[row, -k:]
                    rows[key].append(y)
            mode = mode_series(t, v)
            i0 = int(round(t[0] / T))  # the control step: columns at fixed steps
            for key, ys in rows.items():
                self._envs[key].add(i0, t, np.vstack([*ys, mode]))
        drawn = []
        for spec in SPECS:
            xd, yd = self._envs[spec.key].view()
            if xd.shape[0] < 2:
                continue
            data_rows = yd[:-1]
            finite = data_rows[np.isfinite(data_rows)]  # the envelope keeps every extreme
            drawn.append((spec, xd, yd, finite))
        # only the sending in one block: while a block is open viser sends nothing at all,
        # so a long one (a whole frame, measured) starved the page of every message
        with self._atomic():
            for spec, xd, yd, finite in drawn:
                if finite.size:
                    self._set_range(spec.key, y_range(float(finite.min()), float(finite.max()),
                                                      spec.min_span, self._ranges.get(spec.key)))
                self.handles[spec.key].data = (xd - xd[-1], *yd)


def mode_series(t: np.ndarray, v) -> np.ndarray:
    """1 where PD ran, 0 where P did, at times ``t`` (from the view's mode switches)."""
    switches = list(v.mode_switches)
    cur = 1.0 if v.force_control == "PD" else 0.0
    if not switches:
        return np.full(t.shape, cur)
    times = np.array([s[0] for s in switches])
    vals = np.array([1.0 if s[1] == "PD" else 0.0 for s in switches])
    first = 1.0 - vals[0]  # the mode before the first switch
    idx = np.searchsorted(times, t, side="right")
    return np.where(idx == 0, first, vals[np.maximum(idx - 1, 0)])
