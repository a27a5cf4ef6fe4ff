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


def test_an_onset_at_the_end_of_a_read_is_reported_with_its_peak_in_the_next_message():
    """An onset in the last sample of a read has no yank yet (the filter's yank rises
    after the force): it is held for the next message, with its peak, once."""
    from app.live.tap import Read

    T = 1e-4
    t = np.arange(400) * T
    f_env = np.where(t >= 199 * T, 5.0, 0.0)  # contact from sample 199 on
    yank = np.where(t >= 199 * T, 300.0 * (t - 199 * T) / T, 0.0)  # rising after the onset
    block = np.vstack([t, f_env, yank, -f_env])  # the feed's channels: t, f_env, yank_s, f_s

    class View:
        def __init__(self, t_now):
            from types import SimpleNamespace

            import core
            self.params = core.SimParams()
            self.state = {"t": t_now, "f_env": 0.0, "x_m": 0.0}
            self.published_at = time.monotonic()
            self.stats = SimpleNamespace(drift_s=0.0)
            self.speed, self.force_control = 1.0, "PD"

    reads = [block[:, :200], block[:, 200:400]]

    class Cursor:
        def read(self, limit):
            part = reads.pop(0)
            return Read(view=View(float(part[0, -1])), main=part, twin=None, start=0, epoch=0, fresh=False,
                        behind=False)

    class Runner:
        view = View(0.0)

        def cursor(self, *a, **k):
            return Cursor()

    feed = FeelFeed(Runner())
    first = feed.message()
    assert first["impacts"] == [] and feed.holding  # the onset came in the read's last sample
    second = feed.message()
    assert [i["t"] for i in second["impacts"]] == [pytest.approx(199 * T)] and not feed.holding
    assert second["impacts"][0]["yank_peak"] > 10.0
