"""Measure the live app with one headless browser attached (figures printed, nothing asserted).

    .venv/bin/python tools/measure_live.py [--seconds 60] [--root DIR] [--compare] [--json]
    .venv/bin/python tools/measure_live.py --doc docs/performance/live.md LABEL=JSON ...

Starts `yanksim serve` on free ports, opens the page in Debian's headless Chromium,
auto-hammers the nail (``--compare``: with the P/PD twin, whose traces join the charts
and the impact view), and reports: the runner's drift, late chunks and real-time
factor, the server process's CPU (from /proc), the bytes per second sent to the
browser on viser's websocket (the kernel's socket counters, via ss), the delay
from an operator change to slave motion (API call -> applied -> slave moved 50 um),
and the handle's drag as a browser sends it (viser's SceneNodeDragMessage on its
websocket, tools/viser_wire): drag -> hand target applied, and how long viser's port
takes to answer a plain HTTP request (its site icon) right after a burst of 100 drag
events, i.e. how long the burst held viser's event loop.
The second form measures nothing: it rewrites the live block of that file
(app.reports.blocks; ``--readme``, the option's old name, does the same) from saved
``--json`` outputs (docs/measurements/live_*.json), one column each.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from app.reports import blocks  # noqa: E402
from tools.launch import CHROMIUM, CHROMIUM_ARGS, start_server  # noqa: E402

HANDLE = "/master/handle"  # the scene node a user drags (app.gui.scene)
SCENE_W = 10.0  # scene units per metre of master travel (app.gui.scene.W)


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def finish(out: dict, as_json: bool) -> int:
    """Note the load average after a measurement and print its figures, as JSON or one
    ``name: value`` line each; returns 0 (the exit status)."""
    out["load_average_after"] = os.getloadavg()
    if as_json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


DOC, BLOCK = "docs/performance/live.md", "live"  # where the table lives (app.reports.blocks)
ROWS = (("real-time factor (sim s per wall s)", "< 1 % off", lambda d: f"{d['sim_over_wall']:.3f}"),
        ("runner's real-time factor (its 2 s window)", "1.00", lambda d: f"{d['rt_factor_reported']:.4f}"),
        ("drift (sim minus owed time)", "< 1 ms", lambda d: f"{d['drift_ms']:.2f} ms"),
        ("late chunks (wake-up > 50 ms after the previous)", "", lambda d: f"{d['late_chunks_over_run']}"),
        ("server process CPU", "< 30 % of a core", lambda d: f"{d['server_cpu_pct_of_one_core']:.1f} %"),
        ("bytes/s to the browser (viser websocket)", "",
         lambda d: f"{d['viser_bytes_per_s_to_browser'] / 1e6:.2f} MB/s"),
        ("API call -> command applied (median)", "", lambda d: f"{d['command_applied_ms']:.1f} ms"),
        ("API call -> slave moved 50 um (median / worst)", "< 50 ms",
         lambda d: f"{d['api_to_slave_moved_ms']:.1f} / {d['api_to_slave_moved_worst_ms']:.1f} ms"),
        ("of which simulated: target step -> slave moved 50 um", "",
         lambda d: f"{d['sim_target_to_slave_ms']:.1f} ms"),
        ("load average (1 min) at the end", "", lambda d: f"{d['load_average_1min']:.1f}"))


def doc_block(runs: dict[str, dict]) -> str:
    """The live block's table from saved measurements ({label: this tool's --json output}),
    one column a run."""
    L = ["| figure | target | " + " | ".join(runs) + " |", "|---|---|" + "---|" * len(runs)]
    L += [f"| {name} | {target} | " + " | ".join(f(d) for d in runs.values()) + " |"
          for name, target, f in ROWS]
    return "\n".join(L)


def bytes_sent(port: int) -> int:
    """Bytes the server has sent on its established sockets from ``port`` (ss's bytes_sent)."""
    out = subprocess.run(["ss", "-tinH", "state", "established", f"( sport = :{port} )"],
                         capture_output=True, text=True).stdout
    return sum(int(m) for m in re.findall(r"bytes_sent:(\d+)", out))


def operator_delay(c, trials: int = 10) -> dict:
    """Step the hand target and time the chain; median and worst over ``trials``."""
    applied, moved, sim_ms, missed = [], [], [], []
    c.put("/api/scenario", json={"name": "free"})
    time.sleep(1.0)
    for k in range(trials):
        s0 = c.get("/api/state").json()
        goal = 0.02 if k % 2 == 0 else 0.0
        t0 = time.perf_counter()
        c.put("/api/operator", json={"target_m": goal})
        t_app = None
        while time.perf_counter() - t0 < 2.0:
            s = c.get("/api/state").json()
            if t_app is None and abs(s["target"] - s0["target"]) > 1e-6:
                t_app = time.perf_counter() - t0
            if abs(s["x_s"] - s0["x_s"]) > 50e-6:
                moved.append(time.perf_counter() - t0)
                break
        applied.append(t_app if t_app is not None else float("nan"))
        rec = c.get("/api/recording", params={"seconds": 2.0, "format": "json"}).json()["data"]
        t, tg, xs = rec["t"], rec["target"], rec["x_s"]
        i0 = next((i for i in range(1, len(t)) if abs(tg[i] - tg[i - 1]) > 1e-9 and t[i] > s0["t"] - 0.01),
                  None)
        if i0 is None:  # the step is not in the recording: say so, never crash the whole measurement
            keys = ("t", "target", "x_s", "operator")
            missed.append({"trial": k, "goal": goal, "s0": {n: s0[n] for n in keys if n in s0},
                           "moved": abs(s["x_s"] - s0["x_s"]) > 50e-6,
                           "now": {n: s[n] for n in keys if n in s},
                           "recording_t": [t[0], t[-1]] if t else []})
            time.sleep(1.2)
            continue
        i1 = next((i for i in range(i0, len(t)) if abs(xs[i] - xs[i0]) > 50e-6), len(t) - 1)
        sim_ms.append(1e3 * (t[i1] - t[i0]))
        time.sleep(1.2)
    med = lambda v: sorted(v)[len(v) // 2]  # noqa: E731
    return {"command_applied_ms": 1e3 * med(applied), "api_to_slave_moved_ms": 1e3 * med(moved),
            "api_to_slave_moved_worst_ms": 1e3 * max(moved), "sim_target_to_slave_ms": med(sim_ms),
            "operator_trials_missed": missed}


def _drag_message(phase: str, px: float) -> bytes:
    import msgspec.msgpack

    return msgspec.msgpack.encode({
        "type": "SceneNodeDragMessage", "phase": phase, "name": HANDLE, "instance_index": None,
        "start_position": (0.0, 0.0, 0.4), "start_screen_pos": (0.5, 0.5),
        "end_position": (px, 0.0, 0.4), "end_screen_pos": (0.5, 0.5), "button": "left",
        "modifier": None, "owner": ""})


async def _drag(viser_port: int, api: str, trials: int, burst: int) -> dict:
    import asyncio

    import httpx

    from tools import viser_wire

    ws = await viser_wire.connect(viser_port, max_queue=None)

    async def drain():  # read everything the server sends: a client that reads
        try:
            while True:
                await ws.recv()
        except Exception:
            pass

    reader = asyncio.create_task(drain())
    await asyncio.sleep(2.0)  # registered as a client (its camera sent)
    out: dict = {}
    async with httpx.AsyncClient(base_url=api, timeout=10.0) as c, \
            httpx.AsyncClient(base_url=f"http://127.0.0.1:{viser_port}", timeout=10.0) as v:
        await c.put("/api/scenario", json={"name": "free"})
        await asyncio.sleep(1.0)
        applied = []
        for k in range(trials):
            s0 = (await c.get("/api/state")).json()
            d = 0.01 if k % 2 == 0 else -0.01
            if not -0.02 <= s0["x_m"] + d <= 0.04:
                d = -d
            await ws.send(_drag_message("start", 0.0))
            t0 = time.perf_counter()
            await ws.send(_drag_message("update", SCENE_W * d))
            while time.perf_counter() - t0 < 2.0:
                s = (await c.get("/api/state")).json()
                if abs(s["target"] - s0["target"]) > 1e-6:
                    applied.append(time.perf_counter() - t0)
                    break
            await ws.send(_drag_message("end", SCENE_W * d))
            await asyncio.sleep(0.5)
        answer, final_err = [], []
        for _ in range(trials):
            s0 = (await c.get("/api/state")).json()
            sign = 1.0 if s0["x_m"] < 0.01 else -1.0
            steps = [sign * 0.015 * (i + 1) / burst for i in range(burst)]
            await ws.send(_drag_message("start", 0.0))
            for d in steps:  # back to back, as a fast pointer does between two frames
                await ws.send(_drag_message("update", SCENE_W * d))
            t0 = time.perf_counter()
            await v.get("/favicon.ico")
            answer.append(time.perf_counter() - t0)
            await ws.send(_drag_message("end", SCENE_W * steps[-1]))
            await asyncio.sleep(1.0)  # the hand's lag: the target settles
            s = (await c.get("/api/state")).json()
            final_err.append(abs(s["target"] - (s0["x_m"] + steps[-1])))
    reader.cancel()
    await ws.close()
    med = lambda v: sorted(v)[len(v) // 2]  # noqa: E731
    out.update({"drag_applied_ms": 1e3 * med(applied), "drag_applied_worst_ms": 1e3 * max(applied),
                "viser_answer_after_drag_burst_ms": 1e3 * med(answer),
                "viser_answer_after_drag_burst_worst_ms": 1e3 * max(answer),
                "drag_burst_events": burst,
                "drag_burst_final_target_error_mm": 1e3 * max(final_err)})
    return out


def drag_delay(srv, trials: int = 10, burst: int = 100) -> dict:
    """The handle's drag over viser's websocket: drag -> target applied (median, worst);
    viser's port answering an HTTP request sent right after ``burst`` drag events
    (median, worst over ``trials`` bursts); and how far the target ended from the burst's
    newest (0: the newest was applied)."""
    from tools import viser_wire

    return viser_wire.run(_drag(srv.viser_port, srv.url, trials, burst))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--root", default=None, help="run the server from another checkout (A/B)")
    ap.add_argument("--compare", action="store_true", help="run the compare twin too (its traces charted)")
    ap.add_argument("--doc", "--readme", dest="doc", nargs="+", metavar=("DOC", "LABEL=JSON"),
                    help=f"only rewrite the live block of DOC ({DOC}) from saved --json outputs, one column "
                         "each")
    a = ap.parse_args()
    if a.doc:
        runs = {lab: json.load(open(path)) for lab, path in (x.split("=", 1) for x in a.doc[1:])}
        blocks.replace_block(a.doc[0], BLOCK, doc_block(runs))
        return 0
    from playwright.sync_api import sync_playwright

    srv = start_server("--scenario", "nail", root=a.root)
    c = srv.client
    try:
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            pg = b.new_page(viewport={"width": 1400, "height": 900})
            pg.goto(srv.url + "/")
            time.sleep(8.0)  # client up, first scene burst done
            if a.compare:
                c.put("/api/compare", json={"on": True})
            c.put("/api/operator", json={"kind": "hammer"})
            b0, cpu0 = bytes_sent(srv.viser_port), cpu_seconds(srv.proc.pid)
            s0 = c.get("/api/state").json()
            w0 = time.monotonic()
            time.sleep(a.seconds)
            s1 = c.get("/api/state").json()
            w1 = time.monotonic()
            b1, cpu1 = bytes_sent(srv.viser_port), cpu_seconds(srv.proc.pid)
            delay = operator_delay(c)
            b.close()
        delay.update(drag_delay(srv))
        wall = w1 - w0
        out = {
            "seconds": round(wall, 1),
            "compare": a.compare,
            "load_average_1min": os.getloadavg()[0],
            "sim_over_wall": (s1["t"] - s0["t"]) / wall,
            "rt_factor_reported": s1["rt_factor"],
            "drift_ms": 1e3 * s1["drift_s"],
            "late_chunks_over_run": s1["late_chunks"] - s0["late_chunks"],
            "server_cpu_pct_of_one_core": 100.0 * (cpu1 - cpu0) / wall,
            "viser_bytes_per_s_to_browser": (b1 - b0) / wall,
            **delay,
        }
    finally:
        srv.stop()
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:>30}: {v:.3f}" if isinstance(v, float) else f"{k:>30}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
