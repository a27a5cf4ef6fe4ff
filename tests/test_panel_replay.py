"""The Replay folder's comparison (app.gui.sections.replay.compare) from a live runner: the
replay over the same steps in the same mode is the live run itself; in the other mode
the same hand gives another force."""

import time

import numpy as np
import pytest

import core
from app.gui.sections.replay import CHANNELS, compare
from app.live.runner import Runner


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


def test_strikes_are_scored_in_both_runs_as_the_impact_view_scores_them():
    """A scripted hammer on the nail: the replay in the same mode finds the live run's
    strikes, each with its peak force and depth gained; in the other mode the same
    blows strike with other forces."""
    r = Runner(scenario="nail", force_control="PD")
    r.start()
    try:
        r.set_operator("hammer")
        time.sleep(3.0)
        logd = r.input_log(10.0)
        live = r.samples(12.5, channels=CHANNELS)
    finally:
        r.stop()
    same = compare(live, core.replay(logd))
    ls, rs = same["live"]["strikes"], same["replay"]["strikes"]
    assert len(ls["onsets"]) >= 3 and np.array_equal(ls["onsets"], rs["onsets"])
    assert all(a == b for a, b in zip(ls["scores"], rs["scores"], strict=True))
    assert all(s.peak_N > 1.0 for s in ls["scores"]) and sum(s.depth_gain_m for s in ls["scores"]) > 0
    other = compare(live, core.replay(logd, force_control="P"))
    assert len(other["replay"]["strikes"]["onsets"]) >= 3
    assert [s.peak_N for s in other["replay"]["strikes"]["scores"]] != [s.peak_N for s in ls["scores"]]
