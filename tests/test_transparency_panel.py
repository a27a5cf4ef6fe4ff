"""The Transparency tab (app.gui.sections.transparency) on a real runner and viser server, in
process: a change of w2 reaches the Bode chart and the atlas marker, computed off the
runner's thread. (Its response time and the runner's real-time factor meanwhile are
measured by tools/measure_live_transparency.py, not asserted here.)"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
import viser

from app.gui.panel import Panel
from app.live.runner import Runner
from app.live.workers import FREQUENCIES_HZ, environment_for
from tools.launch import free_port


@pytest.fixture(scope="module")
def live():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    runner = Runner(scenario="wall")
    runner.start()
    panel = Panel(server, runner)
    stop = threading.Event()

    def frames():  # what the viewer's frame thread does, at 30 Hz
        while not stop.is_set():
            panel.sync()
            panel.update_charts()
            stop.wait(1 / 30)

    th = threading.Thread(target=frames, daemon=True)
    th.start()
    yield runner, panel
    stop.set()
    th.join(2)
    panel.transparency.worker.stop()
    runner.stop()
    server.stop()


def wait_for(pred, timeout=30.0):
    t = time.monotonic()
    while time.monotonic() - t < timeout:
        if pred():
            return True
        time.sleep(0.02)
    return False


def test_w2_moves_the_bode_chart_and_the_atlas_marker(live):
    from core.analysis import zwidth
    from core.analysis.transparency import transparency

    runner, panel = live
    tab = panel.transparency
    w = tab.worker
    assert wait_for(lambda: w.atlas is not None)
    before_b, before_a = w.bode, w.atlas
    steps0 = runner.view.steps
    runner.set_params(w2=25.0)
    req = w._requests
    assert wait_for(lambda: w.bode is not None and w.bode.request > before_b.request
                    and w.atlas is not None and w.atlas.request > before_a.request)
    assert runner.view.steps > steps0  # the runner ran on meanwhile
    p = runner.view.params
    assert p.controller.w2 == 25.0 and w.bode.request <= req + 1
    env = environment_for(p, "wall")
    want = transparency(p, FREQUENCIES_HZ, env)
    assert np.allclose(w.bode.result.Z_t, want.Z_t, equal_nan=True)
    assert not np.allclose(w.bode.result.Z_t, before_b.result.Z_t)  # w2 changed what is felt
    crit = zwidth.critical_delay(p, "acceleration", "PD", 1.0, env.stiffness_Npm, env.damping_Nspm)
    assert w.atlas.critical_s == pytest.approx(crit["delay_s"])
    assert w.atlas.critical_s != pytest.approx(before_a.critical_s)  # the marker moved
    assert wait_for(lambda: tab._drawn_bode is w.bode)  # and the frame thread drew it
    assert "updated" in tab.status.content and "acceleration" in tab.status.content


def test_the_latest_request_wins(live):
    runner, panel = live
    w = panel.transparency.worker
    for v in (5.0, 10.0, 15.0, 20.0):
        runner.set_params(w2=v)
        panel.transparency.request_if_changed()
    last = w._requests
    assert wait_for(lambda: w.bode is not None and w.bode.request == last)
    assert w.bode.result.Z_t is not None and runner.view.params.controller.w2 == 20.0
    assert wait_for(lambda: w.atlas is not None and w.atlas.request == last)  # the stale ones abandoned
    assert w.errors == 0


def test_a_stale_computation_is_abandoned_and_nothing_else_is():
    """The worker's ABANDON signal cuts short only a block marked abandonable (a marker
    or a curve point), never a message in transit or a Bode chart."""
    import os
    import signal

    from app.live import workers as pt

    class Conn:  # what the block tells the panel at its first end
        sent = []

        def send(self, m):
            self.sent.append(m)

    pt._announced[0] = False
    old = signal.signal(pt.ABANDON, pt._abandon)
    try:
        with pt._may_abandon(Conn()):
            pass
        assert Conn.sent == [("ready", None)]
        with pytest.raises(pt._Abandoned), pt._may_abandon(Conn()):
            os.kill(os.getpid(), pt.ABANDON)
            time.sleep(1.0)  # the handler raises at the next bytecode, long before this ends
        os.kill(os.getpid(), pt.ABANDON)  # outside: ignored
        time.sleep(0.01)
        assert pt._abandonable == [False]
    finally:
        signal.signal(pt.ABANDON, old)


def test_the_curve_waits_for_the_marker_and_takes_its_point(live):
    """The curve lane is handed a request only once its marker is back (so the two do not
    share a core while the user waits for the marker), leaves the marker's stiffness out
    and the marker's value fills that point: every stiffness of the curve is there."""
    from app.live.workers import ATLAS_STIFFNESSES

    runner, panel = live
    w = panel.transparency.worker
    runner.set_params(w2=18.0)
    panel.transparency.request_if_changed()
    req = w._requests
    t = time.monotonic()
    while time.monotonic() - t < 60 and not (w.atlas is not None and w.atlas.request == req
                                             and len(w.atlas.curve) == len(ATLAS_STIFFNESSES)):
        with w._lock:
            if w._curve[0] == req:  # a curve point of req: its marker came first
                assert w.atlas is not None and w.atlas.request >= req
        time.sleep(0.002)
    a = w.atlas
    assert a.request == req and [k for k, _ in a.curve] == list(ATLAS_STIFFNESSES)
    assert dict(a.curve)[a.k_Npm] == a.critical_s and a.k_Npm in ATLAS_STIFFNESSES
    assert w.errors == 0


def test_the_marker_is_the_full_critical_delay_and_unverified_is_no_number():
    """What the marker shows is core.analysis.zwidth.critical_delay of the current settings
    (architecture, force control, filter, the environment's damping) to the bit; a point
    whose root counts do not confirm it (a 10x faster filter on a 100 N/m wall) is NaN
    and printed "unverified", drawn as no point."""
    from app.gui.sections.transparency import _shown, critical_text
    from app.live.workers import critical_at
    from core.analysis import zwidth
    from core.analysis.contact_modes import scaled_filter
    from core.analysis.transparency import Environment
    from core.params import SimParams

    base = SimParams()
    for p, env, k in ((base.replace(w2=12.0), Environment("wall", 1e5, 20.0), 1e5),
                      (base.replace(force_control="P"), Environment("wall", 1e4, 50.0), 1e4),
                      (base.replace(architecture="four-channel"), Environment("spring", 1e5), 1e5)):
        d = env.damping_Nspm if env.kind == "wall" else base.environment.wall_damping_Nspm
        full = zwidth.critical_delay(p, p.channel.architecture, p.controller.force_control, 1.0, k, d)
        assert full["verified"] and critical_at(p, env, k) == full["delay_s"]
    fast = base.replace(**scaled_filter(10.0, base))
    c = critical_at(fast, Environment("wall", 1e2, 20.0), 1e2)
    assert math.isnan(c) and critical_text(c) == "unverified" and math.isnan(_shown(c))
    assert critical_text(0.0) == "unstable without delay" and critical_text(0.00471) == "4.71 ms"
    assert critical_text(math.inf) == "stable for every delay"
