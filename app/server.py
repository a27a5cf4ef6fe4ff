"""`yanksim serve`: the runner thread, the viser server and the FastAPI app, one process.

Start-up order: warm the JIT (numba's first compile holds the GIL), build the runner,
then the servers; the runner and viser start and stop in FastAPI's lifespan, so Ctrl-C
and SIGTERM (which uvicorn turns into a graceful exit) stop everything within ~2 s,
even with a websocket client that never reads.

Both ports answer only the host names the server was started for (:mod:`app.web.hosts`)
and limit their connections (:mod:`app.web.connections`).
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import logging
import signal
import sys
import time
import webbrowser

import uvicorn

import core

from .live.runner import Runner
from .web.api import create_app
from .web.connections import HEAD_TIMEOUT_S, MAX_HTTP_CONNECTIONS, guarded_h11, raise_descriptor_limit
from .web.feel import FEEL_MAX_MESSAGE, FEEL_PING_S
from .web.hosts import ANY_INTERFACE, LOOPBACK, HostPolicy
from .web.starting import StartingPage

log = logging.getLogger("yanksim")


def return_freed_memory_to_the_os() -> bool:
    """Keep blocks over 8 MB out of glibc's heap. glibc raises its mmap threshold each time
    a large block is freed, so later recordings and exports (tens of MB) come from the
    heap, whose pages stay with the process after use: after a few exports the server
    kept ~1 GB. With the threshold fixed they are mapped on their own and returned when
    freed. (Not lower: the charts copy ~5 MB 25 times a second, and a fresh mapping
    each time costs its page faults.) False where there is no glibc."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return False
    m_mmap_threshold = -3  # mallopt parameter number, from glibc's malloc.h
    return libc.mallopt(m_mmap_threshold, 8 << 20) == 1


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernel; returns the seconds it took."""
    t = time.perf_counter()
    core.simulate("nail", duration=0.001)
    return time.perf_counter() - t


def build(scenario: str = "nail", force_control: str = "PD", host: str = "127.0.0.1",
          viser_port: int = 8080, params: core.SimParams | None = None, port: int = 8000,
          allow_hosts: tuple[str, ...] = ()):
    """(runner, viewer, app) wired together, not yet started. Both servers answer the
    host names of ``host`` and ``allow_hosts``, and pages from ``port`` and viser's port."""
    from .gui.viewer import Viewer

    policy = HostPolicy(host, allow_hosts)
    runner = Runner(params, scenario=scenario, force_control=force_control)
    viewer = Viewer(runner, host=host, port=viser_port, policy=policy)
    policy.ports.update({port, viewer.port})

    @contextlib.asynccontextmanager
    async def lifespan(app):
        # The first request would import anyio's thread-pool backend and streams, holding
        # the GIL for ~60 ms: do it now, before the runner has a deadline to keep.
        import anyio.streams.memory  # noqa: F401
        import anyio.streams.stapled  # noqa: F401
        import anyio.to_thread

        await anyio.to_thread.run_sync(lambda: None)
        # A full (generation 2) garbage collection walks every object of the process:
        # with numba, viser and FastAPI loaded that held the GIL for ~110 ms. Everything
        # alive now lives as long as the server: freeze it out of the collector's sight.
        gc.collect()
        gc.freeze()
        runner.start()
        viewer.start()
        try:
            yield
        finally:
            viewer.stop()
            runner.stop()

    app = create_app(runner, viser_port=viewer.port, lifespan=lifespan, policy=policy)
    return runner, viewer, app


def host_warning(host: str) -> str | None:
    """The warning printed when a server would listen beyond this machine."""
    if host in LOOPBACK:
        return None
    extra = (" Requests must name this machine by a loopback name or an --allow-host NAME."
             if host in ANY_INTERFACE else "")
    return (f"WARNING: listening on {host}: anyone who can reach this host can drive the simulator "
            f"(there is no authentication). Use the default 127.0.0.1 unless you mean it.{extra}")


def serve(host: str = "127.0.0.1", port: int = 8000, viser_port: int = 8080, scenario: str = "nail",
          force_control: str = "PD", open_browser: bool = False, allow_hosts: tuple[str, ...] = (),
          max_connections: int = MAX_HTTP_CONNECTIONS, head_timeout_s: float = HEAD_TIMEOUT_S,
          architecture: str | None = None) -> int:
    """Run the live simulator until Ctrl-C or SIGTERM; returns the exit code. ``architecture``:
    the one the run starts with (a built-in or a controller plugin already loaded)."""
    core.get_scenario(scenario)
    params = core.SimParams().replace(architecture=architecture) if architecture else None
    raise_descriptor_limit()  # idle sockets are capped, but a low soft limit helps no one
    return_freed_memory_to_the_os()
    # The runner's wake-up needs the GIL; hand it over every 1 ms instead of 5 ms so a
    # burst of Python work elsewhere (a client connecting) cannot hold the runner back.
    sys.setswitchinterval(0.001)
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s: %(message)s")
    warning = host_warning(host)
    if warning:
        print(warning, flush=True)
    url = f"http://{'127.0.0.1' if host in ANY_INTERFACE else host}:{port}/"
    # a browser opened now gets a page that says what is happening (app.web.starting)
    starting = StartingPage(host, port, tuple(allow_hosts))
    try:
        print(f"yanksim: compiling the simulator (numba: 10-30 s on a first start, a few seconds from "
              f"its cache later); {url} already says so ...", flush=True)
        print(f"yanksim: simulator ready in {warm_up():.1f} s; starting the 3D viewer and the web "
              "server ...", flush=True)
        starting.phase = "starting the 3D viewer and the web server"
        runner, viewer, app = build(scenario, force_control, host, viser_port, params=params, port=port,
                                    allow_hosts=tuple(allow_hosts))
    finally:
        starting.close()
    print(f"yanksim: open {url}   (3D viewer on port {viewer.port}, API docs at {url}docs)", flush=True)
    # The app's only websocket is the feel feed (viser serves its own port): its messages
    # are refused above FEEL_MAX_MESSAGE bytes as they arrive (close 1009), before
    # anything is buffered or decoded, and a client that stops answering pings (one that
    # never reads) is dropped within FEEL_PING_S x 2, freeing its slot.
    config = uvicorn.Config(app, host=host, port=port, log_level="warning", lifespan="on",
                            http=guarded_h11(head_timeout_s, max_connections),
                            ws_max_size=FEEL_MAX_MESSAGE,
                            ws_ping_interval=FEEL_PING_S, ws_ping_timeout=FEEL_PING_S,
                            timeout_graceful_shutdown=1)
    server = uvicorn.Server(config)
    if open_browser:
        webbrowser.open(url)
    # uvicorn shuts down gracefully on SIGTERM, then raises the signal again for the
    # handler that was there before it: make that one end the run like Ctrl-C does, so
    # the runner and viser are stopped below and the exit status is 0.
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        server.run()
    except (KeyboardInterrupt, _Terminated):  # uvicorn re-raises the signal after its shutdown
        pass
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one cannot cut the clean-up
        viewer.stop()
        runner.stop()
        signal.signal(signal.SIGTERM, previous)
    print("yanksim: stopped", flush=True)
    return 0


class _Terminated(Exception):
    """SIGTERM arrived: the server ends as on Ctrl-C (exit status 0)."""


def _terminated(signum, frame):
    raise _Terminated()
