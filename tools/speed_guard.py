"""The speed guard: this tree's kernel against the first release (73cd22d), through what
both releases have, measured in one run, interleaved.

    python tools/speed_guard.py [--base 73cd22d] [--rounds 5] [--min-ratio 1.3] [--json]

Each case is ``core.simulate(scenario, mode, duration=10)``: 1e5 control periods of
10 physics sub-steps, timed around the call (parameter packing and the result's arrays
included, as a user meets them). Cases: the wall with the 5.8 N force source (the first
release's experiment 1: its ``wall`` scenario; here ``operator="constant"``), free
motion and the nail, in P and PD. The base's ``core`` is extracted with ``git archive``;
every round runs one child process of each release (the order alternates between
rounds), each child compiles or loads its kernels outside the clock and times every
case once; the figure of a case is its best round. Both see the same machine load:
read the ratio (and the load average printed with it), not the absolute rates.

Exits 1 if a ratio is below ``--min-ratio``.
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
FIRST_RELEASE = "73cd22d"
PERIODS = 100_000  # duration 10 s at 10 kHz
# (case, scenario, operator for this tree; None: the scenario's). The first release's
# wall scenario is the 5.8 N force source; today's is the operator robot.
CASES = (("wall-5.8N", "wall", "constant"), ("free", "free", None), ("nail", "nail", None))
MODES = ("P", "PD")

CHILD = """
import inspect, json, os, sys, time
import core
cases = json.loads(sys.argv[1])
has_op = "operator" in inspect.signature(core.simulate).parameters
def run(sc, op, mode, duration):
    kw = {"operator": op} if (has_op and op) else {}
    return core.simulate(sc, mode, duration=duration, **kw)
for name, sc, op in cases:  # compile (or load from the cache) outside the clock
    run(sc, op, "PD", 0.001)
res = {}
for name, sc, op in cases:
    for mode in ("P", "PD"):
        t = time.perf_counter()
        r = run(sc, op, mode, 10.0)
        dt = time.perf_counter() - t
        assert len(r.t) == PERIODS, (name, mode, len(r.t))
        res[name + "/" + mode] = PERIODS / dt
print(json.dumps(res))
""".replace("PERIODS", str(PERIODS))


def extract(commit: str, into: str) -> str:
    """The commit's ``core`` in a new directory under ``into``; returns its path."""
    path = os.path.join(into, commit)
    os.mkdir(path)
    archive = subprocess.run(["git", "archive", commit, "core"], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", path], input=archive, check=True)
    return path


def child(path: str, cache: str, cases=CASES) -> dict:
    env = dict(os.environ, PYTHONPATH=path, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cases)], cwd=path, env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def compare(base: str = FIRST_RELEASE, rounds: int = 5, tree: str | None = None) -> dict:
    """Best rate [periods/s] of each case for the base commit and this tree (or ``tree``),
    ``rounds`` alternating child processes each, and their ratios; load averages before
    and after."""
    res: dict = {"base": base, "rounds": rounds, "periods": PERIODS, "substeps": 10,
                 "load_before": [round(x, 2) for x in os.getloadavg()]}
    with tempfile.TemporaryDirectory(prefix="yanksim-guard-") as tmp:
        paths = {"base": extract(base, tmp), "new": tree or str(ROOT)}
        caches = {k: os.path.join(tmp, "cache_" + k) for k in paths}
        best: dict = {"base": {}, "new": {}}
        for k in paths:  # compile into each cache once (first child), outside the rounds
            child(paths[k], caches[k], CASES[:1])
        for r in range(rounds):
            for k in (("base", "new") if r % 2 == 0 else ("new", "base")):
                for case, v in child(paths[k], caches[k]).items():
                    best[k][case] = max(best[k].get(case, 0.0), v)
    res["load_after"] = [round(x, 2) for x in os.getloadavg()]
    res["base_rate"], res["new_rate"] = best["base"], best["new"]
    res["ratio"] = {c: best["new"][c] / best["base"][c] for c in best["base"]}
    res["geomean"] = math.exp(sum(map(math.log, res["ratio"].values())) / len(res["ratio"]))
    return res


def table(res: dict) -> str:
    lines = [f"| case | first release {res['base']} [M periods/s] | this tree [M periods/s] | ratio |",
             "|---|---|---|---|"]
    for c, r in res["ratio"].items():
        lines.append(f"| {c} | {res['base_rate'][c] / 1e6:.2f} | {res['new_rate'][c] / 1e6:.2f} | {r:.2f}x |")
    lines.append(f"\ngeometric mean {res['geomean']:.2f}x; {res['rounds']} alternating rounds, best of each; "
                 f"load average (1, 5, 15 min) {res['load_before']} before, {res['load_after']} after")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default=FIRST_RELEASE)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--min-ratio", type=float, default=1.3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    res = compare(a.base, a.rounds)
    print(json.dumps(res, indent=2) if a.json else table(res))
    low = {c: r for c, r in res["ratio"].items() if r < a.min_ratio}
    if low:
        print(f"below {a.min_ratio}x: " + ", ".join(f"{c} {r:.2f}x" for c, r in low.items()), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
