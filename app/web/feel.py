"""The feel feed: a small websocket of the app's own page (``/ws/feel``) for what viser
cannot do, sound and the gamepad (they need browser JavaScript, and viser's HTML
elements run no scripts).

Server to page, at ``FEED_HZ`` and at once on a contact onset (watched every
``WATCH_S``): the contact as the page needs it to sound it and rumble
it (``static/feel.js``):

- ``f``: the true contact force on the slave now [N] (``f_env``), ``f_max``: its largest
  value since the last message (so a 1 ms impact between two messages is not lost);
- ``impacts``: every contact onset since the last message, each with its peak yank
  [N/s] (the RFOB force's filtered derivative, the quantity the paper is about), its
  peak force [N] and ``wall_ms``, the wall-clock time (Unix ms) at which the real-time
  simulation was due to reach it (the runner's pacing, not when the message was made):
  the page compares it with its own clock plus the audio output latency to measure the
  latency from contact to sound;
- ``hum_hz``: the frequency of the contact's ringing, measured from the force itself
  (zero crossings of f_s about its mean while in contact, last 0.3 s of simulated time);
- ``t``, ``mode``, ``contact``, ``x_m`` (the master's position [m], where a gamepad
  takes over from) and ``rail`` (the master's travel [m], what a target may be).

Each feed reads the samples from its own cursor on the runner's tap (app.live.tap):
no command, nothing copied but its four channels since its last message.

Page to server: ``{"target_m": x}`` (the gamepad's stick or trigger, at the browser's
frame rate, posted to the runner as the mouse's drag is: ``Runner.post_operator_target``,
which never waits for a chunk). A refused target gets ``{"error": "..."}`` back and
changes nothing.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import time

import numpy as np

# at module level: FastAPI resolves the handler's annotation in this module's namespace
from fastapi import WebSocket, WebSocketDisconnect

log = logging.getLogger("yanksim.feel")
FEED_HZ = 60.0
MAX_CLIENTS = 8  # feeds at once (each reads samples at FEED_HZ): a ninth is refused
FEEL_MAX_MESSAGE = 1024  # bytes a page's message may have: larger ones close the feed (1009) as
                         # they arrive, before they are buffered (uvicorn's ws_max_size, app.server)
FEEL_PING_S = 2.0  # a feed that does not answer a ping within this is dropped (it stopped reading)
SEND_TIMEOUT_S = 1.0  # a message not taken by the client within this drops the feed
CLOSE_UNSUPPORTED = 1003  # a binary frame: the feed speaks JSON text only
WATCH_S = 0.004  # how often the feed looks for a contact onset (the runner's chunk period)
HUM_WINDOW_S = 0.3
READ_S = 1.0  # the most one message reads (a feed that stalled longer skips the rest)
FEEL_CHANNELS = ("t", "f_env", "yank_s", "f_s")  # what a feed reads of the samples
CH = {c: i for i, c in enumerate(FEEL_CHANNELS)}
_TOUCH_N = 1e-9  # true force above which the slave touches
IMPACT_MIN_S = 0.001  # an onset is reported once this much of it is in hand (its peak yank)


def hum_frequency(t: np.ndarray, f_s: np.ndarray, f_env: np.ndarray) -> float:
    """Ringing frequency [Hz] of the slave force while in contact: half the zero
    crossings of f_s about its mean per second; 0 if not in contact or too few."""
    touching = f_env > _TOUCH_N
    if len(t) < 3 or not np.all(touching):
        return 0.0
    d = f_s - np.mean(f_s)
    crossings = np.count_nonzero(np.signbit(d[1:]) != np.signbit(d[:-1]))
    span = float(t[-1] - t[0])
    return 0.5 * crossings / span if span > 0 and crossings >= 2 else 0.0


class FeelFeed:
    """Turns the runner's full-rate samples into feel messages (one per call to
    :meth:`message`); reads only the samples new since the previous call (its own
    cursor on the runner's tap) and keeps the last ``HUM_WINDOW_S`` of them for the hum."""

    def __init__(self, runner):
        self.runner = runner
        self._cursor = runner.cursor(FEEL_CHANNELS)
        self._t_last = -math.inf
        self._touch_last = False
        self._tail = np.empty((3, 0))  # t, f_s, f_env of the last HUM_WINDOW_S
        self._held = None  # the samples from an onset that came too late in the last read

    @property
    def holding(self) -> bool:
        """An onset came too late in the last read to measure: the next message has it."""
        return self._held is not None

    def message(self) -> dict:
        """The next message: what happened since the previous one."""
        T = self.runner.view.params.T_s
        first = not math.isfinite(self._t_last)
        got = self._cursor.read(int(round((HUM_WINDOW_S if first else READ_S) / T)))
        view = got.view or self.runner.view  # the view published with these samples
        now_wall = time.time()
        # the wall clock at which the simulation was due at view.state's time: the view's
        # age (the runner clock is monotonic) and the pacer's drift, not "now"
        age = time.monotonic() - view.published_at
        due_wall = now_wall - age + view.stats.drift_s / (view.speed or 1.0)
        t_now = float(view.state.get("t", 0.0))
        speed = float(view.speed) or 1.0
        T = view.params.T_s
        m = view.params.master
        msg = {"t": t_now, "mode": view.force_control, "f": float(view.state.get("f_env", 0.0)),
               "x_m": float(view.state.get("x_m", 0.0)), "rail": [m.x_min_m, m.x_max_m],
               "f_max": 0.0, "contact": False, "impacts": [], "hum_hz": 0.0, "wall_ms": 1e3 * now_wall}
        if t_now < self._t_last:  # the run restarted (reset, scenario): start over
            self._t_last, self._touch_last, self._tail = -math.inf, False, np.empty((3, 0))
            self._held = None
        data = got.main
        if self._held is not None:  # an onset held back from the last message: its samples first
            data = np.hstack([self._held, data]) if data.shape[1] else self._held
            self._held = None
        if data.shape[1] == 0:
            return msg
        new = data[:, data[CH["t"]] > self._t_last]
        if new.shape[1] == 0:
            return msg
        tn, fn, yn = new[CH["t"]], new[CH["f_env"]], new[CH["yank_s"]]
        msg["f"] = float(fn[-1])
        msg["contact"] = bool(fn[-1] > _TOUCH_N)
        msg["f_max"] = float(np.max(fn))
        touch = fn > _TOUCH_N
        prev = np.r_[self._touch_last, touch[:-1]]
        onsets = np.nonzero(touch & ~prev)[0]
        keep = len(tn)  # the samples this message consumes
        if onsets.size and len(tn) - onsets[-1] < max(1, int(round(IMPACT_MIN_S / T))):
            # the read ends within IMPACT_MIN_S of an onset: its peak yank is not in hand
            # yet (the filter's yank rises after the force does), so it is reported in the
            # next message, at most a runner chunk later, with its samples
            keep = int(onsets[-1])
            self._held = new[:, keep:]
            onsets = onsets[:-1]
        ends = np.r_[onsets[1:], keep] if onsets.size else onsets
        for i, j in zip(onsets, ends, strict=True):
            seg = slice(i, min(j, i + int(0.02 / T) + 1))  # its first 20 ms
            msg["impacts"].append({
                "t": float(tn[i]), "yank_peak": float(np.max(np.abs(yn[seg]))),
                "f_peak": float(np.max(fn[seg])),
                # the wall clock when the simulation was at that sample
                "wall_ms": 1e3 * (due_wall - (t_now - float(tn[i])) / speed)})
        if keep == 0:  # nothing but the held onset: the next message starts with it
            return msg
        self._touch_last = bool(touch[keep - 1])
        self._t_last = float(tn[keep - 1])
        tail = np.hstack([self._tail, np.vstack([tn[:keep], new[CH["f_s"], :keep], fn[:keep]])])
        self._tail = tail[:, tail[0] >= tn[keep - 1] - HUM_WINDOW_S]
        msg["hum_hz"] = hum_frequency(*self._tail)
        return msg


def add_feel_route(app, runner, allowed=lambda host, origin: True) -> None:
    """Register ``/ws/feel`` on a FastAPI app; ``allowed(host, origin)`` decides whether a
    page's websocket may connect (the server's Host/Origin policy: HTTP middleware does
    not see websockets)."""
    clients: set = set()

    @app.websocket("/ws/feel")
    async def feel(ws: WebSocket):
        """The feel feed (see app.web.feel): contact for sound and rumble, gamepad targets in."""
        if not allowed(ws.headers.get("host"), ws.headers.get("origin")):
            await ws.close(code=1008)
            return
        if len(clients) >= MAX_CLIENTS:
            await ws.accept()  # to say why: 1013, try again later
            await ws.close(code=1013, reason=f"at most {MAX_CLIENTS} feel feeds at once")
            return
        clients.add(ws)  # counted before the first await: a burst cannot overshoot the cap
        try:
            await ws.accept()
            await _serve(ws)
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            clients.discard(ws)

    async def _serve(ws: WebSocket) -> None:
        feed = FeelFeed(runner)

        async def receive():
            while True:
                event = await ws.receive()
                if event["type"] == "websocket.disconnect":
                    raise WebSocketDisconnect(event.get("code", 1000))
                text = event.get("text")
                if text is None:  # a binary frame: say so with a close code, not a dropped feed
                    await ws.close(code=CLOSE_UNSUPPORTED, reason="the feel feed takes JSON text only")
                    return
                try:
                    _apply(text)  # checked here, posted: never waits for the runner's chunk
                except (ValueError, TimeoutError) as e:
                    await ws.send_text(json.dumps({"error": str(e)}))

        reader = asyncio.create_task(receive())
        period = 1.0 / FEED_HZ
        try:
            due, touching = time.monotonic(), False
            while not reader.done():
                # a contact onset goes out at once (the runner's chunk rate), the rest at
                # FEED_HZ on a fixed schedule (a slow message does not push the next one
                # back): watching the latest sample costs nothing, a message a copy
                now_touch = float(runner.view.state.get("f_env", 0.0)) > _TOUCH_N
                # (or an onset the last message held back goes out with the next chunk)
                onset, touching = (now_touch and not touching) or feed.holding, now_touch
                now = time.monotonic()
                if not onset and now < due:
                    await asyncio.sleep(min(WATCH_S, due - now))
                    continue
                if not onset:
                    due += period
                    if due <= now:  # behind by more than a period (a stall): no burst to catch up
                        due = now + period
                try:
                    # a bounded read of the tap (no waiting for the runner), on a worker thread
                    # all the same: its numpy calls would each wait for the GIL on the event loop
                    msg = await asyncio.to_thread(feed.message)
                except Exception:  # a bug here must not silently end the feed: say it, go on
                    log.exception("feel message failed")
                    await asyncio.sleep(1.0)
                    continue
                # one message in flight per client: one that does not take it in time is dropped
                await asyncio.wait_for(ws.send_text(json.dumps(msg)), timeout=SEND_TIMEOUT_S)
        except (WebSocketDisconnect, asyncio.TimeoutError, RuntimeError, OSError):
            pass  # a client gone, or one that stopped reading: drop it
        finally:
            reader.cancel()

    def _apply(text: str) -> None:
        """A page's message: ``{"target_m": x}``; ValueError names what is wrong."""
        try:
            msg = json.loads(text) if len(text) < FEEL_MAX_MESSAGE else None
        except RecursionError:
            msg = None
        if not isinstance(msg, dict):
            raise ValueError(f"a message must be a JSON object under {FEEL_MAX_MESSAGE} bytes")
        if "target_m" in msg:
            x = msg["target_m"]
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise ValueError(f"target_m={x!r}: must be a number")
            if isinstance(x, int) and abs(x) > 10 ** 30:
                raise ValueError(f"target_m: an integer of {len(str(abs(x)))} digits; must be finite "
                                 "and within the master's travel")
            runner.post_operator_target(x)
