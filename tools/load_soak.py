"""Load and soak the live app (figures printed, nothing asserted).

    .venv/bin/python tools/load_soak.py [--load-seconds 60] [--soak-seconds 600]

Load: 8 viser websocket clients (each speaks viser's protocol and reads everything the
server sends) plus 50 API requests per second (state reads, parameter reads and
patches) for --load-seconds, with the auto-hammer running. Reported: achieved
real-time factor, late chunks and the longest runner gap, API latency, errors.
Soak: one viser client and 5 requests per second for --soak-seconds; every 30 s the
server's resident memory, thread count and drift are sampled. Reported: memory growth
after warm-up, threads alive, worst drift.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import httpx  # noqa: E402
import viser  # noqa: E402
import websockets  # noqa: E402

from tests.conftest import start_server  # noqa: E402


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(ln.split()[1]) for ln in f if ln.startswith("VmRSS")) / 1024


def threads(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


async def viser_client(port: int, stop: asyncio.Event, counters: dict) -> None:
    proto = [f"viser-v{viser.__version__}"]
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=proto, max_size=None) as ws:
        while not stop.is_set():
            try:
                msg = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            counters["bytes"] += len(msg)
            counters["messages"] += 1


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


async def phase(srv, clients: int, rate: float, seconds: float, sample_every: float | None = None):
    stop = asyncio.Event()
    counters = {"bytes": 0, "messages": 0}
    api = {"lat": [], "bad": 0}
    tasks = [asyncio.create_task(viser_client(srv.viser_port, stop, counters)) for _ in range(clients)]
    tasks.append(asyncio.create_task(api_load(srv.url, rate, stop, api)))
    s0 = srv.client.get("/api/state").json()
    w0 = time.monotonic()
    samples = []
    while time.monotonic() - w0 < seconds:
        await asyncio.sleep(min(sample_every or seconds, seconds - (time.monotonic() - w0)) or 0.01)
        if sample_every:
            st = srv.client.get("/api/state").json()
            samples.append({"t_wall": time.monotonic() - w0, "rss_mb": rss_mb(srv.proc.pid),
                            "threads": threads(srv.proc.pid), "drift_ms": 1e3 * st["drift_s"]})
    s1 = srv.client.get("/api/state").json()
    w1 = time.monotonic()
    stop.set()
    await asyncio.gather(*tasks, return_exceptions=True)
    lat = sorted(api["lat"]) or [float("nan")]
    return {
        "seconds": w1 - w0,
        "sim_over_wall": (s1["t"] - s0["t"]) / (w1 - w0),
        "rt_factor_reported": s1["rt_factor"],
        "late_chunks": s1["late_chunks"] - s0["late_chunks"],
        "max_runner_gap_ms": 1e3 * s1["max_gap_60s_s"],  # phases of 60 s or less
        "drift_ms": 1e3 * s1["drift_s"],
        "api_requests_per_s": len(api["lat"]) / (w1 - w0),
        "api_p50_ms": 1e3 * lat[len(lat) // 2], "api_p99_ms": 1e3 * lat[int(len(lat) * 0.99)],
        "api_failures": api["bad"],
        "viser_MB_per_s_all_clients": counters["bytes"] / (w1 - w0) / 1e6,
        "runner_errors": s1["errors"], "fault": s1["fault"],
    }, samples


async def main_async(a) -> dict:
    srv = start_server("--scenario", "nail")
    try:
        srv.client.put("/api/operator", json={"kind": "hammer"})
        await asyncio.sleep(2.0)
        load, _ = await phase(srv, 8, 50.0, a.load_seconds)
        soak, samples = await phase(srv, 1, 5.0, a.soak_seconds, sample_every=30.0)
        base = samples[1]["rss_mb"] if len(samples) > 1 else samples[0]["rss_mb"]
        soak["max_runner_gap_ms"] = None  # the soak is longer than the 60 s gap window
        soak.update({
            "rss_start_mb": base, "rss_end_mb": samples[-1]["rss_mb"],
            "rss_growth_mb": samples[-1]["rss_mb"] - base,
            "threads_start": samples[0]["threads"], "threads_end": samples[-1]["threads"],
            "worst_drift_ms": max(abs(s["drift_ms"]) for s in samples),
            "runner_alive": srv.client.get("/api/health").json()["runner_alive"],
        })
        return {"load": load, "soak": soak, "soak_samples": samples}
    finally:
        srv.stop()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--load-seconds", type=float, default=60.0)
    ap.add_argument("--soak-seconds", type=float, default=600.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    r = asyncio.run(main_async(a))
    if a.json:
        print(json.dumps(r, indent=2))
        return 0
    for name in ("load", "soak"):
        print(f"== {name}")
        for k, v in r[name].items():
            print(f"  {k:>28}: {v:.3f}" if isinstance(v, float) else f"  {k:>28}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
