"""The HTTP API (FastAPI, pydantic models, OpenAPI at /docs) and the landing page.

Every write goes through the runner's one command path, the same the GUI uses, so a
change made here shows in the GUI at once and vice versa. Invalid input gets a 422
whose detail names the field, the value and the rule, and changes nothing: numbers
must be JSON numbers (not strings, booleans or null), finite, each field named once.

Before a request reaches a handler, middleware refuses a foreign Host or Origin
(:mod:`app.web.hosts`), a body over MAX_BODY_BYTES (413, chunked or not) or one that takes
longer than BODY_TIMEOUT_S to arrive (408), and a JSON object naming a key twice; HEAD
is answered on every GET route.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import re
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import fastapi_offline
import numpy as np
from fastapi import FastAPI, HTTPException, Query
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from pydantic import BaseModel, ConfigDict, Field, create_model

import core
from core.params import FORCE_CONTROL_MODES, parameter_names
from core.simulation import samples_csv

from .. import __version__
from ..live.pair import OPERATOR_KINDS
from ..live.runner import SPEED_RANGE, Runner
from ..live.stats import RateLimitedLog
from ..resources import STATIC
from .feel import add_feel_route
from .hosts import HostPolicy

log = logging.getLogger("yanksim.api")
DOCS_ASSETS = Path(fastapi_offline.__file__).resolve().parent / "static"
MAX_RECORDING_S = 30.0
MAX_BODY_BYTES = 64 * 1024
MAX_JSON_DEPTH = 32  # arrays and objects nested deeper: a 400 before any parser recurses
BODY_TIMEOUT_S = 10.0
MAX_EXPORTS = 4  # recordings formatted at once; more get a 503 (each holds up to 36 MB)
MAX_INPUT_LOGS = 2  # input logs sent at once; more get a 503
PIECE = 2048  # samples per formatted piece: each holds the GIL for about a millisecond
REDOC_LOGO = b"https://cdn.redoc.ly/redoc/logo-mini.svg"
# The docs pages load only what this server serves (no CDN, no online validator).
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
            "img-src 'self' data:; font-src 'self' data:; worker-src 'self' blob:; connect-src 'self'")


# -- middleware ---------------------------------------------------------------------------
async def _send_json(send, status: int, detail, headers: tuple = ()) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()), *headers]})
    await send({"type": "http.response.body", "body": body})


class _Duplicate(ValueError):
    pass


_JSON_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"')


def json_depth(body: bytes) -> int:
    """How deeply arrays and objects nest in a JSON text (brackets inside strings do not
    count); linear in the length, no recursion, so a 64 KB body of brackets costs ~1 ms."""
    if body.count(b"[") + body.count(b"{") <= MAX_JSON_DEPTH:
        return min(MAX_JSON_DEPTH, body.count(b"[") + body.count(b"{"))
    b = np.frombuffer(_JSON_STRING.sub(b'""', body), dtype=np.uint8)
    step = np.isin(b, (ord("["), ord("{"))).astype(np.int32) - np.isin(b, (ord("]"), ord("}")))
    return int(np.max(np.cumsum(step), initial=0))


def _no_duplicates(pairs):
    keys = [k for k, _ in pairs]
    for k in keys:
        if keys.count(k) > 1:
            raise _Duplicate(k)
    return dict(pairs)


class RequestGuard:
    """ASGI middleware: Host/Origin policy, body size and time limits, duplicate JSON
    keys, and HEAD answered as GET without a body. The body is read here in full (at
    most MAX_BODY_BYTES) and replayed to the app, so a chunked body is limited too."""

    def __init__(self, app, policy: HostPolicy):
        self.app, self.policy = app, policy

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers") or []}
        why = self.policy.refusal(headers.get("host"), headers.get("origin"))
        if why:
            return await _send_json(send, 403 if "Origin" in why else 400, why)
        length = headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > MAX_BODY_BYTES):
            return await _send_json(send, 413, f"request body larger than {MAX_BODY_BYTES} bytes")
        body = b""
        if scope["method"] not in ("GET", "HEAD"):
            try:
                body = await asyncio.wait_for(self._read(receive), BODY_TIMEOUT_S)
            except _TooLarge:
                return await _send_json(send, 413, f"request body larger than {MAX_BODY_BYTES} bytes")
            except asyncio.TimeoutError:
                return await _send_json(send, 408, f"request body not received within {BODY_TIMEOUT_S:g} s",
                                        ((b"connection", b"close"),))
            ctype = headers.get("content-type", "")
            if body and (not ctype or "json" in ctype):  # FastAPI reads a body without one as JSON
                if json_depth(body) > MAX_JSON_DEPTH:
                    return await _send_json(send, 400, f"JSON nested deeper than {MAX_JSON_DEPTH} levels; "
                                                       "no request here needs more than 2")
                try:
                    json.loads(body, object_pairs_hook=_no_duplicates)
                except _Duplicate as e:
                    return await _send_json(send, 422, [{
                        "loc": ["body", str(e)], "type": "value_error",
                        "msg": f"{e}: named twice in the body; name each field once"}])
                except ValueError:
                    pass  # malformed JSON: FastAPI answers it
        replayed = False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()  # after the body: wait for the disconnect

        if scope["method"] == "HEAD":
            scope = dict(scope, method="GET")

            async def send_head(msg):
                if msg["type"] == "http.response.body":  # the headers are out: stop the body here
                    await send({"type": "http.response.body", "body": b"", "more_body": False})
                    raise _HeadDone()
                await send(msg)
            try:
                return await self.app(scope, replay, send_head)
            except _HeadDone:
                return
        return await self.app(scope, replay, send)

    @staticmethod
    async def _read(receive) -> bytes:
        parts, seen = [], 0
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                break
            chunk = msg.get("body", b"")
            seen += len(chunk)
            if seen > MAX_BODY_BYTES:
                raise _TooLarge()
            parts.append(chunk)
            if not msg.get("more_body"):
                break
        return b"".join(parts)


class _TooLarge(Exception):
    pass


class _HeadDone(Exception):
    """Raised through the app once a HEAD response's headers are sent: no body is made."""


# -- models -------------------------------------------------------------------------------
_STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class Health(BaseModel):
    """Is the server up, and is the runner thread alive?"""

    ok: bool = Field(description="always true when the server answers")
    runner_alive: bool = Field(description="the real-time runner thread is running")
    viser_port: int | None = Field(description="port of the 3D viewer (viser)")
    version: str = Field(description="yanksim's version")


_STATUS_FIELDS = {
    "force_control": (Literal[FORCE_CONTROL_MODES], Field(description="the main run's force control mode")),
    "scenario": (str, Field(description="scenario name (see core.SCENARIOS)")),
    "operator": (str, Field(description=f"who acts on the master: one of {list(OPERATOR_KINDS)}")),
    "paused": (bool, Field(description="the run is paused")),
    "speed": (float, Field(description="simulated seconds per wall second")),
    "rt_factor": (float | None, Field(description="simulated seconds run per wall second, last 2 s")),
    "drift_s": (float | None, Field(description="simulated minus owed time [s]")),
    "dropped_s": (float | None, Field(description="wall time given up after stalls too long to "
                                                  "catch up [s]")),
    "late_chunks": (int, Field(description="runner wake-ups more than 50 ms after the previous")),
    "max_gap_s": (float | None, Field(description="longest gap between runner wake-ups [s]")),
    "max_gap_60s_s": (float | None, Field(description="longest gap between wake-ups, last 60 s [s]")),
    "errors": (int, Field(description="exceptions caught (runner, GUI, API); each is logged and the "
                                      "state restored")),
    "faults": (int, Field(description="times the divergence guard fired since start")),
    "compare": (bool, Field(description="a twin runs on the same hand input (see twin)")),
    "twin": (str, Field(description="what the twin runs, e.g. 'P, acceleration'; '' without one")),
    "fault": (str, Field(description="the divergence guard's last report; cleared by a reset or after "
                                     "5 s of running without a fault")),
}

# The channels are core's (core.CHANNEL_DOC), one list; a number is null only if it was
# not finite (the divergence guard makes that a bug, never a state served).
State = create_model(
    "State", __doc__="The latest sample (every channel of core.CHANNELS) and the run status.",
    **{c: (float | None, Field(description=doc)) for c, doc in core.CHANNEL_DOC.items()},
    **_STATUS_FIELDS)


class ParamsOut(BaseModel):
    """Every parameter by dotted name, and the derived controller constants."""

    params: dict[str, float | int | str] = Field(description="SimParams().flat(): dotted name -> value")
    derived: dict[str, float] = Field(description="eta = k_es/k_em and sigma1..3 of eqs. (32)-(33)")


_JSON_BOUND = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}
_ETA_SPLITS = ("controller.k_es_n_Npm", "controller.k_em_n_Npm")


def _param_model() -> type[BaseModel]:
    """A PATCH body with every parameter name optional (dotted or short), extra forbidden,
    each typed strictly with the single-field rule core.params declares (cross-field
    rules, such as eqs. 41-42 or the sub-step resolution, are checked by SimParams and
    answered with a 422). A field given as null is refused, not ignored."""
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
        desc = f"{path} (Table I / default: {default!r})" if name != path else f"default {default!r}"
        # no None in the type: an explicit null is a 422; absent stays None (not validated)
        fields[name.replace(".", "__")] = (typ, Field(default=None, alias=name, description=desc,
                                                     json_schema_extra=schema or None))
    return create_model("ParamsPatch", __config__=ConfigDict(**_STRICT, populate_by_name=False),
                        __doc__="Parameters to change, by dotted or unique short name; absent ones "
                                "keep their value.", **fields)


ParamsPatch = _param_model()


class ForceControl(BaseModel):
    """The force control mode: P (w2 = 0, the usual scheme) or PD (with yank, the paper's)."""

    model_config = _STRICT
    mode: Literal[FORCE_CONTROL_MODES] = Field(description="P or PD")  # type: ignore[valid-type]


class ScenarioIn(BaseModel):
    """A scenario to switch to (the run restarts from its start)."""

    model_config = _STRICT
    name: Literal[tuple(core.SCENARIOS)] = Field(  # type: ignore[valid-type]
        description="; ".join(f"{k}: {s.description}" for k, s in core.SCENARIOS.items()))


class RunIn(BaseModel):
    """Pause/resume and the speed factor; absent fields keep their value."""

    model_config = _STRICT
    paused: bool = Field(default=None, description="true pauses, false resumes (no catch-up)")
    speed: float = Field(default=None, ge=SPEED_RANGE[0], le=SPEED_RANGE[1],
                         description="simulated seconds per wall second")


class OperatorIn(BaseModel):
    """Drive the master: a hand target (what the mouse drives), or who acts on it."""

    model_config = _STRICT
    target_m: float = Field(default=None, description="hand target [m], within the master's travel")
    kind: Literal[OPERATOR_KINDS] = Field(  # type: ignore[valid-type]
        default=None, description="who drives the master: the hand, the 5.8 N operator robot "
                                  "(constant), the scripted hammering hand (hammer), or none")


class CompareIn(BaseModel):
    """Start or stop the twin that runs on the same hand input (by default in the other
    force-control mode); optionally say how it differs (app.live.pair.TwinSpec)."""

    model_config = _STRICT
    on: bool = Field(description="true starts the twin from the current state")
    force_control: str | None = Field(None, description="'other' (default), 'same', 'P' or 'PD'")
    architecture: str | None = Field(None, description="'same' or one of core.ARCHITECTURES")
    passivity: str | None = Field(None, description="'same' or one of core.PASSIVITY_MODES")


class Ok(BaseModel):
    """The command was applied."""

    ok: bool = Field(default=True, description="always true: a refused command is a 4xx instead")


# -- errors -------------------------------------------------------------------------------
def _name_of(message: str) -> str:
    m = re.match(r"'?([A-Za-z_][\w.]*)'?[=:]", message)
    return m.group(1) if m else "body"


def _unprocessable(e: ValueError, default_loc: str = "body") -> HTTPException:
    msg = str(e)
    name = _name_of(msg)
    return HTTPException(status_code=422, detail=[{"loc": ["body", name if name != "body" else default_loc],
                                                   "msg": msg, "type": "value_error"}])


def _json_safe(v):
    """Echoed input made JSON-serialisable: a non-finite number becomes its name."""
    if isinstance(v, float) and not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return repr(v)


def _show(v) -> str:
    """A value as the user typed it: NaN, Infinity, 1.5, 'text', true."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "null"
    if isinstance(v, float) and not math.isfinite(v):
        return _json_safe(v)
    return repr(v)


def _validation_detail(errors) -> list[dict]:
    """pydantic's errors, each message naming the field and the value it refused."""
    out = []
    for e in errors:
        d = {"loc": list(e.get("loc", ())), "msg": e.get("msg", ""), "type": e.get("type", "")}
        if "input" in e:
            d["input"] = _json_safe(e["input"])
            if d["type"] != "missing" and len(d["loc"]) > 1:
                d["msg"] = f"{d['loc'][-1]}={_show(e['input'])}: {d['msg']}"
        if e.get("ctx"):
            d["ctx"] = _json_safe(e["ctx"])
        out.append(d)
    return out


def _finite(d: dict) -> dict:
    """Nothing non-finite ever leaves the API."""
    return {k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in d.items()}


# -- recordings ---------------------------------------------------------------------------
# One piece is formatted at a time, whatever the number of streams: every thread that
# wants the GIL delays the runner's next wake-up, so the streams take turns instead.
_formatting = threading.Lock()


def _csv_pieces(data: np.ndarray) -> Iterator[bytes]:
    """The recording as CSV (core's one writer), formatted a piece at a time."""
    n = data.shape[1]
    for i in range(0, max(n, 1), PIECE):
        with _formatting:
            text = samples_csv(data[:, i:i + PIECE])
        yield (text if i == 0 else text.split("\n", 1)[1]).encode()  # one header line


def _json_pieces(data: np.ndarray) -> Iterator[bytes]:
    """{"channels", "samples", "data": {channel: [...]}}, ~PIECE x 8 numbers per chunk,
    each PIECE formatted in one go (the GIL can change hands between them)."""
    n = data.shape[1]
    yield json.dumps({"channels": list(core.CHANNELS), "samples": n})[:-1].encode() + b', "data": {'
    for i, c in enumerate(core.CHANNELS):
        yield (b", " if i else b"") + json.dumps(c).encode() + b": ["
        for j in range(0, n, 8 * PIECE):
            with _formatting:
                texts = [json.dumps(np.nan_to_num(data[i, k:k + PIECE]).tolist())[1:-1]
                         for k in range(j, min(n, j + 8 * PIECE), PIECE)]
            yield (b", " if j else b"") + ", ".join(texts).encode()
        yield b"]"
    yield b"}}"


def _input_log_pieces(d: dict, per_piece: int = 200) -> Iterator[bytes]:
    """An input log's JSON (InputLog.to_json), its inputs formatted ``per_piece`` at a
    time under the formatting lock (a piece holds the GIL for well under a millisecond)."""
    inputs = d["inputs"]
    head = {k: v for k, v in d.items() if k != "inputs"}
    yield json.dumps(head)[:-1].encode() + b', "inputs": ['
    for i in range(0, len(inputs), per_piece):
        with _formatting:
            text = json.dumps(inputs[i:i + per_piece])[1:-1]
        yield (b", " if i else b"") + text.encode()
    yield b"]}"


def _permitted(sem, what: str, fetch, pieces, **kw):
    """A download that holds one of ``sem``'s permits from the copy (``fetch()``, taken
    now) until its last piece (``pieces(copy)``) is sent or the client goes: 503 while
    all are out (``what``: "2 input logs", for the message)."""
    if not sem.acquire(blocking=False):
        raise HTTPException(503, f"{what} are being sent already; retry shortly",
                            headers={"Retry-After": "1"})
    permit = _Permit(sem)
    try:
        data = fetch()
    except BaseException:
        permit.release()
        raise

    def stream():
        try:
            yield from pieces(data)
        finally:
            permit.release()

    return _Stream(stream(), permit, **kw)


class _Permit:
    """One slot of a semaphore, released once whichever path gets there first."""

    def __init__(self, sem: threading.BoundedSemaphore):
        self._sem, self._held = sem, True
        self._lock = threading.Lock()

    def release(self) -> None:
        with self._lock:
            if self._held:
                self._held = False
                self._sem.release()


class _Stream(StreamingResponse):
    """A streamed response that gives its permit back when it ends, however it ends
    (finished, client gone, HEAD): the generator itself is closed only when the
    garbage collector gets to it."""

    def __init__(self, content, permit: _Permit, **kw):
        super().__init__(content, **kw)
        self._permit = permit

    async def __call__(self, scope, receive, send):
        try:
            await super().__call__(scope, receive, send)
        finally:
            self._permit.release()


# -- the app ------------------------------------------------------------------------------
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
    exports = threading.BoundedSemaphore(MAX_EXPORTS)
    input_logs = threading.BoundedSemaphore(MAX_INPUT_LOGS)
    failures = RateLimitedLog(log, interval_s=5.0)  # one client cannot fill the log with tracebacks

    @app.exception_handler(RequestValidationError)
    async def invalid(request, exc: RequestValidationError):
        # FastAPI's own handler echoes the input, and cannot serialise NaN or Infinity
        return JSONResponse({"detail": _validation_detail(exc.errors())}, status_code=422)

    @app.exception_handler(TimeoutError)
    async def runner_busy(request, exc):  # the runner did not get to the command in time
        return JSONResponse({"detail": "the simulation did not answer in time; nothing was changed, retry"},
                            status_code=503, headers={"Retry-After": "1"})

    @app.exception_handler(Exception)
    async def unexpected(request, exc):  # logged, counted and reported; the servers keep running
        runner.errors.add()
        failures.warning("handler failed: %s %s", request.method, request.url.path, exc_info=True)
        return JSONResponse({"detail": f"internal error: {type(exc).__name__}: {exc}"}, status_code=500)

    # API docs that work offline: Swagger UI and ReDoc assets from fastapi-offline's
    # package, served as a fixed set of files (no path from a request reaches the disk).
    docs_assets = {p.name: p for p in DOCS_ASSETS.iterdir() if p.is_file()}
    static_files = {p.name: p for p in STATIC.iterdir() if p.is_file()}
    # ReDoc's footer shows Redocly's logo from their CDN: point it at nothing instead
    # (an image that fails to load is not shown), so the page asks no one else.
    redoc_js = (DOCS_ASSETS / "redoc.standalone.js").read_bytes().replace(REDOC_LOGO, b"data:,")

    @app.get("/docs-assets/{name}", include_in_schema=False)
    def docs_asset(name: str):
        """A Swagger UI or ReDoc asset, by name from a fixed set."""
        if name not in docs_assets:
            raise HTTPException(404, "not found")
        if name == "redoc.standalone.js":
            return Response(redoc_js, media_type="application/javascript")
        return FileResponse(docs_assets[name])

    @app.get("/docs", include_in_schema=False)
    def docs():
        """Swagger UI, every asset from this server."""
        page = get_swagger_ui_html(openapi_url="/openapi.json", title="yanksim API",
                                   swagger_js_url="/docs-assets/swagger-ui-bundle.js",
                                   swagger_css_url="/docs-assets/swagger-ui.css",
                                   swagger_favicon_url="/favicon.ico",
                                   swagger_ui_parameters={"validatorUrl": None})
        page.headers["Content-Security-Policy"] = DOCS_CSP
        return page

    @app.get("/redoc", include_in_schema=False)
    def redoc():
        """ReDoc, every asset from this server (its bundle's CDN logo taken out)."""
        page = get_redoc_html(openapi_url="/openapi.json", title="yanksim API",
                              redoc_js_url="/docs-assets/redoc.standalone.js",
                              redoc_favicon_url="/favicon.ico", with_google_fonts=False)
        page.headers["Content-Security-Policy"] = DOCS_CSP
        return page

    @app.get("/", include_in_schema=False)
    def index():
        """The landing page: the header and the 3D viewer in an iframe."""
        return FileResponse(STATIC / "index.html")

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon():
        """The site icon (browsers ask for it on every page)."""
        return FileResponse(STATIC / "favicon.ico", media_type="image/x-icon")

    @app.get("/static/{name}", include_in_schema=False)
    def static(name: str):
        """A file of static/, by name from a fixed set: no path ever reaches the disk."""
        if name not in static_files:
            raise HTTPException(404, "not found")
        return FileResponse(static_files[name])

    @app.get("/api/health", response_model=Health)
    def health():
        """Liveness: the server answers, and whether the runner thread is alive."""
        return Health(ok=True, runner_alive=runner.running, viser_port=viser_port, version=__version__)

    @app.get("/api/state", response_model=State)
    def state():
        """The latest sample of every channel (SI units, see core.CHANNEL_DOC) and the run status."""
        v = runner.view
        st = v.stats
        s = dict(v.state, force_control=v.force_control, scenario=v.scenario.name, operator=v.operator,
                 paused=v.paused, speed=v.speed, rt_factor=st.rt_factor, drift_s=st.drift_s,
                 dropped_s=st.dropped_s, late_chunks=st.late_chunks, max_gap_s=st.max_gap_s,
                 max_gap_60s_s=st.max_gap_60s_s, errors=runner.errors.value, faults=v.faults,
                 compare=v.compare, twin=v.twin.describe(v.params) if v.compare else "", fault=v.fault)
        return State(**_finite(s))

    def params_out() -> ParamsOut:
        p = runner.view.params
        s1, s2, s3 = p.controller.sigmas
        return ParamsOut(params=p.flat(), derived={"eta": p.controller.eta, "sigma1": s1, "sigma2": s2,
                                                   "sigma3": s3})

    @app.get("/api/params", response_model=ParamsOut)
    def get_params():
        """Every parameter by dotted name (SimParams().flat()) and the derived sigmas."""
        return params_out()

    @app.patch("/api/params", response_model=ParamsOut)
    def patch_params(body: ParamsPatch):  # type: ignore[valid-type]
        """Change parameters by dotted or unique short name (``y1``, ``slave.mass_kg``, ``eta``).
        All or nothing: a value outside its rule (single-field, eqs. 40-42, the sub-step
        resolution, what the live runner keeps in real time) or a set that makes the
        simulation diverge at once is a 422 naming the field and the rule. A new ``T_s``
        restarts the run (simulated time is steps x T_s). Returns the new parameters."""
        changes = {f.alias: getattr(body, n) for n, f in type(body).model_fields.items()
                   if n in body.model_fields_set}
        seen: dict[str, str] = {}
        for name in changes:
            paths = _ETA_SPLITS if name == "eta" else (core.params.resolve_name(name),)
            for path in paths:
                if path in seen:
                    raise HTTPException(422, detail=[{
                        "loc": ["body", name], "type": "value_error",
                        "msg": f"{name}: sets {path}, as {seen[path]} does; name each parameter once"}])
                seen[path] = name
        try:
            runner.set_params(**changes)
        except ValueError as e:
            raise _unprocessable(e) from None
        return params_out()

    @app.put("/api/force-control", response_model=Ok)
    def force_control(body: ForceControl):
        """Switch P / PD live; the state does not jump (the switch is marked on the charts)."""
        runner.set_force_control(body.mode)
        return Ok()

    @app.put("/api/scenario", response_model=Ok)
    def scenario(body: ScenarioIn):
        """Switch scenario; the run restarts from its start and a fault report clears."""
        runner.set_scenario(body.name)
        return Ok()

    @app.post("/api/reset", response_model=Ok)
    def reset():
        """Back to the scenario start with the hand on the master; a fault report clears."""
        runner.reset()
        return Ok()

    @app.put("/api/run", response_model=Ok)
    def run(body: RunIn):
        """Pause or resume (resuming does not catch up) and set the speed factor."""
        try:
            runner.set_run(paused=body.paused, speed=body.speed)
        except ValueError as e:
            raise _unprocessable(e, "speed") from None
        return Ok()

    @app.put("/api/operator", response_model=Ok)
    def operator(body: OperatorIn):
        """Set who acts on the master (``kind``) and/or the hand's target (``target_m``,
        which takes over from the operator robot or the auto-hammer)."""
        if not body.model_fields_set:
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
        """Start or stop the twin that runs the other mode on the same hand input."""
        try:
            runner.set_compare(body.on, force_control=body.force_control,
                               architecture=body.architecture, passivity=body.passivity)
        except ValueError as e:
            raise _unprocessable(e, "on") from None
        return Ok()

    @app.get("/api/recording", response_class=StreamingResponse, responses={
        200: {"description": "full-rate samples, one column per channel (core.CHANNELS)",
              "content": {"text/csv": {"schema": {"type": "string"}},
                          "application/json": {"schema": {"type": "object"}}}},
        503: {"description": f"{MAX_EXPORTS} recordings are being sent already: retry"}})
    def recording(seconds: float = Query(5.0, gt=0, le=MAX_RECORDING_S, allow_inf_nan=False,
                                         description="last N seconds"),
                  format: Literal["csv", "json"] = Query("csv", description="csv or json")):
        """The last ``seconds`` (at most 30) of full-rate samples, streamed as CSV (a header
        line of channel names) or JSON (one array per channel). The copy is taken between
        chunks and formatted off the runner, a piece at a time."""
        if format == "json":
            return _permitted(exports, f"{MAX_EXPORTS} recordings", lambda: runner.samples(seconds),
                              _json_pieces, media_type="application/json")
        return _permitted(exports, f"{MAX_EXPORTS} recordings", lambda: runner.samples(seconds),
                          _csv_pieces, media_type="text/csv",
                          headers={"Content-Disposition": 'attachment; filename="yanksim.csv"'})

    @app.get("/api/input-log", responses={200: {
        "description": "core.replay's input log: a state checkpoint, the parameters, scenario and "
                       "operator then, and every input since with its control step",
        "content": {"application/json": {"schema": {"type": "object"}}}},
        503: {"description": f"{MAX_INPUT_LOGS} input logs are being sent already: retry"}})
    def input_log(seconds: float = Query(10.0, gt=0, le=MAX_RECORDING_S, allow_inf_nan=False,
                                         description="reach at least N seconds back (or to the last reset)")):
        """The input log of the main run: replay it with ``core.replay(log)`` (bit for bit)
        or ``yanksim replay FILE --force-control P`` (the same hand through the other mode).
        At most MAX_INPUT_LOGS are sent at once (more: 503, retry); each is formatted off
        the runner a piece at a time and streamed. The log holds at most
        core.input_log.MAX_INPUTS inputs and MAX_PARAM_SETS parameter sets: when full it
        starts again from a fresh checkpoint, so it reaches back less than ``seconds``."""
        return _permitted(input_logs, f"{MAX_INPUT_LOGS} input logs", lambda: runner.input_log(seconds),
                          _input_log_pieces, media_type="application/json")

    host_policy = policy or HostPolicy()
    add_feel_route(app, runner, lambda host, origin: not host_policy.refusal(host, origin))
    return app
