"""The runner and its parts (pacer, simulation pair, command queue, statistics), with an
injected clock: no timing, no threads unless a test is about threads."""

import logging
import threading

import numpy as np
import pytest

import core
from app.live.commands import CommandQueue
from app.live.pacer import Pacer
from app.live.pair import MODE_SWITCHES_KEPT
from app.live.runner import Runner
from app.live.stats import RateLimitedLog, Stats


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def make(**kw):
    clock = FakeClock()
    r = Runner(clock=clock, **kw)
    r._pacer.rebase()
    return r, clock


def run_for(r, clock, seconds, dt=0.005):
    for _ in range(int(round(seconds / dt))):
        clock.t += dt
        r.tick()


def diverge(r, **changes):
    """Put a diverging parameter set into the live run past the runner's trial on a
    copy, as a set that diverges only later (or only with another operator) would."""
    r.command(lambda pair: pair.main.set_params(pair.main.params.replace(**changes)))


# -- pacing -----------------------------------------------------------------------------
def test_runs_exactly_the_steps_the_clock_owes_with_jittery_wakeups():
    r, clock = make(scenario="wall")
    rng = np.random.default_rng(0)
    start = clock.t
    for _ in range(2000):
        clock.t += rng.choice([0.001, 0.004, 0.004, 0.02, 0.06])  # sleeps that overrun
        r.tick()
        owed = int(np.floor((clock.t - start) * 1e4 + 1e-9))
        assert r.view.steps == owed  # never ahead, never behind after a tick
        assert abs(r.view.stats.drift_s) <= 1e-4
    assert r.view.stats.late_chunks > 0 and r.view.stats.max_gap_s == pytest.approx(0.06)


def test_speed_factor_scales_simulated_time():
    r, clock = make(scenario="free")
    r.set_run(speed=0.25)
    run_for(r, clock, 1.0, dt=0.01)
    assert r.view.t == pytest.approx(0.25, abs=2e-4)
    assert r.view.stats.rt_factor == pytest.approx(0.25, rel=0.02)


def test_pause_resume_and_single_step():
    r, clock = make(scenario="free")
    clock.t += 0.1
    r.tick()
    t_paused = r.view.t
    r.set_run(paused=True)
    clock.t += 5.0
    r.tick()
    assert r.view.t == t_paused
    assert r.single_step(10) == "stepped 1 ms"
    assert r.view.t == pytest.approx(t_paused + 1e-3)
    r.set_run(paused=False)  # resuming does not catch up the paused time
    clock.t += 0.01
    r.tick()
    assert r.view.t == pytest.approx(t_paused + 1e-3 + 0.01, abs=1.5e-4)


def test_single_step_while_running_pauses_first_and_says_so():
    r, clock = make(scenario="free")
    run_for(r, clock, 0.1)
    t0 = r.view.t
    assert r.single_step(10) == "paused, then stepped 1 ms"
    assert r.view.paused and r.view.t == pytest.approx(t0 + 1e-3)
    run_for(r, clock, 0.5)
    assert r.view.t == pytest.approx(t0 + 1e-3)  # it stays paused: the step is visible


def test_a_stall_longer_than_a_chunk_is_given_up_and_counted():
    r, clock = make(scenario="free", max_chunk_s=0.25)
    clock.t += 3.0
    assert r.tick() == 2500
    assert r.view.stats.dropped_s == pytest.approx(2.75, abs=1e-3)
    clock.t += 0.01
    assert r.tick() == 100


def test_rt_factor_is_never_negative_after_a_reset_or_a_scenario_switch():
    r, clock = make(scenario="free")
    run_for(r, clock, 3.0)
    for restart in (r.reset, lambda: r.set_scenario("wall")):
        restart()
        for _ in range(50):
            clock.t += 0.005
            r.tick()
            assert r.view.stats.rt_factor == pytest.approx(1.0, abs=0.01)


def test_a_new_control_period_is_paced_from_when_it_was_set():
    r, clock = make(scenario="free")
    run_for(r, clock, 2.0)
    r.set_params(T_s=1e-3)  # steps already run must not count as owed at the new period
    assert r.view.t == 0.0  # the run restarts: simulated time is steps x T_s
    run_for(r, clock, 1.0)
    assert r.view.params.T_s == 1e-3
    assert r.view.t == pytest.approx(1.0, abs=2e-3)
    assert r.view.stats.rt_factor == pytest.approx(1.0, abs=0.01)
    assert abs(r.view.stats.drift_s) <= 1e-3


@pytest.mark.parametrize("changes,field,rule", [
    ({"T_s": 1e-6}, "T_s", "from 0.0001 s up"),
    ({"substeps": 1000}, "substeps", "keeps real time up to"),
    ({"T_s": 2e-4, "substeps": 500}, "substeps", "keeps real time up to"),
])
def test_what_the_runner_cannot_keep_in_real_time_is_refused(changes, field, rule):
    r, clock = make(scenario="free")
    before = r.view.params
    with pytest.raises(ValueError, match=rule) as e:
        r.set_params(**changes)
    assert str(e.value).startswith(f"{field}=")
    assert r.view.params == before


# -- commands ---------------------------------------------------------------------------
def test_commands_are_validated_before_anything_changes():
    r, clock = make()
    before = r.view.params
    for bad in ({"alpha": 2.5}, {"y1": float("nan")}, {"nope": 1}, {"slave.gravity_mps2": 1e5}):
        with pytest.raises(ValueError):
            r.set_params(**bad)
        assert r.view.params == before
    with pytest.raises(ValueError, match="speed"):
        r.set_run(speed=3.0)
    with pytest.raises(ValueError, match="speed"):
        r.set_run(speed=True)
    with pytest.raises(ValueError, match="paused"):
        r.set_run(paused="yes")
    with pytest.raises(ValueError, match="mode"):
        r.set_force_control("PID")
    with pytest.raises(ValueError, match="target_m"):
        r.set_operator_target(1.0)
    with pytest.raises(ValueError, match="operator"):
        r.set_operator("teleport")
    assert r.view.speed == 1.0 and r.view.force_control == "PD" and not r.view.paused


def test_a_diverging_parameter_is_refused_naming_it_and_the_run_goes_on():
    r, clock = make(scenario="free")
    run_for(r, clock, 0.2)
    for changes in ({"slave.gravity_mps2": 1e5}, {"master.x_min_m": 0.1}):
        name = next(iter(changes))
        with pytest.raises(ValueError, match=f"^{name}=.*diverges") as e:
            r.set_params(**changes)
        assert "nothing changed" in str(e.value)
    # an identified friction no motor has: harmless while the hand holds the master still
    r.set_params(**{"master.viscous_n_Nspm": 1e12})
    with pytest.raises(ValueError, match="operator='hammer'.*diverges"):
        r.set_operator("hammer")  # ... but the hammer script would diverge with it
    t0 = r.view.t
    run_for(r, clock, 0.2)
    assert r.view.t == pytest.approx(t0 + 0.2, abs=2e-4) and r.view.faults == 0


def test_mode_switches_are_recorded_and_keep_the_state():
    r, clock = make(scenario="wall")
    run_for(r, clock, 0.05)
    before = dict(r.view.state), r.view.steps
    r.set_force_control("P")
    assert (dict(r.view.state), r.view.steps) == before
    assert r.view.mode_switches == ((pytest.approx(0.05), "P"),)
    r.set_params(force_control="PD")
    assert r.view.mode_switches[-1][1] == "PD"


def test_mode_switches_stay_bounded_whichever_path_makes_them():
    r, clock = make(scenario="free")
    for k in range(3 * MODE_SWITCHES_KEPT):
        r.set_params(force_control="P" if k % 2 == 0 else "PD")
        r.set_force_control("PD" if k % 2 == 0 else "P")
    assert len(r.view.mode_switches) == MODE_SWITCHES_KEPT


def test_recording_holds_the_last_samples_in_order():
    r, clock = make(scenario="wall", record_seconds=1.0)
    run_for(r, clock, 1.5)
    rec = r.samples(0.5)
    assert rec.shape == (len(core.CHANNELS), 5000)
    assert np.all(np.diff(rec[0]) == pytest.approx(1e-4))
    assert rec[0, -1] == pytest.approx(r.view.t - 1e-4)


def test_a_long_recording_is_copied_in_pieces_and_a_restart_midway_keeps_the_newest_part(monkeypatch):
    import app.live.runner

    r, clock = make(scenario="wall")
    run_for(r, clock, 3.0)
    monkeypatch.setattr(app.live.runner, "COPY_PIECE", 7000)  # 2.5 s: four pieces
    rec = r.samples(2.5)
    assert rec.shape == (len(core.CHANNELS), 25000)
    assert np.allclose(np.diff(rec[0]), 1e-4) and rec[0, -1] == pytest.approx(r.view.t - 1e-4)
    newest = rec[0, -1]
    real, calls = r._pair.piece, []

    def then_reset(*a):
        calls.append(a)
        out = real(*a)
        if len(calls) == 2:
            r._pair.reset()  # as if a reset command came between two pieces
        return out

    r._pair.piece = then_reset
    rec = r.samples(2.5)
    assert rec.shape == (len(core.CHANNELS), 14000)  # the two newest pieces, in order
    assert np.allclose(np.diff(rec[0]), 1e-4) and rec[0, -1] == newest


def test_reads_do_not_bump_the_version_that_tells_viewers_to_refresh():
    r, clock = make(scenario="free")
    run_for(r, clock, 0.2)
    v0 = r.view.version
    r.samples(0.1)
    assert r.view.version == v0
    r.set_run(speed=0.5)
    assert r.view.version == v0 + 1


def test_command_queue_runs_in_order_and_hands_back_results_and_errors():
    q = CommandQueue()
    seen = []
    futs = [q.submit(lambda k=k: seen.append(k) or k) for k in range(5)]
    bad = q.submit(lambda: (_ for _ in ()).throw(ValueError("no")))
    published = []
    assert q.drain(lambda: published.append(len(seen)), budget_s=1.0) == 6
    assert seen == [0, 1, 2, 3, 4] and [f.result() for f in futs] == [0, 1, 2, 3, 4]
    assert published == [1, 2, 3, 4, 5, 5]  # published before each future resolves
    with pytest.raises(ValueError, match="no"):
        bad.result()


def test_pacer_knows_only_clock_and_period():
    clock = FakeClock()
    p = Pacer(clock, 1e-4)
    clock.t += 0.01
    assert p.owed(clock()) == 100
    p.ran(100)
    p.set_period(1e-3)
    clock.t += 0.01
    assert p.owed(clock()) == 10


# -- faults and exceptions --------------------------------------------------------------
def test_divergence_guard_resets_reports_and_the_report_clears():
    r, clock = make(scenario="wall")
    run_for(r, clock, 0.1)
    diverge(r, **{"slave.gravity_mps2": 1e5})
    clock.t += 0.005
    r.tick()
    diverge(r, **{"slave.gravity_mps2": 0.0})  # a one-off runaway: the parameters are fine again
    assert r.view.faults == 1 and "reset to the scenario start" in r.view.fault
    run_for(r, clock, 1.0)
    assert r.view.t == pytest.approx(1.0, abs=0.01)  # restarted at the fault, running again
    assert r.view.fault  # still reported ...
    run_for(r, clock, 4.5)
    assert r.view.fault == "" and r.view.faults == 1  # ... and cleared after 5 s without one
    s = r.view.state
    assert all(np.isfinite(v) for v in s.values())
    assert np.all(np.isfinite(r.samples(1.0)))


def test_a_fault_report_clears_when_the_user_resets():
    r, clock = make(scenario="free")
    diverge(r, **{"slave.gravity_mps2": 1e5})
    clock.t += 0.005
    r.tick()
    diverge(r, **{"slave.gravity_mps2": 0.0})
    assert r.view.fault
    r.reset()
    assert r.view.fault == ""


def test_a_moving_run_refuses_what_diverges_once_it_moves():
    r, clock = make(scenario="nail")
    r.set_operator("hammer")
    run_for(r, clock, 0.5)
    with pytest.raises(ValueError, match="^master.viscous_n_Nspm=1000000000000.0: the simulation diverges"):
        r.set_params(**{"master.viscous_n_Nspm": 1e12})
    assert r.view.params.master.viscous_n_Nspm == 1.0


def test_parameters_that_diverge_by_themselves_do_not_loop_forever(caplog):
    r, clock = make(scenario="free")
    run_for(r, clock, 1.5)  # Table I ran 1 s without a fault: the last good set
    with caplog.at_level(logging.WARNING, logger="yanksim.runner"):
        diverge(r, **{"slave.gravity_mps2": 1e5})
        run_for(r, clock, 3.0)
    v = r.view
    assert v.params.slave.gravity_mps2 == 0.0  # the last set that ran was restored
    assert v.faults == 2 and "last parameters that ran were restored" in v.fault
    assert v.t == pytest.approx(3.0, abs=0.01)  # and the run goes on
    assert len([rec for rec in caplog.records if "fault" in rec.getMessage()]) <= 2


def test_a_set_that_diverges_even_after_recovery_ends_at_table_i_and_paused():
    r, clock = make(scenario="nail")
    r.set_params(**{"master.viscous_n_Nspm": 1e12})  # harmless while the hand holds still ...
    run_for(r, clock, 1.5)  # ... so it becomes the last set that ran
    r.command(lambda pair: pair.set_operator("hammer"))  # past the trial: its script diverges
    run_for(r, clock, 1.0)
    v = r.view
    assert v.paused and "Table I's defaults were restored" in v.fault
    assert v.params == core.SimParams().replace(force_control=v.force_control)


def test_a_fault_shortened_chunk_counts_only_the_steps_it_ran():
    r, clock = make(scenario="free")
    diverge(r, **{"slave.gravity_mps2": 1e5})
    clock.t += 0.004
    assert r.tick() < 10  # the guard fired within the first steps of the 40 owed
    assert r.view.stats.steps < 10


def test_an_exception_in_a_chunk_restores_both_runs_and_goes_on():
    r, clock = make(scenario="wall")
    r.set_compare(True)
    run_for(r, clock, 0.1)
    before = dict(r.view.state), dict(r.view.twin_state), r.view.steps
    real = r._pair.twin_ring.append

    def boom(block):  # fails after both runs stepped: both must go back
        raise RuntimeError("boom")

    r._pair.twin_ring.append = boom
    clock.t += 0.01
    r.tick()
    assert r.view.errors == 1
    assert (dict(r.view.state), dict(r.view.twin_state), r.view.steps) == before
    r._pair.twin_ring.append = real
    clock.t += 0.01
    assert r.tick() > 0


def test_compare_mode_runs_a_twin_in_the_other_mode_on_the_same_hand():
    r, clock = make(scenario="wall")
    r.set_compare(True)
    assert r.view.compare and r._pair.twin.force_control == "P"
    r.set_operator_target(0.05)
    run_for(r, clock, 0.5)
    a, b = r.view.state, r.view.twin_state
    assert a["target"] == b["target"]
    assert a["f_s"] != b["f_s"]  # they part
    r.set_force_control("P")
    assert r._pair.twin.force_control == "PD"
    r.set_compare(False)
    assert not r.view.compare and r.view.twin_state is None


# -- statistics and logging ---------------------------------------------------------------
def test_late_chunk_warnings_are_rate_limited(caplog):
    r, clock = make(scenario="free")
    r.tick()
    with caplog.at_level(logging.WARNING, logger="yanksim.runner"):
        for _ in range(100):  # 100 late wake-ups in 6 s
            clock.t += 0.06
            r.tick()
    lines = [rec.getMessage() for rec in caplog.records if "late chunk" in rec.getMessage()]
    assert r.view.stats.late_chunks == 100
    assert len(lines) == 1


def test_rate_limited_log_reports_what_it_held_back(caplog):
    clock = FakeClock()
    lim = RateLimitedLog(logging.getLogger("yanksim.test"), interval_s=10.0, clock=clock)
    with caplog.at_level(logging.WARNING, logger="yanksim.test"):
        assert lim.warning("x %d", 1) and not lim.warning("x %d", 2) and not lim.warning("x %d", 3)
        clock.t += 10.0
        assert lim.warning("x %d", 4)
    assert [r.getMessage() for r in caplog.records] == [
        "x 1; the next such line in 10 s at the earliest",
        "x 4 (and 2 more like it in the last 10 s); the next such line in 20 s at the earliest"]


def test_a_machine_late_all_the_time_gets_a_summary_every_few_minutes_not_a_stream(caplog):
    """Issue 23 item 7: late every second for 30 min logged 180 lines at one per 10 s;
    the interval now doubles up to 5 min (10 lines), and starts over after a quiet spell."""
    clock = FakeClock()
    lim = RateLimitedLog(logging.getLogger("yanksim.test"), interval_s=10.0, clock=clock)
    with caplog.at_level(logging.WARNING, logger="yanksim.test"):
        for _ in range(1800):
            lim.warning("late chunk")
            clock.t += 1.0
        n = len(caplog.records)
        clock.t += 700.0  # quiet for longer than the longest interval
        lim.warning("late chunk")
    times = [0, 10, 30, 70, 150, 310, 610, 910, 1210, 1510]
    assert n == len(times), [r.getMessage() for r in caplog.records]
    assert "(and 299 more like it in the last 300 s)" in caplog.records[n - 1].getMessage()
    assert caplog.records[-1].getMessage().endswith("the next such line in 10 s at the earliest")


def test_longest_gap_of_the_last_minute_forgets_older_gaps():
    st = Stats()
    for now, in ((0.0,), (0.5,), (1.0,)):  # gaps of 0.5 s
        st.wake(now)
    for k in range(1, 200):
        st.wake(1.0 + 0.5 * k)  # ... and 99.5 s later
    st.wake(100.0 + 0.01)
    assert st.max_gap_since(100.01 - 60.0) == pytest.approx(0.5)
    for k in range(1, 7000):
        st.wake(100.01 + 0.01 * k)
    assert st.max_gap_since(st._last_wake - 60.0) == pytest.approx(0.01)


def test_readers_never_see_a_half_made_state_while_the_runner_runs():
    """The runner thread publishes immutable views; readers in other threads only ever
    read them (the old runner let /api/state iterate a deque the runner appended to)."""
    clock = FakeClock()

    def jumpy():  # every wake-up looks 20 ms late: the runner logs a gap each time
        clock.t += 0.02
        return clock.t

    r = Runner(scenario="free", clock=jumpy, period_s=0.0005)
    r.start()
    errors = []

    def reader():
        try:
            for _ in range(3000):
                v = r.view
                assert set(v.state) == set(core.CHANNELS)
                v.stats.max_gap_60s_s  # noqa: B018
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    ts = [threading.Thread(target=reader) for _ in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(30)
    r.stop()
    assert not errors


# -- the compare twin ----------------------------------------------------------------------
def test_the_twin_can_run_another_architecture_on_the_same_hand():
    """Issue 12: the compare twin runs another architecture or passivity setting than the
    main run; with the same mode, architecture and passivity it is the main run itself."""
    r, clock = make(scenario="spring", force_control="PD")
    r.set_compare(True, force_control="same")
    r.set_operator_target(0.02)
    run_for(r, clock, 0.5)
    assert r.view.twin_state["x_s"] == r.view.state["x_s"]  # nothing differs: bit for bit
    r.set_compare(True, architecture="position-position", passivity="tdpa")
    v = r.view
    assert v.twin.describe(v.params) == "PD, position-position, passivity tdpa"
    assert v.params.channel.architecture == "acceleration"  # the main run is untouched
    r.set_operator_target(0.03)
    run_for(r, clock, 0.5)
    assert r.view.twin_state["x_s"] != r.view.state["x_s"]
    assert abs(r.view.twin_state["x_s"] - r.view.state["x_s"]) < 5e-3  # both follow the hand


def test_a_twin_setting_that_does_not_exist_is_refused_and_changes_nothing():
    r, clock = make(scenario="free")
    r.set_compare(True)
    before = r.view.twin
    with pytest.raises(ValueError, match="^architecture='wave-wave': must be one of same, acceleration"):
        r.set_compare(True, architecture="wave-wave")
    assert r.view.twin == before and r.view.compare
    with pytest.raises(ValueError, match="^force_control='PID'"):
        r.set_compare(True, force_control="PID")
