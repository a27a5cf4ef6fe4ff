"""The Transparency tab's response time and the runner's real-time factor meanwhile
(figures printed as JSON, nothing asserted).

    .venv/bin/python tools/measure_live_transparency.py [--rounds 3]

In one process, as `yanksim serve` assembles them: the real-time runner (wall scenario),
a viser server and the control panel, with a frame thread calling the panel's refresh at
30 Hz as the viewer does. Phases, interleaved per round under the same machine load:

- ``idle``: 4 s with no change (the reference real-time factor);
- ``steps``: w2 set to a new value every 2 s (3 changes): seconds from the command to
  the Bode chart drawn, and to the atlas marker drawn;
- ``drag``: w2 moved every 50 ms for 1 s (what a slider drag sends), then let go:
  seconds from the last move to its Bode chart and marker drawn.

For each phase: simulated seconds per wall second (from the runner's clock) and the
lowest real-time factor the runner reported (its 2 s window), sampled every 100 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main() -> int:
    import viser

    from app.launch import free_port
    from app.panel import Panel
    from app.runner import Runner
    from app.server import warm_up

    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    warm_up()
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    runner = Runner(scenario="wall")
    runner.start()
    panel = Panel(server, runner)
    tab = panel.transparency
    stop = threading.Event()

    def frames():
        while not stop.is_set():
            panel.sync()
            panel.update_charts()
            stop.wait(1 / 30)

    threading.Thread(target=frames, daemon=True).start()
    rtf: list[float] = []
    sampling = threading.Event()

    def sample():
        while not stop.is_set():
            if sampling.is_set():
                rtf.append(runner.view.stats.rt_factor)
            time.sleep(0.1)

    threading.Thread(target=sample, daemon=True).start()

    def drawn_after(req, t0):
        """Seconds from t0 until the Bode and the marker of a request >= req are drawn."""
        tb = ta = None
        while time.monotonic() - t0 < 30 and (tb is None or ta is None):
            b, at = tab._drawn_bode, tab._drawn_atlas
            if tb is None and b is not None and b.request >= req:
                tb = round(time.monotonic() - t0, 3)
            if ta is None and at is not None and at.request >= req:
                ta = round(time.monotonic() - t0, 3)
            time.sleep(0.005)
        return tb, ta

    def phase(name, body):
        rtf.clear()
        v0, w0 = runner.view.t, time.monotonic()
        sampling.set()
        lat = body()
        sampling.clear()
        sim_per_wall = (runner.view.t - v0) / (time.monotonic() - w0)
        return {"phase": name, "sim_s_per_wall_s": round(sim_per_wall, 4),
                "min_rt_factor": round(min(rtf), 4) if rtf else None, "latencies_s": lat}

    w2s = iter([10.0, 15.0, 20.0, 25.0, 30.0, 8.0, 12.0, 18.0, 22.0, 28.0] * 20)

    def steps():
        out = []
        for _ in range(3):
            t_cmd = time.monotonic()
            r0 = tab.worker._requests
            runner.set_params(w2=next(w2s))
            tb, ta = drawn_after(r0 + 1, t_cmd)
            out.append({"bode_s": tb, "marker_s": ta})
            time.sleep(max(0.0, 2.0 - (time.monotonic() - t_cmd)))
        return out

    def drag():
        for _ in range(19):
            runner.set_params(w2=next(w2s))
            time.sleep(0.05)
        t_cmd = time.monotonic()
        r0 = tab.worker._requests
        runner.set_params(w2=next(w2s))
        tb, ta = drawn_after(r0 + 1, t_cmd)
        time.sleep(1.0)
        return [{"bode_s": tb, "marker_s": ta}]

    while tab._drawn_atlas is None:
        time.sleep(0.1)
    results = []
    for _ in range(a.rounds):
        results.append(phase("idle", lambda: time.sleep(4.0)))
        results.append(phase("steps", steps))
        results.append(phase("drag", drag))
    stop.set()
    tab.worker.stop()
    runner.stop()
    server.stop()
    print(json.dumps({"load_avg_at_end": os.getloadavg(), "cpus": os.cpu_count(), "results": results},
                     indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
