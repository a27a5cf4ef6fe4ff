"""`yanksim sweep`: a parameter study from the command line, here or on a Dask cluster.

    yanksim sweep --scenario wall --grid w2=0,5,20 --grid wall_stiffness_Npm=1e3:1e6:log:13 \\
        --metric settling --scheduler tcp://HOST:8786 --out study.nc

Axes (``--grid``, Cartesian): ``NAME=v1,v2,...`` (numbers or words, e.g.
``force_control=P,PD``), ``NAME=lo:hi:N`` (N evenly spaced) or ``NAME=lo:hi:log:N`` (N
evenly spaced in log10). Sampled parameters (``--sample NAME=lo:hi`` or
``NAME=lo:hi:log``) make ``--runs`` points of a Latin hypercube (``--design lhs``) or
of independent uniform draws (``--design random``), seeded by ``--seed``, at every
grid cell. The output (``--out FILE.nc``) is core.study's xarray Dataset as netCDF-4.

A progress bar shows runs done, runs/s and the time left. Ctrl-C stops: the runs that
finished are written (the others NaN, ``done`` = 0, ``fault`` = -1) and the exit code is
130. Bad arguments exit with 2 and a message naming the value and the rule.
"""

from __future__ import annotations

import math
import os
import shlex
import signal
import sys

import numpy as np

MAX_AXIS_POINTS = 100_000  # values of one lo:hi:N axis (a study runs at most 1e6 anyway)
_AXIS_RULE = "must be NAME=v1,v2,... or NAME=lo:hi:N or NAME=lo:hi:log:N"
_RANGE_RULE = "must be NAME=lo:hi or NAME=lo:hi:log"


def _number(text: str, where: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{where}: {what}={text!r} must be a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{where}: {what}={text!r} must be finite")
    return v


def _value(text: str, integer: bool):
    try:
        v = float(text)
    except ValueError:
        return text  # a choice, e.g. force_control=P
    if integer and v.is_integer():
        return int(v)
    return v


def _is_int_param(name: str) -> bool:
    import core
    from core.params import resolve_name
    from core.studies.sweep import SWEEP_VARIABLES

    if name in SWEEP_VARIABLES:
        return False
    try:
        return isinstance(core.SimParams().flat().get(resolve_name(name)), int)
    except ValueError:
        return False  # an unknown name: core.study names it


def parse_axis(item: str) -> tuple[str, list]:
    """``--grid`` text to (name, values); ValueError naming the item and the rule."""
    from core.studies import designs

    name, sep, spec = item.partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep or not name or not spec:
        raise ValueError(f"--grid {item!r}: {_AXIS_RULE}")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) == 3:
            lo, hi, n, log = parts[0], parts[1], parts[2], False
        elif len(parts) == 4 and parts[2] == "log":
            lo, hi, n, log = parts[0], parts[1], parts[3], True
        else:
            raise ValueError(f"--grid {item!r}: {_AXIS_RULE}")
        lo_v = _number(lo, f"--grid {item!r}", "lo")
        hi_v = _number(hi, f"--grid {item!r}", "hi")
        if not n.isdigit() or not 1 <= int(n) <= MAX_AXIS_POINTS:
            raise ValueError(f"--grid {item!r}: N={n!r} must be an integer in [1, {MAX_AXIS_POINTS}]")
        try:
            if int(n) == 1:
                values = [lo_v]
            else:
                values = (designs.log_range if log else designs.lin_range)(lo_v, hi_v, int(n))
        except ValueError as e:
            raise ValueError(f"--grid {item!r}: {e}") from None
    else:
        texts = [t.strip() for t in spec.split(",")]
        if any(not t for t in texts):
            raise ValueError(f"--grid {item!r}: empty value; {_AXIS_RULE}")
        integer = _is_int_param(name)
        values = [_value(t, integer) for t in texts]
        if len(set(values)) != len(values):
            raise ValueError(f"--grid {item!r}: values must be distinct")
    return name, values


def parse_range(item: str):
    """``--sample`` text to (name, core.studies.designs.Range)."""
    from core.studies.designs import Range

    name, sep, spec = item.partition("=")
    name = name.strip()
    parts = spec.strip().split(":")
    if not sep or not name or len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
        raise ValueError(f"--sample {item!r}: {_RANGE_RULE}")
    lo = _number(parts[0], f"--sample {item!r}", "lo")
    hi = _number(parts[1], f"--sample {item!r}", "hi")
    try:
        return name, Range(lo, hi, log=len(parts) == 3)
    except ValueError as e:
        raise ValueError(f"--sample {item!r}: {e}") from None


def build_design(a):
    """The core.studies.designs.Design the arguments describe."""
    from core.studies import designs

    axes: dict = {}
    for item in a.grid or []:
        name, values = parse_axis(item)
        if name in axes:
            raise ValueError(f"--grid {item!r}: {name} is already an axis")
        axes[name] = values
    ranges: dict = {}
    for item in a.sample or []:
        name, r = parse_range(item)
        if name in ranges or name in axes:
            raise ValueError(f"--sample {item!r}: {name} is already in the design")
        ranges[name] = r
    if not axes and not ranges:
        raise ValueError("give at least one --grid NAME=... or --sample NAME=lo:hi")
    if a.runs is not None and not ranges:
        raise ValueError(f"--runs {a.runs}: only with --sample (a grid has as many runs as cells)")
    from core.studies.sweep import _MAX_RUNS

    if a.runs is not None and not 1 <= a.runs <= _MAX_RUNS:
        raise ValueError(f"--runs {a.runs}: must be an integer in [1, {_MAX_RUNS}]")
    cells = math.prod(len(v) for v in axes.values())
    total = cells * ((100 if a.runs is None else a.runs) if ranges else 1)
    if total > _MAX_RUNS:  # counted before the design is built (a 1e9-point grid is 8 GB itself)
        sizes = " x ".join([str(len(v)) for v in axes.values()] + ([str(100 if a.runs is None else a.runs)]
                                                                    if ranges else []))
        raise ValueError(f"the design has {sizes} = {total} runs; a study runs at most {_MAX_RUNS}")
    d = designs.grid(axes)
    if ranges:
        n = 100 if a.runs is None else a.runs
        sampler = designs.lhs if a.design == "lhs" else designs.random
        d = d * sampler(ranges, n, seed=a.seed)
    return d


def add_parser(sub) -> None:
    """Add the ``sweep`` subcommand to yanksim's subparsers."""
    import core
    from core.studies.sweep import METRICS, SWEEP_VARIABLES

    p = sub.add_parser("sweep", help="a parameter study (grid, random or LHS) here or on a Dask cluster",
                       description=__doc__, formatter_class=_raw())
    p.add_argument("--scenario", default="wall", choices=list(core.SCENARIOS))
    from .options import add_plugin_option

    add_plugin_option(p)  # runs on this machine's threads see it (a Dask cluster's workers do not)
    p.add_argument("--force-control", default="PD", choices=["P", "PD"],
                   help="mode of every run unless an axis sets force_control")
    p.add_argument("--duration", type=float, default=2.0, help="seconds of simulated time per run")
    p.add_argument("--grid", action="append", metavar="NAME=VALUES",
                   help="a Cartesian axis: v1,v2,... | lo:hi:N | lo:hi:log:N (repeatable); NAME is a "
                        f"parameter (SimParams().flat()) or {', '.join(SWEEP_VARIABLES)}")
    p.add_argument("--sample", action="append", metavar="NAME=lo:hi[:log]",
                   help="a sampled parameter (repeatable); see --design, --runs, --seed")
    p.add_argument("--design", default="lhs", choices=["lhs", "random"], help="sampler of --sample")
    p.add_argument("--runs", type=int, help="points of the sample (default 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampler")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed parameter for every run")
    p.add_argument("--metric", action="append", metavar="NAME",
                   help=f"metric to compute (repeatable; default all): {', '.join(METRICS)}")
    p.add_argument("--traces", metavar="CH,CH", help="also keep these channels' traces")
    p.add_argument("--decimate", type=int, default=10, help="keep every N-th sample of the traces")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786 "
                   "(default: threads on this machine)")
    p.add_argument("--threads", type=int, help="threads on this machine (default: every CPU)")
    p.add_argument("--batch", type=int, default=8, help="runs per kernel call")
    p.add_argument("--out", metavar="FILE.nc", help="write the Dataset (netCDF-4)")
    p.add_argument("--progress", default="auto", choices=["auto", "on", "off"],
                   help="progress bar on stderr (auto: when it is a terminal)")
    p.set_defaults(fn=run)


def _raw():
    import argparse

    return argparse.RawDescriptionHelpFormatter


class _Bar:
    """tqdm progress bar fed by core.study's progress(done, total) callback."""

    def __init__(self, total: int, mode: str):
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="run", desc="sweep", file=sys.stderr, dynamic_ncols=True,
                        disable=None if mode == "auto" else mode == "off", smoothing=0.1)

    def __call__(self, done: int, total: int) -> None:
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        self.bar.close()


def run(a) -> int:
    """Run the study the arguments describe; 0 on success, 130 if interrupted."""
    import core
    from core.studies.sweep import METRICS, StudyInterrupted, save

    from .options import check_out_path, parse_sets

    if a.out and not a.out.endswith(".nc"):
        raise ValueError(f"--out {a.out!r}: must end in .nc (netCDF-4)")
    if a.out:
        check_out_path("--out", a.out)  # before the study, not after it
    if a.threads is not None and a.scheduler:
        raise ValueError(f"--threads {a.threads}: only without --scheduler (a worker's own "
                         "--nthreads sets its threads)")
    for flag, v, lo, hi in (("--threads", a.threads, 1, 1024), ("--batch", a.batch, 1, 1024),
                            ("--decimate", a.decimate, 1, 10**9)):
        if v is not None and not lo <= v <= hi:
            raise ValueError(f"{flag} {v}: must be an integer in [{lo}, {hi}]")
    if not (math.isfinite(a.duration) and 0 < a.duration <= 3600):
        raise ValueError(f"--duration {a.duration:g}: must be a number of seconds in (0, 3600]")
    d = build_design(a)
    base = core.SimParams().replace(**parse_sets(a.set)) if a.set else None
    traces = tuple(t.strip() for t in a.traces.split(",")) if a.traces else ()
    check_memory(d.n_runs, a.duration, (base or core.SimParams()).T_s, len(traces), a.decimate,
                 a.batch, None if a.scheduler else (a.threads or os.cpu_count() or 1))
    metrics = tuple(a.metric) if a.metric else tuple(METRICS)
    bar = _Bar(d.n_runs, a.progress)
    interrupted = False
    try:
        ds = core.study(a.scenario, d, metrics=metrics, force_control=a.force_control,
                        duration=a.duration, params=base, traces=traces, decimate=a.decimate,
                        client=a.scheduler, threads=a.threads, batch=a.batch, progress=bar)
    except StudyInterrupted as e:
        ds, interrupted = e.result, True
    finally:
        bar.close()
    ds.attrs["command"] = command(a)
    if a.out:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C cannot cut the file
        try:
            save(ds, a.out)
        finally:
            signal.signal(signal.SIGINT, previous)
    _print_summary(ds, a.out, interrupted)
    return 130 if interrupted else 0


def available_bytes() -> int | None:
    """Memory the system can give without swapping (Linux: MemAvailable), None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def check_memory(runs: int, duration: float, T_s: float, traces: int, decimate: int, batch: int,
                 threads: int | None, available: int | None = None) -> int:
    """Refuse a study whose arrays cannot fit, before it starts: every local worker
    thread holds one block of full-rate samples (at least one run: steps x channels x 8
    bytes; core.sweep), and the traces of every run are collected here (runs x traces x
    steps/decimate x 8 bytes, twice while they are gathered). ``threads`` None: the runs
    go to a cluster, only the traces count here. Returns the bytes counted."""
    from core.records import N_CHANNELS
    from core.studies.sweep import _BLOCK_BYTES

    steps = int(round(duration / T_s))
    run_bytes = steps * N_CHANNELS * 8
    lanes = max(1, min(batch, _BLOCK_BYTES // max(1, run_bytes)))
    workers = (threads or 0) * lanes * run_bytes
    kept = 2 * runs * traces * -(-steps // decimate) * 8
    need = workers + kept
    available = available_bytes() if available is None else available
    if available is not None and need > 0.8 * available:
        parts = []
        if workers:
            parts.append(f"{threads} threads x {lanes} runs x {steps} steps x {N_CHANNELS} channels "
                         f"x 8 B = {workers / 2**30:.2f} GiB of samples")
        if kept:
            parts.append(f"{runs} runs x {traces} traces x {-(-steps // decimate)} samples x 8 B x 2 = "
                         f"{kept / 2**30:.2f} GiB of traces")
        raise ValueError(f"the study needs {' + '.join(parts)}, more than 80 % of the "
                         f"{available / 2**30:.2f} GiB of memory available; shorten --duration, "
                         "use fewer --threads, fewer runs or traces, or a larger --decimate")
    return need


def command(a) -> str:
    """The command line that makes this study (canonical order; --out, --progress and
    where it ran left out: they do not change a number)."""
    parts = ["yanksim", "sweep", "--scenario", a.scenario, "--force-control", a.force_control,
             "--duration", f"{a.duration:g}"]
    for flag, items in (("--grid", a.grid), ("--sample", a.sample), ("--set", a.set), ("--metric", a.metric)):
        for item in items or []:
            parts += [flag, item]
    if a.sample:
        runs = 100 if a.runs is None else a.runs
        parts += ["--design", a.design, "--runs", str(runs), "--seed", str(a.seed)]
    if a.traces:
        parts += ["--traces", a.traces, "--decimate", str(a.decimate)]
    return shlex.join(parts)


def _print_summary(ds, out, interrupted: bool) -> None:
    done = int(ds.done.sum())
    faults = int((ds.fault > 0).sum())
    print(f"{ds.attrs['scenario']}: {done} of {ds.attrs['n_runs']} runs done"
          f"{' (interrupted)' if interrupted else ''}, {faults} faulted; dims "
          + ", ".join(f"{k}={v}" for k, v in ds.sizes.items() if k not in ("channel", "time")))
    names = [k for k in ds.data_vars if k not in ("fault", "fault_step", "done", "traces")]
    if names:
        print(f"{'metric':>16} {'unit':>5} {'min':>10} {'median':>10} {'max':>10} {'NaN':>5}")
    for k in names:
        v = ds[k].values.ravel()
        ok = v[np.isfinite(v)]
        stats = [f"{x:10.4g}" for x in (ok.min(), np.median(ok), ok.max())] if ok.size else ["       nan"] * 3
        print(f"{k:>16} {ds[k].attrs.get('units', ''):>5} {' '.join(stats)} {v.size - ok.size:>5}")
    if out:
        print(f"written: {out}")
