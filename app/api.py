"""The HTTP API (FastAPI, pydantic models, OpenAPI at /docs) and the landing page.

Every write goes through the runner's one command path, the same the GUI uses, so a
change made here shows in the GUI at once and vice versa. Invalid input gets a 422
whose detail names the field and the rule, and changes nothing.
"""

from __future__ import annotations

import logging
import math
import re
from pathlib import Path
from typing import Literal

import fastapi_offline
import numpy as np
from fastapi import FastAPI, HTTPException, Query
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, JSONResponse, PlainTextResponse
from pydantic import BaseModel, ConfigDict, Field, create_model

import core
from core import CHANNELS
from core.params import parameter_names
from core.simulation import samples_csv

from .runner import SPEED_RANGE, Runner

STATIC = Path(__file__).resolve().parent.parent / "static"
DOCS_ASSETS = Path(fastapi_offline.__file__).resolve().parent / "static"
MAX_RECORDING_S = 30.0
MAX_BODY_BYTES = 64 * 1024


class BodyLimit:
    """ASGI middleware: a request body over MAX_BODY_BYTES gets a 413, unread."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = dict(scope.get("headers") or []).get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > MAX_BODY_BYTES):
            return await _reject(send)
        seen = 0

        async def limited():
            nonlocal seen
            msg = await receive()
            seen += len(msg.get("body", b""))
            if seen > MAX_BODY_BYTES:
                raise _TooLarge()
            return msg

        try:
            await self.app(scope, limited, send)
        except _TooLarge:
            await _reject(send)


class _TooLarge(Exception):
    pass


async def _reject(send):
    body = b'{"detail":"request body larger than %d bytes"}' % MAX_BODY_BYTES
    await send({"type": "http.response.start", "status": 413,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


class Health(BaseModel):
    ok: bool
    runner_alive: bool
    viser_port: int | None
    version: str


class State(BaseModel):
    """The latest sample and the run status. A number is null only if it was not finite
    (the divergence guard makes that a bug, never a state served)."""

    t: float | None = Field(description="simulated time [s]")
    x_m: float | None = Field(description="master position [m]")
    x_s: float | None = Field(description="slave position [m]")
    v_m: float | None = Field(description="master velocity [m/s]")
    v_s: float | None = Field(description="slave velocity [m/s]")
    f_m: float | None = Field(description="master reaction force, RFOB [N], + against +x")
    f_s: float | None = Field(description="slave reaction force, RFOB [N]")
    yank_m: float | None = Field(description="master yank [N/s]")
    yank_s: float | None = Field(description="slave yank [N/s]")
    f_op: float | None = Field(description="true operator force on the master [N], + in +x")
    f_env: float | None = Field(description="true environment force on the slave [N]")
    target: float | None = Field(description="operator hand target, smoothed [m]")
    nail_depth: float | None = Field(description="nail depth [m]")
    force_control: Literal["P", "PD"]
    scenario: str
    operator: str
    paused: bool
    speed: float
    rt_factor: float | None = Field(description="simulated seconds per wall second, last 2 s")
    drift_s: float | None = Field(description="simulated minus owed time [s]")
    late_chunks: int = Field(description="runner wake-ups more than 50 ms after the previous")
    max_gap_s: float | None = Field(description="longest gap between runner wake-ups [s]")
    max_gap_60s_s: float | None = Field(description="longest gap between wake-ups, last 60 s [s]")
    errors: int = Field(description="exceptions caught in the runner (logged, state restored)")
    compare: bool
    fault: str = Field(description="last divergence-guard report, empty if none")


_JSON_BOUND = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}


def _param_model() -> type[BaseModel]:
    """A PATCH body with every parameter name optional (dotted or short), extra forbidden,
    each with the single-field rule core.params declares (cross-field rules, such as eqs.
    41-42 or the sub-step resolution, are checked by SimParams and answered with a 422)."""
    flat = core.SimParams().flat()
    fields = {}
    for name in parameter_names():
        path = "controller.eta" if name == "eta" else core.params.resolve_name(name)
        default = 0.5 if name == "eta" else flat[path]
        rule = {"gt": 0.0} if name == "eta" else core.params.constraints(path)
        if "choices" in rule:
            typ, rule = Literal[rule["choices"]], {}  # type: ignore[valid-type]
        elif isinstance(default, int) and not isinstance(default, bool):
            typ = int
        elif isinstance(default, str):
            typ = str
        else:
            typ = float
        # published, not enforced here: SimParams answers with the rule and its equation
        schema = {_JSON_BOUND[k]: v for k, v in rule.items()}
        py = name.replace(".", "__")
        fields[py] = (typ | None, Field(default=None, alias=name, json_schema_extra=schema or None))
    return create_model("ParamsPatch", __config__=ConfigDict(extra="forbid", populate_by_name=False),
                        **fields)


ParamsPatch = _param_model()


class ForceControl(BaseModel):
    model_config = ConfigDict(extra="forbid")
    mode: Literal["P", "PD"]


class ScenarioIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: Literal[tuple(core.SCENARIOS)]  # type: ignore[valid-type]


class RunIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    paused: bool | None = None
    speed: float | None = Field(default=None, ge=SPEED_RANGE[0], le=SPEED_RANGE[1],
                                description="simulated seconds per wall second")


class OperatorIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    target_m: float | None = Field(default=None, description="hand target [m] (what the mouse drives)")
    kind: Literal["hand", "constant", "hammer"] | None = Field(
        default=None, description="who drives the master: the hand, the 5.8 N operator robot, "
                                  "or the scripted hammering hand")


class CompareIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    on: bool


class Ok(BaseModel):
    ok: bool = True


def _name_of(message: str) -> str:
    m = re.match(r"'?([A-Za-z_][\w.]*)'?[=:]", message)
    return m.group(1) if m else "body"


def _unprocessable(e: ValueError, default_loc: str = "body") -> HTTPException:
    msg = str(e)
    name = _name_of(msg)
    return HTTPException(status_code=422, detail=[{"loc": ["body", name if name != "body" else default_loc],
                                                   "msg": msg, "type": "value_error"}])


def _finite(d: dict) -> dict:
    """Nothing non-finite ever leaves the API."""
    return {k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in d.items()}


def create_app(runner: Runner, viser_port: int | None = None, lifespan=None) -> FastAPI:
    app = FastAPI(title="yanksim", version="0.1.0", lifespan=lifespan, docs_url=None, redoc_url=None,
                  description="Live bilateral-teleoperation simulator (PD force control with yank). "
                              "SI units throughout.")
    app.add_middleware(BodyLimit)

    @app.exception_handler(Exception)
    async def unexpected(request, exc):  # logged and reported; the servers keep running
        logging.getLogger("yanksim.api").exception("handler failed: %s %s", request.method, request.url.path)
        return JSONResponse({"detail": f"internal error: {type(exc).__name__}: {exc}"}, status_code=500)

    # API docs that work offline: Swagger UI and ReDoc assets from fastapi-offline's
    # package, served as a fixed set of files (no path from a request reaches the disk).
    docs_assets = {p.name: p for p in DOCS_ASSETS.iterdir() if p.is_file()}

    @app.get("/docs-assets/{name}", include_in_schema=False)
    def docs_asset(name: str):
        if name not in docs_assets:
            raise HTTPException(404, "not found")
        return FileResponse(docs_assets[name])

    @app.get("/docs", include_in_schema=False)
    def docs():
        return get_swagger_ui_html(openapi_url="/openapi.json", title="yanksim API",
                                   swagger_js_url="/docs-assets/swagger-ui-bundle.js",
                                   swagger_css_url="/docs-assets/swagger-ui.css",
                                   swagger_favicon_url="/docs-assets/favicon.png")

    @app.get("/redoc", include_in_schema=False)
    def redoc():
        return get_redoc_html(openapi_url="/openapi.json", title="yanksim API",
                              redoc_js_url="/docs-assets/redoc.standalone.js",
                              redoc_favicon_url="/docs-assets/favicon.png", with_google_fonts=False)

    @app.get("/", include_in_schema=False)
    def index():
        return FileResponse(STATIC / "index.html")

    @app.get("/static/{name}", include_in_schema=False)
    def static(name: str):
        files = {p.name: p for p in STATIC.iterdir() if p.is_file()}
        if name not in files:  # a fixed set: no path ever reaches the file system
            raise HTTPException(404, "not found")
        return FileResponse(files[name])

    @app.get("/api/health", response_model=Health)
    def health():
        return Health(ok=True, runner_alive=runner.running, viser_port=viser_port, version="0.1.0")

    @app.get("/api/state", response_model=State)
    def state():
        s = runner.snapshot_state()
        s.pop("twin", None)
        return State(**_finite({k: s[k] for k in State.model_fields}))

    @app.get("/api/params")
    def get_params() -> dict:
        p = runner.sim.params
        s1, s2, s3 = p.controller.sigmas
        return {"params": p.flat(), "derived": {"eta": p.controller.eta, "sigma1": s1, "sigma2": s2,
                                                "sigma3": s3}}

    @app.patch("/api/params")
    def patch_params(body: ParamsPatch) -> dict:  # type: ignore[valid-type]
        changes = {k: v for k, v in body.model_dump(by_alias=True).items() if v is not None}
        try:
            runner.set_params(**changes)
        except ValueError as e:
            raise _unprocessable(e) from None
        return get_params()

    @app.put("/api/force-control", response_model=Ok)
    def force_control(body: ForceControl):
        runner.set_force_control(body.mode)
        return Ok()

    @app.put("/api/scenario", response_model=Ok)
    def scenario(body: ScenarioIn):
        runner.set_scenario(body.name)
        return Ok()

    @app.post("/api/reset", response_model=Ok)
    def reset():
        runner.reset()
        return Ok()

    @app.put("/api/run", response_model=Ok)
    def run(body: RunIn):
        try:
            runner.set_run(paused=body.paused, speed=body.speed)
        except ValueError as e:
            raise _unprocessable(e, "speed") from None
        return Ok()

    @app.put("/api/operator", response_model=Ok)
    def operator(body: OperatorIn):
        if body.target_m is None and body.kind is None:
            raise HTTPException(422, detail=[{"loc": ["body"], "msg": "give target_m or kind",
                                              "type": "value_error"}])
        try:
            if body.kind is not None:
                runner.set_operator(body.kind)
            if body.target_m is not None:
                runner.set_operator_target(body.target_m)
        except ValueError as e:
            raise _unprocessable(e, "target_m") from None
        return Ok()

    @app.put("/api/compare", response_model=Ok)
    def compare(body: CompareIn):
        runner.set_compare(body.on)
        return Ok()

    @app.get("/api/recording", response_class=PlainTextResponse, responses={200: {
        "description": "full-rate samples, one column per channel (core.CHANNELS)",
        "content": {"text/csv": {"schema": {"type": "string"}},
                    "application/json": {"schema": {"type": "object"}}}}})
    def recording(seconds: float = Query(5.0, gt=0, le=MAX_RECORDING_S, description="last N seconds"),
                  format: Literal["csv", "json"] = "csv"):
        data = runner.recording(seconds)
        if format == "json":
            series = {c: np.nan_to_num(data[i]).tolist() for i, c in enumerate(CHANNELS)}
            return JSONResponse({"channels": list(CHANNELS), "samples": data.shape[1], "data": series})
        return PlainTextResponse(samples_csv(data), media_type="text/csv",
                                 headers={"Content-Disposition": 'attachment; filename="yanksim.csv"'})

    return app
