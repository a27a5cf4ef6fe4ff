"""The sample tap (app.live.tap): every cursor sees every published sample once, a slow
one gets a bounded read that says it fell behind, a restart starts cursors over."""

from __future__ import annotations

import numpy as np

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
