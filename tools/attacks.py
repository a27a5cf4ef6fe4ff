"""Attack a live server the way issue 9 did, one numbered item at a time, and print what
happened (figures printed, nothing asserted).

    .venv/bin/python tools/attacks.py [--root DIR] [--only 1,3,10] [--json]

``--root`` runs the server from another checkout (for example an export of an older
commit), so the same attacks measure the code before and after a change. Each item
starts its own server where the attack leaves damage behind.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import httpx  # noqa: E402

from tools import viser_wire  # noqa: E402
from tools.launch import start_server  # noqa: E402

JSON = {"content-type": "application/json"}
BODY_ENDPOINTS = [("PUT", "/api/run", "speed"), ("PATCH", "/api/params", "y1"),
                  ("PUT", "/api/force-control", "mode"), ("PUT", "/api/scenario", "name"),
                  ("PUT", "/api/operator", "target_m"), ("PUT", "/api/compare", "on")]


def rss_mb(pid: int, key: str = "VmRSS") -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(ln.split()[1]) for ln in f if ln.startswith(key)) / 1024


def cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        v = f.read().rsplit(")", 1)[1].split()
    return (int(v[11]) + int(v[12])) / os.sysconf("SC_CLK_TCK")


def state(srv) -> dict:
    return srv.client.get("/api/state").json()


def sim_rate(srv, seconds: float) -> float:
    """Simulated seconds per wall second over ``seconds``."""
    a, w0 = state(srv)["t"], time.monotonic()
    time.sleep(seconds)
    return (state(srv)["t"] - a) / (time.monotonic() - w0)


# -- the items ----------------------------------------------------------------------------
def status(srv, method: str, path: str, body: str) -> int:
    """The status code, or 0 if the server dropped the connection without an answer."""
    try:  # a fresh connection each time: the old server drops some mid-request
        with httpx.Client(base_url=srv.url, timeout=10) as c:
            return c.request(method, path, content=body, headers=JSON).status_code
    except httpx.HTTPError:
        return 0


def item1_nonfinite(srv) -> dict:
    codes = []
    for method, path, field in BODY_ENDPOINTS:
        for lit in ("NaN", "Infinity", "-Infinity", "1e400"):
            for key in (field, "foo"):
                codes.append(status(srv, method, path, f'{{"{key}": {lit}}}'))
    return {"bodies": len(codes), "answered 5xx": sum(c >= 500 for c in codes),
            "connection dropped, no answer": codes.count(0), "answered 422": codes.count(422)}


def item2_race(srv, seconds: float = 20.0) -> dict:
    """State reads from 4 threads while 4 websocket clients load the server."""
    stop = threading.Event()
    bad = {"500": 0, "n": 0}

    def reader():
        with httpx.Client(base_url=srv.url, timeout=10) as c:
            while not stop.is_set():
                r = c.get("/api/state")
                bad["n"] += 1
                bad["500"] += r.status_code >= 500

    async def clients():
        wss = [await viser_wire.connect(srv.viser_port) for _ in range(4)]
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            for ws in wss:
                try:
                    await asyncio.wait_for(ws.recv(), 0.05)
                except asyncio.TimeoutError:
                    pass
        for ws in wss:
            await ws.close()

    ts = [threading.Thread(target=reader) for _ in range(4)]
    for t in ts:
        t.start()
    asyncio.run(clients())
    stop.set()
    for t in ts:
        t.join()
    return {"state_requests": bad["n"], "state_5xx": bad["500"]}


def item3_period(srv) -> dict:
    out = {}
    r = srv.client.patch("/api/params", json={"T_s": 0.001})
    out["T_s=1e-3: status"] = r.status_code
    time.sleep(0.5)
    out["T_s=1e-3: sim s per wall s"] = round(sim_rate(srv, 3.0), 3)
    srv.client.patch("/api/params", json={"T_s": 1e-4})
    srv.client.post("/api/reset")
    r = srv.client.patch("/api/params", json={"T_s": 1e-6})
    out["T_s=1e-6: status"] = r.status_code
    time.sleep(1.0)
    out["T_s=1e-6: sim s per wall s"] = round(sim_rate(srv, 3.0), 3)
    out["T_s=1e-6: drift reported ms"] = round(1e3 * state(srv)["drift_s"], 3)
    r = srv.client.patch("/api/params", json={"substeps": 1000})
    out["+substeps=1000: status"] = r.status_code
    time.sleep(1.0)
    out["+substeps=1000: sim s per wall s"] = round(sim_rate(srv, 3.0), 3)
    lat = []
    for _ in range(20):
        t = time.perf_counter()
        srv.client.patch("/api/params", json={"w2": 5.0})
        lat.append(time.perf_counter() - t)
    out["+substeps=1000: PATCH latency max ms"] = round(1e3 * max(lat), 1)
    srv.client.patch("/api/params", json={"T_s": 1e-4, "substeps": 10})
    return out


def item4_fault_loop(srv) -> dict:
    out = {}
    srv.client.put("/api/scenario", json={"name": "free"})
    time.sleep(0.5)
    log0 = srv.output().count("\n")
    r = srv.client.patch("/api/params", json={"slave.gravity_mps2": 1e5})
    out["gravity 1e5: status"] = r.status_code
    time.sleep(0.2)
    t0 = state(srv)["t"]
    time.sleep(3.0)
    s = state(srv)
    out["gravity 1e5: sim t advanced in 3 s"] = round(s["t"] - t0, 3)
    out["gravity 1e5: log lines per s"] = round((srv.output().count("\n") - log0) / 3.2, 1)
    srv.client.patch("/api/params", json={"slave.gravity_mps2": 0.0})
    srv.client.post("/api/reset")
    time.sleep(2.0)
    out["after revert + reset: fault field"] = state(srv)["fault"][:60]
    return out


def item5_rt_after_reset(srv) -> dict:
    time.sleep(3.0)
    srv.client.post("/api/reset")
    low, end = 99.0, time.monotonic() + 2.5
    while time.monotonic() < end:
        low = min(low, state(srv)["rt_factor"])
        time.sleep(0.05)
    return {"lowest rt_factor in 2.5 s after a reset": round(low, 2)}


def item6_mode_switches(srv, toggles: int = 3000) -> dict:
    def idle_cpu():
        c0, w0 = cpu_s(srv.proc.pid), time.monotonic()
        time.sleep(5.0)
        return 100 * (cpu_s(srv.proc.pid) - c0) / (time.monotonic() - w0)

    before = idle_cpu()
    with httpx.Client(base_url=srv.url) as c:
        for k in range(toggles):
            c.patch("/api/params", json={"force_control": "P" if k % 2 else "PD"})
    return {"idle CPU % before": round(before, 1), f"idle CPU % after {toggles} PATCH toggles":
            round(idle_cpu(), 1)}


LAX = [("PATCH", "/api/params", '{"substeps": true}'), ("PATCH", "/api/params", '{"y1": true}'),
       ("PUT", "/api/run", '{"paused": "yes"}'), ("PUT", "/api/compare", '{"on": "true"}'),
       ("PATCH", "/api/params", '{"alpha": "0.4"}'),
       ("PATCH", "/api/params", '{"alpha": 0.4, "filter.alpha": 0.6}'),
       ("PATCH", "/api/params", '{"alpha": 0.4, "alpha": 0.6}'), ("PATCH", "/api/params", '{"alpha": null}'),
       ("PUT", "/api/run", '{"speed": null}'), ("PUT", "/api/operator", '{"target_m": "0.01"}')]


def item7_coercion(srv) -> dict:
    accepted = []
    for method, path, body in LAX:
        r = srv.client.request(method, path, content=body, headers=JSON)
        if r.status_code < 300:
            accepted.append(body)
    srv.client.patch("/api/params", json={"substeps": 10, "y1": 3000.0, "alpha": 0.5})
    srv.client.put("/api/run", json={"paused": False, "speed": 1.0})
    srv.client.put("/api/compare", json={"on": False})

    async def over_websocket():
        labels = {"y1 (position P) [1/s^2]", "log10 wall stiffness [N/m]"}
        ws = await viser_wire.connect(srv.viser_port)
        el = await viser_wire.gui_elements(ws, labels)
        await ws.send(viser_wire.gui_update(el["y1 (position P) [1/s^2]"]["uuid"], value=1e308))
        await ws.send(viser_wire.gui_update(el["log10 wall stiffness [N/m]"]["uuid"], value=7.0))
        await asyncio.sleep(1.0)
        await ws.close()

    asyncio.run(over_websocket())
    p = srv.client.get("/api/params").json()["params"]
    srv.client.patch("/api/params", json={"y1": 3000.0, "wall_stiffness_Npm": 1e5})
    return {"lax bodies accepted": f"{len(accepted)} of {len(LAX)}", "accepted": accepted,
            "websocket y1=1e308 applied": p["controller.y1"] == 1e308,
            "websocket wall 1e7 applied": p["environment.wall_stiffness_Npm"] == 1e7}


def item8_chunked(srv) -> dict:
    def gen():
        yield b'{"y1": 3000, "pad": "'
        for _ in range(70):
            yield b"x" * 1024
        yield b'"}'

    r = srv.client.patch("/api/params", content=gen(), headers=JSON)
    return {"chunked 70 KB body: status": r.status_code}


def item9_host_origin(srv) -> dict:
    out = {}
    r = srv.client.get("/api/state", headers={"Host": "evil.example"})
    out["Host: evil.example -> status"] = r.status_code
    r = srv.client.get("/api/state/", headers={"Host": "evil.example"}, follow_redirects=False)
    out["redirect Location"] = r.headers.get("location", "")
    out["cross-site POST /api/reset -> status"] = srv.client.post(
        "/api/reset", headers={"Origin": "http://evil.example"}).status_code

    async def ws_origin():
        try:
            ws = await viser_wire.connect(srv.viser_port, origin="http://evil.example")
        except Exception as e:
            return f"refused ({type(e).__name__})"
        await ws.close()
        return "accepted"

    out["viser websocket, Origin evil.example"] = asyncio.run(ws_origin())
    return out


def item10_export(srv) -> dict:
    out = {}
    pid = srv.proc.pid

    async def stuck_exporter_and_watcher(clicks: int = 20):
        labels = {"Export CSV"}
        stuck = await viser_wire.connect(srv.viser_port, max_queue=1)
        el = await viser_wire.gui_elements(stuck, labels)
        watcher = await viser_wire.connect(srv.viser_port)
        rss0 = rss_mb(pid)
        gaps = []
        last = time.monotonic()
        for _ in range(clicks):
            await stuck.send(viser_wire.gui_update(el["Export CSV"]["uuid"], value=True))
            end = time.monotonic() + 0.5
            while time.monotonic() < end:  # the watcher reads: how long do frames stop?
                try:
                    await asyncio.wait_for(watcher.recv(), 0.5)
                except asyncio.TimeoutError:
                    pass
                now = time.monotonic()
                gaps.append(now - last)
                last = now
        await asyncio.sleep(2.0)
        rss1 = rss_mb(pid)
        await watcher.close()
        stuck.transport.abort()
        return rss1 - rss0, max(gaps)

    growth, freeze = asyncio.run(stuck_exporter_and_watcher())
    out["20 exports to a never-reading client: RSS growth MB"] = round(growth, 1)
    out["longest gap between frames to another client ms"] = round(1e3 * freeze, 0)
    s0 = state(srv)
    t = time.perf_counter()
    srv.client.get("/api/recording", params={"seconds": 30, "format": "json"}, timeout=60)
    one = time.perf_counter() - t
    s1 = state(srv)
    out["one 30 s JSON recording: took s"] = round(one, 2)
    out["one 30 s JSON recording: runner longest gap ms"] = round(1e3 * s1["max_gap_60s_s"], 0)
    out["  late chunks during it"] = s1["late_chunks"] - s0["late_chunks"]

    def fetch():
        with httpx.Client(base_url=srv.url, timeout=120) as c:
            c.get("/api/recording", params={"seconds": 30, "format": "json"})

    t0, w0 = state(srv)["t"], time.monotonic()
    ts = [threading.Thread(target=fetch) for _ in range(4)]
    for th in ts:
        th.start()
    for th in ts:
        th.join()
    out["4 parallel 30 s JSON recordings: sim s per wall s"] = round(
        (state(srv)["t"] - t0) / (time.monotonic() - w0), 3)
    out["peak RSS MB (VmHWM)"] = round(rss_mb(pid, "VmHWM"), 0)
    time.sleep(2.0)
    out["RSS after MB"] = round(rss_mb(pid), 0)
    return out


def item11_slowloris(srv, n: int = 200, hold: float = 15.0) -> dict:
    socks = []
    for _ in range(n):
        s = socket.create_connection(("127.0.0.1", srv.port))
        s.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        socks.append(s)
    end = time.monotonic() + hold
    while time.monotonic() < end:
        for s in socks:
            try:
                s.sendall(b"X-a: b\r\n")
            except OSError:
                pass
        time.sleep(1.0)
    open_ = 0
    for s in socks:
        s.setblocking(False)
        try:
            open_ += s.recv(1) != b""  # b"" = closed by the server
        except BlockingIOError:
            open_ += 1
        except OSError:
            pass
        s.close()
    return {f"slowloris connections still open after {hold:.0f} s": f"{open_} of {n}"}


def item11_descriptors(root, n: int = 1100) -> dict:
    srv = start_server("--scenario", "free", root=root, nofile=1024)
    socks = []
    try:
        for port in (srv.port,):
            for _ in range(n):
                try:
                    socks.append(socket.create_connection(("127.0.0.1", port), timeout=2))
                except OSError:
                    break
        time.sleep(1.0)
        t = time.perf_counter()
        try:
            ok = httpx.get(srv.url + "/api/health", timeout=5).status_code
        except httpx.HTTPError as e:
            ok = type(e).__name__
        return {f"{len(socks)} idle sockets, ulimit -n 1024: /api/health": ok,
                "  answered in s": round(time.perf_counter() - t, 2)}
    finally:
        for s in socks:
            s.close()
        srv.stop()


def item12_shutdown(root) -> dict:
    srv = start_server("--scenario", "nail", root=root)
    stuck = viser_wire.stuck_socket(srv.viser_port)
    srv.client.put("/api/operator", json={"kind": "hammer"})
    time.sleep(3.0)
    took = srv.stop()
    stuck.close()
    return {"SIGTERM with one never-reading websocket client: s to exit": round(took, 2)}


def item13_head_errors(srv) -> dict:
    e0 = state(srv)["errors"]
    fives = sum(status(srv, "PUT", "/api/run", '{"speed": NaN}') in (0, 500) for _ in range(3))
    return {"HEAD /api/state": srv.client.head("/api/state").status_code,
            "HEAD /api/health": srv.client.head("/api/health").status_code,
            "server errors (500 or dropped) / errors counted": f"{fives} / {state(srv)['errors'] - e0}"}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", default=None, help="checkout to run the server from")
    ap.add_argument("--only", default="", help="comma-separated item numbers")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    only = {int(x) for x in a.only.split(",") if x}
    results: dict = {}

    def want(k):
        return not only or k in only

    def run(k, fn, *args):
        try:
            results[k] = {**results.get(k, {}), **fn(*args)}
        except Exception as e:  # an attack that breaks the client is a finding too
            results.setdefault(k, {})[f"{fn.__name__} failed"] = f"{type(e).__name__}: {e}"

    shared = start_server("--scenario", "free", root=a.root)
    try:
        for k, fn in ((1, item1_nonfinite), (13, item13_head_errors), (7, item7_coercion), (8, item8_chunked),
                      (9, item9_host_origin), (5, item5_rt_after_reset), (2, item2_race)):
            if want(k):
                run(k, fn, shared)
    finally:
        shared.stop()
    for k, fn in ((3, item3_period), (4, item4_fault_loop), (6, item6_mode_switches),
                  (10, item10_export), (11, item11_slowloris)):
        if want(k):
            srv = start_server("--scenario", "nail" if k == 10 else "free", root=a.root)
            try:
                if k == 10:
                    srv.client.put("/api/operator", json={"kind": "hammer"})
                    time.sleep(31.0)  # a full 30 s ring
                run(k, fn, srv)
            finally:
                srv.stop()
    if want(11):
        run(11, item11_descriptors, a.root)
    if want(12):
        run(12, item12_shutdown, a.root)
    if a.json:
        print(json.dumps(results, indent=2, default=str))
        return 0
    for k in sorted(results):
        print(f"== item {k}")
        for name, v in results[k].items():
            print(f"  {name}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
