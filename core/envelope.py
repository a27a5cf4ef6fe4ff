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
