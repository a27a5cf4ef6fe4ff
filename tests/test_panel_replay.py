"""The Replay folder's comparison (app.panel_replay.compare) from a live runner: the
replay over the same steps in the same mode is the live run itself; in the other mode
the same hand gives another force."""

import time

import numpy as np
import pytest

import core
from app.panel_replay import CHANNELS, compare
from app.runner import Runner


@pytest.fixture(scope="module")
def driven():
    r = Runner(scenario="spring", force_control="PD")
    r.start()
    try:
        for x in (0.04, 0.05, 0.035, 0.045):
            time.sleep(0.4)
            r.set_operator_target(x)
        time.sleep(0.5)
        logd = r.input_log(10.0)
        live = r.samples(12.5, channels=CHANNELS)
    finally:
        r.stop()
    return logd, live


def test_same_mode_replay_is_the_live_run(driven):
    logd, live = driven
    c = compare(live, core.replay(logd))
    assert c["n"] > 10_000
    assert np.array_equal(c["live"]["force"], c["replay"]["force"])
    assert c["live"]["peak_N"] == c["replay"]["peak_N"] > 0.5


def test_other_mode_replay_shows_the_same_hand_through_p(driven):
    logd, live = driven
    rep = core.replay(logd, force_control="P")
    c = compare(live, rep)
    assert np.array_equal(rep.target[:c["n"]], core.replay(logd).target[:c["n"]])  # the same hand
    assert not np.allclose(c["live"]["force"], c["replay"]["force"], atol=1e-3)
    assert np.isfinite(c["replay"]["peak_N"]) and c["t"][-1] == 0.0
