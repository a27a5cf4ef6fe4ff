"""core.analysis.envelope: the min/max decimator of the charts and the figures."""

import numpy as np
import pytest

from core.analysis.envelope import minmax_envelope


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


def test_the_rolling_envelope_matches_the_one_shot_envelope_of_the_same_samples():
    from core.analysis.envelope import RollingEnvelope

    rng = np.random.default_rng(7)
    n, k, cols = 20_000, 37, 50
    x = np.arange(n) * 1e-4
    ys = rng.normal(size=(3, n))
    ys[1, 5000:5100] = np.nan
    ys[2, 19_500] = 99.0  # a one-sample spike in the last window
    env = RollingEnvelope(3, k, cols)
    i0 = 1003  # not a column boundary: the envelope starts at the next one
    i = 0
    while i < n:
        m = min(int(rng.integers(1, 900)), n - i)
        env.add(i0 + i, x[i:i + m], ys[:, i:i + m])
        i += m
        end = i0 + i  # samples before 'end' are in; complete columns end at a multiple of k
        done = end // k * k
        first = max(done - cols * k, (i0 + k - 1) // k * k)
        xd, yd = env.view()
        a, b = first - i0, done - i0
        if b - a > 2 * k:  # (shorter: minmax_envelope passes the samples through)
            rx, ry = minmax_envelope(x[a:b], ys[:, a:b], (b - a) // k)
            assert np.array_equal(xd[:len(rx)], rx) and np.array_equal(yd[:, :len(rx)], ry, equal_nan=True)
        if end > done:  # the filling column: its min and max so far, in time order
            tail = ys[:, done - i0:end - i0]
            for r in range(3):
                if not np.isnan(tail[r]).all():
                    lo, hi = np.nanargmin(tail[r]), np.nanargmax(tail[r])
                    assert yd[r, -2:].tolist() == [tail[r, min(lo, hi)], tail[r, max(lo, hi)]]
    assert n - cols * k < 19_500 and 99.0 in yd  # the spike is in the window: kept


def test_a_rolling_envelope_starts_over_when_a_block_does_not_continue():
    from core.analysis.envelope import RollingEnvelope

    env = RollingEnvelope(1, 10, 5)
    env.add(0, np.arange(100.0), np.arange(100.0)[None, :])
    env.add(500, np.arange(500.0, 520.0), np.full((1, 20), -1.0))  # a gap: the run restarted
    xd, yd = env.view()
    assert xd.tolist() == [500.0, 509.0, 510.0, 519.0] and np.all(yd == -1.0)
    with pytest.raises(ValueError, match="k=0"):
        RollingEnvelope(1, 0, 5)


def test_an_envelope_over_a_window_keeps_the_window_in_about_the_columns_asked():
    from core.analysis.envelope import RollingEnvelope

    e = RollingEnvelope.over(1, 4.0, 1e-4, 250)  # the live charts at 1x
    assert (e.k, e.columns) == (160, 250) and e.k * e.columns == 40_000
    e = RollingEnvelope.over(1, 0.04, 1e-4, 250)  # at 0.01x: fewer samples than columns x 2
    assert (e.k, e.columns) == (1, 400)
