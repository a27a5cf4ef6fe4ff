"""Scenario events: the hand-target steps a scenario scripts, applied at their period."""

import numpy as np
import pytest

import core


def test_an_event_sets_the_target_at_its_control_period():
    r = core.simulate("drag", "PD", duration=0.2)
    k = 1000  # (0.1 s, 0.02 m): the commanded target jumps at the start of period 1000
    a = 1.0 - np.exp(-core.SimParams().T_s / core.SimParams().operator.hand_target_tau_s)
    assert np.all(r.target[:k] == 0.0)
    assert r.target[k] == pytest.approx(a * 0.02, rel=1e-12)  # one step of the hand's lag


def test_several_events_apply_in_time_order():
    sc = core.Scenario("steps", "free", "hand", events=((0.05, 0.01), (0.02, 0.03)))
    sim = core.Simulation(core.SimParams(), sc, buffer=1000)
    r = sim.step(1000)
    assert r.target[199] == 0.0 and r.target[200] > 0.0  # (0.02, 0.03) first
    assert np.all(np.diff(r.target[200:500]) > 0) and np.all(np.diff(r.target[500:]) < 0)  # then 0.01
    assert sim.record.target_cmd == 0.01
    # stepping in chunks gives the same run: the events are counted from the reset
    sim.reset()
    parts = np.hstack([sim.step(n).target for n in (150, 100, 750)])
    assert np.array_equal(parts, r.target)


def test_bad_events_are_refused():
    with pytest.raises(ValueError, match="event"):
        core.Scenario("bad", "free", "hand", events=((-1.0, 0.01),))
    with pytest.raises(ValueError, match="within the master's travel"):
        core.Simulation(core.SimParams(), core.Scenario("far", "free", "hand", events=((0.1, 1.0),)))
