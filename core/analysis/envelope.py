"""A min/max envelope: decimate a signal for drawing without losing its extremes.

A chart a few hundred pixels wide cannot show 40,000 samples, and plain subsampling
drops a 100 us impact spike. :func:`minmax_envelope` splits the samples into equal
columns and keeps, for each, its smallest and largest value in the order they occur,
each at its own time: a one-sample spike always survives, and the decimated curve
goes up and down as the signal did.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def minmax_envelope(x, ys, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Decimate rows ``ys`` (series x samples) over ``x`` to at most ``2 * columns`` points.

    Parameters
    ----------
    x : (n,) array
        The abscissa, non-decreasing (time).
    ys : (m, n) array
        The series.
    columns : int
        The number of columns; each keeps two samples (its min and max).

    Returns
    -------
    x_dec : (2 columns,) array
        For each column, its first and last sample times (shared by every series, so
        the abscissa is monotonic; an extreme is drawn at most one column away).
    ys_dec : (m, 2 columns) array
        Each series' min and max per column, in the order they occur in the column.
        NaNs are ignored; a column of NaNs only stays NaN. If n <= 2 columns, the
        input is returned unchanged. When n is not a multiple of the column width the
        oldest few samples are dropped (at most one column's worth minus one).
    """
    x = np.asarray(x, dtype=float)
    ys = np.atleast_2d(np.asarray(ys, dtype=float))
    n = x.shape[0]
    if n <= 2 * columns:
        return x, ys
    k = n // columns
    out_x = np.empty(2 * columns)
    out_y = np.empty((ys.shape[0], 2 * columns))
    _envelope(x, ys, n - k * columns, k, out_x, out_y)
    return out_x, out_y


@njit(cache=True, nogil=True)
def _envelope(x, ys, start, k, out_x, out_y):
    """One pass over the samples from ``start``: columns of ``k`` (the live charts run
    this on 40,000 samples x 4 series, 12.5 times a second)."""
    columns = out_x.shape[0] // 2
    for c in range(columns):
        a = start + c * k
        out_x[2 * c] = x[a]
        out_x[2 * c + 1] = x[a + k - 1]
        for i in range(ys.shape[0]):
            lo = hi = -1
            for j in range(a, a + k):
                v = ys[i, j]
                if v != v:  # NaN: ignored
                    continue
                if lo < 0 or v < ys[i, lo]:
                    lo = j
                if hi < 0 or v > ys[i, hi]:
                    hi = j
            if lo < 0:
                out_y[i, 2 * c] = out_y[i, 2 * c + 1] = np.nan
            else:
                out_y[i, 2 * c] = ys[i, min(lo, hi)]
                out_y[i, 2 * c + 1] = ys[i, max(lo, hi)]


class RollingEnvelope:
    """:func:`minmax_envelope` of a stream, kept up to date column by column.

    Sample number ``i`` (counted from any fixed origin, e.g. the control step) falls in
    column ``i // k``; a column's min and max are computed once, when its last sample
    arrives, and the newest ``columns`` complete columns are kept, so an update costs
    only the samples that are new (the live charts: ~800 a frame instead of 40,000).
    :meth:`view` adds the column still filling.

    Parameters
    ----------
    rows : int
        The number of series.
    k : int
        Samples per column (>= 1).
    columns : int
        Complete columns kept (>= 1).
    """

    def __init__(self, rows: int, k: int, columns: int):
        if k < 1 or columns < 1 or rows < 1:
            raise ValueError(f"rows={rows}, k={k}, columns={columns}: each must be >= 1")
        self.rows, self.k, self.columns = rows, k, columns
        self._x = np.empty(2 * columns)
        self._y = np.empty((rows, 2 * columns))
        self._done = 0  # complete columns held (<= columns), the newest at the ring's head
        self._head = 0
        self._px = np.empty(k)
        self._py = np.empty((rows, k))
        self._fill = 0  # samples in the column filling
        self.next = None  # the sample number add() continues from (None: nothing yet)

    @classmethod
    def over(cls, rows: int, seconds: float, T: float, columns: int) -> RollingEnvelope:
        """An envelope of ``rows`` series sampled every ``T`` seconds that keeps the last
        ``seconds`` in about ``columns`` columns (at most 2 x ``columns`` when ``seconds``
        holds fewer than 2 x ``columns`` samples, one a column)."""
        n = max(1, int(round(seconds / T)))
        k = max(1, n // columns)
        return cls(rows, k, max(1, n // k))

    def add(self, i0: int, x, ys) -> None:
        """Samples ``i0``, ``i0 + 1``, ... (``x``: (n,), ``ys``: (rows, n)). A block that does
        not continue the previous one (``i0 != self.next``) starts the envelope over, from
        the first column boundary in it."""
        x = np.asarray(x, dtype=float)
        ys = np.asarray(ys, dtype=float)
        n = x.shape[0]
        if n == 0:
            return
        if self.next is None or i0 != self.next:
            self._done = self._head = self._fill = 0
            skip = (-i0) % self.k  # start at a column's first sample, as minmax_envelope drops the oldest
            x, ys, i0, n = x[skip:], ys[:, skip:], i0 + skip, n - skip
            if n <= 0:
                return
        self.next = i0 + n
        j = 0
        if self._fill:  # complete the filling column first
            m = min(self.k - self._fill, n)
            self._px[self._fill:self._fill + m] = x[:m]
            self._py[:, self._fill:self._fill + m] = ys[:, :m]
            self._fill += m
            j = m
            if self._fill == self.k:
                self._push(self._px, self._py, 1)
                self._fill = 0
        whole = (n - j) // self.k
        if whole:
            self._push(x[j:j + whole * self.k], ys[:, j:j + whole * self.k], whole)
            j += whole * self.k
        rest = n - j
        if rest:
            self._px[:rest] = x[j:]
            self._py[:, :rest] = ys[:, j:]
            self._fill = rest

    def _push(self, x, ys, count: int) -> None:
        if count > self.columns:  # only the newest fit
            drop = (count - self.columns) * self.k
            x, ys, count = x[drop:], ys[:, drop:], self.columns
        ox = np.empty(2 * count)
        oy = np.empty((self.rows, 2 * count))
        _envelope(x, ys, 0, self.k, ox, oy)
        for c in range(count):
            h = self._head
            self._x[2 * h:2 * h + 2] = ox[2 * c:2 * c + 2]
            self._y[:, 2 * h:2 * h + 2] = oy[:, 2 * c:2 * c + 2]
            self._head = (h + 1) % self.columns
        self._done = min(self.columns, self._done + count)

    def view(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, ys) oldest first: two points per complete column, as :func:`minmax_envelope`
        gives them, then the filling column's min and max so far."""
        order = (np.arange(self._done) + self._head - self._done) % self.columns
        idx = np.empty(2 * self._done, dtype=np.int64)
        idx[0::2], idx[1::2] = 2 * order, 2 * order + 1
        x, y = self._x[idx], self._y[:, idx]
        if self._fill:
            ox, oy = np.empty(2), np.empty((self.rows, 2))
            _envelope(self._px[:self._fill], self._py[:, :self._fill], 0, self._fill, ox, oy)
            x, y = np.r_[x, ox], np.hstack([y, oy])
        return x, y
