"""The live app's timing with a long communication delay and TDPA on (figures printed,
nothing asserted).

    .venv/bin/python tools/measure_live_channel.py [--seconds 60] [--delay 0.5]

Starts `yanksim serve`, attaches one headless Chromium (as tools/measure_live.py),
auto-hammers the nail, and measures two phases in the same session, one after the
other: the channel at ``--delay`` each way with ``passivity=tdpa``, then without delay
(the reference, under the same machine load); ``--rounds`` repeats the pair. For each
phase: simulated seconds per wall second, the runner's reported real-time factor,
drift, late chunks and server CPU.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from tools.launch import CHROMIUM, CHROMIUM_ARGS, start_server  # noqa: E402
from tools.measure_live import cpu_seconds, finish  # noqa: E402


def phase(srv, seconds: float) -> dict:
    c = srv.client
    c.put("/api/scenario", json={"name": "nail"})
    c.put("/api/operator", json={"kind": "hammer"})
    time.sleep(2.0)
    s0, cpu0, w0 = c.get("/api/state").json(), cpu_seconds(srv.proc.pid), time.monotonic()
    time.sleep(seconds)
    s1, cpu1, w1 = c.get("/api/state").json(), cpu_seconds(srv.proc.pid), time.monotonic()
    wall = w1 - w0
    return {"sim_over_wall": (s1["t"] - s0["t"]) / wall, "rt_factor_reported": s1["rt_factor"],
            "drift_ms": 1e3 * s1["drift_s"], "late_chunks": s1["late_chunks"] - s0["late_chunks"],
            "server_cpu_pct_of_one_core": 100.0 * (cpu1 - cpu0) / wall}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--delay", type=float, default=0.5)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    srv = start_server("--scenario", "nail")
    out = {"load_average_before": os.getloadavg()}
    try:
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            pg = b.new_page(viewport={"width": 1400, "height": 900})
            pg.goto(srv.url + "/")
            time.sleep(8.0)
            for k in range(a.rounds):
                for name, body in ((f"delay {a.delay:g} s + tdpa", {"delay_s": a.delay, "passivity": "tdpa"}),
                                   ("no delay", {"delay_s": 0.0, "passivity": "off"})):
                    srv.client.patch("/api/params", json=body).raise_for_status()
                    out[f"{name}, round {k + 1}"] = phase(srv, a.seconds)
    finally:  # (leaving sync_playwright closes the browser)
        srv.stop()
    return finish(out, a.json)


if __name__ == "__main__":
    sys.exit(main())
