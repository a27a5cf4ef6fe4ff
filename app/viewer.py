"""The viser side: the scene and the panel, refreshed from the runner at screen rate.

One thread publishes at ``fps``: it reads the newest samples (under the runner's lock,
briefly), moves the scene, redraws the charts and pulls changes made elsewhere into
the controls. The master's handle is dragged along the rail: the drag's pointer is
projected onto the x axis and becomes the hand target, through the runner's command
path like every other change. Two users dragging at once: the latest update wins.
"""

from __future__ import annotations

import contextlib
import io
import logging
import threading
import time

import numpy as np
import viser

from core import CHANNELS

from .panel import Panel
from .runner import Runner
from .scene import Scene, W

log = logging.getLogger("yanksim.viewer")
I_FENV = CHANNELS.index("f_env")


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
    def __init__(self, runner: Runner, host: str = "127.0.0.1", port: int = 8080, fps: float = 25.0):
        self.runner = runner
        warm_viser()
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: we print one URL
            self.server = viser.ViserServer(host=host, port=port, label="yanksim", verbose=False)
        self.port = self.server.get_port()
        self.scene = Scene(self.server, runner.sim.params)
        self.panel = Panel(self.server, runner)
        self.fps = fps
        self.frames = 0
        self.errors = 0
        self._env = runner.sim.scenario.environment
        self._fault_seen = ""
        self._last_t = -1.0
        self._last_fenv = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.scene.build_environment(self._env, runner.sim.params)
        self._wire_drag()

    def _wire_drag(self) -> None:
        lo, hi = self.runner.sim.params.master.x_min_m, self.runner.sim.params.master.x_max_m

        grabs: dict[int, tuple[float, float]] = {}  # client -> (pointer x, master x) at grab

        async def on_drag(event: viser.SceneNodeDragEvent) -> None:
            px = float(event.end_position[0])
            if not np.isfinite(px):
                return
            if event.phase == "start" or event.client_id not in grabs:
                grabs[event.client_id] = (px, self.runner.sim.state["x_m"])
            p0, x0 = grabs[event.client_id]
            # the hand moves as much as the pointer did: grabbing off-centre causes no jump
            self.runner.set_operator_target(float(np.clip(x0 + (px - p0) / W, lo, hi)))
            if event.phase == "end":
                grabs.pop(event.client_id, None)

        self.scene.handle.on_drag(on_drag)
        self.scene.master.on_drag(on_drag)

    # -- frames --------------------------------------------------------------------------
    def frame(self) -> None:
        r = self.runner
        with r.lock:
            s = r.sim.state
            twin = r.twin.state if r.twin is not None else None
            env = r.sim.scenario.environment
            params = r.sim.params
            fault = r.fault
            new = r.ring.last(max(1, int((r.sim.t - self._last_t) / params.T_s)))
            self._last_t = r.sim.t
        if env != self._env:
            self._env = env
            self.scene.build_environment(env, params)
        fe = np.r_[self._last_fenv, new[I_FENV]]
        self._last_fenv = fe[-1]
        touch = fe > 1e-9
        onset = bool(np.any(touch[1:] & ~touch[:-1]))
        impact = float(np.max(fe)) if onset else 0.0
        if not all(np.isfinite(v) for v in s.values()):
            return  # never draw a non-finite state (the guard resets the run)
        self.scene.update(s, time.monotonic(), impact, twin,
                          params.environment.nail_m)
        self.panel.sync()
        self.panel.update_charts()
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
        self._thread = threading.Thread(target=self._loop, name="yanksim-viewer", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        self.server.stop()
