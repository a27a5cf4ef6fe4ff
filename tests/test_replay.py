"""core.replay: an input log replays a run bit for bit, or through another controller."""

import json

import numpy as np
import pytest

import core
from core.input_log import InputLog, InputRecorder, replay


def _drive(sim, rec, chunks=60, seed=0):
    """A 'live' run: irregular chunks, hand targets, a mode switch, an operator switch."""
    rng = np.random.default_rng(seed)
    outs = []
    for k in range(chunks):
        outs.append(sim.step(int(rng.integers(20, 60))))
        rec.checkpoint()
        if k % 5 == 0:
            x = float(rng.uniform(0, 0.07))
            sim.set_operator_target(x)
            rec.record("target", x)
        if k == 30:
            sim.set_force_control("P")
            rec.record("params")
        if k == 40:
            sim.set_operator("hammer")
            rec.record("operator", "hammer")
    return np.hstack([o.array() for o in outs])


def test_an_unchanged_replay_is_bit_identical_through_json():
    sim = core.Simulation(core.SimParams(), "nail", operator="hand")
    rec = InputRecorder(sim, checkpoint_steps=1000, keep=2)
    live = _drive(sim, rec)
    log = rec.log()
    assert log.start_step > 0  # older checkpoints were dropped: it starts from a state
    r = replay(json.loads(json.dumps(log.to_json())))
    n = log.end_step - log.start_step
    assert r.array().shape[1] == n
    assert np.array_equal(r.array(), live[:, -n:])


def test_a_changed_replay_drives_another_controller_with_the_same_hand():
    sim = core.Simulation(core.SimParams(), "nail", operator="hand")
    rec = InputRecorder(sim, checkpoint_steps=10**9)
    live = _drive(sim, rec)
    other = replay(rec.log(), force_control="PD", w2=20.0)
    assert other.force_control == "PD"
    assert np.array_equal(other.target, live[core.CHANNELS.index("target")])  # the same hand
    assert not np.array_equal(other.f_s, live[core.CHANNELS.index("f_s")])


def test_since_picks_the_latest_checkpoint_before_it():
    sim = core.Simulation(core.SimParams(), "free", operator="hand")
    rec = InputRecorder(sim, checkpoint_steps=500, keep=10)
    _drive(sim, rec, chunks=40)
    log = rec.log(since_step=1200)
    assert log.start_step <= 1200 and 1200 - log.start_step < 600
    assert all(step >= log.start_step for step, _, _ in log.inputs)


def test_a_malformed_log_is_refused_by_name():
    sim = core.Simulation(core.SimParams(), "free")
    d = InputRecorder(sim).log().to_json()
    with pytest.raises(ValueError, match="format"):
        InputLog.from_json({**d, "format": "other"})
    with pytest.raises(ValueError, match="kind='teleport'"):
        InputLog.from_json({**d, "inputs": [{"step": 0, "kind": "teleport", "value": 1}]})
    with pytest.raises(ValueError, match="step order"):
        InputLog.from_json({**d, "end_step": 10, "inputs": [{"step": 5, "kind": "target", "value": 0.0},
                                            {"step": 4, "kind": "target", "value": 0.0}]})
    with pytest.raises(ValueError, match="after end_step"):
        InputLog.from_json({**d, "inputs": [{"step": d["end_step"] + 1, "kind": "target", "value": 0.0}]})
    with pytest.raises(ValueError, match="state"):
        InputLog.from_json({**d, "state": "AAAA"})
