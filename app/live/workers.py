"""Worker processes of the live app: the transparency tab's computations.

The computing happens in two worker processes (:class:`TransparencyWorker`; a thread
would take the GIL from the runner for a linearisation's Python loops: measured, the
runner's real-time factor fell to 0.89 on a loaded machine), one for the Bode chart and
the marker, one for the atlas curve (the slow part, ~0.2 s of CPU a point, which would
otherwise hold up the next chart), each with the latest-request-wins rule: requests
waiting when one ends are dropped but the newest, and a curve is abandoned as soon as a
newer request waits. The runner thread and viser's event loop never wait for it: the
panel's refresh (the viewer's frame thread) sends the parameters down a pipe and draws
the newest result the receiving threads have put down. For each request: the Bode chart
(one linearisation, ~25 ms of CPU) then the critical delay at the current stiffness (the
atlas marker: :func:`core.analysis.zwidth.critical_delay` itself, ~0.2 s of CPU: the crossing
search about half, the root counts that verify it and the linearisation the rest) in one
lane; the curve point by point in the other, which is told to drop its curve when the
request is made and handed the request only when the marker is back, so that the marker
has the worker's share of the cores to itself, and which leaves the marker's stiffness
to the marker. A new request also abandons a marker or curve point still in progress for
an older one (a signal; a Bode chart runs to its end, so a drag draws them). On a busy
machine the marker's delay is that CPU time stretched: where the kernel shares the cores
between sessions (Linux's autogroup), the niced worker gets what the server's session
has left after the runner. tools/measure_live_transparency.py measures the delays and
the worker's CPU (docs/performance/live.md, from docs/measurements/live_transparency*.json).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import multiprocessing as mp
import os
import signal
import threading
import time
from dataclasses import dataclass

import numpy as np

log = logging.getLogger("yanksim.workers")
FREQUENCIES_HZ = np.geomspace(0.5, 1000.0, 120)
ATLAS_STIFFNESSES = (1e2, 1e3, 1e4, 3e4, 1e5, 3e5, 1e6)
_HOLD = "hold"  # to the curve lane: abandon the curve in progress, the next job follows
NICE = 5  # the workers' priority below the server's (0): 10 starved them on a loaded machine


def environment_for(params, scenario_environment: str):
    """The linear environment the slave meets in a scenario: core.analysis.transparency's
    environment_of (the one mapping: wall, spring, the nail's contact, Hunt-Crossley and
    contact plugins linearised under the operator robot's push), or free space for a
    contact with no operating point to linearise at (one the push never reaches)."""
    from core.analysis.transparency import Environment, environment_of

    try:
        return environment_of(params, scenario_environment)
    except ValueError:
        return Environment("free")


@dataclass(frozen=True)
class Bode:
    """One computed Bode chart: for ``request`` (a counter), the Transparency result, the
    seconds from the request to its end, the frequencies absolutely stable (Llewellyn) and
    the CPU seconds the worker spent on it."""

    request: int
    result: object
    latency_s: float
    stable: int
    cpu_s: float = math.nan


@dataclass(frozen=True)
class Atlas:
    """The atlas of one request: stiffness of the marker, its delay, the critical delay at
    it (s; NaN unverified), the curve's points so far [(k, critical delay)], the seconds
    from the request to the marker and the CPU seconds the worker spent on the request
    up to the marker (the Bode chart's included)."""

    request: int
    k_Npm: float
    delay_s: float
    critical_s: float
    curve: tuple
    marker_latency_s: float
    marker_cpu_s: float = math.nan


def critical_at(params, env, k_Npm: float) -> float:
    """The linear critical one-way delay [s] of ``params`` (its architecture, force control
    and filter) on a wall of stiffness ``k_Npm``: :func:`core.analysis.zwidth.critical_delay` itself,
    with the damping of ``env`` (an Environment; the params' wall damping for a spring or
    free space). 0: unstable without delay, inf: stable for every delay, NaN: unverified
    (never a guess)."""
    from core.analysis import zwidth

    d_env = env.damping_Nspm if env.kind == "wall" else params.environment.wall_damping_Nspm
    return zwidth.critical_delay(params, params.channel.architecture, params.controller.force_control,
                                 1.0, k_Npm, d_env)["delay_s"]


def _with_marker(points: tuple, atlas: Atlas) -> tuple:
    """The curve's points with the marker's own (k, critical delay) when k is one of the
    curve's stiffnesses (the curve lane leaves that one to the marker), sorted by k."""
    if atlas.k_Npm in ATLAS_STIFFNESSES and all(k != atlas.k_Npm for k, _ in points):
        points = (*points, (atlas.k_Npm, atlas.critical_s))
    return tuple(sorted(points))


class _Abandoned(BaseException):
    """Raised in a worker by :data:`ABANDON` while it computes what a newer request made
    stale (a BaseException: no ``except Exception`` on the way swallows it)."""


ABANDON = getattr(signal, "SIGUSR1", None)  # the panel's "a newer request waits" to a worker
_abandonable = [False]  # set only around a computation: never while a message is in transit
_announced = [False]  # this worker has told the panel it may signal


def _abandon(signum, frame) -> None:
    if _abandonable[0]:
        _abandonable[0] = False
        raise _Abandoned


@contextlib.contextmanager
def _may_abandon(conn):
    """The block may be cut short by :data:`ABANDON` (raising :class:`_Abandoned`). After
    the first such block has run to its end (numba has compiled what it needs: a compile
    is never cut short) the worker tells the panel, through ``conn``, that it may signal."""
    _abandonable[0] = True
    try:
        yield
    finally:
        _abandonable[0] = False
    if not _announced[0] and ABANDON is not None:
        _announced[0] = True
        conn.send(("ready", None))


def _compute(conn, lane, req, t0, params, env, k) -> None:
    """One request's stages in one lane, each sent back as soon as it is done; it stops as
    soon as a newer request waits in ``conn``, and a marker or a curve point in progress
    is abandoned when the panel signals :data:`ABANDON` (a Bode chart never is: during a
    drag each one is drawn). Lane "fast": the Bode chart, then the critical delay at the
    current stiffness (the marker); lane "curve": the atlas curve, point by point, but for
    the marker's stiffness (the marker brings that point)."""
    from core.analysis.transparency import transparency

    delay = round(params.channel.delay_s / params.T_s) * params.T_s
    if lane == "fast":
        c0 = time.process_time()
        tr = transparency(params, FREQUENCIES_HZ, env)
        conn.send(("bode", Bode(req, tr, time.monotonic() - t0, int(np.sum(tr.llewellyn)),
                                time.process_time() - c0)))
        if conn.poll():
            return
        with _may_abandon(conn):
            crit = critical_at(params, env, k)
        conn.send(("marker", Atlas(req, k, delay, crit, (), time.monotonic() - t0, time.process_time() - c0)))
        return
    curve = []
    for kk in ATLAS_STIFFNESSES:
        if kk == k:
            continue
        if conn.poll():
            return
        with _may_abandon(conn):
            crit = critical_at(params, env, kk)
        curve.append((kk, crit))
        conn.send(("curve", (req, tuple(curve))))


def _serve(conn, lane: str, plugins: tuple = ()) -> None:
    """A worker process: load the server's ``plugins`` (core.plugins.origins() of the
    server, so a plugin architecture linearises here too), then take the newest request,
    compute its lane, repeat; exit when the panel's end of the pipe closes or sends None."""
    with contextlib.suppress(OSError):
        os.nice(NICE)  # the runner's real-time work goes first when the cores are busy
    if plugins:
        from core import plugins as registry

        try:
            registry.load_all(plugins)
        except Exception as e:  # every request would fail: say why each time
            failed = repr(e)
            while True:
                try:
                    job = conn.recv()
                except (EOFError, OSError):
                    return
                if job is None:
                    return
                if job != _HOLD:
                    with contextlib.suppress(Exception):
                        conn.send(("error", f"loading the plugins failed: {failed}"))
    if ABANDON is not None:  # the panel signals only once told (before, it would kill)
        signal.signal(ABANDON, _abandon)
    while True:
        try:
            job = conn.recv()
            while conn.poll():  # latest request wins
                job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        if job == _HOLD:  # a newer request is on its way: drop the one in hand, wait
            continue
        try:
            _compute(conn, lane, *job)
        except _Abandoned:  # a newer request (or a hold) is in the pipe
            continue
        except (EOFError, OSError, BrokenPipeError):
            return
        except Exception as e:  # report and wait for the next request
            with contextlib.suppress(Exception):
                conn.send(("error", repr(e)))


class TransparencyWorker:
    """Computes in two worker processes (no share of the runner's GIL), one for the Bode
    chart and the marker, one for the slow atlas curve, so a curve in progress never
    delays the next chart; :meth:`submit` never blocks and the newest request wins.
    Threads receive the results. The curve lane is told to drop its curve at once and
    is handed the request only when its marker has come back (or failed), so the two
    never compete for a core while the user waits for the marker; a marker or curve point
    in progress for an older request is abandoned then and there (:data:`ABANDON`, sent
    once the lane has said it may be: after its first marker or point)."""

    def __init__(self):
        from core import plugins

        ctx = mp.get_context("spawn")  # a fresh interpreter: the server's threads are not forked
        sources = tuple(plugins.origins())  # the plugins loaded here, loaded there too
        self._lock = threading.Lock()
        self._requests = 0
        self.bode: Bode | None = None
        self.atlas: Atlas | None = None
        self._curve: tuple = (0, ())
        self._pending = None  # the newest request the curve lane has not been handed
        self._ready = [False, False]  # a lane's process may be sent ABANDON
        self.errors = 0
        self._lanes = []
        for lane in ("fast", "curve"):
            conn, child = ctx.Pipe()
            proc = ctx.Process(target=_serve, args=(child, lane, sources),
                               name=f"yanksim-transparency-{lane}",
                               daemon=True)
            proc.start()
            child.close()
            rx = threading.Thread(target=self._receive, args=(conn, lane),
                                  name=f"yanksim-transparency-{lane}-rx", daemon=True)
            rx.start()
            self._lanes.append((conn, proc))

    def submit(self, params, environment, k_Npm: float) -> int:
        """Ask for the charts of ``params`` (a SimParams) closed by ``environment``, the atlas
        marker at stiffness ``k_Npm``; returns the request's number."""
        with self._lock:
            self._requests += 1
            job = (self._requests, time.monotonic(), params, environment, float(k_Npm))
            self._send("fast", job)
            self._send("curve", _HOLD)
            self._pending = job
            for (_, proc), ready in zip(self._lanes, self._ready, strict=True):
                # what they compute for older requests is stale (is_alive: never a reused pid)
                if ready and ABANDON is not None and proc.is_alive():
                    with contextlib.suppress(OSError):
                        os.kill(proc.pid, ABANDON)
            return self._requests

    def _send(self, lane: str, message) -> None:
        """Send to a lane's process (under the lock: two threads send)."""
        conn = self._lanes[("fast", "curve").index(lane)][0]
        try:
            conn.send(message)
        except (OSError, ValueError):
            self.errors += 1

    def _hand_curve(self, request: int | None) -> None:
        """Hand the curve lane the pending request if it is ``request`` (None: whichever)."""
        job = self._pending
        if job is not None and (request is None or job[0] == request):
            self._pending = None
            self._send("curve", job)

    def _receive(self, conn, lane: str) -> None:
        while True:
            try:
                kind, value = conn.recv()
            except (EOFError, OSError, TypeError, ValueError):
                with self._lock:  # the process is gone: its pid may be another's soon
                    self._ready[("fast", "curve").index(lane)] = False
                return
            with self._lock:
                if kind == "ready":
                    self._ready[("fast", "curve").index(lane)] = True
                elif kind == "bode":
                    self.bode = value
                elif kind == "marker":
                    c = self._curve
                    self.atlas = dataclasses.replace(
                        value, curve=_with_marker(c[1] if c[0] == value.request else (), value))
                    self._hand_curve(value.request)
                elif kind == "curve":
                    self._curve = value
                    a = self.atlas
                    if a is not None and a.request == value[0]:
                        self.atlas = dataclasses.replace(a, curve=_with_marker(value[1], a))
                else:
                    self.errors += 1
                    log.warning("transparency computation failed: %s", value)
                    if lane == "fast":  # no marker will come: the curve need not wait for it
                        self._hand_curve(None)

    def stop(self) -> None:
        """End the worker processes (within ~2 s)."""
        for conn, _ in self._lanes:
            with self._lock:
                try:
                    conn.send(None)
                except (OSError, ValueError):
                    pass
        for conn, proc in self._lanes:
            proc.join(2.0)
            if proc.is_alive():
                proc.terminate()
                proc.join(1.0)
            conn.close()
