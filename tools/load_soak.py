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

from app.launch import start_server  # noqa: E402
from tools import viser_wire  # noqa: E402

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


ATTACKS = {"nonfinite_bodies": nonfinite_bodies, "never_reading_clients": never_reading_clients,
           "slowloris": slowloris, "recordings_30s": recordings}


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
            await asyncio.sleep(max(0.0, 31.0 - a.load_seconds))  # a full 30 s ring to record
            for name in ATTACKS:
                out[f"attack: {name}"], _ = await phase(srv, 1, 10.0, a.attack_seconds, attacks=(name,))
                await asyncio.sleep(2.0)
            out["attack: all at once"], _ = await phase(srv, 1, 10.0, a.attack_seconds,
                                                        attacks=tuple(ATTACKS))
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
