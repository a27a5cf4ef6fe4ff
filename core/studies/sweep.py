"""Parameter studies: many independent runs of the kernel, here or on a Dask cluster.

>>> ds = core.study("wall", {"w2": [0, 5, 20], "wall_stiffness_Npm": [1e4, 1e5, 1e6]},
...                 metrics=("settling", "peak_force"), duration=2.0)
>>> ds.settling.sel(w2=5)                    # an xarray.Dataset, one dimension per axis
>>> core.sweep("wall", {"w2": [0, 5]}, channels=("f_s",)).channel("f_s")   # the arrays

:func:`study` returns an ``xarray.Dataset``: one dimension per grid axis (and ``run``
for a random or Latin-hypercube sample, :mod:`core.studies.designs`), the chosen metrics as
variables (:data:`METRICS`, or any function ``f(result) -> float`` of a
:class:`core.Result`), ``fault`` and ``done`` per run, traces only on request, units
and the fixed parameters as attributes. :func:`sweep` is the same engine returning the
traces as arrays (:class:`SweepResult`).

Engines. With ``client=None`` the runs go to a thread pool on this machine (the kernel
runs without the GIL); with a ``dask.distributed.Client`` or a scheduler address they
go to the cluster's workers in blocks of runs. Either way a block is
:func:`run_block`: the runs' parameters packed as :func:`core.simulate` packs them,
advanced by the same kernel from the same start, each run independent of the others
in its block, so neither the engine nor the blocking can change a result (bit for bit;
tested on a 2-worker LocalCluster). Workers load the compiled kernel from numba's
on-disk cache on their first block and keep it (``kernel_loads`` in the attributes
counts compilations and cache loads per worker).

dask, distributed and xarray are imported only by the functions that need them.
"""

from __future__ import annotations

import json
import math
import os
import socket
import threading
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass

import numpy as np

from .. import metrics as _m
from ..params import SimParams, resolve_name
from ..physics.guard import FAULTS
from ..physics.kernel import advance_scripted
from ..plugins import load_all, origins
from ..records import CHANNELS, N_CHANNELS, SAMPLE, new_params, new_state
from ..scenarios import Scenario, get_scenario
from ..simulation import Result, Simulation
from .batch import advance_batch
from .designs import Design, as_design

NOT_RUN = -1  # fault code of a run that was never run (an interrupted study)
KERNELS = ("batch", "single")
_BLOCK_BYTES = 64 * 2**20  # sample buffer of one block of lanes
_MAX_RUNS = 1_000_000  # the design's runs are listed in memory (about 0.5 KB each)


# -- sweep variables: names a design may use beside SimParams' -----------------------
def _filter_scale(p: SimParams, s) -> SimParams:
    if isinstance(s, bool) or not isinstance(s, (int, float)) or not (math.isfinite(s) and s > 0):
        raise ValueError(f"filter_scale={s!r}: must be a finite number > 0")
    return p.replace(beta=p.filter.beta * s, gamma=p.filter.gamma * s * s)


SWEEP_VARIABLES: dict[str, tuple[Callable, str]] = {
    # the yank filter's bandwidth: beta x s, gamma x s^2 scale its slow poles by ~s
    "filter_scale": (_filter_scale, "yank filter bandwidth scale: beta x s, gamma x s^2 of the "
                                    "run's own beta, gamma (s = 1: unchanged)"),
}


def run_params(base: SimParams, changes: dict) -> SimParams:
    """The parameters of one run: ``base`` with ``changes`` (names of SimParams.replace,
    then the sweep variables of :data:`SWEEP_VARIABLES`, applied to the result)."""
    plain = {k: v for k, v in changes.items() if k not in SWEEP_VARIABLES}
    p = base.replace(**plain) if plain else base
    for k, v in changes.items():
        if k in SWEEP_VARIABLES:
            p = SWEEP_VARIABLES[k][0](p, v)
    return p


_UNITS = (("_Nspm", "N s/m"), ("_Npm", "N/m"), ("_NpA", "N/A"), ("_radps", "rad/s"),
          ("_mps2", "m/s^2"), ("_ps2", "1/s^2"), ("_ps", "1/s"), ("_kg", "kg"), ("_mm", "mm"),
          ("_m", "m"), ("_s", "s"), ("_N", "N"))
_GAIN_UNITS = {"y1": "1/s^2", "w1": "1/s", "y2": "1/s^2", "w2": "1/s", "T_s": "s"}


def parameter_unit(name: str) -> str:
    """Unit of a parameter, read from its name (core.params: SI, the unit in the name;
    Table I's gains by eqs. 27-28); "1" for a dimensionless one, "" for a choice."""
    leaf = name.split(".")[-1]
    if leaf in _GAIN_UNITS:
        return _GAIN_UNITS[leaf]
    if leaf in ("force_control", "yank_source"):
        return ""
    for suffix, unit in _UNITS:
        if leaf.endswith(suffix):
            return unit
    return "1"


# -- metrics ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Metric:
    """A number per run: ``fn(result) -> float`` of a :class:`core.Result`, its unit and
    what it is. NaN where it cannot be computed (e.g. no contact). The result's arrays
    are views into the study's sample buffer, valid during the call: copy what you keep."""

    name: str
    fn: Callable
    units: str = ""
    doc: str = ""


def _first_contact(r: Result) -> float:
    onsets = _m.contact_onsets(r.f_env, r.t)
    return float(onsets[0]) if len(onsets) else math.nan


def force_settling(r: Result) -> float:
    """Settling of the slave's RFOB force f_s into +-5 % of its step (core.metrics),
    counted from the first contact (Fig. 5's definition); NaN without contact."""
    t0 = _first_contact(r)
    return math.nan if math.isnan(t0) else _m.settling_time(r.t, r.f_s, band=0.05, t0=t0)


def true_force_settling(r: Result) -> float:
    """The same on the true environment force f_env."""
    t0 = _first_contact(r)
    return math.nan if math.isnan(t0) else _m.settling_time(r.t, r.f_env, band=0.05, t0=t0)


def position_overshoot(r: Result) -> float:
    """Master position overshoot, 100 (max x_m - final) / (final - x_m(0)) (Fig. 5)."""
    return _m.overshoot_pct(r.x_m, start=float(r.x_m[0]))


def force_overshoot(r: Result) -> float:
    """Overshoot of f_s over its final value from the first contact on, relative to the
    final value (the step from 0); NaN without contact."""
    t0 = _first_contact(r)
    return math.nan if math.isnan(t0) else _m.overshoot_pct(r.f_s[r.t >= t0], start=0.0)


def peak_force(r: Result) -> float:
    """Largest true environment force."""
    return float(np.max(r.f_env))


def final_nail_depth(r: Result) -> float:
    """Nail depth at the end of the run."""
    return float(r.nail_depth[-1])


METRICS: dict[str, Metric] = {m.name: m for m in (
    Metric("settling", force_settling, "s", "settling time of the slave's RFOB force f_s into +-5 % "
                                            "of its step, from the first contact"),
    Metric("settling_env", true_force_settling, "s", "settling of the true force f_env, 5 % band, "
                                                    "from the first contact"),
    Metric("overshoot", position_overshoot, "%", "master position overshoot"),
    Metric("force_overshoot", force_overshoot, "%", "f_s overshoot over its final value from the "
                                                    "first contact"),
    Metric("peak_force", peak_force, "N", "largest true environment force f_env"),
    Metric("nail_depth", final_nail_depth, "m", "nail depth at the end of the run"),
)}


def _metric(m) -> Metric:
    if isinstance(m, Metric):
        return m
    if isinstance(m, str):
        if m not in METRICS:
            raise ValueError(f"metric {m!r}: must be one of {list(METRICS)} or a function f(result) -> float")
        return METRICS[m]
    if callable(m):
        name = getattr(m, "__name__", "")
        if not name.isidentifier() or name == "<lambda>":
            raise ValueError(f"metric {m!r}: a function needs a name; give Metric(name, fn, units)")
        return Metric(name, m, "", (m.__doc__ or "").strip().split("\n")[0])
    raise ValueError(f"metric {m!r}: must be a name of {list(METRICS)}, a function or a Metric")


# -- the work of one block --------------------------------------------------------------
@dataclass(frozen=True)
class Job:
    """What every block of a study shares (sent once to each Dask worker)."""

    scenario: Scenario
    base: SimParams
    n: int                      # control periods per run
    metrics: tuple[Metric, ...]
    keep: tuple[int, ...]       # indices in CHANNELS of the traces to return
    decimate: int
    batch: int                  # lanes per kernel call
    kernel: str                 # "batch" or "single"
    plugins: tuple[str, ...] = ()  # core.plugins.origins(): what a worker loads first


@dataclass
class Block:
    """What :func:`run_block` returns: per run the metrics (runs x metrics), fault
    code and step, traces (runs x channels x samples, or None) and where it ran."""

    metrics: np.ndarray
    faults: np.ndarray
    fault_steps: np.ndarray
    traces: np.ndarray | None
    worker: str
    compiled: int
    loaded: int


def _kernel_counts() -> tuple[int, int]:
    """(compilations, loads from numba's on-disk cache) of the study kernels in this process."""
    c = l_ = 0
    for d in (advance_batch, advance_scripted):
        st = d.stats
        c += sum(st.cache_misses.values())
        l_ += sum(st.cache_hits.values())
    return c, l_


_LOCAL = threading.local()


def _sample_buffer(lanes: int, n: int) -> np.recarray:
    """This thread's sample buffer of (lanes, n) records, kept from block to block (a
    fresh one per block would be tens of MB of page faults each time). Only samples
    written in the current block are ever read."""
    buf = getattr(_LOCAL, "buf", None)
    if buf is None or buf.shape != (lanes, n):
        buf = _LOCAL.buf = np.zeros((lanes, n), dtype=SAMPLE).view(np.recarray)
    return buf


def run_block(job: Job, runs: list[dict]) -> Block:
    """Run a block of runs (each a dict of parameter changes); pure numerics, on any
    worker. Lanes of ``job.batch`` runs share one kernel call; each lane is packed by
    :class:`core.Simulation` (the parameters and start of core.simulate) and advanced
    independently, so a run's numbers do not depend on its neighbours."""
    load_all(job.plugins)  # a worker process has the plugins of the caller (once per process)
    n, k = job.n, len(runs)
    n_out = (n + job.decimate - 1) // job.decimate
    out_m = np.full((k, len(job.metrics)), np.nan)
    faults = np.zeros(k, np.int64)
    fault_steps = np.zeros(k, np.int64)
    traces = np.full((k, len(job.keep), n_out), np.nan) if job.keep else None
    keep = list(job.keep)
    lanes = max(1, min(job.batch, _BLOCK_BYTES // max(1, n * N_CHANNELS * 8)))
    buf = _sample_buffer(lanes, n)
    flat = buf.view(np.float64).reshape(lanes, n, N_CHANNELS)
    for lo in range(0, k, lanes):
        group = runs[lo:lo + lanes]
        B = len(group)
        S, P = new_state(B), new_params(B)
        modes = []
        script = None
        for i, kw in enumerate(group):
            sim = Simulation(run_params(job.base, kw), job.scenario, buffer=1)
            S[i], P[i] = sim.S[0], sim.P[0]
            modes.append(sim.force_control)
            script = sim.script  # the scenario's events; T_s is shared, so every run's are these
        if job.kernel == "batch":
            advance_batch(S, P, buf[:B], 0, n, *script)
        else:
            for i in range(B):
                advance_scripted(S[i:i + 1], P[i:i + 1], buf[i], 0, n, *script)
        for i in range(B):
            r = lo + i
            f = int(S[i].fault)
            faults[r] = f
            fault_steps[r] = int(S[i].fault_step) if f else 0
            done = int(S[i].fault_step) + 1 if f else n
            if traces is not None:
                tr = flat[i, :done:job.decimate][:, keep].T
                traces[r, :, :tr.shape[1]] = tr
            if f:
                continue  # a run that did not finish has no metrics: NaN
            # the channels as views into the buffer (no copy; valid while the metrics run)
            res = Result.from_array(flat[i].T, scenario=job.scenario.name, force_control=modes[i])
            for j, m in enumerate(job.metrics):
                v = m.fn(res)
                if isinstance(v, bool) or not isinstance(v, (int, float, np.number)):
                    raise ValueError(f"metric {m.name!r} returned {v!r} for run {runs[r]}: must be a number")
                out_m[r, j] = float(v)
    c, l_ = _kernel_counts()
    return Block(out_m, faults, fault_steps, traces, f"{socket.gethostname()}:{os.getpid()}", c, l_)


# -- engines ----------------------------------------------------------------------------
class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study: the runs that finished are in ``.result`` (the others NaN,
    ``done`` False, fault NOT_RUN)."""

    def __init__(self, result):
        super().__init__("study interrupted")
        self.result = result


def _blocks(n_runs: int, size: int) -> list[tuple[int, int]]:
    return [(lo, min(n_runs, lo + size)) for lo in range(0, n_runs, size)]


def _run_local(job, runs, threads, block, progress, on_block):
    spans = _blocks(len(runs), block)
    done = 0
    ex = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="yanksim-study")
    try:
        pending = {ex.submit(run_block, job, runs[lo:hi]): (lo, hi) for lo, hi in spans}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                lo, hi = pending.pop(f)
                on_block(lo, hi, f.result())
                done += hi - lo
                if progress:
                    progress(done, len(runs))
    except BaseException as e:  # Ctrl-C, or a block's error: drop the blocks not started
        for f in pending:
            f.cancel()
        ex.shutdown(wait=True)  # running blocks are short
        if isinstance(e, KeyboardInterrupt):  # keep what they finished
            for f, (lo, hi) in pending.items():
                if f.done() and not f.cancelled() and f.exception() is None:
                    on_block(lo, hi, f.result())
        raise
    finally:
        ex.shutdown(wait=True)


def _client(client):
    """(Client, whether we opened it) for a Client or a scheduler address."""
    from distributed import Client

    if isinstance(client, str):
        return Client(client), True
    if isinstance(client, Client):
        return client, False
    raise ValueError(f"client={client!r}: must be a dask.distributed.Client or a scheduler address")


def _run_dask(job, runs, client, block, progress, on_block):
    from distributed import as_completed

    c, own = _client(client)
    futures, where = [], {}
    try:
        if block is None:
            threads = sum(c.nthreads().values()) or 1
            block = _default_block(len(runs), threads, job.batch)
        [job_f] = c.scatter([job], broadcast=True, hash=False)
        spans = _blocks(len(runs), block)
        futures = [c.submit(run_block, job_f, runs[lo:hi], pure=False) for lo, hi in spans]
        where = {f.key: span for f, span in zip(futures, spans, strict=True)}
        done = 0
        for f, res in as_completed(futures, with_results=True):
            lo, hi = where[f.key]
            on_block(lo, hi, res)
            done += hi - lo
            if progress:
                progress(done, len(runs))
    except BaseException as e:  # Ctrl-C, or a block's error: the cluster drops the rest
        c.cancel([f for f in futures if not f.done()])
        if isinstance(e, KeyboardInterrupt):  # keep what finished
            for f in futures:
                if f.status == "finished":
                    lo, hi = where[f.key]
                    on_block(lo, hi, f.result())
        raise
    finally:
        if own:
            c.close()


def _cpus() -> int:
    aff = getattr(os, "sched_getaffinity", None)
    return len(aff(0)) if aff else (os.cpu_count() or 1)


def _default_block(n_runs: int, threads: int, batch: int) -> int:
    # ~4 blocks per worker thread (balance, progress, a prompt Ctrl-C), at least a batch
    return int(min(256, max(batch, math.ceil(n_runs / (4 * threads)))))


@dataclass
class _Collected:
    metrics: np.ndarray
    faults: np.ndarray
    fault_steps: np.ndarray
    traces: np.ndarray | None
    done: np.ndarray
    workers: dict


def _execute(job: Job, runs: list[dict], client, threads, block, progress) -> _Collected:
    k = len(runs)
    n_out = (job.n + job.decimate - 1) // job.decimate
    col = _Collected(np.full((k, len(job.metrics)), np.nan), np.full(k, NOT_RUN, np.int64),
                     np.zeros(k, np.int64),
                     np.full((k, len(job.keep), n_out), np.nan) if job.keep else None,
                     np.zeros(k, bool), {})

    def on_block(lo, hi, b: Block):
        col.metrics[lo:hi] = b.metrics
        col.faults[lo:hi] = b.faults
        col.fault_steps[lo:hi] = b.fault_steps
        if col.traces is not None:
            col.traces[lo:hi] = b.traces
        col.done[lo:hi] = True
        w = col.workers.setdefault(b.worker, {"blocks": 0})
        w["blocks"] += 1
        w["compiled"], w["loaded_from_cache"] = b.compiled, b.loaded

    for name, v in (("threads", threads), ("block", block)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise ValueError(f"{name}={v!r}: must be None or an integer >= 1")
    try:
        if client is None:
            threads = threads or _cpus()
            _run_local(job, runs, threads, block or job.batch, progress, on_block)
        else:
            _run_dask(job, runs, client, block, progress, on_block)
    except KeyboardInterrupt:
        raise StudyInterrupted(col) from None
    return col


# -- the public functions ----------------------------------------------------------------
def _prepare(scenario, design, force_control, duration, params, metrics, channels, decimate,
             batch, kernel) -> tuple[Job, Design, list[dict]]:
    base = (params if params is not None else SimParams())
    if not isinstance(base, SimParams):
        raise ValueError(f"params={params!r}: must be a SimParams")
    base = base.replace(force_control=force_control)
    sc = get_scenario(scenario)
    d = as_design(design)
    for name in d.names:
        if name not in SWEEP_VARIABLES and name != "eta":
            if resolve_name(name) == "T_s":
                raise ValueError("T_s: cannot be swept (the runs share one clock); give "
                                 "params=SimParams(T_s=...)")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and 0 < duration <= 3600):
        raise ValueError(f"duration={duration!r}: must be a number of seconds in (0, 3600]")
    for c in channels:
        if c not in CHANNELS:
            raise ValueError(f"channel {c!r}: must be one of {CHANNELS}")
    if isinstance(decimate, bool) or not isinstance(decimate, int) or decimate < 1:
        raise ValueError(f"decimate={decimate!r}: must be an integer >= 1")
    if isinstance(batch, bool) or not isinstance(batch, int) or not 1 <= batch <= 1024:
        raise ValueError(f"batch={batch!r}: must be an integer in [1, 1024]")
    if kernel not in KERNELS:
        raise ValueError(f"kernel={kernel!r}: must be one of {KERNELS}")
    if d.n_runs > _MAX_RUNS:
        raise ValueError(f"design of {d.n_runs} runs: at most {_MAX_RUNS} in one study")
    ms = tuple(_metric(m) for m in metrics)
    names = [m.name for m in ms]
    if len(set(names)) != len(names):
        raise ValueError(f"metrics {names}: names must be distinct")
    runs = d.runs()
    for i, kw in enumerate(runs):  # every run checked before anything runs
        try:
            run_params(base, kw)
        except ValueError as e:
            raise ValueError(f"run {i} {kw}: {e}") from None
    n = int(round(duration / base.T_s))
    job = Job(sc, base, n, ms, tuple(CHANNELS.index(c) for c in channels), decimate, batch, kernel,
              tuple(origins()))
    return job, d, runs


def study(scenario, design, metrics=tuple(METRICS), force_control: str = "PD",
          duration: float = 2.0, params: SimParams | None = None, traces=(), decimate: int = 1,
          client=None, threads: int | None = None, batch: int = 8, kernel: str = "batch",
          block: int | None = None, progress: Callable[[int, int], None] | None = None):
    """Run a design (a :class:`core.studies.designs.Design`, or a dict of grid axes) of the
    scenario; returns an ``xarray.Dataset`` (see the module docstring).

    metrics: names of :data:`METRICS`, functions ``f(result) -> float`` or
    :class:`Metric`; traces: channels to keep (variable ``traces``, dims ``(*design,
    channel, time)``), every ``decimate``-th sample; client: None (threads here, as
    many as ``threads``, default the CPUs this process may use), a
    ``dask.distributed.Client`` or a scheduler address ("tcp://host:8786"); batch:
    runs per kernel call; kernel: "batch" (:func:`core.studies.batch.advance_batch`) or
    "single" (:func:`core.physics.kernel.advance_scripted` per run), identical numbers; block:
    runs per task; progress(done, total) is called as blocks finish. Ctrl-C raises
    :class:`StudyInterrupted` whose ``.result`` is the Dataset of the finished runs.
    Bad input raises ValueError before anything runs.
    """
    import xarray  # noqa: F401  (before the runs: a missing package fails now, not after)

    job, d, runs = _prepare(scenario, design, force_control, duration, params, metrics, traces,
                            decimate, batch, kernel)
    try:
        col = _execute(job, runs, client, threads, block, progress)
    except StudyInterrupted as e:
        raise StudyInterrupted(to_dataset(job, d, e.result, client, interrupted=True)) from None
    return to_dataset(job, d, col, client)


def to_dataset(job: Job, d: Design, col: _Collected, client=None, interrupted: bool = False):
    """Label a study's numbers: an xarray.Dataset over the design's dimensions."""
    import xarray as xr

    shape, dims = d.shape, d.dims
    coords: dict = {}
    for name, values in d.axes.items():
        coords[name] = (name, np.asarray(values), _param_attrs(name))
    if d.samples:
        coords["run"] = ("run", np.arange(d.n_samples))
        for name, values in d.samples.items():
            coords[name] = ("run", np.asarray(values, float), _param_attrs(name))
    data: dict = {}
    for j, m in enumerate(job.metrics):
        data[m.name] = (dims, col.metrics[:, j].reshape(shape), {"units": m.units, "long_name": m.doc})
    data["fault"] = (dims, col.faults.reshape(shape), {
        "long_name": "divergence-guard fault code (core.physics.guard.FAULTS)",
        "meanings": "; ".join([f"{NOT_RUN}: not run (interrupted)"]
                              + [f"{k}: {v or 'none'}" for k, v in FAULTS.items()])})
    data["fault_step"] = (dims, col.fault_steps.reshape(shape), {"long_name": "control period of the fault"})
    data["done"] = (dims, col.done.reshape(shape), {"long_name": "the run finished (False: interrupted)"})
    if col.traces is not None:
        chans = [CHANNELS[i] for i in job.keep]
        n_out = col.traces.shape[-1]
        coords["channel"] = ("channel", np.array(chans))
        coords["time"] = ("time", np.arange(n_out) * job.decimate * job.base.T_s, {"units": "s"})
        data["traces"] = ((*dims, "channel", "time"), col.traces.reshape(*shape, len(chans), n_out),
                          {"long_name": "sampled channels (core.CHANNEL_DOC), NaN after a fault"})
    swept = {resolve_name(k) for k in d.names if k not in SWEEP_VARIABLES and k != "eta"}
    attrs = {"title": f"yanksim study: scenario {job.scenario.name}",
             "scenario": job.scenario.name, "force_control": job.base.controller.force_control,
             "duration_s": job.n * job.base.T_s, "design": d.kind, "n_runs": d.n_runs,
             "runs_done": int(col.done.sum()), "interrupted": int(interrupted),
             "engine": "local threads" if client is None else f"dask {_address(client)}",
             "kernel": job.kernel, "kernel_loads": json.dumps(col.workers, sort_keys=True),
             "sweep_variables": json.dumps({k: SWEEP_VARIABLES[k][1] for k in d.names
                                            if k in SWEEP_VARIABLES})}
    if d.seed is not None:
        attrs["seed"] = int(d.seed)
    for k, v in job.base.flat().items():
        if k not in swept:
            attrs[f"param.{k}"] = v
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _param_attrs(name: str) -> dict:
    if name in SWEEP_VARIABLES:
        return {"units": "1", "long_name": SWEEP_VARIABLES[name][1]}
    path = "controller.eta" if name == "eta" else resolve_name(name)
    return {"units": parameter_unit(path), "long_name": path}


def _address(client) -> str:
    if isinstance(client, str):
        return client
    try:
        return client.scheduler.address
    except AttributeError:
        return repr(client)


def save(ds, path) -> None:
    """Write a study's Dataset to netCDF-4 (``.nc``, via h5netcdf: HDF5 from PyPI wheels)."""
    ds.to_netcdf(path, engine="h5netcdf")


def load(path):
    """Read a study written by :func:`save` (fully into memory)."""
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


# -- the array result (the original core.sweep) ----------------------------------------
@dataclass
class SweepResult:
    """runs[i] is the dict of grid values of run i; data[i, c, k] is channel
    ``channels[c]`` of run i at sample k*decimate (NaN after a fault); faults[i] is its
    fault code (0: none, see core.physics.guard.FAULTS)."""

    runs: list[dict]
    channels: tuple[str, ...]
    t: np.ndarray
    data: np.ndarray
    faults: np.ndarray

    def channel(self, name: str) -> np.ndarray:
        """(runs, samples) array of one channel."""
        return self.data[:, self.channels.index(name), :]


def sweep(scenario, grid, force_control: str = "PD", duration: float = 1.0,
          params: SimParams | None = None, channels=CHANNELS, decimate: int = 1, *,
          client=None, threads: int | None = None, batch: int = 8, kernel: str = "batch",
          block: int | None = None, progress=None) -> SweepResult:
    """The runs of ``grid`` (a dict name -> values, Cartesian, or a Design) with their
    traces as arrays; the engine of :func:`study` (same runs, same numbers)."""
    job, d, runs = _prepare(scenario, grid, force_control, duration, params, (), channels,
                            decimate, batch, kernel)
    col = _execute(job, runs, client, threads, block, progress)
    n_out = (job.n + decimate - 1) // decimate
    data = col.traces if col.traces is not None else np.empty((len(runs), 0, n_out))
    t = np.arange(n_out) * decimate * job.base.T_s
    return SweepResult(runs, tuple(channels), t, data, col.faults)
