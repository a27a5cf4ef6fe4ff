"""The "Transparency" tab of the control panel: the impedance the operator feels, live.

A Bode chart of |Z_t| (what the operator feels through the teleoperator) against |Z_e|
(the environment the slave meets), their phases, and a small Z-width atlas: the linear
critical one-way delay of the current settings against wall stiffness, with markers
where the current stiffness and delay are and where the critical delay at that
stiffness lies. Everything comes from core.transparency and core.analysis.zwidth for the
parameters in use: a gain, the filter, the architecture, the delay or the environment
changes them.

The computing happens in two worker processes (:mod:`app.live.workers`): the runner
thread and viser's event loop never wait for it; the panel's frame sends the
parameters and draws the newest result.

:func:`add_transparency_tab` builds it into a :class:`app.gui.panel.Panel` (a tab beside the
live charts) and registers it as a section (its refresh once a frame): one line in the
panel.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import viser
import viser.uplot as uplot

from ...live.workers import ATLAS_STIFFNESSES, Atlas, TransparencyWorker, environment_for
from ..charts import PADDING

log = logging.getLogger("yanksim.panel")
DELAY_CAP_S = 0.55  # the channel's buffer: "stable for every delay" is drawn here
DELAY_FLOOR_S = 1e-5  # 0 (unstable without delay, or no delay) is drawn here on the log axis


def critical_text(c: float) -> str:
    """A critical delay [s] as the tab prints it: "unverified" for NaN (no number is shown
    for a point whose root counts did not confirm it), "unstable without delay" for 0,
    "stable for every delay" for inf, else milliseconds."""
    return ("unverified" if math.isnan(c) else "unstable without delay" if c == 0 else
            "stable for every delay" if math.isinf(c) else f"{1e3 * c:.2f} ms")


def four_channel_limit_text(tr, kappa: float = 1.0) -> str:
    """The sentence the tab adds for the four-channel: the limit its acceleration estimate
    sets (core.physics.architectures), from the computed result ``tr`` (a core.transparency
    Transparency; ``kappa`` = position_scale force_scale of its params): the estimate's
    cut-off g_a, and the frequency below which |Z_t| is within 1 dB of |kappa Z_e|
    (Transparency.band_edge_hz) or, in free space, the mass the operator feels above g_a,
    Z_t = m_n (1 + kappa) s^2/(s + g_a) (core.analysis.transparency.four_channel_closed_form).
    "" for the other architectures."""
    g = tr.accel_cutoff_radps
    if tr.architecture != "four-channel" or not math.isfinite(g):
        return ""
    head = (f"The four-channel's acceleration estimate, a lag of g_a = {g:.3g} rad/s "
            f"({g / (2 * math.pi):.2g} Hz; `channel.accel_cutoff_radps`), hides the devices' mass "
            "only below g_a: ")
    if tr.environment.kind == "free":
        return head + "in free space the operator feels it rise as Z_t = m s^2/(s + g_a) above it."
    edge = tr.band_edge_hz(1.0, kappa)
    f = tr.frequencies_hz
    if math.isnan(edge):
        return head + f"|Z_t| is more than 1 dB from |Z_e| already at {f[0]:.3g} Hz here."
    if math.isinf(edge):
        return head + f"|Z_t| is within 1 dB of |Z_e| up to {f[-1]:.3g} Hz here, the whole chart."
    return head + f"|Z_t| is within 1 dB of |Z_e| below {edge:.3g} Hz here."


def atlas_text(a: Atlas, passivity: str = "off") -> str:
    """The sentence under the atlas for ``a``, computed for parameters whose passivity
    control is ``passivity``. The critical delay is linear and leaves passivity control
    out (core.analysis.zwidth): with it on, the sentence says the curve is for passivity off and
    gives no verdict on the live setting, which TDPA or wave variables may keep stable."""
    tail = (f" (marker {1e3 * a.marker_latency_s:.0f} ms after the change; curve "
            f"{len(a.curve)}/{len(ATLAS_STIFFNESSES)} points).")
    if passivity != "off":
        return (f"**Passivity control ({passivity}) is on: this curve and the critical delay are for "
                f"passivity off**, the linear loop without it; the live run with {passivity} is not "
                f"analysed here and may be stable above the curve, so your setting is not marked. "
                f"At k = {a.k_Npm:.3g} N/m, without passivity control: critical delay "
                f"{critical_text(a.critical_s)}; yours is {1e3 * a.delay_s:g} ms" + tail)
    return (f"At k = {a.k_Npm:.3g} N/m, delay {1e3 * a.delay_s:g} ms: critical "
            f"delay {critical_text(a.critical_s)}" + tail)


def _shown(d: float) -> float:
    """A delay [s] as drawn on the log axis [ms]."""
    if math.isnan(d):
        return math.nan
    return 1e3 * min(DELAY_CAP_S, max(DELAY_FLOOR_S, d))


class TransparencyTab:
    """The tab's charts, fed from a :class:`TransparencyWorker`."""

    def __init__(self, panel):
        self.panel, self.runner = panel, panel.runner
        gui = panel.server.gui
        self.worker = TransparencyWorker()
        tab = panel.chart_panel.add_tab("Transparency", viser.Icon.WAVE_SINE)
        log_x = uplot.Scale(time=False, distr=3, log=10)
        zeros = tuple(np.ones(2) for _ in range(3))
        with tab:
            self.status = gui.add_markdown("computing...")
            self.mag = gui.add_uplot(
                zeros, (uplot.Series(label="f [Hz]"),
                        uplot.Series(label="|Z_t| (felt)", stroke="#e6553a", width=2),
                        uplot.Series(label="|Z_e| (environment)", stroke="#3a8ee6", width=1.5,
                                     dash=(5.0, 3.0))),
                title="|Z| [dB re 1 N s/m]: Z_t on Z_e = transparent", scales={"x": log_x}, aspect=1.8,
                padding=PADDING)
            self.phase = gui.add_uplot(
                zeros, (uplot.Series(label="f [Hz]"),
                        uplot.Series(label="Z_t", stroke="#e6553a", width=2),
                        uplot.Series(label="Z_e", stroke="#3a8ee6", width=1.5, dash=(5.0, 3.0))),
                title="phase [deg]", scales={"x": log_x}, aspect=2.4, padding=PADDING)
            self.atlas_chart = gui.add_uplot(
                tuple(np.ones(2) for _ in range(4)),
                (uplot.Series(label="k [N/m]"),
                 uplot.Series(label="critical delay", stroke="#8fd14f", width=1.5,
                              points={"show": True, "size": 6}),
                 uplot.Series(label="you (k, delay)", stroke="#f0d040", width=0,
                              points={"show": True, "size": 14, "fill": "#f0d040"}),
                 uplot.Series(label="critical at your k", stroke="#d14fc4", width=0,
                              points={"show": True, "size": 12, "fill": "#d14fc4"})),
                title="Z-width: stable below the curve [ms] (0.55 s: every delay)",
                scales={"x": log_x, "y": uplot.Scale(distr=3, log=10)}, aspect=1.8, padding=PADDING)
            self.atlas_md = gui.add_markdown("")
        self._key = None
        self._asked = {}  # request number -> the params it was made with
        self._drawn_bode = self._drawn_atlas = None

    def request_if_changed(self) -> None:
        """Hand the current parameters to the worker if they changed (frame thread)."""
        v = self.runner.view
        env = environment_for(v.params, v.scenario.environment)
        key = (v.params, env)
        if key == self._key:
            return
        self._key = key
        k = env.stiffness_Npm if env.kind != "free" else v.params.environment.wall_stiffness_Npm
        request = self.worker.submit(v.params, env, k)
        self._asked = {r: p for r, p in self._asked.items() if r > request - 8}  # those in flight
        self._asked[request] = v.params

    def update(self) -> None:
        """Request if needed, then draw whatever newer result the worker has."""
        self.request_if_changed()
        b = self.worker.bode
        if b is not None and b is not self._drawn_bode:
            self._drawn_bode = b
            tr = b.result
            f = tr.frequencies_hz
            self.mag.data = (f, np.nan_to_num(tr.magnitude_db("Z_t")), np.nan_to_num(tr.magnitude_db("Z_e")))
            self.phase.data = (f, np.nan_to_num(tr.phase_deg("Z_t")), np.nan_to_num(tr.phase_deg("Z_e")))
            e = tr.environment
            where = (f"{e.kind} k = {e.stiffness_Npm:.3g} N/m, d = {e.damping_Nspm:g} N s/m"
                     if e.kind != "free" else "free space")
            self.status.content = (
                f"**{tr.architecture}**, {tr.force_control}, delay {1e3 * tr.delay_s:g} ms, {where}; "
                f"absolutely stable (Llewellyn) at {b.stable} of {len(f)} frequencies; "
                f"{'linearisation ok' if tr.ok else 'linearisation FAILED: NaN'}; "
                f"updated {1e3 * b.latency_s:.0f} ms after the change")
            ch = (self._asked.get(b.request) or self.runner.view.params).channel
            limit = four_channel_limit_text(tr, ch.position_scale * ch.force_scale)
            if limit:
                self.status.content += "\n\n" + limit
            if tr.notes:  # what the linear analysis leaves out (passivity, jitter, loss): say it
                self.status.content += "\n\n**Left out of this analysis:** " + "; ".join(tr.notes) + "."
        a = self.worker.atlas
        if a is not None and a is not self._drawn_atlas:
            self._drawn_atlas = a
            ks = sorted({*ATLAS_STIFFNESSES, a.k_Npm})
            curve = dict(a.curve)
            y = np.array([_shown(curve[k]) if k in curve else math.nan for k in ks])
            asked = self._asked.get(a.request) or self.runner.view.params
            passive = asked.channel.passivity
            # with passivity control on, the curve is the loop without it: the live run may be
            # stable above it, so the setting is not marked against it (no verdict it contradicts)
            you = np.array([_shown(a.delay_s) if k == a.k_Npm and passive == "off" else math.nan for k in ks])
            crit = np.array([_shown(a.critical_s) if k == a.k_Npm else math.nan for k in ks])
            self.atlas_chart.data = (np.array(ks, float), y, you, crit)
            self.atlas_md.content = atlas_text(a, passive)


    def on_frame(self, frame) -> None:
        """The panel's frame (app.gui.frame.Section): :meth:`update`."""
        self.update()

    def sync(self, force: bool = False) -> None:
        """Nothing to pull: the tab has no controls."""


def add_transparency_tab(panel) -> TransparencyTab:
    """Add the Transparency tab to ``panel`` (an app.gui.panel.Panel) as one of its
    sections (its refresh once a frame; a failure is logged, never stops the frame)."""
    return panel.add_section(TransparencyTab(panel))
