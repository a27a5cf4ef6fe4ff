"""viser's port at the web edge: the Host/Origin policy, the connection cap and short
handshake timeouts on its websocket server, the site icon, the patched client page and
the CSV export route (plain HTTP answers on the viewer's own origin).

viser 1.1 has no hook for any of these; :func:`guarded_websocket_server` patches
websockets' ``serve`` for the one call ``ViserServer()`` makes (pinned in pyproject.toml).
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import http
import time
from pathlib import Path

import websockets.asyncio.server as ws_server
from websockets.datastructures import Headers
from websockets.http11 import Response

from ..prose import parse_number
from ..resources import STATIC
from .connections import HEAD_TIMEOUT_S, guarded_websocket_connection
from .hosts import HostPolicy

EXPORT_PATH = "/export.csv"  # the panel's one-click export link points here

FAVICON = STATIC / "favicon.ico"
CLIENT_PATCH = STATIC / "viser_patch.js"  # inlined into viser's client page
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


def _unsent(connection) -> bool:
    """Does ``connection`` still hold bytes it has not sent (or is it not done yet)?"""
    try:
        t = connection.transport
        return t is not None and (t.get_write_buffer_size() > 0 or not t.is_closing())
    except (AttributeError, RuntimeError):
        return False



class ExportRoute:
    """GET /export.csv?seconds=N on the viewer's port (the panel's one-click export; a
    link, so the browser downloads it from the page the user clicked in: a file pushed
    over the websocket is not saved from a cross-origin frame). ``export(seconds)`` ->
    (file name, CSV bytes) runs in a worker thread; a request waits EXPORT_WAIT_S for
    it, then is redirected to wait again (``&ticket=``), since viser's websocket server
    must answer within its handshake timeout. One at a time, and none while an earlier
    one has not left this server (a client that never reads cannot make it queue export
    after export): meanwhile a 503."""

    def __init__(self, export):
        self.export = export
        self.job: tuple | None = None  # (ticket, future of (name, bytes))
        self.answered: list = []  # connections an export was answered on

    async def __call__(self, connection, request) -> Response:
        """Answer one request (see the class)."""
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
        job = self.job
        if ticket:
            if job is None or job[0] != ticket:
                return text(404, "Not Found", f"ticket={ticket!r}: no such export (it was sent or replaced)")
        else:
            unsent = [c for c in self.answered if _unsent(c)]
            self.answered = unsent
            if job is not None and job[1].done():  # finished but never collected: abandoned
                job = self.job = None
            if job is not None or unsent:
                return text(503, "Service Unavailable", "another export is being prepared or sent; "
                                                        "try again in a moment")
            ticket = f"{time.monotonic_ns():x}"
            work = asyncio.ensure_future(asyncio.to_thread(self.export, seconds))
            job = self.job = (ticket, work)
        try:  # a websocket server answers within its handshake timeout: redirect to wait again
            name, body = await asyncio.wait_for(asyncio.shield(job[1]), EXPORT_WAIT_S)
        except asyncio.TimeoutError:
            return Response(307, "Temporary Redirect", Headers({
                "Location": f"{EXPORT_PATH}?seconds={seconds:g}&ticket={ticket}", "Content-Length": "0",
                "Cache-Control": "no-store"}), b"")
        except Exception as e:  # the copy failed (the runner stopped): say so
            self.job = None
            return text(500, "Internal Server Error", f"export failed: {e}")
        self.job = None
        self.answered.append(connection)
        return Response(200, "OK", Headers({"Content-Type": "text/csv; charset=utf-8",
                                            "Content-Disposition": f'attachment; filename="{name}"',
                                            "Content-Length": str(len(body)), "Cache-Control": "no-store"}),
                        body)
