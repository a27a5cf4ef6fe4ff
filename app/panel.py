"""The control panel (viser GUI): the live P/PD toggle, gain and filter sliders,
scenario and run controls, operator buttons, recording export, and uPlot charts.

User changes go to the runner's one command path; a refused value (outside its rule,
e.g. eqs. 40-42 for the filter) raises a notification to that user and the control
springs back. Changes made elsewhere (the HTTP API, another tab) are pulled into the
controls by :meth:`Panel.sync`, as programmatic updates (``event.client is None``),
which the callbacks ignore.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as uplot

import core
from core.envelope import minmax_envelope

from .downloads import send_csv
from .panel_channel import add_channel_folder
from .panel_replay import add_replay_folder
from .panel_transparency import add_transparency_tab
from .runner import SPEED_RANGE, Runner

log = logging.getLogger("yanksim.panel")
CHART_CHANNELS = ("t", "x_m", "x_s", "target", "f_m", "f_s", "yank_m", "yank_s")
CH = {c: i for i, c in enumerate(CHART_CHANNELS)}  # rows of what update_charts reads
WINDOW_S = 4.0
COLUMNS = 300  # min/max pairs per chart (~1 per pixel column): <= 600 points a series


@dataclass
class SliderSpec:
    label: str
    name: str  # parameter name for SimParams.replace
    lo: float
    hi: float
    step: float
    get: Callable[[core.SimParams], float]
    log10: bool = False  # the slider shows log10 of the value
    hint: str = ""


SLIDERS = (
    SliderSpec("y1 (position P) [1/s^2]", "y1", 100, 20000, 100, lambda p: p.controller.y1,
               hint="eq. 27: e_p'' + w1 e_p' + y1 e_p = 0"),
    SliderSpec("w1 (position D) [1/s]", "w1", 10, 1000, 5, lambda p: p.controller.w1),
    SliderSpec("y2 (force P) [1/s^2]", "y2", 1, 500, 1, lambda p: p.controller.y2,
               hint="eq. 28: e_f'' + w2 e_f' + y2 e_f = 0"),
    SliderSpec("w2 (force D, yank) [1/s]", "w2", 0, 50, 0.5, lambda p: p.controller.w2,
               hint="used in PD only; P is w2 = 0"),
    SliderSpec("eta = k_es/k_em", "eta", 0.1, 10, 0.05, lambda p: p.controller.eta,
               hint="sigma1 = eta/(eta+1), sigma2 = 1/(eta+1); sigma3 kept"),
    SliderSpec("alpha", "alpha", 0.01, 1.99, 0.01, lambda p: p.filter.alpha, hint="eq. 40: 0 < alpha < 2"),
    SliderSpec("log10 beta", "beta", -6, 0.5, 0.05, lambda p: p.filter.beta, log10=True,
               hint="eq. 41: 0 < beta < 4 - 2 alpha"),
    SliderSpec("log10 gamma", "gamma", -8, 0, 0.05, lambda p: p.filter.gamma, log10=True,
               hint="eq. 42: 0 < gamma < 4 alpha beta / (2 - alpha)"),
    SliderSpec("DOB cutoff g_dis [rad/s]", "g_dis_radps", 100, 5000, 50, lambda p: p.observers.g_dis_radps),
    SliderSpec("RFOB cutoff g_reac [rad/s]", "g_reac_radps", 100, 5000, 50,
               lambda p: p.observers.g_reac_radps),
    SliderSpec("hand stiffness [N/m]", "hand_stiffness_Npm", 20, 2000, 10,
               lambda p: p.operator.hand_stiffness_Npm),
    SliderSpec("log10 wall stiffness [N/m]", "wall_stiffness_Npm", 1, 6, 0.1,
               lambda p: p.environment.wall_stiffness_Npm, log10=True,
               hint="small force steps, Table I filter: PD settles faster on 178-1.8e3 and 5.6e4-1e6 N/m, "
                    "slower on 17.8-100 and 5.6e3-3.2e4 N/m; a 10x filter is unstable on 3.2e4-5.6e4 N/m "
                    "(yanksim reproduce)"),
)

# Yank-filter bandwidth presets: Table I's beta, gamma scaled by s and s^2 (the filter's
# poles scale by s). The bandwidth shown is |s| of the filter's slow pole pair, exact.
TABLE_I_FILTER = core.FilterParams()


def _filter_bandwidth_hz(k: float) -> float:
    from core.linearize import abg_poles

    f = TABLE_I_FILTER
    s = abg_poles(f.alpha, f.beta * k, f.gamma * k * k, core.SimParams().T_s)[1]
    return float(abs(s[np.argmax(s.imag)]) / (2 * math.pi))


FILTER_PRESETS = {(f"Table I x{k}" if k > 1 else "Table I") + f" ({_filter_bandwidth_hz(k):.1f} Hz)": k
                  for k in (1, 3, 10, 30)}


def _to_slider(spec: SliderSpec, value: float) -> float:
    v = math.log10(value) if spec.log10 else value
    return float(min(spec.hi, max(spec.lo, round(v / spec.step) * spec.step)))


def _from_slider(spec: SliderSpec, v: float) -> float:
    """The parameter value of slider position ``v``; ValueError outside what the slider
    shows (a client can send any number: viser does not clamp on the server side)."""
    x = _within(spec.label, v, spec.lo, spec.hi)
    return 10.0 ** x if spec.log10 else x


def _within(label: str, v, lo: float, hi: float) -> float:
    """``v`` as a float if it is a finite number in [lo, hi] (the control's range)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise ValueError(f"{label} = {v!r}: must be a number within the control's range [{lo:g}, {hi:g}]")
    return float(v)


class Panel:
    """The GUI controls and charts of one viser server, wired to the runner's commands."""

    def __init__(self, server: viser.ViserServer, runner: Runner):
        self.server, self.runner = server, runner
        self.queued_bytes: Callable[[], int] = lambda: 0  # the viewer tells what waits to be sent
        v = runner.view
        gui = server.gui
        self._seen_version = -1
        gui.configure_theme(control_layout="fixed", control_width="medium", dark_mode=True,
                            show_share_button=False)
        gui.add_markdown("**Force control** — P: w2 = 0, the usual scheme; PD: with yank (the paper)")
        self.pd = gui.add_checkbox("PD force control (yank)", v.force_control == "PD",
                                   hint="toggle live: the state does not jump")
        self.mode_md = gui.add_markdown("")
        self.status = gui.add_markdown("")
        with gui.add_folder("Operator"):
            self.robot = gui.add_button("Operator robot: 5.8 N push (exp. 1)")
            self.hammer = gui.add_button("Auto-hammer (exp. 2)")
            gui.add_markdown("Grab the orange handle to take over again.")
        with gui.add_folder("Scenario and run"):
            self.scenario = gui.add_dropdown("Scenario", tuple(core.SCENARIOS),
                                             initial_value=v.scenario.name)
            self.reset = gui.add_button("Reset (pulls the nail out)")
            self.pause = gui.add_checkbox("Pause", v.paused)
            self.step = gui.add_button("Single step (1 ms)")
            self.speed = gui.add_slider("Speed (x real time)", *SPEED_RANGE, 0.01, v.speed)
            self.compare = gui.add_checkbox("Compare P and PD (twin)", False,
                                            hint="a twin runs the other mode on the same hand input")
        with gui.add_folder("Gains and filter"):
            self.sliders = {}
            for spec in SLIDERS:
                h = gui.add_slider(spec.label, spec.lo, spec.hi, spec.step,
                                   _to_slider(spec, spec.get(v.params)), hint=spec.hint or None)
                self.sliders[spec.name] = (spec, h)
            self.preset = gui.add_dropdown("Yank filter bandwidth", (*FILTER_PRESETS, "custom"),
                                           initial_value=self._preset_name(v.params))
            self.derived = gui.add_markdown("")
        with gui.add_folder("Record"):
            self.rec_seconds = gui.add_slider("Seconds to export", 1.0, 30.0, 1.0, 10.0)
            self.export = gui.add_button("Export CSV")
        self.chart_panel = gui.add_panel()
        self._chart_tab = self.chart_panel.add_tab("Live charts (last 4 s)", viser.Icon.CHART_LINE)
        self.charts = self._make_charts()
        self.chart_panel.dock_left()
        self.chart_panel.set_width(440)
        self._wire()
        self.sync(force=True)
        self.channel = add_channel_folder(self)  # delay, architecture, passivity (app.panel_channel)
        self.replay = add_replay_folder(self)  # the same hand through the other mode (app.panel_replay)
        self.transparency = add_transparency_tab(self)  # Z_t and Z-width, live (app.panel_transparency)

    # -- charts --------------------------------------------------------------------------
    def _make_charts(self) -> dict:
        gui = self.server.gui
        x_scale = {"x": uplot.Scale(time=False, range=(-WINDOW_S, 0.0)),
                   "mode": uplot.Scale(range=(-0.05, 1.05))}
        mode_series = uplot.Series(label="PD on (1) / P (0)", stroke="#aaaaaa", width=1, scale="mode",
                                   dash=(4.0, 4.0))
        axes = (uplot.Axis(), uplot.Axis(), uplot.Axis(scale="mode", side=1, show=False))

        def chart(title, series, order):
            zeros = tuple(np.zeros(2) for _ in range(len(series) + 2))
            with self._chart_tab:
                return gui.add_uplot(zeros, (uplot.Series(label="t - now [s]"), *series, mode_series),
                                     title=title, scales=x_scale, axes=axes, aspect=2.2, order=order)

        twin = self.runner.view.compare
        self._charts_twin = twin
        return {
            "pos": chart("Position [mm]", (uplot.Series(label="x_m", stroke="#e6553a", width=1.5),
                                           uplot.Series(label="x_s", stroke="#3a8ee6", width=1.5),
                                           uplot.Series(label="hand", stroke="#f0d9a0", width=1)), 100),
            "force": chart("Force [N]: f_m on -f_s = transparent",
                           (uplot.Series(label="f_m", stroke="#e6553a", width=1.5),
                            uplot.Series(label="-f_s", stroke="#3a8ee6", width=1.5),
                            *((uplot.Series(label="-f_s twin", stroke="#e04040", width=1, dash=(3.0, 2.0)),)
                              if twin else ())), 101),
            "yank": chart("Yank [N/s]", (uplot.Series(label="yank_m", stroke="#e6553a", width=1.5),
                                         uplot.Series(label="-yank_s", stroke="#3a8ee6", width=1.5)), 102),
            "err": chart("Errors: e_p [mm], e_f [N]",
                         (uplot.Series(label="e_p = x_m - x_s", stroke="#8fd14f", width=1.5),
                          uplot.Series(label="e_f = f_m + f_s", stroke="#d14fc4", width=1.5)), 103),
        }

    def rebuild_charts(self) -> None:
        """New charts (the twin's trace comes or goes)."""
        for h in self.charts.values():
            h.remove()
        self.charts = self._make_charts()

    def update_charts(self) -> None:
        """Redraw the charts from the newest samples (a copy through the command path)."""
        r = self.runner
        data = r.samples(WINDOW_S, channels=CHART_CHANNELS)
        if data.shape[1] < 2:
            return
        twin = r.samples(WINDOW_S, twin=True, channels=("f_s",)) if self._charts_twin else None
        t = data[CH["t"]]
        now = t[-1]
        g = lambda k: data[CH[k]]  # noqa: E731
        mode = self._mode_series(t, r.view)
        rows = {
            "pos": [1e3 * g("x_m"), 1e3 * g("x_s"), 1e3 * g("target")],
            "force": [g("f_m"), -g("f_s")],
            "yank": [g("yank_m"), -g("yank_s")],
            "err": [1e3 * (g("x_m") - g("x_s")), g("f_m") + g("f_s")],
        }
        if twin is not None:
            tw = np.full(t.shape, np.nan)
            if twin.shape[1]:
                k = min(twin.shape[1], t.shape[0])
                tw[-k:] = -twin[0, -k:]
            rows["force"].append(np.nan_to_num(tw, nan=0.0))
        with self.server.atomic():
            for key, ys in rows.items():
                xd, yd = minmax_envelope(t - now, np.vstack(ys + [mode]), COLUMNS)
                self.charts[key].data = (xd, *[np.nan_to_num(y) for y in yd])

    @staticmethod
    def _mode_series(t: np.ndarray, v) -> np.ndarray:
        switches = list(v.mode_switches)
        cur = 1.0 if v.force_control == "PD" else 0.0
        if not switches:
            return np.full(t.shape, cur)
        times = np.array([s[0] for s in switches])
        vals = np.array([1.0 if s[1] == "PD" else 0.0 for s in switches])
        first = 1.0 - vals[0]  # the mode before the first switch
        idx = np.searchsorted(times, t, side="right")
        return np.where(idx == 0, first, vals[np.maximum(idx - 1, 0)])

    # -- callbacks -----------------------------------------------------------------------
    def _refuse(self, client, err: Exception) -> None:
        if client is not None:
            client.add_notification("Refused", str(err), color="red", auto_close_seconds=6.0)
        self.sync(force=True)

    def _wire(self) -> None:
        r = self.runner

        def user(fn):
            async def cb(event):
                if event.client is None:  # our own programmatic update
                    return
                try:
                    fn(event)
                except ValueError as e:
                    self._refuse(event.client, e)
                except Exception as e:  # never let a GUI callback break the app
                    log.exception("GUI callback failed")
                    self.runner.errors.add()
                    self._refuse(event.client, e)
            return cb

        self.pd.on_update(user(lambda e: r.set_force_control("PD" if self.pd.value else "P")))
        self.robot.on_click(user(lambda e: r.set_operator("constant")))
        self.hammer.on_click(user(lambda e: r.set_operator("hammer")))
        self.scenario.on_update(user(lambda e: r.set_scenario(self.scenario.value)))
        self.reset.on_click(user(lambda e: r.reset()))
        self.pause.on_update(user(lambda e: r.set_run(paused=bool(self.pause.value))))
        self.step.on_click(user(self._single_step))
        self.speed.on_update(user(lambda e: r.set_run(
            speed=_within("speed", self.speed.value, *SPEED_RANGE))))
        self.compare.on_update(user(lambda e: r.set_compare(bool(self.compare.value))))
        self.export.on_click(self._export)
        self.preset.on_update(user(self._apply_preset))
        for name, (spec, h) in self.sliders.items():
            h.on_update(user(lambda e, n=name, sp=spec, hh=h:
                             r.set_params(**{n: _from_slider(sp, hh.value)})))

    @staticmethod
    def _preset_name(p: core.SimParams) -> str:
        for name, k in FILTER_PRESETS.items():
            f = TABLE_I_FILTER
            if (math.isclose(p.filter.alpha, f.alpha)
                    and math.isclose(p.filter.beta, f.beta * k, rel_tol=1e-6)
                    and math.isclose(p.filter.gamma, f.gamma * k * k, rel_tol=1e-6)):
                return name
        return "custom"

    def _apply_preset(self, event) -> None:
        k = FILTER_PRESETS.get(self.preset.value)
        if k is not None:
            f = TABLE_I_FILTER
            self.runner.set_params(alpha=f.alpha, beta=f.beta * k, gamma=f.gamma * k * k)

    def _single_step(self, event) -> None:
        done = self.runner.single_step(10)
        if done.startswith("paused"):  # it was running: say why it stopped
            event.client.add_notification("Single step", f"{done}. Untick Pause to run again.",
                                          color="blue", auto_close_seconds=6.0)
        self.sync(force=True)

    async def _export(self, event) -> None:
        if event.client is None:
            return
        try:
            seconds = _within("seconds to export", self.rec_seconds.value, 1.0, 30.0)
            await send_csv(event.client, self.runner, seconds, self.queued_bytes)
        except ValueError as e:
            self._refuse(event.client, e)
        except Exception as e:  # never let a GUI callback break the app
            log.exception("export failed")
            self.runner.errors.add()
            self._refuse(event.client, e)

    # -- pull state into the controls ----------------------------------------------------
    def sync(self, force: bool = False) -> None:
        """Pull changes made elsewhere (API, other tabs) into the controls, and the status."""
        v = self.runner.view
        if not force and v.version == self._seen_version:
            self._update_status()
            return
        self._seen_version = v.version
        p = v.params
        want = [(self.pd, v.force_control == "PD"), (self.pause, v.paused), (self.speed, v.speed),
                (self.scenario, v.scenario.name), (self.compare, v.compare)]
        want += [(h, _to_slider(spec, spec.get(p))) for spec, h in self.sliders.values()]
        want.append((self.preset, self._preset_name(p)))
        for h, value in want:
            if h.value != value:
                h.value = value
        if self._charts_twin != v.compare:
            self.rebuild_charts()
        s1, s2, s3 = p.controller.sigmas
        f = p.filter
        self.derived.content = (
            f"sigma1 = {s1:.3f}, sigma2 = {s2:.3f}, sigma3 = 1/{1 / s3:.0f} m/N  \n"
            f"beta = {f.beta:.3g} (< {4 - 2 * f.alpha:.3g}), gamma = {f.gamma:.3g} "
            f"(< {4 * f.alpha * f.beta / (2 - f.alpha):.3g})")
        mode = v.force_control
        self.mode_md.content = (f"## Mode: {'PD (with yank)' if mode == 'PD' else 'P (no yank)'}")
        self._update_status()

    def _update_status(self) -> None:
        v = self.runner.view
        st = v.stats
        fault = f"  \n**fault:** {v.fault}" if v.fault else ""
        self.status.content = (
            f"t = {v.t:.2f} s, operator: {v.operator}, nail {1e3 * v.nail_depth:.2f} mm  \n"
            f"real-time factor {st.rt_factor:.2f}, drift {1e3 * st.drift_s:+.2f} ms, "
            f"late chunks {st.late_chunks}{fault}")
