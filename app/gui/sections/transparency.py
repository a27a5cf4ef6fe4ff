"""The "Transparency" tab of the control panel: the impedance the operator feels, live.

A Bode chart of |Z_t| (what the operator feels through the teleoperator) against |Z_e|
(the environment the slave meets), their phases, and a small Z-width atlas: the linear
critical one-way delay of the current settings against wall stiffness, with markers
where the current stiffness and delay are and where the critical delay at that
stiffness lies. Everything comes from core.transparency and core.analysis.zwidth for the
parameters in use: a gain, the filter, the architecture, the delay or the environment
changes them.

The computing happens in two worker processes (:class:`TransparencyWorker`; a thread
would take the GIL from the runner for a linearisation's Python loops: measured, the
runner's real-time factor fell to 0.89 on a loaded machine), one for the Bode chart and
the marker, one for the atlas curve (the slow part, ~0.2 s of CPU a point, which would
otherwise hold up the next chart), each with the latest-request-wins rule: requests
waiting when one ends are dropped but the newest, and a curve is abandoned as soon as a
newer request waits. The runner thread and viser's event loop never wait for it: the
panel's refresh (the viewer's frame thread) sends the parameters down a pipe and draws
the newest result the receiving threads have put down. For each request: the Bode chart
(one linearisation, ~25 ms of CPU) then the critical delay at the current stiffness (the
atlas marker: :func:`core.analysis.zwidth.critical_delay` itself, ~0.2 s of CPU: the crossing
search about half, the root counts that verify it and the linearisation the rest) in one
lane; the curve point by point in the other, which is told to drop its curve when the
request is made and handed the request only when the marker is back, so that the marker
has the worker's share of the cores to itself, and which leaves the marker's stiffness
to the marker. A new request also abandons a marker or curve point still in progress for
an older one (a signal; a Bode chart runs to its end, so a drag draws them). On a busy
machine the marker's delay is that CPU time stretched: where the kernel shares the cores
between sessions (Linux's autogroup), the niced worker gets what the server's session
has left after the runner. tools/measure_live_transparency.py measures the delays and
the worker's CPU (README, docs/measurements/live_transparency*.json).

:func:`add_transparency_tab` builds it into a :class:`app.gui.panel.Panel` (a tab beside the
live charts) and registers it as a section (its refresh once a frame): one line in the
panel.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import multiprocessing as mp
import os
import signal
import threading
import time
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as uplot

from ..charts import PADDING

log = logging.getLogger("yanksim.panel")
FREQUENCIES_HZ = np.geomspace(0.5, 1000.0, 120)
ATLAS_STIFFNESSES = (1e2, 1e3, 1e4, 3e4, 1e5, 3e5, 1e6)
DELAY_CAP_S = 0.55  # the channel's buffer: "stable for every delay" is drawn here
_HOLD = "hold"  # to the curve lane: abandon the curve in progress, the next job follows
NICE = 5  # the workers' priority below the server's (0): 10 starved them on a loaded machine
DELAY_FLOOR_S = 1e-5  # 0 (unstable without delay, or no delay) is drawn here on the log axis


def environment_for(params, scenario_environment: str):
    """The linear environment the slave meets in a scenario: the wall (its stiffness and
    damping), the spring, the nail's contact spring-damper, or free space."""
    from core.analysis.transparency import Environment

    e = params.environment
    if scenario_environment == "wall":
        return Environment("wall", e.wall_stiffness_Npm, e.wall_damping_Nspm)
    if scenario_environment == "spring":
        return Environment("spring", e.spring_stiffness_Npm)
    if scenario_environment == "nail":
        return Environment("wall", e.nail_stiffness_Npm, e.nail_damping_Nspm)
    return Environment("free")


@dataclass(frozen=True)
class Bode:
    """One computed Bode chart: for ``request`` (a counter), the Transparency result, the
    seconds from the request to its end, the frequencies absolutely stable (Llewellyn) and
    the CPU seconds the worker spent on it."""

    request: int
    result: object
    latency_s: float
    stable: int
    cpu_s: float = math.nan


@dataclass(frozen=True)
class Atlas:
    """The atlas of one request: stiffness of the marker, its delay, the critical delay at
    it (s; NaN unverified), the curve's points so far [(k, critical delay)], the seconds
    from the request to the marker and the CPU seconds the worker spent on the request
    up to the marker (the Bode chart's included)."""

    request: int
    k_Npm: float
    delay_s: float
    critical_s: float
    curve: tuple
    marker_latency_s: float
    marker_cpu_s: float = math.nan


def critical_at(params, env, k_Npm: float) -> float:
    """The linear critical one-way delay [s] of ``params`` (its architecture, force control
    and filter) on a wall of stiffness ``k_Npm``: :func:`core.analysis.zwidth.critical_delay` itself,
    with the damping of ``env`` (an Environment; the params' wall damping for a spring or
    free space). 0: unstable without delay, inf: stable for every delay, NaN: unverified
    (never a guess)."""
    from core.analysis import zwidth

    d_env = env.damping_Nspm if env.kind == "wall" else params.environment.wall_damping_Nspm
    return zwidth.critical_delay(params, params.channel.architecture, params.controller.force_control,
                                 1.0, k_Npm, d_env)["delay_s"]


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


def _with_marker(points: tuple, atlas: Atlas) -> tuple:
    """The curve's points with the marker's own (k, critical delay) when k is one of the
    curve's stiffnesses (the curve lane leaves that one to the marker), sorted by k."""
    if atlas.k_Npm in ATLAS_STIFFNESSES and all(k != atlas.k_Npm for k, _ in points):
        points = (*points, (atlas.k_Npm, atlas.critical_s))
    return tuple(sorted(points))


class _Abandoned(BaseException):
    """Raised in a worker by :data:`ABANDON` while it computes what a newer request made
    stale (a BaseException: no ``except Exception`` on the way swallows it)."""


ABANDON = getattr(signal, "SIGUSR1", None)  # the panel's "a newer request waits" to a worker
_abandonable = [False]  # set only around a computation: never while a message is in transit
_announced = [False]  # this worker has told the panel it may signal


def _abandon(signum, frame) -> None:
    if _abandonable[0]:
        _abandonable[0] = False
        raise _Abandoned


@contextlib.contextmanager
def _may_abandon(conn):
    """The block may be cut short by :data:`ABANDON` (raising :class:`_Abandoned`). After
    the first such block has run to its end (numba has compiled what it needs: a compile
    is never cut short) the worker tells the panel, through ``conn``, that it may signal."""
    _abandonable[0] = True
    try:
        yield
    finally:
        _abandonable[0] = False
    if not _announced[0] and ABANDON is not None:
        _announced[0] = True
        conn.send(("ready", None))


def _compute(conn, lane, req, t0, params, env, k) -> None:
    """One request's stages in one lane, each sent back as soon as it is done; it stops as
    soon as a newer request waits in ``conn``, and a marker or a curve point in progress
    is abandoned when the panel signals :data:`ABANDON` (a Bode chart never is: during a
    drag each one is drawn). Lane "fast": the Bode chart, then the critical delay at the
    current stiffness (the marker); lane "curve": the atlas curve, point by point, but for
    the marker's stiffness (the marker brings that point)."""
    from core.analysis.transparency import transparency

    delay = round(params.channel.delay_s / params.T_s) * params.T_s
    if lane == "fast":
        c0 = time.process_time()
        tr = transparency(params, FREQUENCIES_HZ, env)
        conn.send(("bode", Bode(req, tr, time.monotonic() - t0, int(np.sum(tr.llewellyn)),
                                time.process_time() - c0)))
        if conn.poll():
            return
        with _may_abandon(conn):
            crit = critical_at(params, env, k)
        conn.send(("marker", Atlas(req, k, delay, crit, (), time.monotonic() - t0, time.process_time() - c0)))
        return
    curve = []
    for kk in ATLAS_STIFFNESSES:
        if kk == k:
            continue
        if conn.poll():
            return
        with _may_abandon(conn):
            crit = critical_at(params, env, kk)
        curve.append((kk, crit))
        conn.send(("curve", (req, tuple(curve))))


def _serve(conn, lane: str) -> None:
    """A worker process: take the newest request, compute its lane, repeat; exit when the
    panel's end of the pipe closes or sends None."""
    with contextlib.suppress(OSError):
        os.nice(NICE)  # the runner's real-time work goes first when the cores are busy
    if ABANDON is not None:  # the panel signals only once told (before, it would kill)
        signal.signal(ABANDON, _abandon)
    while True:
        try:
            job = conn.recv()
            while conn.poll():  # latest request wins
                job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        if job == _HOLD:  # a newer request is on its way: drop the one in hand, wait
            continue
        try:
            _compute(conn, lane, *job)
        except _Abandoned:  # a newer request (or a hold) is in the pipe
            continue
        except (EOFError, OSError, BrokenPipeError):
            return
        except Exception as e:  # report and wait for the next request
            with contextlib.suppress(Exception):
                conn.send(("error", repr(e)))


class TransparencyWorker:
    """Computes in two worker processes (no share of the runner's GIL), one for the Bode
    chart and the marker, one for the slow atlas curve, so a curve in progress never
    delays the next chart; :meth:`submit` never blocks and the newest request wins.
    Threads receive the results. The curve lane is told to drop its curve at once and
    is handed the request only when its marker has come back (or failed), so the two
    never compete for a core while the user waits for the marker; a marker or curve point
    in progress for an older request is abandoned then and there (:data:`ABANDON`, sent
    once the lane has said it may be: after its first marker or point)."""

    def __init__(self):
        ctx = mp.get_context("spawn")  # a fresh interpreter: the server's threads are not forked
        self._lock = threading.Lock()
        self._requests = 0
        self.bode: Bode | None = None
        self.atlas: Atlas | None = None
        self._curve: tuple = (0, ())
        self._pending = None  # the newest request the curve lane has not been handed
        self._ready = [False, False]  # a lane's process may be sent ABANDON
        self.errors = 0
        self._lanes = []
        for lane in ("fast", "curve"):
            conn, child = ctx.Pipe()
            proc = ctx.Process(target=_serve, args=(child, lane), name=f"yanksim-transparency-{lane}",
                               daemon=True)
            proc.start()
            child.close()
            rx = threading.Thread(target=self._receive, args=(conn, lane),
                                  name=f"yanksim-transparency-{lane}-rx", daemon=True)
            rx.start()
            self._lanes.append((conn, proc))

    def submit(self, params, environment, k_Npm: float) -> int:
        """Ask for the charts of ``params`` (a SimParams) closed by ``environment``, the atlas
        marker at stiffness ``k_Npm``; returns the request's number."""
        with self._lock:
            self._requests += 1
            job = (self._requests, time.monotonic(), params, environment, float(k_Npm))
            self._send("fast", job)
            self._send("curve", _HOLD)
            self._pending = job
            for (_, proc), ready in zip(self._lanes, self._ready, strict=True):
                # what they compute for older requests is stale (is_alive: never a reused pid)
                if ready and ABANDON is not None and proc.is_alive():
                    with contextlib.suppress(OSError):
                        os.kill(proc.pid, ABANDON)
            return self._requests

    def _send(self, lane: str, message) -> None:
        """Send to a lane's process (under the lock: two threads send)."""
        conn = self._lanes[("fast", "curve").index(lane)][0]
        try:
            conn.send(message)
        except (OSError, ValueError):
            self.errors += 1

    def _hand_curve(self, request: int | None) -> None:
        """Hand the curve lane the pending request if it is ``request`` (None: whichever)."""
        job = self._pending
        if job is not None and (request is None or job[0] == request):
            self._pending = None
            self._send("curve", job)

    def _receive(self, conn, lane: str) -> None:
        while True:
            try:
                kind, value = conn.recv()
            except (EOFError, OSError, TypeError, ValueError):
                with self._lock:  # the process is gone: its pid may be another's soon
                    self._ready[("fast", "curve").index(lane)] = False
                return
            with self._lock:
                if kind == "ready":
                    self._ready[("fast", "curve").index(lane)] = True
                elif kind == "bode":
                    self.bode = value
                elif kind == "marker":
                    c = self._curve
                    self.atlas = dataclasses.replace(
                        value, curve=_with_marker(c[1] if c[0] == value.request else (), value))
                    self._hand_curve(value.request)
                elif kind == "curve":
                    self._curve = value
                    a = self.atlas
                    if a is not None and a.request == value[0]:
                        self.atlas = dataclasses.replace(a, curve=_with_marker(value[1], a))
                else:
                    self.errors += 1
                    log.warning("transparency computation failed: %s", value)
                    if lane == "fast":  # no marker will come: the curve need not wait for it
                        self._hand_curve(None)

    def stop(self) -> None:
        """End the worker processes (within ~2 s)."""
        for conn, _ in self._lanes:
            with self._lock:
                try:
                    conn.send(None)
                except (OSError, ValueError):
                    pass
        for conn, proc in self._lanes:
            proc.join(2.0)
            if proc.is_alive():
                proc.terminate()
                proc.join(1.0)
            conn.close()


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
