"""The viser side: the scene and the panel, refreshed from the runner at screen rate.

One thread publishes at ``fps``: it reads the samples new since its last frame from
its cursor on the runner's tap (app.live.tap: no command) and the view published
with them, moves the scene, and hands the panel one :class:`~app.gui.frame.Frame`
(controls, charts, and every section's ``on_frame``). The master's handle is dragged
along the rail: the drag's pointer is projected onto the x axis and becomes the hand
target, posted to the runner without waiting (``Runner.post_operator_target``: viser's
event loop never waits for a chunk; of a burst between two chunks the newest is
applied). Two users dragging at once: the latest update wins.

viser's websocket port answers the same Host/Origin policy as the API
(:mod:`app.web.hosts`), caps its connections (:mod:`app.web.connections`), serves the site
icon, and on stop drops every connection at once, so a client that never reads cannot
hold the shutdown.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import logging
import threading
import time

import numpy as np
import viser

from ..live.runner import Runner
from ..web.hosts import HostPolicy
from ..web.viser_port import EXPORT_PATH, ExportRoute, client_page_route, guarded_websocket_server
from .downloads import pending_download_bytes
from .frame import Frame
from .panel import Panel
from .scene import Scene, W, fit_camera

log = logging.getLogger("yanksim.viewer")
FRAME_CHANNELS = ("t", "f_env")  # what a frame reads of the new samples
I_T, I_FENV = 0, 1
FRAME_READ_S = 1.0  # the most of them one frame reads (a frame thread that stalled longer skips the rest)


def warm_viser() -> int:
    """Evaluate the type hints of every viser message class now. viser does it lazily on
    the first message of each type, which holds the GIL for tens of ms when the first
    browser connects: long enough to make the runner late. Returns the classes warmed."""
    import dataclasses

    import viser._messages as messages
    from viser.infra import _messages as infra

    n = 0
    for obj in vars(messages).values():
        if isinstance(obj, type) and dataclasses.is_dataclass(obj):
            try:
                infra.get_type_hints_cached(obj)
                n += 1
            except Exception:  # a private helper of a pinned version: never fatal
                pass
    return n


class Viewer:
    """The viser server with the scene and the panel, and the thread that refreshes them."""

    def __init__(self, runner: Runner, host: str = "127.0.0.1", port: int = 8080, fps: float = 25.0,
                 policy: HostPolicy | None = None):
        self.runner = runner
        warm_viser()
        self._routes: dict = {}
        with contextlib.redirect_stdout(io.StringIO()), \
                guarded_websocket_server(policy or HostPolicy(host), self._routes) as conn_cls:  # quiet
            self.server = viser.ViserServer(host=host, port=port, label="yanksim", verbose=False)
        self._connections = conn_cls.book
        self.port = self.server.get_port()
        v = runner.view
        self.scene = Scene(self.server, v.params)
        self.panel = Panel(self.server, runner)
        self.panel.queued_bytes = self.queued_bytes
        self._routes[EXPORT_PATH] = ExportRoute(self.panel.export)
        self._routes["/"] = self._routes["/index.html"] = client_page_route()
        self.fps = fps
        self.frames = 0
        self.errors = 0
        self._env = v.scenario.environment
        self._fault_seen = ""
        self._cursor = runner.cursor(FRAME_CHANNELS)
        self._last_fenv = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.scene.build_environment(self._env, v.params)
        self._wire_drag()
        self._aspects: dict[int, float] = {}
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(lambda c: self._aspects.pop(c.client_id, None))

    def _on_connect(self, client) -> None:
        """Fit the client's camera to its canvas when it first reports it, and again when
        the canvas's shape changes by more than 10 % (a resized window), never on orbiting."""
        async def on_camera(cam) -> None:
            try:
                aspect = cam.aspect
            except AssertionError:
                return
            seen = self._aspects.get(client.client_id)
            if seen is None or abs(aspect / seen - 1.0) > 0.1:
                self._aspects[client.client_id] = aspect
                fit_camera(client, aspect)

        client.camera.on_update(on_camera)

    def queued_bytes(self) -> int:
        """Bytes waiting to be sent to all websocket clients: their sockets' write buffers
        and the downloads still in viser's message buffers (call on viser's event loop)."""
        unsent = 0
        for conn in list(self._connections.open):
            with contextlib.suppress(AttributeError, RuntimeError):
                unsent += conn.transport.get_write_buffer_size()
        return unsent + sum(pending_download_bytes(c) for c in self.server.get_clients().values())

    def _wire_drag(self) -> None:
        master = self.runner.view.params.master
        lo, hi = master.x_min_m, master.x_max_m

        grabs: dict[int, tuple[float, float]] = {}  # client -> (pointer x, master x) at grab

        async def on_drag(event: viser.SceneNodeDragEvent) -> None:
            px = float(event.end_position[0])
            if not np.isfinite(px):
                return
            if event.phase == "start" or event.client_id not in grabs:
                grabs[event.client_id] = (px, self.runner.view.state["x_m"])
            p0, x0 = grabs[event.client_id]
            # the hand moves as much as the pointer did: grabbing off-centre causes no jump
            self.runner.post_operator_target(float(np.clip(x0 + (px - p0) / W, lo, hi)))
            if event.phase == "end":
                grabs.pop(event.client_id, None)

        self.scene.handle.on_drag(on_drag)
        self.scene.master.on_drag(on_drag)

    # -- frames --------------------------------------------------------------------------
    def frame(self) -> None:
        """One refresh: scene, controls, charts, and a notification for a new fault."""
        r = self.runner
        got = self._cursor.read(int(round(FRAME_READ_S / r.view.params.T_s)))  # new since the last frame
        v = got.view or r.view  # the view published with them
        new = got.main
        s, twin, params, fault = v.state, v.twin_state, v.params, v.fault
        env = v.scenario.environment
        self.scene.build_environment(env, params)  # a no-op unless the environment changed
        fe = np.r_[self._last_fenv, new[I_FENV]]
        self._last_fenv = fe[-1]
        touch = fe > 1e-9
        onset = bool(np.any(touch[1:] & ~touch[:-1]))
        impact = float(np.max(fe)) if onset else 0.0
        if not all(np.isfinite(v) for v in s.values()):
            return  # never draw a non-finite state (the guard resets the run)
        self.scene.update(s, time.monotonic(), impact, twin, params, operator=v.operator,
                          robot_x=v.robot_x, twin_mode="P" if v.force_control == "PD" else "PD")
        self.panel.on_frame(Frame(self.frames + 1, v, new[I_T], new[I_FENV], got.behind))
        if fault and fault != self._fault_seen:
            for c in self.server.get_clients().values():
                c.add_notification("Divergence guard", fault, color="yellow", auto_close_seconds=8.0)
        self._fault_seen = fault
        self.frames += 1

    def _loop(self) -> None:
        period = 1.0 / self.fps
        next_t = time.monotonic()
        while not self._stop.is_set():
            try:
                self.frame()
            except Exception:
                self.errors += 1
                log.exception("frame failed")
            next_t += period
            delay = next_t - time.monotonic()
            if delay < -period:  # fell behind: skip frames rather than burst
                next_t = time.monotonic()
                delay = 0.0
            self._stop.wait(max(0.0, delay))

    def start(self) -> None:
        """Start the refresh thread."""
        self._thread = threading.Thread(target=self._loop, name="yanksim-viewer", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop refreshing, drop every websocket connection, stop viser (within ~1 s)."""
        if self._stop.is_set():
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        loop = self.server.get_event_loop()
        for conn in list(self._connections.open):
            with contextlib.suppress(RuntimeError):  # the loop may be closed already
                loop.call_soon_threadsafe(conn.transport.abort)
        with contextlib.suppress(RuntimeError, asyncio.CancelledError):
            self.server.stop()
