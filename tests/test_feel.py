"""The feel feed (app.web.feel) from a real runner: impacts found at their onsets with their
peak yank, nothing in free motion, the ringing frequency of a known signal, and the
instant each impact was due on the wall clock."""

import time

import numpy as np
import pytest

from app.live.runner import Runner
from app.web.feel import FeelFeed, hum_frequency


@pytest.fixture
def runner():
    r = Runner(scenario="nail")
    r.start()
    yield r
    r.stop()


def _collect(feed, seconds):
    msgs, t0 = [], time.monotonic()
    while time.monotonic() - t0 < seconds:
        msgs.append(feed.message())
        time.sleep(1 / 60)
    return msgs


def test_free_motion_gives_no_impacts_and_no_force(runner):
    runner.set_scenario("free")
    feed = FeelFeed(runner)
    msgs = _collect(feed, 0.5)
    assert all(m["impacts"] == [] and m["f_max"] == 0.0 and not m["contact"] for m in msgs)
    assert msgs[-1]["rail"] == [runner.view.params.master.x_min_m, runner.view.params.master.x_max_m]


def test_hammer_blows_are_impacts_with_their_yank_and_the_instant_they_were_due(runner):
    runner.set_operator("hammer")
    feed = FeelFeed(runner)
    msgs = _collect(feed, 2.5)
    impacts = [i for m in msgs for i in m["impacts"]]
    period = runner.view.params.operator.hammer_period_s
    assert len(impacts) >= int(2.0 / period) - 1, (len(impacts), period)  # about one onset a blow
    assert all(i["yank_peak"] > 10.0 and i["f_peak"] > 0.0 for i in impacts)
    ts = np.array([i["t"] for i in impacts])
    assert np.all(np.diff(ts) > 0)  # each onset once, in order
    # the runner paces to the wall clock: an impact was due no later than the message
    # that reports it, and not long before (the feed's period plus a runner chunk)
    for m in msgs:
        for i in m["impacts"]:
            assert -5.0 < m["wall_ms"] - i["wall_ms"] < 250.0, (m["wall_ms"], i)


def test_hum_frequency_of_a_ringing_contact_and_none_out_of_contact():
    t = np.arange(0, 0.3, 1e-4)
    f_s = -5.0 + 0.5 * np.sin(2 * np.pi * 40.0 * t + 0.3)
    assert hum_frequency(t, f_s, np.full_like(t, 5.0)) == pytest.approx(40.0, rel=0.05)
    touching = np.full_like(t, 5.0)
    touching[100] = 0.0  # one sample out of contact: a bounce, not a hum
    assert hum_frequency(t, f_s, touching) == 0.0


def test_a_feel_feed_outlives_the_http_head_deadline_and_the_ninth_is_refused(server):
    """The page's feed must not be closed by the HTTP server's deadline for request heads
    (app.web.connections: 5 s; it once was, and the page reconnected every 5 s), and the
    number of feeds is capped (each copies samples at FEED_HZ)."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect  # sync: the browser tests' loop may be running

    from app.web.connections import HEAD_TIMEOUT_S
    from app.web.feel import MAX_CLIENTS

    url = server.url.replace("http://", "ws://") + "/ws/feel"
    socks = [connect(url) for _ in range(MAX_CLIENTS)]
    try:
        extra = connect(url)
        with pytest.raises(ConnectionClosed) as closed:
            extra.recv(timeout=5.0)
        assert closed.value.rcvd.code == 1013
        t0 = time.monotonic()
        while time.monotonic() - t0 < HEAD_TIMEOUT_S + 2.0:
            for s in socks:
                s.recv(timeout=5.0)  # every feed still flowing
    finally:
        for s in socks:
            s.close()
