"""The GUI's CSV export: formatted off viser's event loop, one at a time, with one
export in flight per browser and a bound on what all browsers have queued, so clients
that never read cannot make the server queue export after export.

viser queues a download as 1 MB parts in the client's own message buffer and moves
them to the socket's write buffer as the client reads. A part still in the message
buffer means that export has not left; until it has, a new export for that client is
refused with a notification, and so is any export while MAX_QUEUED_BYTES wait to be
sent to all clients together (their message buffers and socket buffers). Reading the
message buffer uses viser 1.1 internals, pinned in pyproject.toml; if they change, the
per-client check degrades to allowing the export (the total still holds).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from viser import _messages

from core.simulation import samples_csv

MAX_QUEUED_BYTES = 64 * 1024 * 1024
_preparing: set[int] = set()  # clients whose export is being formatted (viser's loop only)


def pending_download_bytes(client) -> int:
    """Bytes of file downloads queued for ``client`` and not yet sent."""
    try:
        queued = list(client._websock_connection.get_message_buffer().message_from_id.values())
    except (AttributeError, RuntimeError):  # another viser version, or the dict changed: allow
        return 0
    return sum(len(m.content) for m in queued if isinstance(m, _messages.FileTransferPart))


async def send_csv(client, runner, seconds: float, queued: Callable[[], int] = lambda: 0) -> None:
    """Send the last ``seconds`` of samples to ``client`` as a CSV download. The copy
    waits on the runner's command path and the formatting runs in a worker thread, so
    viser's event loop (every viewer's updates) never waits for either. ``queued()``:
    bytes waiting to be sent to all clients together."""
    left = pending_download_bytes(client)
    if left or client.client_id in _preparing:
        raise ValueError(f"export refused: the previous one is still being prepared or sent to this "
                         f"browser ({left / 1e6:.1f} MB left); try again when it has arrived")
    if _preparing:
        raise ValueError("export refused: another browser's export is being prepared; try again "
                         "in a moment")
    waiting = queued()
    if waiting > MAX_QUEUED_BYTES:
        raise ValueError(f"export refused: {waiting / 1e6:.0f} MB are still waiting to be sent to the "
                         "browsers; try again when they have arrived")
    _preparing.add(client.client_id)
    try:
        data = await asyncio.to_thread(runner.samples, seconds)
        text = await asyncio.to_thread(lambda: samples_csv(data).encode())
        client.send_file_download("yanksim.csv", text)
    finally:
        _preparing.discard(client.client_id)
