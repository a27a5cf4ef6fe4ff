"""The "Channel" folder of the control panel: communication delay, jitter, loss, the
bilateral architecture and the passivity controller, live (core.params.ChannelParams),
and a chart of the passivity observer (``channel_energy``).

:func:`add_channel_folder` builds it into a :class:`app.gui.panel.Panel` and registers it
as a section (app.gui.frame: the panel calls its ``on_frame`` once a frame, its
``sync`` with its own), so the panel needs one line to have it. The observer chart
reads the runner's tap from its own cursor (app.live.tap), no command. Every change goes through
``Runner.set_params``, the one command path: a refused value (a wave channel on an
architecture that cannot carry it, a delay beyond the buffer) raises a notification to
that user and the control springs back.

The architectures offered are the built-ins and the controller plugins registered in
the process (core.plugin_table, loaded by ``yanksim serve --plugin``; the page only
chooses among them). Each controller plugin has a number field per parameter of its
spec, shown only while it is the architecture in use (label: the name and unit; hint:
its doc and rule), typed like the panel's other numbers (app.gui.inputs) and set by
dotted name ("pd_law.kp"); one outside the plugin's rule is refused like any other.
"""

from __future__ import annotations

import logging

import numpy as np
import viser.uplot as uplot

import core
from core import plugin_table
from core.analysis.envelope import RollingEnvelope

from ...live.runner import COPY_PIECE
from ...web.viser_guard import guard_of
from ..callbacks import user_action
from ..charts import AXIS_PX, PADDING, y_range
from ..frame import Frame, Section
from ..inputs import NumberField, plugin_spec

log = logging.getLogger("yanksim.panel")
WINDOW_S = 4.0
COLUMNS = 200
CHART_CHANNELS = ("t", "channel_energy")
OBSERVER_MIN_SPAN_MJ = 1.0  # the observer chart's smallest y span

# (control, parameter, GUI value -> parameter value, parameter -> GUI value)
_MS = (lambda v: float(v) * 1e-3, lambda s: round(s * 1e3, 3))
_PCT = (lambda v: float(v) * 1e-2, lambda s: round(s * 1e2, 3))
_SAME = (float, float)


class ChannelFolder(Section):
    """The controls and the observer chart; see the module docstring."""

    def __init__(self, panel):
        self.panel = panel
        server, runner = panel.server, panel.runner
        self.runner = runner
        self._cursor = runner.cursor(CHART_CHANNELS)
        self._env, self._env_T = None, 0.0
        gui = server.gui
        ch = runner.view.params.channel
        # last in the panel, after the controls that exist before it
        with gui.add_folder("Channel (delay, architecture, passivity)"):
            gui.add_markdown("Delay each way; try the wall at 20 ms, then TDPA on.")
            archs = plugin_table.architectures()
            self.arch = gui.add_dropdown("Architecture", archs, initial_value=ch.architecture,
                                         hint="acceleration: the paper's eqs. 31-33"
                                              + ("; the others past four-channel are plugins"
                                                 if plugin_table.controllers() else ""))
            self._plugin_fields = self._add_plugin_fields(gui, runner.view.params)
            self.delay = gui.add_slider("Delay each way [ms]", 0.0, 500.0, 1.0, _MS[1](ch.delay_s))
            self.jitter = gui.add_slider("Jitter, extra up to [ms]", 0.0, 50.0, 1.0, _MS[1](ch.jitter_s))
            self.loss = gui.add_slider("Packet loss [%]", 0.0, 50.0, 1.0, _PCT[1](ch.loss))
            self.passivity = gui.add_dropdown("Passivity", core.PASSIVITY_MODES, initial_value=ch.passivity,
                                              hint="tdpa: observer + damper; wave: position-position only")
            self.impedance = gui.add_slider("Wave impedance b [N s/m]", 1.0, 100.0, 1.0, ch.wave_impedance)
            tw = runner.view.twin
            self.twin_arch = gui.add_dropdown("Twin architecture", ("same", *archs),
                                              initial_value=tw.architecture,
                                              hint="what the compare twin runs on the same hand")
            self.twin_passivity = gui.add_dropdown("Twin passivity", ("same", *core.PASSIVITY_MODES),
                                                   initial_value=tw.passivity,
                                                   hint="e.g. plain here, tdpa in the twin")
        # the observer's chart joins the panel's live charts (its tab), below them
        tab = getattr(panel, "_chart_tab", None)
        with tab if tab is not None else gui.add_folder("Passivity observer"):
            self.chart = gui.add_uplot(
                tuple(np.zeros(2) for _ in range(3)),
                (uplot.Series(label="t - now [s]"),
                 uplot.Series(label="min(W_m, W_s) [mJ]", stroke="#8fd14f", width=1.5),
                 uplot.Series(label="0", stroke="#888888", width=1, dash=(4.0, 4.0))),
                title="Passivity observer [mJ]: < 0, the link generated energy",
                scales=self._scales(None), aspect=2.2, order=199, padding=PADDING,
                axes=(uplot.Axis(label="t - now [s]", size=34, labelSize=16),
                      uplot.Axis(scale="y", label="[mJ]", size=AXIS_PX, labelSize=16)))
        self._yr = None  # the y range drawn [mJ]: at least OBSERVER_MIN_SPAN_MJ, so ticks never read "-0"
        self._controls = ((self.delay, "delay_s", _MS), (self.jitter, "jitter_s", _MS),
                          (self.loss, "loss", _PCT), (self.impedance, "wave_impedance", _SAME))
        self._seen = -1
        self._wire()

    def _add_plugin_fields(self, gui, params) -> list:
        """A number field (app.gui.inputs: typed, Enter applies) per parameter of each
        controller plugin, hidden unless its plugin is the architecture: [(plugin name,
        dotted name, Param, NumberField)]. A value is applied by dotted name through the
        one command path; one outside the plugin's rule is refused by core, naming it."""
        given = dict(params.plugin_values)
        in_use = params.channel.architecture
        out = []
        for name, pl in plugin_table.controllers().items():
            for q in pl.params:
                spec = plugin_spec(name, q)
                path = spec.name
                field = NumberField(gui, spec, float(given.get(path, q.default)),
                                    lambda v, path=path: self.runner.set_params(**{path: v}), self._refuse)
                field.visible = name == in_use
                out.append((name, path, q, field))
        return out

    def _refuse(self, client, err: Exception) -> None:
        if client is not None:
            client.add_notification("Refused", str(err), color="red", auto_close_seconds=6.0)
        self.sync(force=True)

    def _wire(self) -> None:
        r = self.runner

        def user(fn):
            return user_action(fn, self._refuse, r.errors)

        self.arch.on_update(user(lambda e: r.set_params(architecture=self.arch.value)))
        self.passivity.on_update(user(lambda e: r.set_params(passivity=self.passivity.value)))
        self.twin_arch.on_update(user(
            lambda e: r.set_compare(r.view.compare, architecture=self.twin_arch.value)))
        self.twin_passivity.on_update(user(
            lambda e: r.set_compare(r.view.compare, passivity=self.twin_passivity.value)))
        for h, name, (to_param, _) in self._controls:
            h.on_update(user(lambda e, h=h, n=name, f=to_param: r.set_params(**{n: f(h.value)})))
        # what a client sends is checked before viser applies it (app.web.viser_guard): the
        # sliders' own range and the parameter's bounds from SimParams, numbers only
        guard = guard_of(self.panel.server)
        for h, name, (to_param, _) in self._controls:
            guard.number(h, name, core.params.resolve_name(name), to_param)
        for h, label in ((self.arch, "architecture"), (self.passivity, "passivity"),
                         (self.twin_arch, "twin architecture"), (self.twin_passivity, "twin passivity")):
            guard.choice(h, label)

    def sync(self, force: bool = False) -> None:
        """Pull the parameters into the controls after a change made elsewhere."""
        r = self.runner
        v = r.view
        if not force and v.version == self._seen:
            return
        self._seen = v.version
        ch = v.params.channel
        want = [(self.arch, ch.architecture), (self.passivity, ch.passivity),
                (self.twin_arch, v.twin.architecture), (self.twin_passivity, v.twin.passivity)]
        want += [(h, to_gui(getattr(ch, name))) for h, name, (_, to_gui) in self._controls]
        for name, _, _, field in self._plugin_fields:
            field.show(field.spec.get(v.params), force=force)
            field.visible = name == ch.architecture
        for h, value in want:
            if h.value != value:
                h.value = value

    @staticmethod
    def _scales(yr) -> dict:
        sc = {"x": uplot.Scale(time=False, range=(-WINDOW_S, 0.0))}
        if yr is not None:
            sc["y"] = uplot.Scale(range=(float(yr[0]), float(yr[1])))
        return sc

    def on_frame(self, frame: Frame) -> None:
        """Redraw the observer chart at the live charts' rate (every other frame)."""
        if frame.index % 2 == 0:
            self.update()

    def update(self) -> None:
        """Redraw the observer chart from the samples new since the last redraw (read from
        its own cursor: at most the window, the newest, when it fell behind)."""
        T = self.runner.view.params.T_s
        got = self._cursor.read(min(int(round(WINDOW_S / T)), COPY_PIECE))
        data = got.main
        if got.fresh or self._env is None or self._env_T != T:
            self._env, self._env_T = RollingEnvelope.over(1, WINDOW_S, T, COLUMNS), T
        if data.shape[1]:
            self._env.add(int(round(data[0, 0] / T)), data[0], data[1:2])
        xd, yd = self._env.view()
        if xd.shape[0] < 2:
            return
        y = 1e3 * np.nan_to_num(yd[0])  # mJ: in J the ticks of a small energy all read "-0"
        yr = y_range(float(y.min()), float(y.max()), OBSERVER_MIN_SPAN_MJ, self._yr)
        if yr != self._yr:
            self._yr = yr
            self.chart.scales = self._scales(yr)
        self.chart.data = (xd - xd[-1], y, np.zeros_like(xd))


def add_channel_folder(panel) -> ChannelFolder:
    """Add the Channel folder to ``panel`` (an app.gui.panel.Panel) as one of its sections."""
    return panel.add_section(ChannelFolder(panel))
