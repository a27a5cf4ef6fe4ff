"""The API's downloads: the recording (CSV or JSON) and the input log, streamed.

The copy is taken between the runner's chunks; formatting runs off the runner, one
piece at a time whatever the number of streams, and at most MAX_EXPORTS recordings and
MAX_INPUT_LOGS input logs are sent at once (more: 503, retry).
"""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from typing import Literal

import numpy as np
from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import StreamingResponse

import core
from core.simulation import samples_csv

from ..live.runner import Runner

MAX_RECORDING_S = 30.0
MAX_EXPORTS = 4  # recordings formatted at once; more get a 503 (each holds up to 36 MB)
MAX_INPUT_LOGS = 2  # input logs sent at once; more get a 503
PIECE = 2048  # samples per formatted piece: each holds the GIL for about a millisecond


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



def router(runner: Runner) -> APIRouter:
    """GET /api/recording and GET /api/input-log of ``runner``."""
    router = APIRouter()
    exports = threading.BoundedSemaphore(MAX_EXPORTS)
    input_logs = threading.BoundedSemaphore(MAX_INPUT_LOGS)

    @router.get("/api/recording", response_class=StreamingResponse, responses={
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

    @router.get("/api/input-log", responses={200: {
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

    return router
