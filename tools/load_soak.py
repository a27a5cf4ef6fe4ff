"""Load, attack and soak the live app (figures printed, nothing asserted).

    .venv/bin/python tools/load_soak.py [--load-seconds 60] [--attack-seconds 20]
                                        [--soak-seconds 600] [--root DIR] [--json]

Load: 8 viser websocket clients (each speaks viser's protocol and reads everything the
server sends) plus 50 API requests per second (state reads, parameter reads and
patches) for --load-seconds, with the auto-hammer running. Reported: achieved
real-time factor, late chunks and the longest runner gap, API latency, errors.

Attacks: the cheap ones of issue 9, each for --attack-seconds while one reading viser
client and 10 requests/s measure the service, then all of them at once:
non-finite JSON bodies (100/s over every endpoint), 10 websocket clients that never
read (clicking Export CSV every second), 500 slowloris connections dripping a header
line per second, and 30 s recordings (JSON, 4 at a time, back to back). Reported per
attack: real-time factor (overall, and the lowest 2 s reading), late chunks, longest
runner gap, the measuring requests' latency and failures, the attack's own answers.

Issue 24's attacks: the feel feed (8 never-reading feel clients, 2 clients sending
16 MiB messages, a page-like feel client's rate), input-log downloads (8 in parallel
while the log grows), and a PATCH flood (40/s with the twin on). An idle baseline
(the same measuring clients, no attack) is taken first in the same run; ``--only``
picks attacks.

Soak: one viser client and 5 requests per second for --soak-seconds; every 30 s the
server's resident memory, thread count and drift are sampled. Reported: memory growth
after warm-up, threads alive, worst drift.

``--root`` runs the server from another checkout, to measure older code the same way.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import httpx  # noqa: E402

from tools import viser_wire  # noqa: E402
from tools.launch import start_server  # noqa: E402

ENDPOINTS = [("PUT", "/api/run", "speed"), ("PATCH", "/api/params", "y1"),
             ("PUT", "/api/force-control", "mode"), ("PUT", "/api/operator", "target_m"),
             ("PUT", "/api/compare", "on")]


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(ln.split()[1]) for ln in f if ln.startswith("VmRSS")) / 1024


def threads(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


async def viser_client(port: int, stop: asyncio.Event, counters: dict) -> None:
    ws = await viser_wire.connect(port, max_queue=None)
    try:
        while not stop.is_set():
            try:
                msg = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            counters["bytes"] += len(msg)
            counters["messages"] += 1
    finally:
        await ws.close()


async def api_load(url: str, rate: float, stop: asyncio.Event, out: dict) -> None:
    async with httpx.AsyncClient(base_url=url, timeout=5.0) as c:
        k = 0
        t0 = time.perf_counter()
        while not stop.is_set():
            k += 1
            t = time.perf_counter()
            try:
                if k % 10 == 0:
                    r = await c.patch("/api/params", json={"w2": 5.0 + (k % 20) / 10})
                elif k % 10 == 5:
                    r = await c.get("/api/params")
                else:
                    r = await c.get("/api/state")
                out["lat"].append(time.perf_counter() - t)
                if r.status_code != 200:
                    out["bad"] += 1
            except httpx.HTTPError:
                out["bad"] += 1
            await asyncio.sleep(max(0.0, t0 + k / rate - time.perf_counter()))


# -- the attacks ---------------------------------------------------------------------------
async def nonfinite_bodies(srv, stop: asyncio.Event, out: dict, rate: float = 100.0) -> None:
    """Refused bodies holding NaN, Infinity or 1e400, in every endpoint's field and a bogus one."""
    bodies = [(m, p, f'{{"{k}": {lit}}}') for m, p, f in ENDPOINTS for k in (f, "foo")
              for lit in ("NaN", "Infinity", "-Infinity", "1e400")]
    async with httpx.AsyncClient(base_url=srv.url, timeout=5.0) as c:
        k = 0
        t0 = time.perf_counter()
        while not stop.is_set():
            m, p, b = bodies[k % len(bodies)]
            k += 1
            try:
                r = await c.request(m, p, content=b, headers={"content-type": "application/json"})
                out[str(r.status_code)] = out.get(str(r.status_code), 0) + 1
            except httpx.HTTPError:
                out["dropped"] = out.get("dropped", 0) + 1
            await asyncio.sleep(max(0.0, t0 + k / rate - time.perf_counter()))


async def never_reading_clients(srv, stop: asyncio.Event, out: dict, n: int = 10) -> None:
    """Websocket clients that stop reading at once and click Export CSV every second."""
    clients = []
    for _ in range(n):
        ws = await viser_wire.connect(srv.viser_port, max_queue=1)
        el = await viser_wire.gui_elements(ws, {"Export CSV"})
        clients.append((ws, el["Export CSV"]["uuid"]))
    out["clients"] = len(clients)
    try:
        while not stop.is_set():
            for ws, uuid in clients:
                await ws.send(viser_wire.gui_update(uuid, value=True))
                out["clicks"] = out.get("clicks", 0) + 1
            await asyncio.sleep(1.0)
    finally:
        for ws, _ in clients:
            ws.transport.abort()


async def slowloris(srv, stop: asyncio.Event, out: dict, n: int = 500) -> None:
    """Connections that send a request head one header line per second, forever."""
    socks = []
    for _ in range(n):
        try:
            s = socket.create_connection(("127.0.0.1", srv.port), timeout=2)
            s.setblocking(False)
            s.send(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
            socks.append(s)
        except OSError:
            out["connect_failed"] = out.get("connect_failed", 0) + 1
    out["opened"] = len(socks)
    closed = 0
    while not stop.is_set():
        alive = []
        for s in socks:
            try:
                s.send(b"X-drip: 1\r\n")
                alive.append(s)
            except OSError:
                closed += 1
                s.close()
        socks = alive
        await asyncio.sleep(1.0)
    out["closed_by_server"] = closed
    out["still_open_at_end"] = len(socks)
    for s in socks:
        s.close()


async def recordings(srv, stop: asyncio.Event, out: dict, parallel: int = 4) -> None:
    """30 s JSON recordings, ``parallel`` at a time, back to back."""
    async def one():
        async with httpx.AsyncClient(base_url=srv.url, timeout=120.0) as c:
            while not stop.is_set():
                t = time.perf_counter()
                try:
                    r = await c.get("/api/recording", params={"seconds": 30, "format": "json"})
                    key = str(r.status_code)
                    if r.status_code == 200:
                        out.setdefault("seconds_each", []).append(time.perf_counter() - t)
                        out["MB"] = out.get("MB", 0.0) + len(r.content) / 1e6
                    else:
                        await asyncio.sleep(0.5)
                except httpx.HTTPError:
                    key = "dropped"
                out[key] = out.get(key, 0) + 1

    await asyncio.gather(*(one() for _ in range(parallel)))


def _stuck_feel(port: int) -> socket.socket:
    """A feel client that completes the handshake and never reads again."""
    import base64

    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /ws/feel HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
               ).encode())
    s.recv(1024)
    return s


async def feel_attack(srv, stop: asyncio.Event, out: dict, big: int = 2, stuck: int = 8) -> None:
    """Issue 24 item 1: ``stuck`` feel clients that never read, ``big`` clients sending
    16 MiB messages back to back (reconnecting when closed), and one page-like feel client
    whose messages per second (and refused connections) are counted."""
    import websockets

    url = srv.url.replace("http://", "ws://") + "/ws/feel"
    socks = [_stuck_feel(srv.port) for _ in range(stuck)]
    payload = "x" * (16 << 20)

    async def sender():
        while not stop.is_set():
            try:
                async with websockets.connect(url, max_size=None, open_timeout=5) as ws:
                    while not stop.is_set():
                        await asyncio.wait_for(ws.send(payload), 10)
                        out["big_sent"] = out.get("big_sent", 0) + 1
                        await asyncio.sleep(0.1)
            except Exception as e:  # closed by the server (1009) or refused (1013): again
                key = f"big_closed_{getattr(getattr(e, 'rcvd', None), 'code', type(e).__name__)}"
                out[key] = out.get(key, 0) + 1
                await asyncio.sleep(0.2)

    async def page():
        n, t0, first = 0, time.monotonic(), None
        while not stop.is_set():
            try:
                async with websockets.connect(url, open_timeout=5) as ws:
                    while not stop.is_set():
                        await asyncio.wait_for(ws.recv(), 5)
                        n += 1
                        first = first or time.monotonic()
            except Exception:
                out["page_refused_or_dropped"] = out.get("page_refused_or_dropped", 0) + 1
                await asyncio.sleep(0.5)
        out["page_msgs_per_s"] = n / (time.monotonic() - t0)
        out["page_first_msg_after_s"] = (first - t0) if first else None

    try:
        await asyncio.gather(page(), *(sender() for _ in range(big)))
    finally:
        for s in socks:
            s.close()


async def input_log_downloads(srv, stop: asyncio.Event, out: dict, parallel: int = 8) -> None:
    """Issue 24 item 2: the log grown by hand targets over a feel websocket as fast as the
    server takes them (about 1000/s) plus 10 PATCHes/s, and after 5 s ``parallel``
    downloads of GET /api/input-log?seconds=30 back to back."""
    import websockets

    url = srv.url.replace("http://", "ws://") + "/ws/feel"
    async with httpx.AsyncClient(base_url=srv.url, timeout=30.0) as c:
        async def grow():
            k = 0
            async with websockets.connect(url) as ws:
                async def drain():  # read the feed (a client that does not is dropped, item 1)
                    async for _ in ws:
                        pass
                reader = asyncio.create_task(drain())
                while not stop.is_set():
                    k += 1
                    await ws.send(json.dumps({"target_m": 0.01 + (k % 10) * 1e-3}))
                    if k % 100 == 0:
                        await c.patch("/api/params", json={"w2": 5.0 + (k % 8) / 10})
                    await asyncio.sleep(0.001)
                reader.cancel()
            out["targets_sent"] = k

        async def download():
            await asyncio.sleep(5.0)
            while not stop.is_set():
                try:
                    r = await c.get("/api/input-log", params={"seconds": 30})
                    key = str(r.status_code)
                    if r.status_code == 200:
                        out["inputs_max"] = max(out.get("inputs_max", 0), len(r.json()["inputs"]))
                        out["MB"] = out.get("MB", 0.0) + len(r.content) / 1e6
                    else:
                        await asyncio.sleep(0.2)
                except httpx.HTTPError:
                    key = "dropped"
                out[key] = out.get(key, 0) + 1

        await asyncio.gather(grow(), *(download() for _ in range(parallel)))


async def patch_flood(srv, stop: asyncio.Event, out: dict, rate: float = 40.0) -> None:
    """Issue 24 item 6: ``rate`` PATCHes per second with the twin on (each is tried on
    copies of both runs for 0.1 s before it lands)."""
    async with httpx.AsyncClient(base_url=srv.url, timeout=10.0) as c:
        await c.put("/api/compare", json={"on": True})
        k, t0 = 0, time.perf_counter()
        try:
            while not stop.is_set():
                k += 1
                try:
                    r = await c.patch("/api/params", json={"w2": 5.0 + (k % 10) / 10})
                    out[str(r.status_code)] = out.get(str(r.status_code), 0) + 1
                except httpx.HTTPError:
                    out["dropped"] = out.get("dropped", 0) + 1
                await asyncio.sleep(max(0.0, t0 + k / rate - time.perf_counter()))
        finally:
            await c.put("/api/compare", json={"on": False})
        out["per_s"] = k / (time.perf_counter() - t0)


async def idle(srv, stop: asyncio.Event, out: dict) -> None:
    """No attack: the baseline of the same run."""
    await stop.wait()


ATTACKS = {"nonfinite_bodies": nonfinite_bodies, "never_reading_clients": never_reading_clients,
           "slowloris": slowloris, "recordings_30s": recordings, "feel_attack": feel_attack,
           "input_log_downloads": input_log_downloads, "patch_flood": patch_flood}


# -- phases -----------------------------------------------------------------------------------
async def phase(srv, clients: int, rate: float, seconds: float, sample_every: float | None = None,
                attacks: tuple[str, ...] = ()):
    stop = asyncio.Event()
    counters = {"bytes": 0, "messages": 0}
    api = {"lat": [], "bad": 0}
    answers: dict[str, dict] = {name: {} for name in attacks}
    tasks = [asyncio.create_task(viser_client(srv.viser_port, stop, counters)) for _ in range(clients)]
    tasks.append(asyncio.create_task(api_load(srv.url, rate, stop, api)))
    tasks += [asyncio.create_task(ATTACKS[name](srv, stop, answers[name])) for name in attacks]
    async with httpx.AsyncClient(base_url=srv.url, timeout=10.0) as c:
        s0 = (await c.get("/api/state")).json()
        w0 = time.monotonic()
        samples, lowest = [], float("inf")
        every = sample_every or 1.0
        while time.monotonic() - w0 < seconds:
            await asyncio.sleep(min(every, max(0.01, seconds - (time.monotonic() - w0))))
            try:
                st = (await c.get("/api/state")).json()
            except httpx.HTTPError:
                continue
            if time.monotonic() - w0 > 2.5:  # a full 2 s window inside the phase
                lowest = min(lowest, st["rt_factor"])
            if sample_every:
                samples.append({"t_wall": time.monotonic() - w0, "rss_mb": rss_mb(srv.proc.pid),
                                "threads": threads(srv.proc.pid), "drift_ms": 1e3 * st["drift_s"]})
        s1 = (await c.get("/api/state")).json()
        w1 = time.monotonic()
    stop.set()
    await asyncio.gather(*tasks, return_exceptions=True)
    lat = sorted(api["lat"]) or [float("nan")]
    for a in answers.values():
        if "seconds_each" in a:
            each = sorted(a.pop("seconds_each"))
            a["median_s_each"] = each[len(each) // 2]
    resets = s1["t"] < s0["t"]  # a reset (or fault) in between: t cannot be compared
    return {
        "seconds": w1 - w0,
        "sim_over_wall": None if resets else (s1["t"] - s0["t"]) / (w1 - w0),
        "rt_factor_lowest_2s": lowest,
        "late_chunks": s1["late_chunks"] - s0["late_chunks"],
        "max_runner_gap_ms": 1e3 * s1["max_gap_60s_s"],  # phases of 60 s or less
        "drift_ms": 1e3 * s1["drift_s"],
        "api_requests_per_s": len(api["lat"]) / (w1 - w0),
        "api_p50_ms": 1e3 * lat[len(lat) // 2], "api_p99_ms": 1e3 * lat[int(len(lat) * 0.99)],
        "api_failures": api["bad"],
        "viser_MB_per_s_all_clients": counters["bytes"] / (w1 - w0) / 1e6,
        "rss_mb_end": rss_mb(srv.proc.pid),
        "runner_errors": s1["errors"], "fault": s1["fault"],
        **({"attack": answers} if answers else {}),
    }, samples


async def main_async(a) -> dict:
    srv = start_server("--scenario", "nail", root=a.root)
    out: dict = {}
    try:
        httpx.put(srv.url + "/api/operator", json={"kind": "hammer"})
        await asyncio.sleep(2.0)
        if a.load_seconds:
            out["load"], _ = await phase(srv, 8, 50.0, a.load_seconds)
        if a.attack_seconds:
            names = a.only.split(",") if a.only else list(ATTACKS)
            if "recordings_30s" in names:
                await asyncio.sleep(max(0.0, 31.0 - a.load_seconds))  # a full 30 s ring to record
            out["idle baseline"], _ = await phase(srv, 1, 10.0, a.attack_seconds)
            await asyncio.sleep(2.0)
            for name in names:
                out[f"attack: {name}"], _ = await phase(srv, 1, 10.0, a.attack_seconds, attacks=(name,))
                await asyncio.sleep(2.0)
            if not a.only:
                out["attack: all at once"], _ = await phase(srv, 1, 10.0, a.attack_seconds,
                                                            attacks=tuple(ATTACKS))
        out["loadavg_end"] = os.getloadavg()
        if a.soak_seconds:
            soak, samples = await phase(srv, 1, 5.0, a.soak_seconds, sample_every=30.0)
            base = samples[1]["rss_mb"] if len(samples) > 1 else samples[0]["rss_mb"]
            soak["max_runner_gap_ms"] = None  # the soak is longer than the 60 s gap window
            async with httpx.AsyncClient(base_url=srv.url) as c:
                alive = (await c.get("/api/health")).json()["runner_alive"]
            soak.update({
                "rss_start_mb": base, "rss_end_mb": samples[-1]["rss_mb"],
                "rss_growth_mb": samples[-1]["rss_mb"] - base,
                "threads_start": samples[0]["threads"], "threads_end": samples[-1]["threads"],
                "worst_drift_ms": max(abs(s["drift_ms"]) for s in samples),
                "runner_alive": alive,
            })
            out["soak"], out["soak_samples"] = soak, samples
        return out
    finally:
        out["shutdown_s"] = srv.stop()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--load-seconds", type=float, default=60.0)
    ap.add_argument("--attack-seconds", type=float, default=20.0)
    ap.add_argument("--soak-seconds", type=float, default=600.0)
    ap.add_argument("--root", default=None, help="checkout to run the server from")
    ap.add_argument("--only", default="", help="comma-separated attacks to run (default: all, then "
                    "all at once); an idle baseline is measured first either way")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    r = asyncio.run(main_async(a))
    if a.json:
        print(json.dumps(r, indent=2))
        return 0
    for name, figures in r.items():
        if name == "soak_samples":
            continue
        if not isinstance(figures, dict):
            print(f"== {name}: {figures:.3f}" if isinstance(figures, float) else f"== {name}: {figures}")
            continue
        print(f"== {name}")
        for k, v in figures.items():
            print(f"  {k:>28}: {v:.3f}" if isinstance(v, float) else f"  {k:>28}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
