"""`yanksim bench`: speed of the fused kernel, measured and printed (never asserted).

Figures: control steps per second (each with ``substeps`` physics sub-steps) for every
scenario in P and PD, single-threaded; the same kernel as plain Python (numba's JIT
disabled, in a subprocess) on a short run, and the ratio; JIT time cold (empty cache)
and from the on-disk cache; the batched kernel (core.studies.batch) against the single-run
kernel on the same sweep, one thread, repeats interleaved, with the count of packed
(SIMD) and scalar instructions the compiler made of it; and studies (core.study) in
process on 1 and 2 threads and on a Dask LocalCluster of 1 and 2 worker processes,
with the load average of the machine (other users' work) before and after; and the ratio
to the first release's kernel (73cd22d) measured in the same run, through
``core.simulate`` in alternating child processes (:func:`versus_first_release`, the
speed guard of tools/speed_guard.py), with its load average.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from . import blocks

_CHILD_JIT = """
import time; t0 = time.perf_counter()
import core
t1 = time.perf_counter()
core.simulate("nail", "PD", duration=0.001); core.sweep("wall", {"w2": [5]}, duration=0.001)
print(t1 - t0, time.perf_counter() - t1)
"""

_CHILD_PY = """
import time, numpy as np, core
from core.physics.kernel import advance
sim = core.Simulation(core.SimParams(), "wall")
out = core.records.new_samples({n})
t = time.perf_counter(); advance(sim.S, sim.P, out, 0, {n}); dt = time.perf_counter() - t
print({n} / dt)
"""


def _child(code: str, env_extra: dict) -> str:
    env = dict(os.environ, **env_extra)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-c", code], env=env, check=True,
                          capture_output=True, text=True).stdout.strip()


def kernel_rate(scenario: str, mode: str, steps: int = 200_000, repeats: int = 3) -> float:
    """Best-of-``repeats`` control steps per second of one kernel call of ``steps``."""
    import core
    from core.physics.kernel import advance

    best = 0.0
    out = core.records.new_samples(steps)
    for _ in range(repeats):
        sim = core.Simulation(core.SimParams().replace(force_control=mode), scenario, buffer=1)
        t = time.perf_counter()
        advance(sim.S, sim.P, out, 0, steps)
        best = max(best, steps / (time.perf_counter() - t))
    return best


def _study_grid(runs: int) -> dict:
    """A wall study of ``runs`` runs: w2 x wall stiffness (4 stiffnesses)."""
    return {"w2": [float(v) for v in np.linspace(0, 20, max(1, runs // 4))],
            "wall_stiffness_Npm": [1e4, 1e5, 3e5, 1e6]}


def batch_vs_single(runs: int = 32, duration: float = 1.0, batch: int = 8, repeats: int = 3,
                    report_vectorisation: bool = True) -> dict:
    """Kernel time only (parameters packed once, outside the clock) of the same runs
    advanced by core.physics.kernel.advance_scripted run by run and by core.studies.batch.advance_batch
    in lanes of ``batch``, one thread; repeats alternate, the ratio is per repeat."""
    import core
    from core.physics.kernel import advance_scripted
    from core.studies.batch import advance_batch, vector_report
    from core.studies.sweep import run_params

    changes = core.studies.designs.grid(_study_grid(runs)).runs()
    n = int(round(duration / core.SimParams().T_s))
    S0, P = core.records.new_state(len(changes)), core.records.new_params(len(changes))
    for i, kw in enumerate(changes):
        sim = core.Simulation(run_params(core.SimParams(), kw), "wall", buffer=1)
        S0[i], P[i] = sim.S[0], sim.P[0]
    steps, targets = sim.script
    out = np.zeros((batch, n), core.records.SAMPLE).view(np.recarray)

    def single():
        S = S0.copy()
        for i in range(len(changes)):
            advance_scripted(S[i:i + 1], P[i:i + 1], out[i % batch], 0, n, steps, targets)

    def batched():
        S = S0.copy()
        for lo in range(0, len(changes), batch):
            advance_batch(S[lo:lo + batch], P[lo:lo + batch], out[:len(S[lo:lo + batch])], 0, n,
                          steps, targets)

    single_w = S0[:1].copy()
    advance_scripted(single_w, P[:1], out[0], 0, 10, steps, targets)  # compile/load both
    advance_batch(S0[:1].copy(), P[:1], out[:1], 0, 10, steps, targets)
    rates: dict = {"single": [], "batch": []}
    for _ in range(repeats):
        for name, fn in (("single", single), ("batch", batched)):
            t = time.perf_counter()
            fn()
            rates[name].append(len(changes) * n / (time.perf_counter() - t))
    res = {"runs": len(changes), "steps_per_run": n, "lanes": batch,
           "single_steps_per_s": max(rates["single"]), "batch_steps_per_s": max(rates["batch"]),
           "ratios": [b / s for b, s in zip(rates["batch"], rates["single"], strict=True)]}
    res["ratio_median"] = float(np.median(res["ratios"]))
    if report_vectorisation:
        res["instructions"] = vector_report(advance_batch)
    return res


def period_anatomy(steps: int = 100_000, repeats: int = 3) -> dict:
    """Where a control period's time goes: the wall (PD) kernel timed with 1 and with 10
    physics sub-steps (repeats alternate, best of each); with t(n) = a + b n, b is one
    sub-step of the three plants and 10 b / t(10) the physics' share of a period."""
    import core
    from core.physics.kernel import advance

    out = core.records.new_samples(steps)
    best = {1: math.inf, 10: math.inf}
    for _ in range(repeats):
        for n_sub in best:
            sim = core.Simulation(core.SimParams(substeps=n_sub), "wall", buffer=1)
            t = time.perf_counter()
            advance(sim.S, sim.P, out, 0, steps)
            best[n_sub] = min(best[n_sub], (time.perf_counter() - t) / steps)
    b = (best[10] - best[1]) / 9
    return {"ns_per_period_1_substep": best[1] * 1e9, "ns_per_period_10_substeps": best[10] * 1e9,
            "ns_per_substep": b * 1e9, "physics_share": 10 * b / best[10]}


_CEILING = """
import time, numpy as np
from numba import njit

# NOT the simulator: the wall/robot physics sub-step reduced to viscous friction and the
# wall contact, to bound what lanes-innermost vectorisation could give. soa: lanes are
# the inner loop over contiguous arrays; one: the same arithmetic one lane at a time.
def body(xm, vm, xs, vs, xr, vr, um, us, ur, k, dt, m, b, kl, dl, xw, dw):
    f_op = kl * (xr - xm) + dl * (vr - vm)
    pen = xs - xw
    f = k * pen + dw * vs
    f_env = f if (pen > 0.0 and f > 0.0) else 0.0
    vm += dt * ((um - (b * vm - f_op)) / m)
    vs += dt * ((us - (b * vs + f_env)) / m)
    vr += dt * ((ur - (b * vr + f_op)) / m)
    return xm + dt * vm, vm, xs + dt * vs, vs, xr + dt * vr, vr
body = njit(inline="always")(body)

@njit
def soa(X, U, k, n, dt):
    for _ in range(n):
        for r in range(X.shape[1]):
            (X[0, r], X[1, r], X[2, r], X[3, r], X[4, r], X[5, r]) = body(
                X[0, r], X[1, r], X[2, r], X[3, r], X[4, r], X[5, r], U[0, r], U[1, r], U[2, r], k[r],
                dt, 0.3, 1.0, 2e4, 50.0, 0.03, 20.0)

@njit
def one(X, U, k, n, dt):
    for r in range(X.shape[1]):
        xm, vm, xs, vs, xr, vr = X[0, r], X[1, r], X[2, r], X[3, r], X[4, r], X[5, r]
        for _ in range(n):
            xm, vm, xs, vs, xr, vr = body(xm, vm, xs, vs, xr, vr, U[0, r], U[1, r], U[2, r], k[r],
                                          dt, 0.3, 1.0, 2e4, 50.0, 0.03, 20.0)
        X[0, r], X[1, r], X[2, r], X[3, r], X[4, r], X[5, r] = xm, vm, xs, vs, xr, vr

B, n = 64, {n}
rng = np.random.default_rng(0)
def data():
    return 0.03 + 1e-3 * rng.standard_normal((6, B)), rng.standard_normal((3, B)), np.geomspace(1e3, 1e6, B)
for f in (soa, one):
    f(*data(), 2, 1e-5)
best = {{"soa": 1e9, "one": 1e9}}
for _ in range(3):
    for name, f in (("one", one), ("soa", soa)):
        X, U, k = data(); t = time.perf_counter(); f(X, U, k, n, 1e-5)
        best[name] = min(best[name], (time.perf_counter() - t) / (B * n) * 1e9)
print(best["one"], best["soa"])
"""


def vectorisation_ceiling(substeps: int = 200_000) -> dict:
    """What vectorising the physics across lanes could give at best (an experiment, not
    the simulator: see _CEILING): ns per lane-sub-step one lane at a time and with lanes
    innermost over arrays, measured in a subprocess without numba's cache."""
    one, soa = (float(x) for x in _child(_CEILING.format(n=substeps), {}).split())
    return {"ns_per_substep_one_lane": one, "ns_per_substep_lanes_innermost": soa, "speedup": one / soa}


# -- the speed guard: this tree's kernel against the first release, through core.simulate
# (tools/speed_guard.py is its command line)
_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIRST_RELEASE = "73cd22d"
PERIODS = 100_000  # duration 10 s at 10 kHz
# (case, scenario, operator for this tree; None: the scenario's). The first release's
# wall scenario is the 5.8 N force source; today's is the operator robot.
GUARD_CASES = (("wall-5.8N", "wall", "constant"), ("free", "free", None), ("nail", "nail", None))

_GUARD_CHILD = """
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


def _extract(commit: str, into: str) -> str:
    """The commit's ``core`` in a new directory under ``into``; returns its path."""
    path = os.path.join(into, commit)
    os.mkdir(path)
    archive = subprocess.run(["git", "archive", commit, "core"], cwd=_ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", path], input=archive, check=True)
    return path


def _guard_child(path: str, cache: str, cases=GUARD_CASES) -> dict:
    env = dict(os.environ, PYTHONPATH=path, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", _GUARD_CHILD, json.dumps(cases)], cwd=path, env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def versus_first_release(base: str = FIRST_RELEASE, rounds: int = 5, tree: str | None = None) -> dict:
    """Best rate [periods/s] of each case for the base commit and this tree (or ``tree``),
    ``rounds`` alternating child processes each, and their ratios; load averages before
    and after."""
    res: dict = {"base": base, "rounds": rounds, "periods": PERIODS, "substeps": 10,
                 "load_before": [round(x, 2) for x in os.getloadavg()]}
    with tempfile.TemporaryDirectory(prefix="yanksim-guard-") as tmp:
        paths = {"base": _extract(base, tmp), "new": tree or _ROOT}
        caches = {k: os.path.join(tmp, "cache_" + k) for k in paths}
        best: dict = {"base": {}, "new": {}}
        for k in paths:  # compile into each cache once (first child), outside the rounds
            _guard_child(paths[k], caches[k], GUARD_CASES[:1])
        for r in range(rounds):
            for k in (("base", "new") if r % 2 == 0 else ("new", "base")):
                for case, v in _guard_child(paths[k], caches[k]).items():
                    best[k][case] = max(best[k].get(case, 0.0), v)
    res["load_after"] = [round(x, 2) for x in os.getloadavg()]
    res["base_rate"], res["new_rate"] = best["base"], best["new"]
    res["ratio"] = {c: best["new"][c] / best["base"][c] for c in best["base"]}
    res["geomean"] = math.exp(sum(map(math.log, res["ratio"].values())) / len(res["ratio"]))
    return res


def first_release_table(res: dict) -> str:
    """The speed guard's result (:func:`versus_first_release`) as a markdown table: each
    case's rate in both trees and their ratio."""
    lines = [f"| case | first release {res['base']} [M periods/s] | this tree [M periods/s] | ratio |",
             "|---|---|---|---|"]
    for c, r in res["ratio"].items():
        lines.append(f"| {c} | {res['base_rate'][c] / 1e6:.2f} | {res['new_rate'][c] / 1e6:.2f} | {r:.2f}x |")
    lines.append(f"\ngeometric mean {res['geomean']:.2f}x; {res['rounds']} alternating rounds, best of each; "
                 f"load average (1, 5, 15 min) {res['load_before']} before, {res['load_after']} after")
    return "\n".join(lines)



def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def _cpu_s(pid: int) -> float:
    """CPU seconds (user + system) a process has used (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class _CliCluster:
    """A scheduler and ``n`` workers started as `dask scheduler` / `dask worker` commands
    (as docs/guide/studies.md deploys them), each in its own session, on 127.0.0.1, no dashboards;
    stopped, by their process ids, on exit."""

    def __init__(self, n: int, tmp: str):
        import shutil

        dask = shutil.which("dask", path=os.path.dirname(sys.executable)) or "dask"
        self.file = os.path.join(tmp, f"scheduler-{n}.json")
        common = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
        self.procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                        "--no-dashboard", "--scheduler-file", self.file], **common)]
        deadline = time.monotonic() + 60
        while not os.path.exists(self.file):
            if time.monotonic() > deadline:
                raise RuntimeError("dask scheduler did not start")
            time.sleep(0.2)
        for _ in range(n):
            self.procs.append(subprocess.Popen(
                [dask, "worker", "--scheduler-file", self.file, "--nthreads", "1", "--nworkers", "1",
                 "--host", "127.0.0.1", "--no-dashboard", "--no-nanny"], **common))

    def client(self, n: int):
        from distributed import Client

        c = Client(scheduler_file=self.file)
        c.wait_for_workers(n, timeout=120)
        return c

    def close(self) -> None:
        for p in reversed(self.procs):
            p.terminate()
        for p in self.procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()


def study_scaling(runs: int = 256, duration: float = 2.0, repeats: int = 3,
                  sessions: str = "one") -> dict:
    """Wall time of one study (settling metric) in process on 1 and 2 threads and on a
    Dask cluster of 1 and 2 worker processes (1 thread each, 127.0.0.1, no dashboard),
    one cluster at a time, started afresh for each measurement (its kernel load is
    outside the clock); configurations alternate within each repeat; best of
    ``repeats``. Also the cores the study got (CPU seconds of the processes that ran it
    / wall seconds): on a shared machine, Linux's autogroup scheduler gives a session its
    share whatever the number of its processes, so a second worker speeds a study up only
    when the machine has a core to spare. ``sessions="own"`` starts the workers as
    `dask worker` commands in sessions of their own, as workers started from separate
    terminals or machines are; ``"one"`` as a LocalCluster in this session."""
    import json as _json

    from distributed import Client, LocalCluster

    import core

    grid = _study_grid(runs)
    n_runs = core.studies.designs.grid(grid).n_runs
    kw = {"metrics": ("settling",), "duration": duration}
    res: dict = {"runs": n_runs, "duration_s": duration, "load_before": _load(), "sessions": sessions}
    tmp = tempfile.mkdtemp(prefix="yanksim-bench-")
    names = ("threads_1", "threads_2", "dask_workers_1", "dask_workers_2")
    times: dict = {k: [] for k in names}
    cores: dict = {k: [] for k in names}
    loads: dict = {}
    for _ in range(repeats):
        for name in names:
            cluster = client = None
            try:
                if name.startswith("dask"):
                    w = int(name[-1])
                    if sessions == "own":
                        cluster = _CliCluster(w, tmp)
                        client = cluster.client(w)
                    else:
                        cluster = LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                                               host="127.0.0.1", dashboard_address=None)
                        client = Client(cluster)
                    core.study("wall", {"w2": [1.0, 2.0]}, client=client, duration=0.01, block=1)  # warm
                    pids = list(client.run(os.getpid).values())
                    extra = {"client": client}
                else:
                    pids, extra = [os.getpid()], {"threads": int(name[-1])}
                c0 = [_cpu_s(p) for p in pids]
                t = time.perf_counter()
                ds = core.study("wall", grid, **kw, **extra)
                wall = time.perf_counter() - t
                times[name].append(wall)
                # CPU the study got: more than one core only if the machine had it to give
                cores[name].append(sum(_cpu_s(p) - c for p, c in zip(pids, c0, strict=True)) / wall)
                if name == "dask_workers_2":
                    loads = _json.loads(ds.attrs["kernel_loads"])
            finally:
                if client is not None:
                    client.close()
                if cluster is not None:
                    cluster.close()
    for name, ts in times.items():
        i = int(np.argmin(ts))
        res[name] = {"seconds": ts[i], "runs_per_s": n_runs / ts[i], "cores_used": cores[name][i],
                     "all_seconds": ts, "all_cores_used": cores[name]}
    res["dask_2_over_1"] = res["dask_workers_1"]["seconds"] / res["dask_workers_2"]["seconds"]
    res["threads_2_over_1"] = res["threads_1"]["seconds"] / res["threads_2"]["seconds"]
    res["dask_2_workers_kernel_loads"] = loads
    res["load_after"] = _load()
    return res


def run(as_json: bool = False, quick: bool = False) -> dict:
    """Measure the kernel per scenario and mode, plain Python, JIT compile, the batched
    kernel and a control period's anatomy (and, unless ``quick``, the vectorisation
    ceiling and the study's scaling); print a table or JSON and return the figures."""
    import core

    steps = 50_000 if quick else 400_000
    report: dict = {"substeps": core.SimParams().substeps, "steps_per_s": {}, "load_at_start": _load()}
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
    report["batch_vs_single"] = batch_vs_single(8 if quick else 32, 0.2 if quick else 2.0,
                                                repeats=2 if quick else 5, report_vectorisation=not quick)
    report["period_anatomy"] = period_anatomy(20_000 if quick else 200_000)
    try:  # the first release's kernel, measured now, interleaved: the ratio is the figure
        report["first_release"] = versus_first_release(rounds=2 if quick else 5)
    except (OSError, subprocess.CalledProcessError) as e:  # no git, or no history (an sdist)
        report["first_release"] = {"error": f"{type(e).__name__}: {e}"}
    report["vectorisation_ceiling"] = None if quick else vectorisation_ceiling()
    report["study_scaling"] = None if quick else study_scaling()
    report["study_scaling_own_sessions"] = None if quick else study_scaling(sessions="own")
    if as_json:
        print(json.dumps(report, indent=2))
    else:
        _print(report)
    return report


_SESSIONS = {"one": "in a LocalCluster (this session)", "own": "as `dask worker` commands, own sessions"}


def _print(r: dict) -> None:
    import core

    T = core.SimParams().T_s  # the rates are of Table I's control period
    print(f"fused kernel, {r['substeps']} physics sub-steps per control step, one thread")
    for k, v in r["steps_per_s"].items():
        print(f"  {k:<12} {v / 1e6:6.2f} M steps/s   ({v * T:,.0f}x real time)")
    print(f"plain Python (numba JIT disabled), {r['python_steps']} steps: "
          f"{r['python_steps_per_s']:,.0f} steps/s")
    print(f"JIT / plain Python (wall, PD, same run): {r['jit_over_python']:,.0f}x")
    print(f"JIT compile: cold {r['jit_cold_s']:.2f} s, from cache {r['jit_cached_s']:.2f} s "
          f"(import {r['import_s']:.2f} s)")
    b = r["batch_vs_single"]
    print(f"batched kernel, {b['runs']} wall runs of {b['steps_per_run']} steps, {b['lanes']} lanes, one "
          f"thread: {b['batch_steps_per_s'] / 1e6:.2f} M steps/s vs single-run kernel "
          f"{b['single_steps_per_s'] / 1e6:.2f}: ratio {b['ratio_median']:.2f} (per repeat "
          + ", ".join(f"{x:.2f}" for x in b["ratios"]) + ")")
    if "instructions" in b:
        i = b["instructions"]
        print(f"  its machine code: {i['packed']} packed (SIMD) and {i['scalar']} scalar double "
              "arithmetic instructions")
    fr = r.get("first_release") or {}
    if "ratio" in fr:
        print(f"against the first release ({fr['base']}), core.simulate of {fr['periods']:,} periods, "
              f"{fr['rounds']} alternating rounds in separate processes, load average {fr['load_before']} "
              f"-> {fr['load_after']}:")
        for c, x in fr["ratio"].items():
            print(f"  {c:<13} {fr['new_rate'][c] / 1e6:5.2f} vs {fr['base_rate'][c] / 1e6:5.2f} M steps/s: "
                  f"{x:.2f}x")
    elif fr:
        print(f"against the first release: not measured ({fr['error']})")
    a = r["period_anatomy"]
    print(f"  one control period (wall, PD): {a['ns_per_period_10_substeps']:.0f} ns with 10 sub-steps, "
          f"{a['ns_per_period_1_substep']:.0f} ns with 1: the physics sub-steps are "
          f"{100 * a['physics_share']:.0f} % of it ({a['ns_per_substep']:.1f} ns each)")
    c = r["vectorisation_ceiling"]
    if c:
        ceiling = 1 / (1 - a["physics_share"] + a["physics_share"] / c["speedup"])
        print(f"  ceiling experiment (a reduced sub-step, not the simulator): lanes innermost over arrays "
              f"{c['ns_per_substep_lanes_innermost']:.1f} ns vs one lane "
              f"{c['ns_per_substep_one_lane']:.1f} ns "
              f"per sub-step ({c['speedup']:.1f}x); if only the physics vectorised that well, a period "
              f"would gain at most {ceiling:.2f}x")
    for st in (r["study_scaling"], r["study_scaling_own_sessions"]):
        if not st:
            continue
        print(f"study of {st['runs']} runs x {st['duration_s']:g} s, Dask workers "
              f"{_SESSIONS[st['sessions']]} "
              f"(load average before {st['load_before']}, after {st['load_after']}):")
        for name in ("threads_1", "threads_2", "dask_workers_1", "dask_workers_2"):
            v = st[name]
            print(f"  {name:<15} {v['seconds']:7.2f} s  {v['runs_per_s']:7.1f} runs/s  "
                  f"({v['cores_used']:.2f} cores used)")
        print(f"  2 Dask workers / 1: {st['dask_2_over_1']:.2f}x; "
              f"2 threads / 1: {st['threads_2_over_1']:.2f}x")
        for w, v in st["dask_2_workers_kernel_loads"].items():
            print(f"  worker {w}: {v['blocks']} blocks, kernel compiled {v['compiled']}, "
                  f"loaded from cache {v['loaded_from_cache']}")


def markdown(r: dict, scaling: list[dict] | None = None) -> str:
    """The bench block of docs/performance/bench.md, as markdown, from a ``yanksim bench --json``
    report (and optionally more study_scaling measurements): no number is copied by hand."""
    rows = ["| scenario | P [M steps/s] | PD [M steps/s] |", "|---|---|---|"]
    rate = r["steps_per_s"]
    for sc in dict.fromkeys(k.split("/")[0] for k in rate):  # scenarios in the report's order
        rows.append(f"| {sc} | {rate[sc + '/P'] / 1e6:.2f} | {rate[sc + '/PD'] / 1e6:.2f} |")
    b, a = r["batch_vs_single"], r["period_anatomy"]
    fr = r.get("first_release") or {}
    load = r.get("load_at_start")
    started = f"Load average (1, 5, 15 min) when this bench started: {', '.join(f'{x:g}' for x in load)}. "
    out = ["\n".join(rows), "",
           (started if load else "")
           + f"Real-time factor on one core (wall, PD): {r['real_time_factor_single_thread']:.0f}x. Plain "
           f"Python (numba's JIT disabled): {r['python_steps_per_s']:,.0f} steps/s, so the JIT is "
           f"{r['jit_over_python']:,.0f}x faster. JIT compile of the kernels: {r['jit_cold_s']:.1f} s cold, "
           f"{r['jit_cached_s']:.2f} s from numba's on-disk cache.", "",
           f"**Batched kernel** (`core.studies.batch.advance_batch`, {b['lanes']} lanes in lockstep) "
           f"against the "
           f"single-run kernel on the same {b['runs']} wall runs of {b['steps_per_run']} steps, one thread, "
           f"kernel time only, {len(b['ratios'])} alternating repeats: {b['batch_steps_per_s'] / 1e6:.2f} "
           f"against {b['single_steps_per_s'] / 1e6:.2f} M steps/s (best of each), ratio per repeat "
           + ", ".join(f"{x:.2f}" for x in b["ratios"]) + f" (median {b['ratio_median']:.2f})."]
    if "instructions" in b:
        i = b["instructions"]
        out[-1] += (f" The compiler made {i['packed']} packed (SIMD) and {i['scalar']} scalar "
                    "double-precision arithmetic instructions of it: nothing is vectorised across lanes.")
    if "ratio" in fr:
        out.append("Against the first release (" + fr["base"] + "), measured in the same run through "
                   f"`core.simulate` ({fr['periods']:,} periods, {fr['rounds']} alternating rounds in "
                   f"separate processes, load average {fr['load_before'][0]:g} -> {fr['load_after'][0]:g}): "
                   + ", ".join(f"{c} {x:.2f}x" for c, x in fr["ratio"].items()) + ".")
    out.append(f"A control period costs {a['ns_per_period_10_substeps']:.0f} ns with 10 sub-steps and "
               f"{a['ns_per_period_1_substep']:.0f} ns with 1: the physics sub-steps are "
               f"{100 * a['physics_share']:.0f} % of it ({a['ns_per_substep']:.1f} ns each).")
    c = r.get("vectorisation_ceiling")
    if c:
        ceiling = 1 / (1 - a["physics_share"] + a["physics_share"] / c["speedup"])
        out[-1] += (f" A ceiling experiment (a reduced sub-step, not the simulator, as arrays with lanes "
                    f"innermost) vectorises and runs {c['speedup']:.1f}x faster than one lane at a time; "
                    f"were the kernel's physics to gain that much, a period would gain at most "
                    f"{ceiling:.2f}x.")
    runs = [x for x in [r.get("study_scaling"), r.get("study_scaling_own_sessions")] + list(scaling or [])
            if x]
    if runs:
        out += ["", "| Dask workers | load average | 1 thread | 2 threads | 1 Dask worker | 2 Dask workers "
                "| 2 workers / 1, wall | 2 workers / 1, per CPU second |",
                "|---|---|---|---|---|---|---|---|"]
        for st in runs:
            cells = [f"{st[k]['runs_per_s']:.0f} runs/s ({st[k]['cores_used']:.2f} cores)"
                     for k in ("threads_1", "threads_2", "dask_workers_1", "dask_workers_2")]
            per_cpu = [st[k]["runs_per_s"] / st[k]["cores_used"]
                       for k in ("dask_workers_1", "dask_workers_2")]
            out.append(f"| {_SESSIONS[st.get('sessions', 'one')]} | {st['load_before'][0]:g} -> "
                       f"{st['load_after'][0]:g} | " + " | ".join(cells) + f" | {st['dask_2_over_1']:.2f}x "
                       f"| {per_cpu[1] / per_cpu[0]:.2f} |")
        st = runs[0]
        out.append("")
        reps = sorted({len(x["threads_1"]["all_seconds"]) for x in runs})
        reps_text = str(reps[0]) if reps[0] == reps[-1] else f"{reps[0]}-{reps[-1]}"
        out.append(f"Each row: a study of {st['runs']} wall runs of {st['duration_s']:g} s, best of "
                   f"{reps_text} alternating repeats; cores = CPU seconds of the "
                   "processes that ran it / wall seconds; per CPU second = runs/s / cores. The most the "
                   "2-worker study got in any row: "
                   f"{max(x['dask_workers_2']['cores_used'] for x in runs):.2f} cores.")
    return "\n".join(out)


DOC = "docs/performance/bench.md"  # where the bench block lives (blocks.markers("bench"))


def fill_doc(path: str, text: str) -> None:
    """Replace the bench block of the markdown file ``path`` with ``text``
    (:func:`app.reports.blocks.replace_block`)."""
    blocks.replace_block(path, "bench", text)


if __name__ == "__main__":
    # python -m app.reports.bench BENCH.json [SCALING.json ...] [--doc docs/performance/bench.md]:
    # the performance markdown, printed or put between the bench markers of that file
    # (--readme FILE, its old name, does the same)
    args = sys.argv[1:]
    doc = None
    for opt in ("--doc", "--readme"):
        if opt in args:
            k = args.index(opt)
            doc = args[k + 1]
            del args[k:k + 2]
    with open(args[0]) as f:
        rep = json.load(f)
    more = []
    for path in args[1:]:
        with open(path) as f:
            more += json.load(f)
    md = markdown(rep, more)
    if doc:
        fill_doc(doc, md)
    else:
        print(md)
