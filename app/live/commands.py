"""The command path: functions submitted from any thread, applied by one thread.

Every change to the simulation (a gain, the mode, the scenario, the hand target, a
copy of the recording) is a command. Callers submit it and wait for its result; the
runner thread applies queued commands between chunks, one after another in the order
they were submitted, so the simulation is only ever touched by that one thread.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any


class CommandQueue:
    """A FIFO of (function, future); :meth:`drain` runs them on the calling thread."""

    def __init__(self):
        self._queue: collections.deque = collections.deque()  # append/popleft are thread-safe
        self.wake = threading.Event()  # set on submit, so the applying thread wakes at once

    def submit(self, fn: Callable[[], Any]) -> Future:
        """Queue ``fn``; its result (or exception) arrives in the returned future."""
        fut: Future = Future()
        self._queue.append((fn, fut))
        self.wake.set()
        return fut

    def drain(self, after_each: Callable[[], None] = lambda: None, budget_s: float = 0.005) -> int:
        """Run queued commands in order until the queue is empty or ``budget_s`` has
        passed (the rest wait for the next call, so a burst cannot stall the caller's
        other work). ``after_each`` runs after every command and before its future is
        resolved: the runner publishes its new state there, so a caller that sees its
        command done also sees its effect. Returns the number of commands run."""
        n = 0
        end = time.perf_counter() + budget_s
        while self._queue:
            fn, fut = self._queue.popleft()
            n += 1
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                result, error = fn(), None
            except BaseException as e:  # handed to the caller, never raised here
                result, error = None, e
            after_each()
            if error is None:
                fut.set_result(result)
            else:
                fut.set_exception(error)
            if time.perf_counter() > end:
                break
        if self._queue:
            self.wake.set()
        return n

    def __len__(self) -> int:
        return len(self._queue)
