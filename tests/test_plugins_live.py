"""Plugins in the live app, in process (issue 25): the runner and its compare twin run a
controller plugin, its parameters change live by dotted name and a refused one changes
nothing; the Channel folder offers the plugin and shows its fields only while it is in
use; the transparency tab's worker processes load the plugins of the server."""

from __future__ import annotations

import time
import types

import pytest
import viser

import core
from app.live.runner import Runner
from core import plugins
from tests.conftest import PLUGIN
from tools.launch import ROOT, free_port


@pytest.fixture(scope="module")
def plugin():
    """The test plugin loaded in this process; forgotten afterwards (other modules see
    the built-ins only)."""
    names = plugins.load(ROOT / PLUGIN)
    yield names
    for n in names:
        plugins.unregister(n)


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


def test_the_twin_runs_a_plugin_architecture_on_the_same_hand(plugin):
    r, clock = make(scenario="free", force_control="PD")
    r.set_compare(True, force_control="same", architecture="pd_law")
    v = r.view
    assert v.twin.describe(v.params) == "PD, pd_law" and v.params.channel.architecture == "acceleration"
    r.set_operator_target(0.02)
    run_for(r, clock, 1.0)
    a, b = r.view.state, r.view.twin_state
    assert b["x_s"] != a["x_s"]  # another law...
    assert abs(b["x_s"] - 0.02) < 3e-3 and abs(a["x_s"] - 0.02) < 3e-3  # ...both follow the hand
    assert r.view.fault == ""


def test_the_main_run_takes_the_plugin_and_its_parameters_live(plugin):
    r, clock = make(scenario="free")
    r.set_params(architecture="pd_law")
    r.set_params(**{"pd_law.kp": 2000.0, "pd_law.kd": 150.0})
    p = r.view.params
    assert p.channel.architecture == "pd_law" and dict(p.plugin_values)["pd_law.kp"] == 2000.0
    r.set_operator_target(0.02)
    run_for(r, clock, 1.0)
    assert abs(r.view.state["x_s"] - 0.02) < 3e-3
    before, version = r.view.params, r.view.version
    with pytest.raises(ValueError, match=r"^pd_law\.kf=100: must be finite, >= 0 and <= 10"):
        r.set_params(**{"pd_law.kf": 100})
    assert r.view.params == before and r.view.version == version
    t = r.view.t
    run_for(r, clock, 0.1)
    assert r.view.t > t and r.view.fault == ""


@pytest.fixture
def folder(plugin):
    """The Channel folder on a real viser server and runner (no browser)."""
    from app.gui.sections.channel import ChannelFolder

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    r, clock = make(scenario="free")
    f = ChannelFolder(types.SimpleNamespace(server=server, runner=r))
    yield f, r
    server.stop()


def test_the_channel_folder_offers_the_plugin_and_shows_its_fields_only_while_in_use(folder):
    f, r = folder
    assert "pd_law" in f.arch.options and "pd_law" in f.twin_arch.options
    # (other test modules may have registered plugins of their own in this process)
    fields = {path: field for _, path, _, field in f._plugin_fields if path.startswith("pd_law.")}
    assert set(fields) == {"pd_law.kp", "pd_law.kd", "pd_law.kf"}
    kp = fields["pd_law.kp"]
    assert kp.text.label == "kp [1/s^2]" and "position stiffness" in kp.text.hint and "> 0" in kp.text.hint
    assert kp.text.value == "3000" and not kp.visible and not kp.form.visible
    r.set_params(architecture="pd_law", **{"pd_law.kp": 2500.0})
    f.sync()
    assert kp.visible and kp.text.value == "2500" and all(h.visible for h in fields.values())
    r.set_params(architecture="four-channel")
    f.sync()
    assert not any(h.visible for h in fields.values())


def test_a_plugin_field_applies_by_dotted_name_and_a_refused_value_changes_nothing(folder):
    f, r = folder
    r.set_params(architecture="pd_law")
    f.sync()
    kf = next(field for _, path, _, field in f._plugin_fields if path == "pd_law.kf")
    told = []
    client = types.SimpleNamespace(add_notification=lambda title, body, **kw: told.append((title, body)))
    kf._commit(client, 0.5)
    assert dict(r.view.params.plugin_values)["pd_law.kf"] == 0.5 and not told
    before = r.view.params
    kf._commit(client, 100.0)
    assert told == [("Refused", "pd_law.kf=100.0: must be finite, >= 0 and <= 10")]
    assert r.view.params == before and kf.text.value == "0.5"  # the field shows what is in force


def test_the_transparency_workers_load_the_plugins_of_the_server(plugin):
    from app.live.workers import FREQUENCIES_HZ, TransparencyWorker, environment_for

    params = core.SimParams().replace(architecture="pd_law")
    w = TransparencyWorker()
    try:
        req = w.submit(params, environment_for(params, "wall"), 1e4)
        t = time.monotonic()
        while time.monotonic() - t < 60 and (w.bode is None or w.bode.request != req) and not w.errors:
            time.sleep(0.05)
        assert not w.errors and w.bode is not None and w.bode.request == req
        tr = w.bode.result
        assert tr.architecture == "pd_law" and len(tr.frequencies_hz) == len(FREQUENCIES_HZ)
    finally:
        w.stop()
