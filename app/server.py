"""`yanksim serve`: the runner thread, the viser server and the FastAPI app, one process.

Start-up order: warm the JIT (numba's first compile holds the GIL), build the runner,
then the servers; the runner and viser start and stop in FastAPI's lifespan, so Ctrl-C
and SIGTERM (which uvicorn turns into a graceful exit) stop everything.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import sys
import time
import webbrowser

import uvicorn

import core

from .api import create_app
from .runner import Runner

log = logging.getLogger("yanksim")
LOCAL = ("127.0.0.1", "localhost", "::1")


def warm_up() -> float:
    t = time.perf_counter()
    core.simulate("nail", duration=0.001)
    return time.perf_counter() - t


def build(scenario: str = "nail", force_control: str = "PD", host: str = "127.0.0.1",
          viser_port: int = 8080, params: core.SimParams | None = None):
    """(runner, viewer, app) wired together, not yet started."""
    from .viewer import Viewer

    runner = Runner(params, scenario=scenario, force_control=force_control)
    viewer = Viewer(runner, host=host, port=viser_port)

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

    app = create_app(runner, viser_port=viewer.port, lifespan=lifespan)
    return runner, viewer, app


def host_warning(host: str) -> str | None:
    """The warning printed when a server would listen beyond this machine."""
    if host in LOCAL:
        return None
    return (f"WARNING: listening on {host}: anyone who can reach this host can drive the simulator "
            "(there is no authentication). Use the default 127.0.0.1 unless you mean it.")


def serve(host: str = "127.0.0.1", port: int = 8000, viser_port: int = 8080, scenario: str = "nail",
          force_control: str = "PD", open_browser: bool = False) -> int:
    core.get_scenario(scenario)
    # The runner's wake-up needs the GIL; hand it over every 1 ms instead of 5 ms so a
    # burst of Python work elsewhere (a client connecting) cannot hold the runner back.
    sys.setswitchinterval(0.001)
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s: %(message)s")
    warning = host_warning(host)
    if warning:
        print(warning, flush=True)
    print(f"yanksim: compiling the kernel ... {warm_up():.1f} s", flush=True)
    runner, viewer, app = build(scenario, force_control, host, viser_port)
    url = f"http://{'127.0.0.1' if host in ('0.0.0.0', '::') else host}:{port}/"
    print(f"yanksim: open {url}   (3D viewer on port {viewer.port}, API docs at {url}docs)", flush=True)
    config = uvicorn.Config(app, host=host, port=port, log_level="warning", lifespan="on",
                            timeout_graceful_shutdown=1)
    server = uvicorn.Server(config)
    if open_browser:
        webbrowser.open(url)
    try:
        server.run()
    except KeyboardInterrupt:  # uvicorn re-raises Ctrl-C after its graceful shutdown
        pass
    finally:
        viewer.stop()
        runner.stop()
    print("yanksim: stopped", flush=True)
    return 0
