"""GUI callbacks that act for a user: one wrapper for every control of the panel and its
folders, so a refusal and an unexpected error are handled the same way everywhere."""

from __future__ import annotations

import logging
from collections.abc import Callable

log = logging.getLogger("yanksim.panel")


def user_action(fn: Callable, refuse: Callable, errors=None) -> Callable:
    """An async viser ``on_update`` callback that runs ``fn(event)`` for a user's change.

    Programmatic updates (``event.client is None``, the panel pulling in a change made
    elsewhere) are ignored. A ``ValueError`` (a refused value) goes to
    ``refuse(client, error)``, which tells the user and puts the control back; any other
    exception is logged, counted in ``errors`` (an ``app.live.stats.ErrorCount``) and refused
    the same way, so a GUI callback never breaks the app.
    """
    async def cb(event):
        if event.client is None:
            return
        try:
            fn(event)
        except ValueError as e:
            refuse(event.client, e)
        except Exception as e:
            log.exception("GUI callback failed")
            if errors is not None:
                errors.add()
            refuse(event.client, e)
    return cb
