"""The Transparency tab (app.panel_transparency) on a real runner and viser server, in
process: a change of w2 reaches the Bode chart and the atlas marker, computed off the
runner's thread. (Its response time and the runner's real-time factor meanwhile are
measured by tools/measure_live_transparency.py, not asserted here.)"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import viser

from app.launch import free_port
from app.panel import Panel
from app.panel_transparency import FREQUENCIES_HZ, environment_for
from app.runner import Runner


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
    from core import zwidth
    from core.transparency import transparency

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
    assert w.errors == 0
