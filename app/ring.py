"""A fixed-size ring of samples (channels x time) and the chart decimator."""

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
        self.head = 0
        self.count = 0

    def append(self, block: np.ndarray) -> None:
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


def minmax_envelope(x: np.ndarray, ys: np.ndarray, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Decimate rows ``ys`` (series x samples) over ``x`` to at most 2*columns points,
    keeping each column's min and max in time order, so a one-sample spike survives.

    Returns (x_dec, ys_dec). NaNs are ignored within a column.
    """
    n = x.shape[0]
    if n <= 2 * columns:
        return x, ys
    edges = np.linspace(0, n, columns + 1).astype(np.int64)
    starts = edges[:-1]
    out_x = np.empty(2 * columns)
    out_y = np.empty((ys.shape[0], 2 * columns))
    # per-column arg-min/max via reduceat on each series; x takes the first series' order
    for i, y in enumerate(ys):
        mn = np.minimum.reduceat(y, starts)
        mx = np.maximum.reduceat(y, starts)
        out_y[i, 0::2] = mn
        out_y[i, 1::2] = mx
    # x: the column's first and last sample times keep the axis monotonic
    out_x[0::2] = x[starts]
    out_x[1::2] = x[edges[1:] - 1]
    return out_x, out_y
