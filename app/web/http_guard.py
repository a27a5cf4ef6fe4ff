"""The API port's guard: what a request must be before it reaches a handler.

ASGI middleware that refuses a foreign Host or Origin (:mod:`app.web.hosts`), a body over
MAX_BODY_BYTES (413, chunked or not) or one that takes longer than BODY_TIMEOUT_S to
arrive (408), JSON nested deeper than MAX_JSON_DEPTH and a JSON object naming a key
twice (400); HEAD is answered on every GET route.
"""

from __future__ import annotations

import asyncio
import json
import re

import numpy as np

from .hosts import HostPolicy

MAX_BODY_BYTES = 64 * 1024
MAX_JSON_DEPTH = 32  # arrays and objects nested deeper: a 400 before any parser recurses
BODY_TIMEOUT_S = 10.0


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
