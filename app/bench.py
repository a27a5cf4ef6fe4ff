"""`yanksim bench`: speed of the fused kernel, measured and printed (never asserted).

Figures: control steps per second (each with ``substeps`` physics sub-steps) for every
scenario in P and PD, single-threaded; the same kernel as plain Python (numba's JIT
disabled, in a subprocess) on a short run, and the ratio; JIT time cold (empty cache)
and from the on-disk cache; and the scaling of :func:`core.sweep` over threads.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

_CHILD_JIT = """
import time; t0 = time.perf_counter()
import core
t1 = time.perf_counter()
core.simulate("nail", "PD", duration=0.001); core.sweep("wall", {"w2": [5]}, duration=0.001)
print(t1 - t0, time.perf_counter() - t1)
"""

_CHILD_PY = """
import time, numpy as np, core
from core.kernel import advance
sim = core.Simulation(core.SimParams(), "wall")
out = core.records.new_samples({n})
t = time.perf_counter(); advance(sim.S, sim.P, out, 0, {n}); dt = time.perf_counter() - t
print({n} / dt)
"""


def _child(code: str, env_extra: dict) -> str:
    env = dict(os.environ, **env_extra)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-c", code], env=env, check=True,
                          capture_output=True, text=True).stdout.strip()


def kernel_rate(scenario: str, mode: str, steps: int = 200_000, repeats: int = 3) -> float:
    """Best-of-``repeats`` control steps per second of one kernel call of ``steps``."""
    import core
    from core.kernel import advance

    best = 0.0
    out = core.records.new_samples(steps)
    for _ in range(repeats):
        sim = core.Simulation(core.SimParams().replace(force_control=mode), scenario, buffer=1)
        t = time.perf_counter()
        advance(sim.S, sim.P, out, 0, steps)
        best = max(best, steps / (time.perf_counter() - t))
    return best


def sweep_scaling(runs: int = 16, duration: float = 2.0) -> dict:
    import numba

    import core

    grid = {"w2": list(np.linspace(0, 20, runs // 4)), "wall_stiffness_Npm": [1e4, 1e5, 3e5, 1e6]}
    core.sweep("wall", grid, duration=0.01, channels=("f_s",))  # compile
    res = {}
    for th in range(1, numba.config.NUMBA_NUM_THREADS + 1):
        numba.set_num_threads(th)
        t = time.perf_counter()
        core.sweep("wall", grid, duration=duration, channels=("f_s",))
        dt = time.perf_counter() - t
        res[th] = {"seconds": dt, "steps_per_s": runs * duration / 1e-4 / dt}
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return res


def run(as_json: bool = False, quick: bool = False) -> dict:
    import core

    steps = 50_000 if quick else 400_000
    report: dict = {"substeps": core.SimParams().substeps, "steps_per_s": {}}
    with tempfile.TemporaryDirectory() as cache:
        cold = _child(_CHILD_JIT, {"NUMBA_CACHE_DIR": cache}).split()
        warm = _child(_CHILD_JIT, {"NUMBA_CACHE_DIR": cache}).split()
    report["jit_cold_s"] = float(cold[1])
    report["jit_cached_s"] = float(warm[1])
    report["import_s"] = float(warm[0])
    core.simulate("wall", duration=0.001)  # compile in this process
    for sc in core.SCENARIOS:
        for mode in ("P", "PD"):
            report["steps_per_s"][f"{sc}/{mode}"] = kernel_rate(sc, mode, steps)
    py_steps = 500 if quick else 2000
    report["python_steps"] = py_steps
    report["python_steps_per_s"] = float(_child(_CHILD_PY.format(n=py_steps), {"NUMBA_DISABLE_JIT": "1"}))
    jit_wall = kernel_rate("wall", "PD", steps)
    report["jit_over_python"] = jit_wall / report["python_steps_per_s"]
    report["real_time_factor_single_thread"] = jit_wall * core.SimParams().T_s
    report["sweep"] = sweep_scaling(8 if quick else 32, 0.5 if quick else 4.0)
    if as_json:
        print(json.dumps(report, indent=2))
    else:
        _print(report)
    return report


def _print(r: dict) -> None:
    print(f"fused kernel, {r['substeps']} physics sub-steps per control step, one thread")
    for k, v in r["steps_per_s"].items():
        print(f"  {k:<12} {v / 1e6:6.2f} M steps/s   ({v * 1e-4:,.0f}x real time)")
    print(f"plain Python (numba JIT disabled), {r['python_steps']} steps: "
          f"{r['python_steps_per_s']:,.0f} steps/s")
    print(f"JIT / plain Python (wall, PD, same run): {r['jit_over_python']:,.0f}x")
    print(f"JIT compile: cold {r['jit_cold_s']:.2f} s, from cache {r['jit_cached_s']:.2f} s "
          f"(import {r['import_s']:.2f} s)")
    base = r["sweep"][1]["seconds"]
    for th, v in r["sweep"].items():
        print(f"sweep, {th} thread(s): {v['seconds']:.3f} s, {v['steps_per_s'] / 1e6:.2f} M steps/s, "
              f"speed-up {base / v['seconds']:.2f}x")
