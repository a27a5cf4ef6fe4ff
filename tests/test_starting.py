"""The page a browser gets while `yanksim` is still compiling (app.web.starting, issue 23 item 8)."""

import json
import socket
import threading
import urllib.error
import urllib.request

from app.web.starting import StartingPage


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(port, path, host=None):
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}")
    if host:
        req.add_header("Host", host)
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


def test_the_starting_page_says_what_is_happening_and_hands_the_port_over():
    port = _free_port()
    page = StartingPage("127.0.0.1", port)
    try:
        code, html = _get(port, "/")
        assert code == 503 and "yanksim is starting" in html and "compiling the simulator" in html
        code, body = _get(port, "/api/state")
        s = json.loads(body)
        assert code == 503 and s["phase"] == "compiling the simulator" and s["elapsed_s"] >= 0
        page.phase = "starting the 3D viewer and the web server"
        assert json.loads(_get(port, "/api/params")[1])["phase"] == page.phase
        assert _get(port, "/", host="evil.example")[0] == 403  # DNS rebinding: not our name
    finally:
        page.close()
    with socket.socket() as s:  # the real server can bind the port at once
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))


def test_serve_answers_the_page_while_the_kernels_compile(monkeypatch):
    """app.server.serve: a browser opened while warm_up runs gets the starting page."""
    from app import server

    port = _free_port()
    seen = {}

    def warm_up():
        seen["during"] = _get(port, "/api/state")
        return 0.0

    class Stop(Exception):
        pass

    def build(*a, **k):
        seen["building"] = _get(port, "/api/state")
        raise Stop

    monkeypatch.setattr(server, "warm_up", warm_up)
    monkeypatch.setattr(server, "build", build)
    t = threading.Thread(target=lambda: seen.setdefault("raised", _run(server, port, Stop)))
    t.start()
    t.join(30)
    assert seen["during"][0] == 503 and json.loads(seen["during"][1])["phase"] == "compiling the simulator"
    assert json.loads(seen["building"][1])["phase"] == "starting the 3D viewer and the web server"
    assert seen["raised"] is True
    with socket.socket() as s:  # closed again when start-up failed
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))


def _run(server, port, stop):
    try:
        server.serve(port=port, viser_port=_free_port())
    except stop:
        return True
    return False
