"""Measure sound and gamepad (static/feel.js) in the live app: the latency from a contact
in the simulation to its click, and the runner's timing with sound and gamepad on
against off, interleaved in one session (figures printed, nothing asserted).

    .venv/bin/python tools/measure_feel.py [--seconds 30] [--rounds 2] [--no-scene] [--json]
    .venv/bin/python tools/measure_feel.py --doc docs/performance/live.md LABEL=JSON ...

The second form measures nothing: it rewrites the feel block of that file
(app.reports.blocks; ``--readme``, the option's old name, does the same) from saved
``--json`` outputs (docs/measurements/feel_*.json).

Starts `yanksim serve` (nail scenario), opens the app's page in Debian's headless
Chromium with the real WebAudio (autoplay allowed, so no gesture is needed) and a
stubbed gamepad whose stick swings the hand into the nail at ~2 Hz, its actuator
recording the rumble calls. Phases, alternated ``--rounds`` times:

- *feel on*: sound on, the gamepad drives the hand (every animation frame a target);
- *feel off*: sound off, no gamepad, the scripted hammer makes the impacts.

Latency: feel.js's own measure per click, (page clock now + the AudioContext's
baseLatency + outputLatency) - the wall-clock instant the real-time simulation was due
at the contact (app.web.feel). Runner: simulated seconds per wall second, the runner's
real-time factor, late chunks, and the server's CPU, per phase. The page also records
each feed message's transit (server clock when sent to page clock when handled), the
part of the latency the page's own event loop adds; ``--no-scene`` blocks the viser
scene, whose software WebGL shares the page's renderer on a machine without a GPU.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from app.reports import blocks  # noqa: E402
from tools.launch import CHROMIUM, CHROMIUM_ARGS, start_server  # noqa: E402
from tools.measure_live import cpu_seconds, finish  # noqa: E402

PAD = """
(() => {
  const calls = [];
  const pad = { id: "measure pad", connected: true, axes: [0, 0, 0, 0],
    buttons: Array.from({ length: 17 }, () => ({ value: 0, pressed: false })),
    vibrationActuator: { effects: ["dual-rumble"],
      playEffect: (t, p) => { calls.push(p.strongMagnitude); return Promise.resolve("complete"); } } };
  window.__pad = pad; window.__rumbleCalls = calls; window.__padOn = false;
  navigator.getGamepads = () => (window.__padOn ? [pad] : []);
  setInterval(() => { pad.axes[0] = 0.45 + 0.55 * Math.sin(performance.now() / 1000 * 2 * Math.PI * 2); }, 4);
})();
"""


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q * len(v)))] if v else float("nan")


def sound(pg, on: bool) -> None:
    """The Feel menu's sound box, as a change event (autoplay is allowed: no gesture needed)."""
    pg.evaluate(f"(() => {{ const b = document.getElementById('feel-sound'); b.checked = {str(on).lower()}; "
                "b.dispatchEvent(new Event('change')); })()")


def phase(srv, pg, on: bool, seconds: float) -> dict:
    c = srv.client
    if on:
        c.put("/api/operator", json={"kind": "hand"})
        pg.evaluate("window.__padOn = true; window.__feel.latencies.length = 0; "
                    "window.__feel.transits.length = 0")
        sound(pg, True)
    else:
        pg.evaluate("window.__padOn = false")
        sound(pg, False)
        time.sleep(1.2)  # the pad lets go of the hand
        c.put("/api/operator", json={"kind": "hammer"})
    time.sleep(2.0)
    s0, cpu0, w0 = c.get("/api/state").json(), cpu_seconds(srv.proc.pid), time.monotonic()
    n0 = pg.evaluate("window.__rumbleCalls.length")
    time.sleep(seconds)
    s1, cpu1, w1 = c.get("/api/state").json(), cpu_seconds(srv.proc.pid), time.monotonic()
    wall = w1 - w0
    out = {"sim_over_wall": (s1["t"] - s0["t"]) / wall, "rt_factor_reported": s1["rt_factor"],
           "late_chunks": s1["late_chunks"] - s0["late_chunks"],
           "server_cpu_pct_of_one_core": 100.0 * (cpu1 - cpu0) / wall,
           "rumble_calls_per_s": (pg.evaluate("window.__rumbleCalls.length") - n0) / wall}
    if on:
        lat = pg.evaluate("window.__feel.latencies.slice()")
        tr = pg.evaluate("window.__feel.transits.slice()")
        audio = pg.evaluate("window.__feel.audio ? [window.__feel.audio.baseLatency || 0, "
                            "window.__feel.audio.outputLatency || 0] : null")
        out.update({"clicks": len(lat), "latency_ms_median": pct(lat, 0.5),
                    "latency_ms_p95": pct(lat, 0.95), "latency_ms_max": max(lat) if lat else float("nan"),
                    "audio_base_output_latency_s": audio, "message_transit_ms_median": pct(tr, 0.5),
                    "message_transit_ms_p95": pct(tr, 0.95)})
    return out


DOC, BLOCK = "docs/performance/live.md", "feel"  # where the table lives (app.reports.blocks)


def doc_block(runs: dict[str, dict]) -> str:
    """The feel block's figures from saved measurements ({label: this tool's --json output})."""
    L = ["| measured with | phase | sim s per wall s | late chunks | server CPU [% of a core] | "
         "contact to click, median / p95 [ms] | message transit, median / p95 [ms] | load average |",
         "|---|---|---|---|---|---|---|---|"]
    for label, d in runs.items():
        load = f"{d['load_average_before'][0]:.1f} -> {d['load_average_after'][0]:.1f}"
        for phase, f in d.items():
            if not phase.startswith("feel"):
                continue
            lat = (f"{f['latency_ms_median']:.0f} / {f['latency_ms_p95']:.0f}" if f.get("clicks") else
                   ("no clicks" if "clicks" in f else "-"))
            tr = (f"{f['message_transit_ms_median']:.0f} / {f['message_transit_ms_p95']:.0f}"
                  if "message_transit_ms_median" in f else "-")
            L.append(f"| {label} | {phase} | {f['sim_over_wall']:.3f} | {f['late_chunks']} | "
                     f"{f['server_cpu_pct_of_one_core']:.0f} | {lat} | {tr} | {load} |")
    out = [f for d in runs.values() for k, f in d.items() if k.startswith("feel on")]
    key = "audio_base_output_latency_s"
    audio = next((f[key] for f in out if f.get(key)), None)
    if audio:
        L += ["", f"The click latency includes the {1e3 * (audio[0] + audio[1]):.0f} ms the browser reports "
              f"for its audio output (baseLatency {1e3 * audio[0]:.0f} ms + outputLatency "
              f"{1e3 * audio[1]:.0f} ms, headless Chromium's default device)."]
    return "\n".join(L)


def write_doc(doc: str, runs: dict[str, dict]) -> None:
    """Rewrite the feel block of the markdown file ``doc``."""
    blocks.replace_block(doc, BLOCK, doc_block(runs))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--doc", "--readme", dest="doc", nargs="+", metavar=("DOC", "LABEL=JSON"),
                    help=f"measure nothing: rewrite the feel block of DOC ({DOC}) from saved --json outputs")
    ap.add_argument("--no-scene", action="store_true",
                    help="block the viser scene (its software WebGL shares the page's renderer)")
    a = ap.parse_args()
    if a.doc:
        runs = {lab: json.load(open(path)) for lab, path in (x.split("=", 1) for x in a.doc[1:])}
        write_doc(a.doc[0], runs)
        return 0
    from playwright.sync_api import sync_playwright

    srv = start_server("--scenario", "nail")
    out = {"load_average_before": os.getloadavg()}
    try:
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                   args=[*CHROMIUM_ARGS, "--autoplay-policy=no-user-gesture-required"])
            ctx = b.new_context(viewport={"width": 1400, "height": 900})
            ctx.add_init_script(PAD)
            if a.no_scene:
                port = srv.client.get("/api/health").json()["viser_port"]
                ctx.route(f"http://127.0.0.1:{port}/**", lambda route: route.abort())
            out["scene"] = not a.no_scene
            pg = ctx.new_page()
            pg.goto(srv.url + "/")
            pg.wait_for_function("window.__feel && window.__feel.last !== null", timeout=60_000)
            pg.evaluate("document.getElementById('feel').open = true")
            time.sleep(5.0)
            for k in range(a.rounds):
                for on in (True, False):
                    out[f"feel {'on' if on else 'off'}, round {k + 1}"] = phase(srv, pg, on, a.seconds)
            b.close()
    finally:
        srv.stop()
    return finish(out, a.json)


if __name__ == "__main__":
    sys.exit(main())
