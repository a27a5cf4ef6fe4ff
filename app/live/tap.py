"""The sample tap: the runner's recording, published once per chunk, read by every
screen-rate consumer from its own cursor.

The runner thread is the only writer. It appends each chunk's samples of the main run
and the twin to the tap's two rings and, when it publishes its view
(:class:`~app.live.runner.RunnerView`), marks how far the rings are published, all
under the tap's lock; nothing else is sent to it. A reader takes a :meth:`Tap.cursor`
and, once a frame, :meth:`Cursor.read` returns the samples published since that
cursor's last read (the channels it asked for, copied under the lock: a frame's worth
of them is a few hundred samples), the twin's at the same steps, and the view they
were published with. A read is bounded (``limit`` samples, the newest kept): a
cursor that fell further behind gets the newest ``limit`` and ``behind`` set, a
cursor whose run restarted (the rings cleared: a new ``epoch``; for a cursor that reads
the twin, also the twin started again) gets the newest ``limit`` samples held and
``fresh`` set; either way its block does not continue its last one and a chart starts
over from it.

The lock is held only to append a chunk (microseconds), to publish (a few
assignments) and to copy one bounded read: never across a chunk, never by the
runner waiting for a reader.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

import core

from .ring import Ring

_EMPTY = np.empty((0, 0))


@dataclass(frozen=True)
class Published:
    """What the runner published last: its view, the epochs (``epoch``: any ring
    cleared; ``main_epoch``: the main ring cleared), and the samples written to each
    ring up to then (counted from the ring's clearing)."""

    view: Any
    epoch: int
    main_epoch: int
    main: int
    twin: int
    twin_on: bool


@dataclass(frozen=True)
class Read:
    """One cursor read. ``main``: the cursor's channels x n samples, oldest first, the
    newest published last; ``twin``: its twin channels at the same steps (aligned at the
    end: fewer columns when the twin started later; None when not asked or no twin);
    ``start``: the main ring's index of ``main[:, 0]``; ``fresh``: the block does not
    continue the previous read (first read, a restart or the twin changed, or
    ``behind``); ``behind``: more was published than the limit, the oldest were
    skipped; ``view``: the runner's view published with these samples (None before the
    first publish)."""

    view: Any
    main: np.ndarray
    twin: np.ndarray | None
    start: int
    epoch: int
    fresh: bool
    behind: bool

    @property
    def n(self) -> int:
        """Main samples in this read."""
        return self.main.shape[1]


class Tap:
    """The recording's two rings (main run, twin), their counters and the lock; see the
    module docstring."""

    def __init__(self, channels: int, capacity: int):
        self.lock = threading.Lock()
        self.ring, self.twin_ring = Ring(channels, capacity), Ring(channels, capacity)
        self.written = {False: 0, True: 0}  # samples appended to each ring since it was cleared
        self.epoch = 0  # bumped whenever a ring is cleared
        self.main_epoch = 0  # bumped whenever the main ring is cleared
        self.published: Published | None = None

    # -- the writer (the runner thread) ----------------------------------------------------
    def append(self, twin: bool, block: np.ndarray) -> None:
        """Append a chunk's (channels x n) samples to one ring (not yet published)."""
        with self.lock:
            (self.twin_ring if twin else self.ring).append(block)
            self.written[twin] += block.shape[1]

    def clear(self, twin_only: bool = False) -> None:
        """Forget the samples of both rings (a restart) or of the twin's (it starts again)."""
        with self.lock:
            self.twin_ring.clear()
            self.written[True] = 0
            if not twin_only:
                self.ring.clear()
                self.written[False] = 0
                self.main_epoch += 1
            self.epoch += 1

    def publish(self, view, twin_on: bool) -> None:
        """Make every sample appended so far, and ``view``, visible to readers."""
        with self.lock:
            self.published = Published(view, self.epoch, self.main_epoch, self.written[False],
                                       self.written[True], twin_on)

    # -- readers (any thread) --------------------------------------------------------------
    def cursor(self, channels: tuple[str, ...] | None = None,
               twin_channels: tuple[str, ...] | None = None) -> Cursor:
        """A reader's own position in the tap, reading ``channels`` (default every
        channel of core.CHANNELS) of the main run and ``twin_channels`` of the twin
        (None: none)."""
        return Cursor(self, channels, twin_channels)


def _rows(channels):
    return slice(None) if channels is None else [core.CHANNELS.index(c) for c in channels]


def _copy(ring: Ring, written: int, start: int, n: int, rows) -> np.ndarray:
    """Samples ``start`` to ``start + n`` of ``ring`` (``written`` appended to it so far),
    rows ``rows``; the caller holds the lock and checked they are held."""
    i = (ring.head - (written - start)) % ring.capacity
    if i + n <= ring.capacity:  # one slice (indexing rows by a list copies already)
        block = ring.data[rows, i:i + n]
        return block.copy() if isinstance(rows, slice) else block
    return np.hstack((ring.data[rows, i:], ring.data[rows, :i + n - ring.capacity]))


class Cursor:
    """One reader's position in a :class:`Tap`: :meth:`read` returns what is new since
    its last read."""

    def __init__(self, tap: Tap, channels=None, twin_channels=None):
        self.tap = tap
        self._rows = _rows(channels)
        self._width = len(core.CHANNELS) if channels is None else len(channels)
        self._trows = _rows(twin_channels) if twin_channels is not None else None
        self._twidth = 0 if twin_channels is None else len(twin_channels)
        self._epoch: int | None = None  # the epoch its last read was in; None: the next read starts over
        self._next = 0  # the main ring's index of the next sample to return

    def restart(self) -> None:
        """The next read starts over (fresh: the newest ``limit`` samples)."""
        self._epoch = None

    def read(self, limit: int) -> Read:
        """The samples published since this cursor's last read, at most ``limit`` (the
        newest; ``behind`` if there were more); on the first read, after
        :meth:`restart` or after a restart of the run, the newest ``limit`` held."""
        limit = max(0, int(limit))
        tap = self.tap
        with tap.lock:
            pub = tap.published
            if pub is None:
                return Read(None, np.empty((self._width, 0)), None, 0, -1, True, False)
            if tap.epoch != pub.epoch:  # cleared since the last publish: nothing to read yet
                return Read(pub.view, np.empty((self._width, 0)), None, self._next, pub.epoch, False, False)
            # a cursor of the twin starts over when the twin does; one of the main run only
            # when the main run does (the twin starting leaves its samples where they were)
            epoch = pub.epoch if self._trows is not None else pub.main_epoch
            ring, written = tap.ring, tap.written[False]
            oldest = max(written - ring.count, 0)  # the oldest sample the ring still holds
            fresh = self._epoch != epoch
            start = oldest if fresh else max(self._next, oldest)
            behind = not fresh and self._next < oldest
            new = pub.main - start
            if new > limit:
                behind = not fresh or behind
                start = pub.main - limit
                new = limit
            main = _copy(ring, written, start, new, self._rows) if new > 0 else np.empty((self._width, 0))
            twin = None
            if self._trows is not None and pub.twin_on:
                tring, twritten = tap.twin_ring, tap.written[True]
                m = min(new, pub.twin, tring.count - (twritten - pub.twin))
                twin = (_copy(tring, twritten, pub.twin - m, m, self._trows) if m > 0
                        else np.empty((self._twidth, 0)))
            self._epoch, self._next = epoch, pub.main
        return Read(pub.view, main, twin, start, pub.epoch, fresh or behind, behind)


__all__ = ["Tap", "Cursor", "Read", "Published"]
