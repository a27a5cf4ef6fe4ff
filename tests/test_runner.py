"""Runner pacing and command path, with an injected clock: no timing, no threads."""

import numpy as np
import pytest

import core
from app.runner import Runner


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t

    def sleep(self, dt):
        self.t += dt


def make(**kw):
    clock = FakeClock()
    r = Runner(clock=clock, sleep=clock.sleep, **kw)
    r._rebase()
    return r, clock


def test_runs_exactly_the_steps_the_clock_owes_with_jittery_wakeups():
    r, clock = make(scenario="wall")
    rng = np.random.default_rng(0)
    start = clock.t
    for _ in range(2000):
        clock.t += rng.choice([0.001, 0.004, 0.004, 0.02, 0.06])  # sleeps that overrun
        r.tick()
        owed = int(np.floor((clock.t - start) * 1e4 + 1e-9))
        assert r.sim.steps == owed  # never ahead, never behind after a tick
        assert abs(r.stats.drift_s) <= 1e-4
    assert r.stats.late_chunks > 0 and r.stats.max_gap_s == pytest.approx(0.06)


def test_speed_factor_scales_simulated_time():
    r, clock = make(scenario="free")
    r.set_run(speed=0.25)
    for _ in range(100):
        clock.t += 0.01
        r.tick()
    assert r.sim.t == pytest.approx(0.25, abs=2e-4)
    assert r.stats.rt_factor == pytest.approx(0.25, rel=0.02)


def test_pause_resume_and_single_step():
    r, clock = make(scenario="free")
    clock.t += 0.1
    r.tick()
    t_paused = r.sim.t
    r.set_run(paused=True)
    clock.t += 5.0
    r.tick()
    assert r.sim.t == t_paused
    r.single_step(10)
    assert r.sim.t == pytest.approx(t_paused + 1e-3)
    r.set_run(paused=False)  # resuming does not catch up the paused time
    clock.t += 0.01
    r.tick()
    assert r.sim.t == pytest.approx(t_paused + 1e-3 + 0.01, abs=1.5e-4)


def test_a_stall_longer_than_a_chunk_is_given_up_and_counted():
    r, clock = make(scenario="free", max_chunk_s=0.25)
    clock.t += 3.0
    assert r.tick() == 2500
    assert r.stats.dropped_s == pytest.approx(2.75, abs=1e-3)
    clock.t += 0.01
    assert r.tick() == 100


def test_commands_are_validated_before_anything_changes():
    r, clock = make()
    before = r.sim.params
    for bad in ({"alpha": 2.5}, {"y1": float("nan")}, {"nope": 1}):
        with pytest.raises(ValueError):
            r.set_params(**bad)
        assert r.sim.params == before
    with pytest.raises(ValueError, match="speed"):
        r.set_run(speed=3.0)
    with pytest.raises(ValueError, match="mode"):
        r.set_force_control("PID")
    with pytest.raises(ValueError, match="target_m"):
        r.set_operator_target(1.0)
    assert r.speed == 1.0 and r.sim.force_control == "PD"


def test_mode_switches_are_recorded_and_keep_the_state():
    r, clock = make(scenario="wall")
    clock.t += 0.05
    r.tick()
    snap = r.sim.snapshot()
    r.set_force_control("P")
    assert np.array_equal(snap, r.sim.S)
    assert r.mode_switches == [(pytest.approx(0.05), "P")]
    r.set_params(force_control="PD")
    assert r.mode_switches[-1][1] == "PD"


def test_recording_holds_the_last_samples_in_order():
    r, clock = make(scenario="wall", record_seconds=1.0)
    for _ in range(300):
        clock.t += 0.005
        r.tick()
    rec = r.recording(0.5)
    assert rec.shape == (len(core.CHANNELS), 5000)
    assert np.all(np.diff(rec[0]) == pytest.approx(1e-4))
    assert rec[0, -1] == pytest.approx(r.sim.t - 1e-4)


def test_divergence_guard_resets_and_reports():
    r, clock = make(scenario="wall")
    for _ in range(20):
        clock.t += 0.005
        r.tick()
    r.command(lambda r: r.sim.record["slave"].__setitem__("v", float("nan")))  # a runaway, injected
    for _ in range(20):
        clock.t += 0.005
        r.tick()
    assert r.stats.faults == 1
    assert r.sim.t == pytest.approx(0.095, abs=2e-4)  # restarted at the fault, running again
    assert "reset to the scenario start" in r.fault
    s = r.snapshot_state()
    assert all(np.isfinite(v) for v in s.values() if isinstance(v, float))
    assert np.all(np.isfinite(r.recording(1.0)))


def test_an_exception_in_a_chunk_restores_the_state_and_goes_on():
    r, clock = make(scenario="free")
    clock.t += 0.01
    r.tick()
    good = r.sim.snapshot()
    orig = r.sim.step
    r.sim.step = lambda n: (_ for _ in ()).throw(RuntimeError("boom"))
    clock.t += 0.01
    r.tick()
    assert r.stats.errors == 1 and np.array_equal(r.sim.S, good)
    r.sim.step = orig
    clock.t += 0.01
    assert r.tick() > 0


def test_compare_mode_runs_a_twin_in_the_other_mode_on_the_same_hand():
    r, clock = make(scenario="wall")
    r.set_compare(True)
    assert r.twin.force_control == "P"
    r.set_operator_target(0.05)
    for _ in range(100):
        clock.t += 0.005
        r.tick()
    a, b = r.sim.state, r.twin.state
    assert a["target"] == b["target"]
    assert a["f_s"] != b["f_s"]  # they part
    r.set_force_control("P")
    assert r.twin.force_control == "PD"
    r.set_compare(False)
    assert r.twin is None
