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
import functools
import http
import io
import logging
import threading
import time
from pathlib import Path

import numpy as np
import viser
import websockets.asyncio.server as ws_server
from websockets.datastructures import Headers
from websockets.http11 import Response

from ..live.runner import Runner
from ..resources import STATIC
from ..web.connections import HEAD_TIMEOUT_S, guarded_websocket_connection
from ..web.hosts import HostPolicy
from .downloads import pending_download_bytes
from .frame import Frame
from .inputs import parse_number
from .panel import EXPORT_PATH, Panel
from .scene import Scene, W, fit_camera

log = logging.getLogger("yanksim.viewer")
FRAME_CHANNELS = ("t", "f_env")  # what a frame reads of the new samples
I_T, I_FENV = 0, 1
FRAME_READ_S = 1.0  # the most of them one frame reads (a frame thread that stalled longer skips the rest)
FAVICON = STATIC / "favicon.ico"
CLIENT_PATCH = FAVICON.parent / "viser_patch.js"  # inlined into viser's client page
CLOSE_TIMEOUT_S = 0.5  # a websocket close handshake never waits longer than this
EXPORT_WAIT_S = 0.6 * HEAD_TIMEOUT_S  # an export answers (or redirects to wait again) within this


@contextlib.contextmanager
def guarded_websocket_server(policy: HostPolicy, routes: dict | None = None):
    """While viser starts its server, give websockets' ``serve`` our Host/Origin check,
    the site icon, the connection cap and short handshake timeouts. viser 1.1 has no
    hook for these; it calls ``websockets.asyncio.server.serve`` once (per port tried)
    while ``ViserServer()`` runs, so the patch is in place only for that call. Yields
    the connection class, whose ``book`` lists the open connections. ``routes``: path ->
    ``async fn(connection, request) -> Response``, plain HTTP answers on the viewer's own origin
    (filled in later: the dict is read at each request)."""
    routes = {} if routes is None else routes
    original = ws_server.serve
    conn_cls = guarded_websocket_connection(ws_server.ServerConnection)
    icon = FAVICON.read_bytes()

    def check(inner, connection, request):
        why = policy.refusal(request.headers.get("Host"), request.headers.get("Origin"))
        if why:
            return connection.respond(http.HTTPStatus.FORBIDDEN, why + "\n")
        path = request.path.partition("?")[0]
        if path == "/favicon.ico":
            return Response(200, "OK", Headers({"Content-Type": "image/x-icon",
                                                "Content-Length": str(len(icon))}), icon)
        if path in routes:
            answer = routes[path](connection, request)
            if answer is not None:  # None: not this route's request (a websocket upgrade)
                return answer
        return inner(connection, request) if inner is not None else None

    def serve(*args, **kw):
        kw["process_request"] = functools.partial(check, kw.get("process_request"))
        kw.update(open_timeout=HEAD_TIMEOUT_S, close_timeout=CLOSE_TIMEOUT_S, create_connection=conn_cls)
        return original(*args, **kw)

    ws_server.serve = serve
    try:
        yield conn_cls
    finally:
        ws_server.serve = original


def patched_client_page() -> bytes:
    """viser's client page (its one self-contained index.html) with static/viser_patch.js
    inlined at the end of <head>: Enter in a text box submits only once the box's final
    text has been sent, and log sliders do not show log10 in their number box."""
    import viser

    page = (Path(viser.__file__).parent / "client" / "build" / "index.html").read_text("utf-8")
    script = "<script>\n" + CLIENT_PATCH.read_text("utf-8") + "\n</script>\n"
    head = page.find("</head>")
    if head < 0:  # another viser build: the patch goes first
        return (script + page).encode()
    return (page[:head] + script + page[head:]).encode()


def client_page_route():
    """The route answering GET / on the viewer's port with :func:`patched_client_page`
    (websocket upgrades on / fall through to viser)."""
    import gzip

    plain = patched_client_page()
    packed = gzip.compress(plain)  # as viser serves it: 0.8 MB of HTML is ~0.25 MB gzipped

    def route(connection, request):
        if request.headers.get("Upgrade", "").lower() == "websocket":
            return None
        zipped = "gzip" in request.headers.get("Accept-Encoding", "")
        body = packed if zipped else plain
        return Response(200, "OK", Headers({"Content-Type": "text/html; charset=utf-8",
                                            "Content-Length": str(len(body)), "Cache-Control": "no-cache",
                                            "Content-Encoding": "gzip" if zipped else "identity"}), body)
    return route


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


def _unsent(connection) -> bool:
    """Does ``connection`` still hold bytes it has not sent (or is it not done yet)?"""
    try:
        t = connection.transport
        return t is not None and (t.get_write_buffer_size() > 0 or not t.is_closing())
    except (AttributeError, RuntimeError):
        return False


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
        self._routes[EXPORT_PATH] = self._export_csv
        self._routes["/"] = self._routes["/index.html"] = client_page_route()
        self._export_job: tuple | None = None  # (ticket, future of (name, bytes))
        self._exports: list = []  # connections an export was answered on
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

    async def _export_csv(self, connection, request) -> Response:
        """GET /export.csv?seconds=N on the viewer's port: the panel's one-click export
        (a link, so the browser downloads it from the page the user clicked in; a file
        pushed over the websocket is not saved from a cross-origin frame). Formatting runs
        in a worker thread; a request waits EXPORT_WAIT_S for it, then is redirected to
        wait again (``&ticket=``), since viser's websocket server must answer within its
        handshake timeout. One at a time, and none while an earlier one has not left this
        server (a client that never reads cannot make it queue export after export):
        meanwhile a 503."""
        from urllib.parse import parse_qs, urlsplit

        def text(status: int, reason: str, body: str) -> Response:
            b = (body + "\n").encode()
            return Response(status, reason, Headers({"Content-Type": "text/plain; charset=utf-8",
                                                     "Content-Length": str(len(b))}), b)

        q = parse_qs(urlsplit(request.path).query)
        try:
            seconds = parse_number("seconds", q.get("seconds", ["10"])[0])
            if not 1.0 <= seconds <= 30.0:
                raise ValueError(f"seconds = {seconds:g}: must be in [1, 30]")
        except ValueError as e:
            return text(400, "Bad Request", str(e))
        ticket = q.get("ticket", [""])[0]
        job = self._export_job
        if ticket:
            if job is None or job[0] != ticket:
                return text(404, "Not Found", f"ticket={ticket!r}: no such export (it was sent or replaced)")
        else:
            unsent = [c for c in self._exports if _unsent(c)]
            self._exports = unsent
            if job is not None and job[1].done():  # finished but never collected: abandoned
                job = self._export_job = None
            if job is not None or unsent:
                return text(503, "Service Unavailable", "another export is being prepared or sent; "
                                                        "try again in a moment")
            ticket = f"{time.monotonic_ns():x}"
            work = asyncio.ensure_future(asyncio.to_thread(self.panel.export, seconds))
            job = self._export_job = (ticket, work)
        try:  # a websocket server answers within its handshake timeout: redirect to wait again
            name, body = await asyncio.wait_for(asyncio.shield(job[1]), EXPORT_WAIT_S)
        except asyncio.TimeoutError:
            return Response(307, "Temporary Redirect", Headers({
                "Location": f"{EXPORT_PATH}?seconds={seconds:g}&ticket={ticket}", "Content-Length": "0",
                "Cache-Control": "no-store"}), b"")
        except Exception as e:  # the copy failed (the runner stopped): say so
            self._export_job = None
            return text(500, "Internal Server Error", f"export failed: {e}")
        self._export_job = None
        self._exports.append(connection)
        return Response(200, "OK", Headers({"Content-Type": "text/csv; charset=utf-8",
                                            "Content-Disposition": f'attachment; filename="{name}"',
                                            "Content-Length": str(len(body)), "Cache-Control": "no-store"}),
                        body)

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
