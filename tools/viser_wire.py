"""A minimal client of viser's websocket protocol, for scripts and tests that act as a
browser would without one: read the GUI the server builds, send GUI updates (a slider
value, a button click), or connect and never read.

The wire format is viser 1.1's (pinned in pyproject.toml): server frames are
[8 B inner length][8 B compressed length][zstd msgpack][binary buffers]; client
messages are plain msgpack dicts with a "type" key.
"""

from __future__ import annotations

import asyncio
import base64
import os
import socket
import threading

import msgspec.msgpack
import viser
import websockets
import zstandard

SUBPROTOCOL = f"viser-v{viser.__version__}"


def run(coro):
    """``asyncio.run(coro)`` on a thread of its own: callers may already be inside an event
    loop (Playwright's sync API keeps one running on the main thread)."""
    out: dict = {}

    def target():
        try:
            out["result"] = asyncio.run(coro)
        except BaseException as e:  # handed to the caller
            out["error"] = e

    t = threading.Thread(target=target, name="viser-wire")
    t.start()
    t.join()
    if "error" in out:
        raise out["error"]
    return out["result"]


def decode(frame: bytes) -> list[dict]:
    """The messages in one server frame (binary buffers left as placeholders)."""
    inner_len = int.from_bytes(frame[:8], "little")
    comp_len = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + comp_len], max_output_size=inner_len)
    return list(msgspec.msgpack.decode(inner)["messages"])


def gui_update(uuid: str, **updates) -> bytes:
    """A client->server GuiUpdateMessage (what a browser sends when a control changes)."""
    return msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": uuid, "updates": updates})


def camera() -> bytes:
    """The camera pose a browser reports first: viser counts a client as connected (and
    runs its GUI callbacks) only after it."""
    return msgspec.msgpack.encode({
        "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, -2.0, 1.0),
        "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 720, "image_width": 1280,
        "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 0.0, 1.0)})


async def connect(port: int, origin: str | None = None, max_queue: int | None = 64, **kw):
    """A websocket to viser's port speaking its protocol, registered as a client (its
    camera sent). ``origin``: the Origin header; ``max_queue``: frames the library
    buffers before it stops reading the socket (1: a client that hardly reads)."""
    headers = {"Origin": origin} if origin else None
    ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                  max_size=None, additional_headers=headers, max_queue=max_queue,
                                  open_timeout=10, **kw)
    await ws.send(camera())
    return ws


async def gui_elements(ws, labels: set[str], timeout: float = 20.0) -> dict[str, dict]:
    """Read until every label in ``labels`` has been created; label -> its create message."""
    found: dict[str, dict] = {}
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not labels <= set(found):
        frame = await asyncio.wait_for(ws.recv(), max(0.1, end - loop.time()))
        for m in decode(frame):
            label = (m.get("props") or {}).get("label")
            if label in labels and "uuid" in m:
                found[label] = m
    return found


def stuck_socket(port: int, rcvbuf: int = 4096) -> socket.socket:
    """A raw TCP connection that completes viser's websocket handshake and never reads
    again (a tiny receive buffer, so the server's writes back up at once)."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
               f"Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n").encode())
    s.recv(1024)  # the 101 response; from here on nothing is read
    return s
