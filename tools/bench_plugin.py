"""What a controller plugin costs against the built-in law it reproduces.

    PYTHONPATH=. .venv/bin/python tools/bench_plugin.py [--rounds 5] [--seconds 4]
        [--doc docs/performance/plugins.md]

The paper's law (eqs. 32-33) written as a plugin (examples/plugins/paper_law.py: the
sigmas from k_es/k_em as core.physics.controller.scaled_sigmas gives them with kappa = 1,
then desired_accelerations' arithmetic, term for term, so its outputs are the built-in's
bit for bit) is run against the built-in "acceleration" architecture on the wall, nail and
free scenarios (PD, default parameters), each measurement its own run of core.simulate,
the two alternating within a round and the order swapped every round; the best of the
rounds of each is printed as steps/s with their ratio, and whether every output column of
the two runs is identical. Then what registering costs with the kernel already compiled:
``plugin.compile_s`` (the two cfuncs) and the wall time of loading the file (import,
compile, probe runs). ``--doc``: write the figures into the file's ``plugin-bench`` block
(app.reports.blocks). Timing on a shared machine is noisy: the load average is printed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import core  # noqa: E402

NAME = "paper_law"
CASES = ("wall", "nail", "free")
DOC, BLOCK = "docs/performance/plugins.md", "plugin-bench"


PAPER_LAW = ROOT / "examples" / "plugins" / "paper_law.py"


def register():
    """The paper's law as the plugin ``paper_law`` (examples/plugins/paper_law.py, loaded
    once per process), Table I's gains its defaults; P force control is ``paper_law.w2 = 0``."""
    core.plugins.load(PAPER_LAW)
    return core.plugin_table.controller(NAME)


def identical(a, b) -> bool:
    """Every output column of two runs equal bit for bit (NaN where both are NaN), same fault."""
    x, y = a.array(), b.array()
    return x.shape == y.shape and a.fault == b.fault and bool(np.array_equal(x, y, equal_nan=True))


def _timed(scenario, arch, seconds):
    t0 = time.perf_counter()
    r = core.simulate(scenario, "PD", duration=seconds, architecture=arch)
    return time.perf_counter() - t0, r


def measure(rounds: int = 5, seconds: float = 4.0) -> dict:
    """The figures: {"cases": {scenario: {...}}, "compile_s", "register_s", "load", ...}."""
    load0 = os.getloadavg()
    core.simulate("wall", duration=0.01)  # the kernel compiled (or loaded from the cache)
    t0 = time.perf_counter()
    pl = register()
    register_s = time.perf_counter() - t0
    n = int(round(seconds / core.SimParams().T_s))
    best = {c: {"acceleration": np.inf, NAME: np.inf} for c in CASES}
    ratios = {c: [] for c in CASES}
    same = {c: True for c in CASES}
    for k in range(rounds):
        for c in CASES:
            order = ("acceleration", NAME) if k % 2 == 0 else (NAME, "acceleration")
            got = {a: _timed(c, a, seconds) for a in order}
            for a, (dt, _r) in got.items():
                best[c][a] = min(best[c][a], dt)
            ratios[c].append(got["acceleration"][0] / got[NAME][0])
            same[c] = same[c] and identical(got["acceleration"][1], got[NAME][1])
    cases = {c: {"built_in_steps_per_s": n / best[c]["acceleration"], "plugin_steps_per_s": n / best[c][NAME],
                 "ratio": best[c]["acceleration"] / best[c][NAME], "round_ratios": ratios[c],
                 "identical": same[c]} for c in CASES}
    return {"cases": cases, "compile_s": pl.compile_s, "register_s": register_s, "rounds": rounds,
            "seconds": seconds, "steps": n, "load": (load0, os.getloadavg())}


def doc_block(m: dict) -> str:
    """The markdown of the figures."""
    L = ["| scenario (PD) | built-in [M steps/s] | plugin [M steps/s] | plugin / built-in, steps/s (best) | "
         "per round | outputs bit-identical |", "|---|---|---|---|---|---|"]
    for c, d in m["cases"].items():
        rr = ", ".join(f"{r:.2f}" for r in d["round_ratios"])
        L.append(f"| {c} | {d['built_in_steps_per_s'] / 1e6:.2f} | {d['plugin_steps_per_s'] / 1e6:.2f} | "
                 f"{d['ratio']:.3f} | {rr} | {d['identical']} |")
    (a, b) = m["load"]
    L += ["", f"{m['rounds']} rounds of {m['seconds']:g} s runs ({m['steps']} steps) each, timed around "
          f"core.simulate (a run's set-up included). Registering it, the kernel already compiled: "
          f"compile_s {m['compile_s']:.3f} s (its two laws), loading its file (import, compile, "
          f"probe runs) {m['register_s']:.3f} s. Load average (1 min) {a[0]:.2f} -> {b[0]:.2f}."]
    return "\n".join(L)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--doc", nargs="?", const=DOC, default=None, help=f"write the block into DOC ({DOC})")
    a = ap.parse_args()
    m = measure(a.rounds, a.seconds)
    text = doc_block(m)
    print(text)
    if a.doc:
        from app.reports import blocks

        blocks.replace_block(a.doc, BLOCK, text)
        print(f"written: {a.doc}, block {BLOCK!r}")
    return 0 if all(d["identical"] for d in m["cases"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
