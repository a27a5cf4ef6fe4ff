"""The sample ring and the chart decimator."""

import numpy as np

from app.ring import Ring, minmax_envelope


def test_ring_keeps_the_newest_samples_in_order_across_wraps():
    r = Ring(2, 100)
    t = 0
    for n in (30, 50, 70, 1, 250, 13):
        blk = np.vstack([np.arange(t, t + n), -np.arange(t, t + n)]).astype(float)
        r.append(blk)
        t += n
    last = r.last(100)
    assert np.array_equal(last[0], np.arange(t - 100, t))
    assert np.array_equal(last[1], -last[0])
    assert r.last(5).shape == (2, 5) and r.last(1000).shape == (2, 100)
    r.clear()
    assert r.last(10).shape == (2, 0)


def test_envelope_never_drops_a_one_sample_spike():
    n = 40_000  # 4 s at 10 kHz
    x = np.arange(n) * 1e-4
    y = np.sin(x)
    y[12_345] = 80.0  # a 100 us impact
    y[30_001] = -55.0
    xd, yd = minmax_envelope(x, y[None, :], 300)
    assert len(xd) == 600 and yd.shape == (1, 600)
    assert yd.max() == 80.0 and yd.min() == -55.0
    assert np.all(np.diff(xd) >= 0)
    # short series pass through untouched: the same values, not even copied
    xs, ys = minmax_envelope(x[:500], y[None, :500], 300)
    assert np.array_equal(xs, x[:500]) and np.array_equal(ys, y[None, :500])
    assert np.shares_memory(xs, x) and np.shares_memory(ys, y)
