"""The sample tap (app.live.tap) and the posted hand target (Runner.post_operator_target):
every cursor sees every published sample once, a slow one gets a bounded read that says it
fell behind, a restart starts cursors over; a drag's target is posted without waiting for
the runner's chunk, and of a burst the newest is the one applied, once."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import core
from app.live.runner import Runner
from app.live.tap import Tap

C = len(core.CHANNELS)
IT = core.CHANNELS.index("t")


def block(start: int, n: int) -> np.ndarray:
    """n samples whose every row is its sample number (so a read shows what it got)."""
    return np.tile(np.arange(start, start + n, dtype=float), (C, 1))


def write(tap: Tap, start: int, n: int, twin: bool = False) -> None:
    tap.append(False, block(start, n))
    if twin:
        tap.append(True, block(start, n))
    tap.publish(None, twin)


def test_two_cursors_each_see_every_published_sample_once():
    tap = Tap(C, 1000)
    a, b = tap.cursor(("t",)), tap.cursor(("t", "f_env"))
    seen = {"a": [], "b": []}
    k = 0
    for i in range(60):
        n = 1 + (i * 7) % 13
        tap.append(False, block(k, n))  # appended, not yet published: nobody sees it
        assert a.read(100).n == 0
        tap.publish(None, False)
        k += n
        ra = a.read(100)
        seen["a"] += list(ra.main[0])
        if i % 3 == 2:  # b reads every third chunk: more at a time, still each once
            rb = b.read(100)
            assert not rb.behind and rb.main.shape[0] == 2
            seen["b"] += list(rb.main[0])
    seen["b"] += list(b.read(100).main[0])
    assert seen["a"] == list(range(k)) and seen["b"] == list(range(k))
    assert a.read(100).n == 0  # nothing new: an empty read


def test_a_slow_cursor_gets_a_bounded_read_of_the_newest_and_the_fell_behind_flag():
    tap = Tap(C, 1000)
    fast, slow = tap.cursor(("t",)), tap.cursor(("t",))
    write(tap, 0, 10)
    assert list(slow.read(50).main[0]) == list(range(10))
    fast.read(50)
    for k in range(10, 310, 30):
        write(tap, k, 30)
        r = fast.read(50)
        assert not r.behind and not r.fresh and r.n == 30
    r = slow.read(50)  # 300 new, 50 allowed: the newest 50, and it says so
    assert r.behind and r.fresh and r.n == 50
    assert list(r.main[0]) == list(range(260, 310))
    write(tap, 310, 5)
    r = slow.read(50)  # caught up: continues from there
    assert not r.behind and not r.fresh and list(r.main[0]) == list(range(310, 315))
    # so far behind that the ring itself lost them: the newest held, behind
    write(tap, 315, 900)
    write(tap, 1215, 900)
    r = slow.read(5000)
    assert r.behind and r.n == 1000 and r.main[0, -1] == 2114


def test_a_restart_starts_cursors_over_and_the_twin_is_aligned_at_the_end():
    tap = Tap(C, 1000)
    main_only, charts = tap.cursor(("t",)), tap.cursor(("t",), ("t",))
    write(tap, 0, 100)
    main_only.read(1000), charts.read(1000)
    tap.clear(twin_only=True)  # the twin starts: main samples continue
    write(tap, 100, 40, twin=True)
    r = main_only.read(1000)
    assert not r.fresh and list(r.main[0]) == list(range(100, 140)) and r.twin is None
    r = charts.read(1000)  # a cursor of the twin starts over: the newest held, the twin's at the end
    assert r.fresh and r.n == 140 and r.twin.shape == (1, 40)
    assert np.array_equal(r.twin[0], r.main[0, -40:])
    tap.clear()  # a reset: both rings cleared
    assert main_only.read(1000).n == 0  # cleared but not yet published: nothing
    write(tap, 0, 20, twin=True)
    r = main_only.read(1000)
    assert r.fresh and list(r.main[0]) == list(range(20))


def test_a_cursor_on_the_runner_reads_each_sample_once_with_the_view_it_came_with():
    clock = [100.0]
    r = Runner(scenario="free", clock=lambda: clock[0])  # no thread: ticked by hand
    r._pacer.rebase()
    cur = r.cursor(("t",))
    ts = []
    for _ in range(20):
        clock[0] += 0.004
        r.tick()
        got = cur.read(10_000)
        ts += list(got.main[0])
        assert got.view is r.view and got.main[0, -1] == got.view.state["t"]
    T = r.view.params.T_s
    assert np.allclose(np.diff(ts), T) and len(ts) == r.view.steps


def test_a_posted_target_never_waits_for_the_chunk_and_the_newest_of_a_burst_is_applied_once():
    r = Runner(scenario="free")
    r.start()
    try:
        inside, release = threading.Event(), threading.Event()
        real_advance, applied = r._pair.advance, []
        real_target = r._pair.set_operator_target

        def held_advance(n):
            if not release.is_set():
                inside.set()
                release.wait(5.0)  # the runner thread sits inside a chunk
            return real_advance(n)

        def counted(x):
            applied.append(x)
            return real_target(x)
        r._pair.set_operator_target = counted
        r._pair.advance = held_advance
        assert inside.wait(5.0)
        targets = np.linspace(0.001, 0.02, 100)
        worst = 0.0
        for x in targets:
            t0 = time.perf_counter()
            r.post_operator_target(float(x))
            worst = max(worst, time.perf_counter() - t0)
        assert worst < 0.005, f"a post waited {1e3 * worst:.1f} ms for the runner"
        with pytest.raises(ValueError, match="target_m"):  # still checked when posted
            r.post_operator_target(1.0)
        assert applied == []  # nothing applied while the chunk runs
        release.set()
        deadline = time.monotonic() + 5.0
        while r.view.state["target"] != pytest.approx(targets[-1], abs=1e-6) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert r.view.state["target"] == pytest.approx(targets[-1], abs=1e-6)
        assert applied == [pytest.approx(targets[-1])]  # one application: the newest
        assert r.view.operator == "hand"
    finally:
        release.set()
        r.stop()


def test_a_posted_target_takes_over_from_a_button_without_a_thread():
    clock = [100.0]
    r = Runner(scenario="free", clock=lambda: clock[0])
    r._pacer.rebase()
    r.set_operator("robot")
    r.post_operator_target(0.01)
    assert r.view.operator == "robot"  # posted, not applied: no thread yet
    clock[0] += 0.004
    r.tick()
    assert r.view.operator == "hand" and r.targets_applied == 1
    for _ in range(100):  # the hand's ghost moves to it
        clock[0] += 0.004
        r.tick()
    assert r.view.state["target"] == pytest.approx(0.01, abs=1e-6) and r.targets_applied == 1
