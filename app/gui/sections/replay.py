"""The "Replay" folder of the control panel: the last 10 s of the live run's hand input,
replayed headless through the other force-control mode (core.replay), drawn beside
what the live run did, with both runs' figures (issue 14): the slave's force over the
10 s, and the impact view's strikes (app.gui.impact: onsets, peak force, settling time,
oscillations, nail depth gained) scored in both runs, with the last strike of each
overlaid on its own onset.

The replay runs on a worker thread (one at a time; a click while one runs is refused
with a notification), never on the runner's thread or viser's event loop: it reads the
runner only through ``Runner.input_log`` and ``Runner.samples``, the command path.
:func:`add_replay_folder` adds it to an :class:`app.gui.panel.Panel` with one call.
"""

from __future__ import annotations

import logging
import threading

import numpy as np
import viser.uplot as uplot

import core
from core.analysis.envelope import minmax_envelope
from core.analysis.strikes import SETTLING_NAME, score_strike, strike_onsets
from core.metrics import settling_time

from ...live.pair import other_mode
from ..charts import PADDING
from ..impact import AFTER_S, BEFORE_S, SCORE_S

log = logging.getLogger("yanksim.panel")
REPLAY_S = 10.0
COLUMNS = 300
CHANNELS = ("t", "x_s", "f_s", "f_env", "nail_depth")


def compare(live: np.ndarray, replayed: core.Result) -> dict:
    """The live samples (``CHANNELS`` x time, as Runner.samples) and a replay over the same
    steps, cut to their overlap: {"t", "live", "replay"} with t relative to the end, and
    each run's figures (peak force on the slave [N], its settling time [s] after the peak,
    the slave's final position [m])."""
    t_live = live[0]
    first = int(np.searchsorted(t_live, replayed.t[0] - 1e-9))
    n = min(len(replayed.t), len(t_live) - first)
    t = replayed.t[:n]
    runs = {"live": live[2, first:first + n], "replay": replayed.f_s[:n]}
    out = {"t": t - t[-1] if n else t, "n": n}
    for name, f_s in runs.items():
        force = f_s  # the slave's reaction force estimate (RFOB), + when the environment pushes back
        k = int(np.argmax(force)) if n else 0
        ts = settling_time(t[k:], force[k:], band=0.05) if n - k > 2 else float("nan")
        out[name] = {"force": force, "peak_N": float(force[k]) if n else float("nan"),
                     "settling_s": float(ts)}
    out["x_s_end_m"] = {"live": float(live[1, first + n - 1]) if n else float("nan"),
                        "replay": float(replayed.x_s[n - 1]) if n else float("nan")}
    for name, f_env, depth in (("live", live[3, first:first + n], live[4, first:first + n]),
                               ("replay", replayed.f_env[:n], replayed.nail_depth[:n])):
        out[name]["strikes"] = strikes(t, f_env, depth, runs[name])
    return out


def strikes(t: np.ndarray, f_env: np.ndarray, depth: np.ndarray, f_s: np.ndarray | None = None) -> dict:
    """The impact view's strikes in one run: onsets, each scored until the next (at most
    SCORE_S; force settling timed on ``f_s`` when given, as the impact view does), and the
    last one's window (BEFORE_S before to AFTER_S after its onset)."""
    onsets = strike_onsets(t, f_env) if len(t) else np.empty(0)
    ends = np.r_[onsets[1:], np.inf] if len(onsets) else onsets
    scores = [score_strike(t, f_env, depth, t0, min(t1, t0 + SCORE_S), f_s=f_s)
              for t0, t1 in zip(onsets, ends, strict=True)]
    last = None
    if len(onsets):
        sel = (t >= onsets[-1] - BEFORE_S) & (t < onsets[-1] + AFTER_S)
        last = {"t": t[sel] - onsets[-1], "f_env": f_env[sel]}
    return {"onsets": onsets, "scores": scores, "last": last}


def _live_and_replay(gui, x_label: str, title: str, x_scale):
    """A chart of two runs over ``x_label``: the live one and its replay."""
    return gui.add_uplot(tuple(np.zeros(2) for _ in range(3)),
                         (uplot.Series(label=x_label),
                          uplot.Series(label="live", stroke="#f39c12", width=1.5),
                          uplot.Series(label="replay", stroke="#5dade2", width=1.5)),
                         title=title, scales={"x": x_scale}, aspect=2.0, padding=PADDING)


class ReplayFolder:
    """The button, the comparison chart and its figures; see the module docstring."""

    def __init__(self, panel):
        self.runner = panel.runner
        gui = panel.server.gui
        with gui.add_folder("Replay (same hand, other mode)"):
            gui.add_markdown("Your last 10 s of hand input, replayed through the other force-control mode.")
            self.button = gui.add_button("Replay last 10 s in the other mode")
            self.summary = gui.add_markdown("")
            self.chart = _live_and_replay(gui, "t - end [s]", "Slave reaction force f_s [N]: live vs replay",
                                          uplot.Scale(time=False))
            self.impact = _live_and_replay(gui, "t - onset [s]",
                                           "Last strike, each on its own onset: true contact force f_env [N]",
                                           uplot.Scale(time=False, range=(-BEFORE_S, AFTER_S)))
        self._busy = threading.Lock()
        self.last: dict | None = None  # the latest comparison (for tests and the curious)

        @self.button.on_click
        def _(event):
            if not self._busy.acquire(blocking=False):
                if event.client is not None:
                    event.client.add_notification("Replay", "a replay is already running", color="yellow",
                                                  auto_close_seconds=3.0)
                return
            threading.Thread(target=self._run, args=(event.client,), name="yanksim-replay",
                             daemon=True).start()

    def _run(self, client) -> None:
        try:
            self.last = self.replay()
            self._show(self.last)
        except Exception as e:  # never let a GUI action break the app
            log.exception("replay failed")
            if client is not None:
                client.add_notification("Replay failed", str(e), color="red", auto_close_seconds=6.0)
        finally:
            self._busy.release()

    def replay(self) -> dict:
        """Take the input log, replay it in the other mode, and compare with the live run."""
        r = self.runner
        mode = r.view.force_control
        other = other_mode(mode)
        logd = r.input_log(REPLAY_S)
        live = r.samples(REPLAY_S + 2.5, channels=CHANNELS)  # the log starts at a checkpoint
        rep = core.replay(logd, force_control=other)
        c = compare(live, rep)
        c["modes"] = {"live": mode, "replay": other}
        return c

    def _show(self, c: dict) -> None:
        if c["n"] < 2:
            self.summary.content = "Nothing to replay yet: move the hand first."
            return
        xd, yd = minmax_envelope(c["t"], np.vstack([c["live"]["force"], c["replay"]["force"]]), COLUMNS)
        self.chart.data = (xd, *yd)

        self._show_impacts(c)

        def fig(name):
            d = c[name]
            st = d["strikes"]["scores"]
            if st:
                def med(k):
                    a = [getattr(x, k) for x in st if np.isfinite(getattr(x, k))]
                    return float(np.median(a)) if a else float("nan")
                depth = sum(x.depth_gain_m for x in st if np.isfinite(x.depth_gain_m))
                settle = med("settling_s")
                settle_txt = f"{1e3 * settle:.0f} ms" if np.isfinite(settle) else "none settled"
                strikes_txt = (f"; {len(st)} strikes: median strike peak f_env {med('peak_N'):.2f} N, median "
                               f"{SETTLING_NAME} {settle_txt}, nail +{1e3 * depth:.2f} mm")
            else:
                strikes_txt = "; no strikes"
            return f"peak slave force f_s (RFOB, whole 10 s) {d['peak_N']:.2f} N{strikes_txt}"
        m = c["modes"]
        self.summary.content = (f"**live ({m['live']})**: {fig('live')}  \n"
                                f"**replay ({m['replay']})**: {fig('replay')}  \n"
                                f"over the last {-c['t'][0]:.1f} s")

    def _show_impacts(self, c: dict) -> None:
        a, b = c["live"]["strikes"]["last"], c["replay"]["strikes"]["last"]
        if a is None and b is None:
            return
        # one time base (the live strike's, else the replay's); the other resampled onto it
        base = a if a is not None else b
        t = base["t"]
        ys = [np.interp(t, w["t"], w["f_env"], left=np.nan, right=np.nan) if w is not None
              else np.full(t.shape, np.nan) for w in (a, b)]
        self.impact.data = (t, *[np.nan_to_num(y) for y in ys])


def add_replay_folder(panel) -> ReplayFolder:
    """Add the Replay folder to ``panel`` (an app.gui.panel.Panel)."""
    return ReplayFolder(panel)
