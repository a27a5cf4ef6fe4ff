"""What viser still has to send a browser: the bytes of file downloads queued for it.

The GUI's CSV export is served over HTTP (:data:`app.web.viser_port.EXPORT_PATH`); this count
keeps any viser download bounded too. viser queues a download as 1 MB parts in the
client's own message buffer and moves
them to the socket's write buffer as the client reads. A part still in the message
buffer means that export has not left; until it has, a new export for that client is
refused with a notification, and so is any export while MAX_QUEUED_BYTES wait to be
sent to all clients together (their message buffers and socket buffers). Reading the
message buffer uses viser 1.1 internals, pinned in pyproject.toml; if they change, the
per-client check degrades to allowing the export (the total still holds).
"""

from __future__ import annotations

from viser import _messages

MAX_QUEUED_BYTES = 64 * 1024 * 1024


def pending_download_bytes(client) -> int:
    """Bytes of file downloads queued for ``client`` and not yet sent."""
    try:
        queued = list(client._websock_connection.get_message_buffer().message_from_id.values())
    except (AttributeError, RuntimeError):  # another viser version, or the dict changed: allow
        return 0
    return sum(len(m.content) for m in queued if isinstance(m, _messages.FileTransferPart))
