"""The GUI's values checked as a client sent them, before viser applies them.

viser casts a control's new value to the type of its current one before any callback
sees it (``bool("no")`` is True, ``float("550")`` is 550.0, ``float(True)`` is 1.0),
and a client can send any value, whatever the widget's range. So a callback cannot
tell a string or a boolean from a number, nor refuse it before the server's widget has
taken it and told the other browsers. :class:`GuiGuard` sits in front of viser's
handler of ``GuiUpdateMessage``: a control with a rule (:meth:`GuiGuard.number`,
:meth:`GuiGuard.boolean`) has the raw value checked with the HTTP API's rule book (a
number is a JSON number, not a string or a boolean, finite, within the widget's range
and the parameter's own bounds from ``core.params.constraints``; a boolean is true or
false); a refused one never reaches viser: the sender gets a notification naming the
value and the rule, its widget is put back to the value in force, and nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from viser import _messages

_BOUND_TEXT = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
_BOUND_OK = {"gt": lambda v, b: v > b, "ge": lambda v, b: v >= b, "lt": lambda v, b: v < b,
             "le": lambda v, b: v <= b}


def _shown(v) -> str:
    text = "true" if v is True else "false" if v is False else repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def check_number(label: str, value, lo: float, hi: float, rule: dict | None = None,
                 to_param: Callable[[float], float] = float, param: str = "") -> float:
    """``value`` as a client sent it: a number (not a boolean or a string), finite, in
    [lo, hi] (the widget's range) and, once ``to_param`` made it a parameter value,
    within ``rule`` (core.params.constraints of ``param``). ValueError names the value
    and the rule; returns the number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{label} = {_shown(value)}: must be a number (not a string or a boolean); "
                         "nothing changed")
    v = float(value) if abs(value) < 1e308 else math.inf
    if not math.isfinite(v) or not lo <= v <= hi:
        raise ValueError(f"{label} = {_shown(value)}: outside the control's range [{lo:g}, {hi:g}]; "
                         "nothing changed")
    p = to_param(v)
    for k, b in (rule or {}).items():
        if k in _BOUND_OK and not _BOUND_OK[k](p, b):
            raise ValueError(f"{label} = {_shown(value)}: {param} = {p:g} must be {_BOUND_TEXT[k]} {b:g}; "
                             "nothing changed")
    return v


def check_boolean(label: str, value) -> bool:
    """``value`` must be true or false (not "no", 0 or 1)."""
    if not isinstance(value, bool):
        raise ValueError(f"{label} = {_shown(value)}: must be true or false; nothing changed")
    return value


class GuiGuard:
    """Checks client messages for the controls given a rule; one per viser server
    (:func:`guard_of`)."""

    def __init__(self, server, refuse: Callable[[object, Exception], None] | None = None):
        self.server = server
        gui = server.gui
        self._iface = gui._websock_interface
        self._inner = gui._handle_gui_updates
        self._iface.unregister_handler(_messages.GuiUpdateMessage, self._inner)
        self._iface.register_handler(_messages.GuiUpdateMessage, self._handle)
        self._rules: dict[str, tuple[object, Callable]] = {}
        self.refused = 0
        self._refuse = refuse or (lambda client, err: client.add_notification(
            "Refused", str(err), color="red", auto_close_seconds=6.0))

    def rule(self, handle, check: Callable[[object], object]) -> None:
        """``check(raw value)`` raises ValueError to refuse a client's new value of ``handle``."""
        self._rules[handle._impl.uuid] = (handle, check)

    def number(self, handle, label: str, param: str = "", to_param: Callable[[float], float] = float) -> None:
        """A slider or number: within its own range and ``param``'s core bounds."""
        import core

        rule = core.params.constraints(param) if param else {}
        self.rule(handle, lambda v: check_number(label, v, handle.min, handle.max, rule, to_param, param))

    def boolean(self, handle, label: str) -> None:
        """A checkbox: true or false only."""
        self.rule(handle, lambda v: check_boolean(label, v))

    def choice(self, handle, label: str) -> None:
        """A dropdown: one of its options, as a string."""
        def check(v):
            if not isinstance(v, str) or v not in handle.options:
                raise ValueError(f"{label} = {_shown(v)}: must be one of {list(handle.options)}; "
                                 "nothing changed")
        self.rule(handle, check)

    async def _handle(self, client_id, message) -> None:
        entry = self._rules.get(message.uuid)
        if entry is not None and "value" in message.updates:
            handle, check = entry
            try:
                check(message.updates["value"])
            except ValueError as e:
                self.refused += 1
                client = self.server._connected_clients.get(client_id)
                if client is not None:
                    # the sender's widget shows what it sent: put it back to the value in force
                    client._websock_connection.queue_message(
                        _messages.GuiUpdateMessage(message.uuid, {"value": handle.value}))
                    self._refuse(client, e)
                return
        await self._inner(client_id, message)


def guard_of(server) -> GuiGuard:
    """The server's GuiGuard (made on first use)."""
    g = getattr(server, "_yanksim_gui_guard", None)
    if g is None:
        g = GuiGuard(server)
        server._yanksim_gui_guard = g
    return g
