"""A fixed-size ring of samples (channels x time); the charts decimate it with
:func:`core.analysis.envelope.minmax_envelope`."""

from __future__ import annotations

import numpy as np


class Ring:
    """The last ``capacity`` samples of ``channels`` rows; allocation only at creation."""

    def __init__(self, channels: int, capacity: int):
        self.data = np.zeros((channels, capacity))
        self.capacity = capacity
        self.head = 0  # index of the next write
        self.count = 0

    def clear(self) -> None:
        """Forget every sample (the capacity stays)."""
        self.head = 0
        self.count = 0

    def append(self, block: np.ndarray) -> None:
        """Append a (channels x n) block, overwriting the oldest samples when full."""
        n = block.shape[1]
        if n >= self.capacity:
            self.data[:, :] = block[:, -self.capacity:]
            self.head, self.count = 0, self.capacity
            return
        end = self.head + n
        if end <= self.capacity:
            self.data[:, self.head:end] = block
        else:
            k = self.capacity - self.head
            self.data[:, self.head:] = block[:, :k]
            self.data[:, :n - k] = block[:, k:]
        self.head = end % self.capacity
        self.count = min(self.capacity, self.count + n)

    def last(self, n: int) -> np.ndarray:
        """A copy of the newest min(n, count) samples, oldest first."""
        n = max(0, min(int(n), self.count))
        start = (self.head - n) % self.capacity
        if start + n <= self.capacity:
            return self.data[:, start:start + n].copy()
        return np.hstack((self.data[:, start:], self.data[:, :self.head]))
