"""Which Host and Origin headers the servers answer: one policy for both ports.

A browser visiting any web site can make requests to 127.0.0.1: a cross-site form or
``fetch`` (its ``Origin`` names the other site) or, after DNS rebinding, a request
whose ``Host`` is the attacker's name. Both ports (the FastAPI app and viser's
websocket) therefore answer only the host names the server was started for (the
loopback names, the ``--host`` value, and any ``--allow-host``), and refuse a request
whose ``Origin`` is not a page of this server. Clients that send no Origin (curl,
scripts) are not browsers driven by another site and are let through.
"""

from __future__ import annotations

from collections.abc import Iterable
from urllib.parse import urlsplit

LOOPBACK = ("127.0.0.1", "localhost", "::1")
ANY_INTERFACE = ("0.0.0.0", "::", "")


def _hostname(host_header: str) -> str:
    """'example:8000' -> 'example', '[::1]:8080' -> '::1'."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1:h.find("]")] if "]" in h else h
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


class HostPolicy:
    """Allowed host names, and the ports whose pages may call the servers (empty: any)."""

    def __init__(self, host: str = "127.0.0.1", allow: Iterable[str] = (), ports: Iterable[int] = ()):
        names = set(LOOPBACK) | {a.strip().lower() for a in allow if a.strip()}
        if host not in ANY_INTERFACE:
            names.add(host.lower())
        self.hosts = frozenset(names)
        self.ports = set(ports)

    def host_ok(self, host_header: str | None) -> bool:
        """Is this Host header one of ours? (None: an HTTP/1.0 request without one.)"""
        return host_header is None or _hostname(host_header) in self.hosts

    def origin_ok(self, origin: str | None) -> bool:
        """Is this Origin header a page of this server? (None: not sent, not a browser.)"""
        if origin is None:
            return True
        try:
            u = urlsplit(origin.strip())
            port = u.port
        except ValueError:
            return False
        if u.scheme not in ("http", "https") or (u.hostname or "") not in self.hosts:
            return False
        return not self.ports or port in self.ports

    def refusal(self, host_header: str | None, origin: str | None) -> str:
        """'' if the request may go on, else why not (for a 4xx body)."""
        if not self.host_ok(host_header):
            return (f"Host {host_header!r} is not served here (allowed: {', '.join(sorted(self.hosts))}; "
                    "start with --allow-host NAME to add one)")
        if not self.origin_ok(origin):
            return f"Origin {origin!r} may not drive this simulator (requests from other sites are refused)"
        return ""
