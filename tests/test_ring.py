"""The sample ring."""

import numpy as np

from app.live.ring import Ring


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
