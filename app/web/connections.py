"""Connection limits for both servers: a deadline for each request head and a cap on
open connections, so idle or dripping sockets (slowloris) cannot hold the process's
descriptors and starve real requests.

- HTTP (uvicorn's h11 protocol): a connection must deliver each complete request head
  within ``head_timeout_s`` of opening or of its previous response; at most
  ``max_connections`` are open, and a new one beyond that evicts the oldest that is
  not in the middle of a request (none free: the newcomer gets a 503 and is closed).
- viser's websocket port: the same cap, evicting the oldest connection still in its
  opening handshake (websockets' own ``open_timeout`` is the head deadline there).
"""

from __future__ import annotations

import collections
import logging
import resource

from uvicorn.protocols.http.h11_impl import H11Protocol

from ..live.stats import RateLimitedLog

log = logging.getLogger("yanksim.connections")
HEAD_TIMEOUT_S = 5.0
MAX_HTTP_CONNECTIONS = 256
MAX_WS_CONNECTIONS = 64


def raise_descriptor_limit() -> int:
    """Lift the soft limit on open descriptors to the hard one; returns the new limit."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft < hard:
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
            soft = hard
        except (ValueError, OSError):
            pass
    return soft


class _Book:
    """Open connections, oldest first (an ordered set)."""

    def __init__(self, cap: int):
        self.cap = cap
        self.open: collections.OrderedDict = collections.OrderedDict()
        self.evicted = 0
        self.refused = 0
        self.log = RateLimitedLog(log, interval_s=10.0)

    def admit(self, conn, idle) -> bool:
        """Register ``conn``; evict the oldest idle one (``idle(c)`` says) if at the cap.
        False: every slot is busy, refuse ``conn``."""
        while len(self.open) >= self.cap:
            victim = next((c for c in self.open if idle(c)), None)
            if victim is None:
                self.refused += 1
                self.log.warning("%d connections open, all busy: refusing a new one", len(self.open))
                return False
            self.open.pop(victim)
            self.evicted += 1
            self.log.warning("%d connections open: closed the oldest idle one", self.cap)
            victim.evict()
        self.open[conn] = None
        return True

    def leave(self, conn) -> None:
        self.open.pop(conn, None)


def guarded_h11(head_timeout_s: float = HEAD_TIMEOUT_S, max_connections: int = MAX_HTTP_CONNECTIONS):
    """An h11 protocol class for uvicorn (``Config(http=...)``) with the head deadline
    and the connection cap; each call makes a class with its own book of connections."""
    book = _Book(max_connections)

    class GuardedH11Protocol(H11Protocol):
        """uvicorn's h11 protocol with a request-head deadline and a connection cap."""

        def connection_made(self, transport) -> None:  # noqa: D102 (asyncio.Protocol)
            super().connection_made(transport)
            self._deadline = None
            if not book.admit(self, lambda c: c._between_requests()):
                transport.write(b"HTTP/1.1 503 Service Unavailable\r\ncontent-length: 0\r\n"
                                b"connection: close\r\n\r\n")
                transport.close()
                return
            self._await_head()

        def connection_lost(self, exc) -> None:  # noqa: D102
            book.leave(self)
            if self._deadline is not None:
                self._deadline.cancel()
            super().connection_lost(exc)

        def handle_events(self) -> None:  # noqa: D102
            before = self.cycle
            super().handle_events()
            if self.cycle is not before and self.cycle is not None and self._deadline is not None:
                self._deadline.cancel()  # a complete head arrived: the request is on its way
                self._deadline = None

        def handle_websocket_upgrade(self, event) -> None:  # noqa: D102
            # the connection becomes a websocket (another protocol object owns it now):
            # no request head is due any more, so the deadline must not close it
            if self._deadline is not None:
                self._deadline.cancel()
                self._deadline = None
            book.leave(self)
            super().handle_websocket_upgrade(event)

        def on_response_complete(self) -> None:  # noqa: D102
            super().on_response_complete()
            if not self.transport.is_closing():
                self._await_head()  # keep-alive: the next head has the same deadline

        def _await_head(self) -> None:
            if self._deadline is not None:
                self._deadline.cancel()
            self._deadline = self.loop.call_later(head_timeout_s, self._head_late)

        def _head_late(self) -> None:
            self._deadline = None
            if self._between_requests() and not self.transport.is_closing():
                self.transport.close()

        def _between_requests(self) -> bool:
            return self.cycle is None or self.cycle.response_complete

        def evict(self) -> None:
            """Closed to make room for a newer connection."""
            if self._deadline is not None:
                self._deadline.cancel()
                self._deadline = None
            self.transport.close()

    GuardedH11Protocol.book = book
    return GuardedH11Protocol


def guarded_websocket_connection(base, max_connections: int = MAX_WS_CONNECTIONS):
    """A subclass of websockets' ``ServerConnection`` ``base`` (passed to its ``serve`` as
    ``create_connection``) that caps open connections, evicting the oldest one still in
    its opening handshake."""
    from websockets.protocol import State

    book = _Book(max_connections)

    class GuardedConnection(base):
        """A websocket server connection that counts itself against the cap."""

        def connection_made(self, transport) -> None:  # noqa: D102
            super().connection_made(transport)
            if not book.admit(self, lambda c: c.protocol.state is State.CONNECTING):
                transport.abort()

        def connection_lost(self, exc) -> None:  # noqa: D102
            book.leave(self)
            super().connection_lost(exc)

        def evict(self) -> None:
            """Closed to make room for a newer connection."""
            self.transport.abort()

    GuardedConnection.book = book
    return GuardedConnection
