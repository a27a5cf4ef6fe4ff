"""core.envelope: the min/max decimator of the charts and the figures."""

import numpy as np

from core.envelope import minmax_envelope


def test_a_one_sample_spike_always_survives():
    n = 40_000  # 4 s at 10 kHz
    x = np.arange(n) * 1e-4
    y = np.sin(x)
    y[12_345] = 80.0  # a 100 us impact
    y[30_001] = -55.0
    xd, yd = minmax_envelope(x, y[None, :], 300)
    assert len(xd) == 600 and yd.shape == (1, 600)
    assert yd.max() == 80.0 and yd.min() == -55.0
    assert np.all(np.diff(xd) >= 0)


def test_each_column_keeps_its_extremes_in_time_order():
    x = np.arange(8.0)
    # column 1 falls (max first), column 2 rises (min first)
    y = np.array([[5.0, 4.0, 3.0, 2.0, 0.0, 1.0, 2.0, 9.0]])
    xd, yd = minmax_envelope(x, y, 2)
    assert yd.tolist() == [[5.0, 2.0, 0.0, 9.0]]
    assert xd.tolist() == [0.0, 3.0, 4.0, 7.0]


def test_nan_is_ignored_and_an_all_nan_column_stays_nan():
    x = np.arange(9.0)
    y = np.array([[np.nan, 1.0, 3.0, np.nan, np.nan, np.nan, 2.0, np.nan, -1.0]])
    xd, yd = minmax_envelope(x, y, 3)
    assert yd[0, :2].tolist() == [1.0, 3.0]
    assert np.all(np.isnan(yd[0, 2:4]))
    assert yd[0, 4:].tolist() == [2.0, -1.0]


def test_short_series_pass_through_and_uneven_lengths_drop_the_oldest():
    x = np.arange(500.0)
    y = np.cos(x)[None, :]
    xs, ys = minmax_envelope(x, y, 300)
    assert np.array_equal(xs, x) and np.array_equal(ys, y)
    assert np.shares_memory(xs, x) and np.shares_memory(ys, y)  # not even copied
    x = np.arange(1001.0)
    xd, yd = minmax_envelope(x, x[None, :], 100)
    assert xd[0] == 1.0 and xd[-1] == 1000.0  # sample 0 dropped, the newest kept
    assert yd.shape == (1, 200)
