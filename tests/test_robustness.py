"""Issue 9's attacks, each against a real server (the session one, or its own where the
attack leaves damage or needs a special start), plus the in-process checks of what no
outside request can trigger. Each test names the item it covers."""

from __future__ import annotations

import asyncio
import json
import socket
import threading
import time

import httpx
import msgspec
import pytest
import websockets
from fastapi.testclient import TestClient

from app.live.runner import Runner
from app.web.api import create_app
from app.web.hosts import HostPolicy
from app.web.http_guard import MAX_BODY_BYTES
from app.web.recordings import MAX_EXPORTS
from tools import viser_wire
from tools.launch import start_server

JSON = {"content-type": "application/json"}
BODY_ENDPOINTS = [("PUT", "/api/run", "speed"), ("PATCH", "/api/params", "y1"),
                  ("PUT", "/api/force-control", "mode"), ("PUT", "/api/scenario", "name"),
                  ("PUT", "/api/operator", "target_m"), ("PUT", "/api/compare", "on")]


def everything(c) -> tuple:
    """What a refused request must leave as it was."""
    s = c.get("/api/state").json()
    return (c.get("/api/params").json(), s["force_control"], s["scenario"], s["operator"], s["paused"],
            s["speed"], s["compare"])


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(ln.split()[1]) for ln in f if ln.startswith("VmRSS")) / 1024


# -- 1: non-finite numbers ------------------------------------------------------------------
@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_1_non_finite_bodies_are_422_naming_the_field_on_every_endpoint(server, literal):
    c = server.client
    before = everything(c)
    for method, path, field in BODY_ENDPOINTS:
        for key in (field, "foo"):
            r = c.request(method, path, content=f'{{"{key}": {literal}}}', headers=JSON)
            assert r.status_code == 422, (method, path, key, r.text)
            detail = r.json()["detail"]
            assert any(d["loc"][-1] == key and d["msg"].startswith(f"{key}=") for d in detail), detail
    assert everything(c) == before


# -- 3: the control period ------------------------------------------------------------------
def test_3_a_live_period_change_keeps_the_run_going_and_what_cannot_run_is_refused(server):
    c = server.client
    time.sleep(1.0)  # steps run at 1e-4 s that must not count as owed at 1e-3 s
    try:
        assert c.patch("/api/params", json={"T_s": 1e-3}).status_code == 200
        t0 = c.get("/api/state").json()["t"]
        time.sleep(1.5)
        assert c.get("/api/state").json()["t"] - t0 > 0.3  # it runs (the old runner froze here)
    finally:
        c.patch("/api/params", json={"T_s": 1e-4, "substeps": 10})
    assert c.get("/api/params").json()["params"]["T_s"] == 1e-4
    before = everything(c)
    for body, field, rule in (({"T_s": 1e-6}, "T_s", "from 0.0001 s up"),
                              ({"substeps": 1000}, "substeps", "keeps real time up to")):
        r = c.patch("/api/params", json=body)
        assert r.status_code == 422, r.text
        msg = r.json()["detail"][0]["msg"]
        assert msg.startswith(f"{field}=") and rule in msg, msg
    assert everything(c) == before


# -- 4: parameters that diverge -----------------------------------------------------------------
@pytest.mark.parametrize("body", [{"slave.gravity_mps2": 1e5}, {"master.x_min_m": 0.1}])
def test_4_a_diverging_parameter_is_refused_and_the_run_goes_on(server, body):
    c = server.client
    before = everything(c)
    r = c.patch("/api/params", json=body)
    assert r.status_code == 422
    msg = r.json()["detail"][0]["msg"]
    assert msg.startswith(f"{next(iter(body))}=") and "diverges" in msg
    t0 = c.get("/api/state").json()["t"]
    time.sleep(0.5)
    s = c.get("/api/state").json()
    assert s["t"] > t0 and s["fault"] == "" and everything(c) == before


# -- 5: rt_factor after a reset -------------------------------------------------------------
def test_5_rt_factor_never_reads_negative_after_a_reset(server):
    c = server.client
    time.sleep(1.0)
    c.post("/api/reset")
    readings = []
    for _ in range(20):
        readings.append(c.get("/api/state").json()["rt_factor"])
        time.sleep(0.05)
    assert min(readings) >= 0.0, readings


# -- 7: lax coercion --------------------------------------------------------------------------
@pytest.mark.parametrize("method,path,body,field", [
    ("PATCH", "/api/params", '{"substeps": true}', "substeps"),
    ("PATCH", "/api/params", '{"y1": true}', "y1"),
    ("PATCH", "/api/params", '{"alpha": "0.4"}', "alpha"),
    ("PATCH", "/api/params", '{"substeps": 10.0}', "substeps"),
    ("PATCH", "/api/params", '{"alpha": null}', "alpha"),
    ("PATCH", "/api/params", '{"alpha": 0.4, "filter.alpha": 0.6}', "filter.alpha"),
    ("PATCH", "/api/params", '{"alpha": 0.4, "alpha": 0.6}', "alpha"),
    ("PATCH", "/api/params", '{"eta": 1.0, "k_es_n_Npm": 50.0}', "k_es_n_Npm"),
    ("PUT", "/api/run", '{"paused": "yes"}', "paused"),
    ("PUT", "/api/run", '{"speed": null}', "speed"),
    ("PUT", "/api/compare", '{"on": "true"}', "on"),
    ("PUT", "/api/compare", '{"on": 1}', "on"),
    ("PUT", "/api/operator", '{"target_m": "0.01"}', "target_m"),
    ("PUT", "/api/force-control", '{"mode": null}', "mode"),
])
def test_7_numbers_are_numbers_booleans_booleans_each_field_once_and_null_refused(
        server, method, path, body, field):
    c = server.client
    before = everything(c)
    r = c.request(method, path, content=body, headers=JSON)
    assert r.status_code == 422, r.text
    assert any(d["loc"][-1] == field for d in r.json()["detail"]), r.text
    assert everything(c) == before


def test_7_the_gui_refuses_values_beyond_what_its_controls_show(server):
    # numbers are text fields committed by their form (app.gui.inputs); the log sliders check
    # their range on the server (a client can send any number)
    labels = {"y1, position P [1/s^2]", "wall stiffness = 1.0e5 N/m", "Speed [x real time]"}
    before = everything(server.client)

    async def attack():
        ws = await viser_wire.connect(server.viser_port)
        el = await viser_wire.gui_elements(ws, labels)
        for label, text in (("y1, position P [1/s^2]", "1e308"), ("Speed [x real time]", "50")):
            await ws.send(viser_wire.gui_update(el[label]["uuid"], value=text))
            await ws.send(msgspec.msgpack.encode({"type": "GuiFormSubmitMessage",
                                                  "uuid": el[label]["container_uuid"]}))
        await ws.send(viser_wire.gui_update(el["wall stiffness = 1.0e5 N/m"]["uuid"], value=7.0))
        refusals, end = [], time.monotonic() + 10
        while len(refusals) < 3 and time.monotonic() < end:
            try:
                frame = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            refusals += [m["props"]["body"] for m in viser_wire.decode(frame)
                         if m["type"] == "NotificationShowMessage" and m["props"]["title"] == "Refused"]
        await ws.close()
        return refusals

    refusals = viser_wire.run(attack())
    assert len(refusals) == 3, refusals
    assert any(b.startswith("y1 = 1e308: outside the panel's range [100, 20000]") for b in refusals), refusals
    assert any(b.startswith("speed=50.0: must be a number in [0.01, 1.0]") for b in refusals), refusals
    assert any(b.startswith("wall_stiffness_Npm: log10 = 7.0 is outside the slider's range [1, 6]")
               for b in refusals), refusals
    assert everything(server.client) == before


# -- 8: chunked bodies --------------------------------------------------------------------------
def test_8_a_chunked_body_over_the_limit_is_413_and_a_small_one_works(server):
    def body(pad: int):
        yield b'{"y1": 3000.0, "w1": 200.0'
        yield b"" if not pad else b', "pad": "' + b"x" * pad + b'"'
        yield b"}"

    r = server.client.patch("/api/params", content=body(MAX_BODY_BYTES + 1024), headers=JSON)
    assert r.status_code == 413, r.text
    r = server.client.patch("/api/params", content=body(0), headers=JSON)
    assert r.status_code == 200 and r.json()["params"]["controller.y1"] == 3000.0


# -- 9: Host and Origin -----------------------------------------------------------------------
def test_9_a_foreign_host_is_refused_and_never_echoed(server):
    c = server.client
    r = c.get("/api/state", headers={"Host": "evil.example"})
    assert r.status_code == 400 and "evil.example" in r.json()["detail"]
    r = c.get("/api/state/", headers={"Host": "evil.example:8000"}, follow_redirects=False)
    assert r.status_code == 400 and "location" not in r.headers
    assert c.get("/api/state/", follow_redirects=False).status_code == 404  # no redirect at all
    for host in ("127.0.0.1", f"127.0.0.1:{server.port}", f"localhost:{server.port}", f"[::1]:{server.port}"):
        assert c.get("/api/health", headers={"Host": host}).status_code == 200, host


def test_9_a_cross_site_write_is_refused_and_changes_nothing(server):
    c = server.client
    time.sleep(0.3)
    t0 = c.get("/api/state").json()["t"]
    for origin in ("http://evil.example", "null", f"http://evil.example:{server.port}",
                   "http://127.0.0.1:1"):
        r = c.post("/api/reset", headers={"Origin": origin})
        assert r.status_code == 403, origin
    assert c.get("/api/state").json()["t"] >= t0  # not reset
    for port in (server.port, server.viser_port):  # the page, and the viewer in its iframe
        assert c.get("/api/state", headers={"Origin": f"http://127.0.0.1:{port}"}).status_code == 200


def test_9_viser_refuses_other_sites_websockets_and_foreign_hosts(server):
    async def connect(origin):
        ws = await viser_wire.connect(server.viser_port, origin=origin)
        await ws.close()

    with pytest.raises(websockets.exceptions.InvalidStatus, match="403"):
        viser_wire.run(connect("http://evil.example"))
    viser_wire.run(connect(f"http://127.0.0.1:{server.viser_port}"))
    viser_wire.run(connect(None))  # no Origin: not a browser
    url = f"http://127.0.0.1:{server.viser_port}/"
    assert httpx.get(url, headers={"Host": "evil.example"}).status_code == 403
    assert httpx.get(url).status_code == 200


# -- 10: exports and recordings -------------------------------------------------------------
@pytest.mark.server
@pytest.mark.slow  # ten 30 s exports to a client that never reads
def test_10_exports_to_a_client_that_never_reads_do_not_pile_up():
    srv = start_server("--scenario", "nail")
    socks = []
    try:
        srv.client.put("/api/operator", json={"kind": "hammer"})
        time.sleep(11.0)  # the default 10 s export of a hammering run: several MB of CSV each
        rss0 = rss_mb(srv.proc.pid)
        codes = []
        for _ in range(20):  # the panel's export link, asked for by a client that never reads
            s = socket.socket()
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            s.connect(("127.0.0.1", srv.viser_port))
            s.sendall(b"GET /export.csv?seconds=10 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            s.settimeout(10)
            codes.append(s.recv(12)[9:12])
            socks.append(s)
            time.sleep(0.3)
        time.sleep(3.0)
        growth = rss_mb(srv.proc.pid) - rss0
        # one at a time (the first is answered or redirected to wait), none until it has left
        assert codes[0] in (b"200", b"307") and codes.count(b"503") >= 15, codes
        assert growth < 150, f"{growth:.0f} MB queued for a client that never reads"  # old: ~300 MB
        assert srv.client.get("/api/health").json()["runner_alive"]
    finally:
        for s in socks:
            s.close()
        srv.stop()


def _slow_reader(port: int, path: str) -> socket.socket:
    """A client that asks for ``path`` and reads only the start of the answer."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", port))
    s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())
    s.settimeout(10)
    assert s.recv(512).startswith(b"HTTP/1.1 200")
    return s


def test_10_recordings_stream_and_at_most_a_few_are_formatted_at_once(server):
    c = server.client
    deadline = time.monotonic() + 15
    while c.get("/api/state").json()["t"] < 5.0 and time.monotonic() < deadline:
        time.sleep(0.5)  # > 15 MB of JSON: more than the socket buffers take
    while c.get("/api/recording", params={"seconds": 0.1}).status_code == 503 and time.monotonic() < deadline:
        time.sleep(0.2)  # streams of earlier tests still closing
    held = []
    try:
        for _ in range(MAX_EXPORTS):
            held.append(_slow_reader(server.port, "/api/recording?seconds=30&format=json"))
        r = c.get("/api/recording", params={"seconds": 1})
        assert r.status_code == 503 and r.headers.get("retry-after") == "1", r.text
    finally:
        for s in held:
            s.close()
    deadline = time.monotonic() + 10
    while (r := c.get("/api/recording", params={"seconds": 0.1})).status_code == 503 \
            and time.monotonic() < deadline:
        time.sleep(0.2)
    assert r.status_code == 200 and "content-length" not in r.headers  # streamed, chunked
    j = c.get("/api/recording", params={"seconds": 0.5, "format": "json"}).json()
    assert j["samples"] == 5000 and len(j["data"]["t"]) == 5000 and list(j["data"]) == j["channels"]


# -- 11: slowloris and idle sockets ----------------------------------------------------------
def test_11_a_request_head_that_never_ends_is_cut_off(server):
    s = socket.create_connection(("127.0.0.1", server.port))
    s.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
    s.settimeout(0.3)
    closed, end = False, time.monotonic() + 15
    while not closed and time.monotonic() < end:
        try:
            s.sendall(b"X-drip: 1\r\n")
            closed = s.recv(1) == b""
        except TimeoutError:
            pass
        except OSError:
            closed = True
    s.close()
    assert closed, "the server kept a dripping request head open for 15 s"


@pytest.mark.server
def test_11_idle_sockets_cannot_starve_the_api_under_a_small_descriptor_limit():
    srv = start_server("--scenario", "free", nofile=1024)
    socks = []
    try:
        for port, n in ((srv.port, 1100), (srv.viser_port, 300)):
            for _ in range(n):
                socks.append(socket.create_connection(("127.0.0.1", port), timeout=5))
        time.sleep(0.5)
        assert httpx.get(srv.url + "/api/health", timeout=10).json()["runner_alive"]

        async def viewer_connects():
            ws = await viser_wire.connect(srv.viser_port)
            await viser_wire.gui_elements(ws, {"PD force control (yank)"})
            await ws.close()

        viser_wire.run(viewer_connects())
    finally:
        for s in socks:
            s.close()
        srv.stop()


# -- 13: HEAD and the error count ------------------------------------------------------------
def test_13_head_answers_every_get_route_like_get_without_a_body(server):
    c = server.client
    spec = c.get("/openapi.json").json()
    paths = [p for p, ops in spec["paths"].items() if "get" in ops] + ["/", "/docs", "/redoc", "/favicon.ico"]
    assert "/api/state" in paths and "/api/recording" in paths
    for p in paths:
        g, h = c.get(p), c.head(p)
        assert h.status_code == g.status_code == 200, p
        assert h.content == b"" and h.headers["content-type"] == g.headers["content-type"], p


TEST_HOST = HostPolicy(allow=["testserver"])  # the name starlette's TestClient sends


def _runner_app():
    r = Runner(scenario="free")
    return r, TestClient(create_app(r, policy=TEST_HOST), raise_server_exceptions=False)


def test_13_api_500s_are_counted_as_errors():
    r, client = _runner_app()

    def broken():
        raise RuntimeError("injected")

    r.reset = broken
    assert client.get("/api/state").json()["errors"] == 0
    resp = client.post("/api/reset")
    assert resp.status_code == 500 and "RuntimeError" in resp.json()["detail"]
    assert client.get("/api/state").json()["errors"] == 1


# -- 2: the state read never races the runner -------------------------------------------------
def test_2_state_reads_never_fail_while_the_runner_logs_gaps():
    """Every wake-up of this runner looks 20 ms late, so it logs a gap each time; the old
    runner appended to that log outside its lock while /api/state iterated it."""
    import sys

    clock = {"t": 100.0}

    def jumpy():
        clock["t"] += 0.02
        return clock["t"]

    r = Runner(scenario="free", clock=jumpy, period_s=0.0002)
    app = create_app(r, policy=TEST_HOST)
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)  # switch threads often: give a race every chance
    r.start()
    codes = []

    def reader():
        with TestClient(app, raise_server_exceptions=False) as client:
            for _ in range(400):
                codes.append(client.get("/api/state").status_code)

    try:
        ts = [threading.Thread(target=reader) for _ in range(4)]
        for t in ts:
            t.start()
        for t in ts:
            t.join(60)
    finally:
        sys.setswitchinterval(old)
        r.stop()
    assert len(codes) == 1600 and set(codes) == {200}, {c: codes.count(c) for c in set(codes)}


def test_json_recording_is_valid_json_when_nothing_is_recorded_yet():
    r, client = _runner_app()
    j = json.loads(client.get("/api/recording", params={"seconds": 1, "format": "json"}).text)
    assert j["samples"] == 0 and j["data"]["t"] == []
