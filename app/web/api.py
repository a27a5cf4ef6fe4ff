"""The HTTP API (FastAPI, OpenAPI at /docs) and the landing page: one app composed of
its routers.

- :mod:`app.web.http_guard`: what a request must be before any handler sees it.
- :mod:`app.web.schemas`: the models in and out, and the 422s.
- :mod:`app.web.pages`: the landing page, static files, the offline docs.
- :mod:`app.web.control`: the live run's reads and commands.
- :mod:`app.web.recordings`: the streamed downloads.
- :mod:`app.web.feel`: the ``/ws/feel`` websocket.
"""

from __future__ import annotations

import logging

from fastapi import FastAPI
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from .. import __version__
from ..live.runner import Runner
from ..live.stats import RateLimitedLog
from . import control, pages, recordings
from .feel import add_feel_route
from .hosts import HostPolicy
from .http_guard import RequestGuard
from .schemas import validation_detail

log = logging.getLogger("yanksim.api")


def create_app(runner: Runner, viser_port: int | None = None, lifespan=None,
               policy: HostPolicy | None = None) -> FastAPI:
    """The FastAPI app for ``runner``: the API, the landing page and offline docs.
    ``policy``: the hosts and origins answered (default: loopback names, any port)."""
    app = FastAPI(title="yanksim", version=__version__, lifespan=lifespan, docs_url=None, redoc_url=None,
                  redirect_slashes=False,
                  description="Live bilateral-teleoperation simulator (PD force control with yank). "
                              "SI units throughout. Every write goes through the same command path as "
                              "the GUI; refused input is a 422 naming the field, the value and the "
                              "rule, and changes nothing.")
    app.add_middleware(RequestGuard, policy=policy or HostPolicy())  # (websockets: see add_feel_route)
    failures = RateLimitedLog(log, interval_s=5.0)  # one client cannot fill the log with tracebacks

    @app.exception_handler(RequestValidationError)
    async def invalid(request, exc: RequestValidationError):
        # FastAPI's own handler echoes the input, and cannot serialise NaN or Infinity
        return JSONResponse({"detail": validation_detail(exc.errors())}, status_code=422)

    @app.exception_handler(TimeoutError)
    async def runner_busy(request, exc):  # the runner did not get to the command in time
        return JSONResponse({"detail": "the simulation did not answer in time; nothing was changed, retry"},
                            status_code=503, headers={"Retry-After": "1"})

    @app.exception_handler(Exception)
    async def unexpected(request, exc):  # logged, counted and reported; the servers keep running
        runner.errors.add()
        failures.warning("handler failed: %s %s", request.method, request.url.path, exc_info=True)
        return JSONResponse({"detail": f"internal error: {type(exc).__name__}: {exc}"}, status_code=500)

    app.include_router(pages.router())
    app.include_router(control.router(runner, viser_port))
    app.include_router(recordings.router(runner))
    host_policy = policy or HostPolicy()
    add_feel_route(app, runner, lambda host, origin: not host_policy.refusal(host, origin))
    return app
