"""The Transparency tab's response time and the runner's real-time factor meanwhile
(figures printed, nothing asserted).

    .venv/bin/python tools/measure_live_transparency.py [--rounds 3] [--json]
    .venv/bin/python tools/measure_live_transparency.py --doc docs/performance/live.md LABEL=JSON ...

The second form measures nothing: it rewrites the table between
``<!-- transparency-live:start -->`` and ``<!-- transparency-live:end -->`` of that file
(app.reports.blocks; ``--readme``, the option's old name, does the same) from saved
``--json`` outputs (docs/measurements/live_transparency*.json), one row each.

In one process, as `yanksim serve` assembles them: the real-time runner (wall scenario),
a viser server and the control panel, with a frame thread calling the panel's refresh at
30 Hz as the viewer does. Phases, interleaved per round under the same machine load:

- ``idle``: 4 s with no change (the reference real-time factor);
- ``steps``: w2 set to a new value every 2 s (3 changes): seconds from the command to
  the Bode chart drawn, and to the atlas marker drawn, and the CPU seconds the worker
  spent on each (the marker's including the Bode chart's); and to the whole atlas curve
  drawn (``curve_s``; None if not within the 2 s);
- ``drag``: w2 moved every 50 ms for 1 s (what a slider drag sends), then let go:
  seconds from the last move to its Bode chart and marker drawn.

For each phase: simulated seconds per wall second (from the runner's clock) and the
lowest real-time factor the runner reported (its 2 s window), sampled every 100 ms.
``summary``: the latencies of every change over all rounds (median, 95th percentile,
largest, how many over 1 s), the worker's CPU, the slowest phase's simulated seconds per
wall second and the lowest real-time factor; the same over the phases in which the
runner kept real time (``real_time``); the 1-minute load average's range over the run
(sampled with the real-time factor). viser's banner goes to stderr, so stdout is the
figures only.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import statistics
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from app.reports import blocks  # noqa: E402
from tools.measure_live import finish  # noqa: E402

DOC, BLOCK = "docs/performance/live.md", "transparency-live"  # where the table lives


REAL_TIME = 0.99  # a phase "at real time": sim s per wall s and every rt factor sampled at least this


def _stats(v: list, over: bool = True) -> dict:
    """n, median, p95, max of ``v`` (None: never drawn within 30 s, left out of the figures
    but counted over 1 s)."""
    got = sorted(x for x in v if x is not None)
    out = {"n": len(v), "median": statistics.median(got) if got else None,
           "p95": got[min(len(got) - 1, round(0.95 * (len(got) - 1)))] if got else None,
           "max": got[-1] if got else None}
    if over:
        out["over_1s"] = sum(1 for x in v if x is None or x > 1.0)
    return out


def _figures(phases: list[dict]) -> dict:
    """The latencies, the worker's CPU, the slowest sim s per wall s and the lowest rt
    factor over ``phases``."""
    out = {key: _stats([x[key] for r in phases for x in (r["latencies_s"] or [])], not key.endswith("cpu_s"))
           for key in ("bode_s", "marker_s", "bode_cpu_s", "marker_cpu_s")}
    curve = [x["curve_s"] for r in phases for x in (r["latencies_s"] or []) if "curve_s" in x]
    out["curve_s"] = {**_stats(curve, over=False), "not_within_2s": sum(1 for x in curve if x is None)}
    out["phases"] = len(phases)
    out["sim_s_per_wall_s_min"] = min((r["sim_s_per_wall_s"] for r in phases), default=None)
    out["min_rt_factor"] = min((r["min_rt_factor"] for r in phases if r["min_rt_factor"] is not None),
                               default=None)
    return out


def summary(results: list[dict], loads: list[float]) -> dict:
    """:func:`_figures` over every phase of every round, and (``real_time``) over the phases
    in which the runner kept real time (both its figures >= REAL_TIME: when the machine is
    so busy that the 10 kHz runner itself falls behind, nothing else keeps up either and
    such a phase says nothing about the tab); the 1-minute load average's range."""
    out = _figures(results)
    out["real_time"] = _figures([r for r in results if r["sim_s_per_wall_s"] >= REAL_TIME
                                 and (r["min_rt_factor"] or 0.0) >= REAL_TIME])
    out["load_average_1min_during"] = [min(loads), max(loads)] if loads else None
    return out


def doc_block(runs: dict[str, dict], sources: list[str] = (), doc: str = DOC) -> str:
    """The block's table from saved ``--json`` outputs ({label: output}): for each, a row over
    every phase and one over the phases at real time; ``sources`` (the LABEL=JSON
    arguments) are named in a comment, the command that rewrites ``doc``."""
    def ms(x):
        return "-" if x is None or math.isnan(x) else f"{1e3 * x:.0f}"

    L = ["| measured | phases | changes of w2 | Bode chart drawn, median / p95 / max [ms] | "
         "marker drawn, median / p95 / max [ms] | marker over 1 s | worker CPU per marker [ms] | "
         "sim s per wall s (slowest phase) | lowest rt factor | 1-min load average |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for label, d in runs.items():
        s = d["summary"]
        lo, hi = s["load_average_1min_during"]
        for which, f in (("all", s), (f"at real time (>= {REAL_TIME})", s["real_time"])):
            b, m = f["bode_s"], f["marker_s"]
            sim, rt = f["sim_s_per_wall_s_min"], f["min_rt_factor"]
            L.append(f"| {label} | {which}: {f['phases']} | {m['n']} | {ms(b['median'])} / {ms(b['p95'])} / "
                     f"{ms(b['max'])} | {ms(m['median'])} / {ms(m['p95'])} / {ms(m['max'])} | "
                     f"{m['over_1s']} | {ms(f['marker_cpu_s']['median'])} | "
                     f"{'-' if sim is None else f'{sim:.3f}'} | {'-' if rt is None else f'{rt:.2f}'} | "
                     f"{lo:.1f}-{hi:.1f} |")
    if sources:
        L += ["", f"<!-- written by: python tools/measure_live_transparency.py --doc {doc} "
              + " ".join(f'"{x}"' for x in sources) + " -->"]
    return "\n".join(L)


def write_doc(doc: str, sources: list[str]) -> None:
    """Rewrite the transparency-live block of the markdown file ``doc`` from LABEL=JSON ``sources``."""
    runs = {}
    for lab, path in (x.split("=", 1) for x in sources):
        with open(path) as f:
            runs[lab] = json.load(f)
    blocks.replace_block(doc, BLOCK, doc_block(runs, sources, doc))


def commit() -> str:
    """The worktree's commit (``git describe --always --dirty``), or "unknown"."""
    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True,
                              cwd=os.path.dirname(os.path.abspath(__file__)), timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--doc", "--readme", dest="doc", nargs="+", metavar=("DOC", "LABEL=JSON"),
                    help=f"measure nothing: rewrite the block of DOC ({DOC}) from saved --json outputs")
    a = ap.parse_args()
    if a.doc:
        write_doc(a.doc[0], a.doc[1:])
        return 0
    out = {"commit": commit(), "load_average_before": os.getloadavg(), "cpus": os.cpu_count()}
    with contextlib.redirect_stdout(sys.stderr):  # viser's banner and notices
        out.update(measure(a.rounds))
    return finish(out, a.json)


def measure(rounds: int) -> dict:
    """Run the phases ``rounds`` times (module doc); {"results", "summary"}."""
    import viser

    from app.gui.panel import Panel
    from app.live.runner import Runner
    from app.live.workers import ATLAS_STIFFNESSES
    from app.server import warm_up
    from tools.launch import free_port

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
    loads: list[float] = []
    sampling = threading.Event()

    def sample():
        while not stop.is_set():
            if sampling.is_set():
                rtf.append(runner.view.stats.rt_factor)
                loads.append(os.getloadavg()[0])
            time.sleep(0.1)

    threading.Thread(target=sample, daemon=True).start()

    def drawn_after(req, t0):
        """For the Bode and the marker of a request >= req: seconds from t0 until drawn, and
        the CPU seconds the worker spent on it ({"bode_s", "marker_s", "bode_cpu_s",
        "marker_cpu_s"}; None: not drawn within 30 s)."""
        out = dict.fromkeys(("bode_s", "marker_s", "bode_cpu_s", "marker_cpu_s"))
        while time.monotonic() - t0 < 30 and (out["bode_s"] is None or out["marker_s"] is None):
            b, at = tab._drawn_bode, tab._drawn_atlas
            if out["bode_s"] is None and b is not None and b.request >= req:
                # (getattr: NaN for a worker from before it reported its CPU, to compare with)
                out.update(bode_s=round(time.monotonic() - t0, 3),
                           bode_cpu_s=round(getattr(b, "cpu_s", math.nan), 3))
            if out["marker_s"] is None and at is not None and at.request >= req:
                out.update(marker_s=round(time.monotonic() - t0, 3),
                           marker_cpu_s=round(getattr(at, "marker_cpu_s", math.nan), 3))
            time.sleep(0.005)
        return out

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
            got = drawn_after(r0 + 1, t_cmd)
            got["curve_s"] = None  # the whole curve drawn before the next change, or None
            while time.monotonic() - t_cmd < 2.0:
                at = tab._drawn_atlas
                if (got["curve_s"] is None and at is not None and at.request > r0
                        and len(at.curve) == len(ATLAS_STIFFNESSES)):
                    got["curve_s"] = round(time.monotonic() - t_cmd, 3)
                time.sleep(0.005)
            out.append(got)
        return out

    def drag():
        for _ in range(19):
            runner.set_params(w2=next(w2s))
            time.sleep(0.05)
        t_cmd = time.monotonic()
        r0 = tab.worker._requests
        runner.set_params(w2=next(w2s))
        out = drawn_after(r0 + 1, t_cmd)
        time.sleep(1.0)
        return [out]

    while tab._drawn_atlas is None:
        time.sleep(0.1)
    results = []
    for _ in range(rounds):
        results.append(phase("idle", lambda: time.sleep(4.0)))
        results.append(phase("steps", steps))
        results.append(phase("drag", drag))
    stop.set()
    tab.worker.stop()
    runner.stop()
    server.stop()
    return {"results": results, "summary": summary(results, loads)}


if __name__ == "__main__":
    sys.exit(main())
