"""Kernel speed of this tree against an older commit, measured in one run, interleaved.

    python tools/bench_compare.py [--base ffebf5b] [--rounds 5] [--steps 400000]

The base commit's ``core`` is extracted with ``git archive`` into a temporary directory;
each round runs ``app.reports.bench.kernel_rate`` for every scenario and mode in a child process
of the base, then of this tree (the order alternates between rounds), so both see the
same machine load. Prints the best rate of each and their ratio (this tree / base).
Timing on a shared machine is noisy: read the ratio, not the absolute figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHILD = """
import json, sys, time
import core
from core.physics.kernel import advance
steps = int(sys.argv[1])
out = core.records.new_samples(steps)
core.simulate("wall", duration=0.001)
res = {}
for sc in core.SCENARIOS:
    for mode in ("P", "PD"):
        best = 0.0
        for _ in range(3):
            sim = core.Simulation(core.SimParams().replace(force_control=mode), sc, buffer=1)
            t = time.perf_counter()
            advance(sim.S, sim.P, out, 0, steps)
            best = max(best, steps / (time.perf_counter() - t))
        res[f"{sc}/{mode}"] = best
print(json.dumps(res))
"""


def _run(path: str, steps: int, cache: str) -> dict:
    env = dict(os.environ, PYTHONPATH=path, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", CHILD, str(steps)], cwd=path, env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="ffebf5b")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=400_000)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = os.path.join(tmp, "base")
        os.mkdir(base)
        archive = subprocess.run(["git", "archive", a.base, "core"], cwd=ROOT, check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", base], input=archive, check=True)
        caches = {k: os.path.join(tmp, "cache_" + k) for k in ("base", "new")}
        paths = {"base": base, "new": str(ROOT)}
        best: dict = {"base": {}, "new": {}}
        for k in ("base", "new"):  # compile once each, outside the timing
            _run(paths[k], 1000, caches[k])
        for r in range(a.rounds):
            for k in (("base", "new") if r % 2 == 0 else ("new", "base")):
                for case, v in _run(paths[k], a.steps, caches[k]).items():
                    best[k][case] = max(best[k].get(case, 0.0), v)
    print(f"{'case':<12} {'base ' + a.base:>16} {'this tree':>12} {'ratio':>7}")
    ratios = []
    for case in best["base"]:
        b, n = best["base"][case], best["new"][case]
        ratios.append(n / b)
        print(f"{case:<12} {b / 1e6:12.2f} M/s {n / 1e6:8.2f} M/s {n / b:7.3f}")
    print(f"geometric mean of the ratios: {math.exp(sum(map(math.log, ratios)) / len(ratios)):.3f}")


if __name__ == "__main__":
    main()
