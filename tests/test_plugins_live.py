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
from tests.test_runner import make, run_for  # the runner on a fake clock, as its own tests drive it
from tools.launch import ROOT, free_port


@pytest.fixture(scope="module")
def plugin():
    """The test plugin loaded in this process; forgotten afterwards (other modules see
    the built-ins only)."""
    names = plugins.load(ROOT / PLUGIN)
    yield names
    for n in names:
        plugins.unregister(n)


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


@pytest.fixture
def environment(plugin):
    """The Environment folder's contact fields on a real viser server and runner."""
    from app.gui.sections.environment import EnvironmentFields

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    r, clock = make(scenario="free")
    with server.gui.add_folder("Environment"):
        f = EnvironmentFields(types.SimpleNamespace(server=server, runner=r))
    yield f, r, clock
    server.stop()


def test_the_contact_fields_show_only_while_their_environment_is_the_scenarios(environment):
    f, r, _ = environment
    by_name = {name: field for _, name, field in f.fields}
    plug = {"soft_contact.x_c", "soft_contact.k", "soft_contact.d"}
    hc = {"hc_m", "hc_stiffness_Npmn", "hc_exponent", "hc_damping_spm"}
    assert set(by_name) == plug | hc
    k = by_name["soft_contact.k"]
    assert k.text.label == "k [N/m]" and "stiffness" in k.text.hint and "> 0 and <= 100000" in k.text.hint
    assert k.text.value == "2000"
    n = by_name["hc_exponent"]  # its rule is core.params', in the words a plugin's rule is put in
    assert core.params.constraints("environment.hc_exponent") == {"ge": 1.0, "le": 3.0}
    assert "finite, >= 1 and <= 3" in n.text.hint and n.text.value == "1.5"
    assert by_name["hc_stiffness_Npmn"].text.label == "contact stiffness k [N/m^n]"

    def shown():
        return {name for _, name, field in f.fields if field.visible and field.form.visible}

    assert shown() == set()  # free: no contact
    for scenario, want in (("soft_contact", plug), ("hunt_crossley", hc), ("wall", set()),
                           ("soft_contact", plug)):
        r.set_scenario(scenario)
        f.sync()
        assert shown() == want, scenario


def test_a_contact_field_applies_and_a_refused_value_changes_nothing_while_the_run_goes_on(environment):
    f, r, clock = environment
    r.set_scenario("soft_contact")
    f.sync()
    by_name = {name: field for _, name, field in f.fields}
    told = []
    client = types.SimpleNamespace(add_notification=lambda title, body, **kw: told.append((title, body)))
    by_name["soft_contact.k"]._commit(client, 3000.0)
    by_name["hc_exponent"]._commit(client, 2.0)  # hidden here, but it applies like the others
    p = r.view.params
    assert dict(p.plugin_values)["soft_contact.k"] == 3000.0 and p.environment.hc_exponent == 2.0 and not told
    before, version = r.view.params, r.view.version
    by_name["soft_contact.k"]._commit(client, 1e6)
    by_name["hc_exponent"]._commit(client, 5.0)
    assert [t for t, _ in told] == ["Refused", "Refused"]
    assert told[0][1].startswith("soft_contact.k=1000000.0: must be finite, > 0 and <= 100000")
    assert told[1][1].startswith("hc_exponent=5.0: must be within [1, 3]")
    assert r.view.params == before and r.view.version == version
    assert by_name["soft_contact.k"].text.value == "3000" and by_name["hc_exponent"].text.value == "2"
    t = r.view.t
    run_for(r, clock, 0.1)
    assert r.view.t > t and r.view.fault == ""


def test_a_bad_plugin_is_refused_while_the_runner_thread_runs_on(plugin):
    """Registering is done beside a running simulation: a refused law (non-finite, wrong
    signature, diverging) leaves the runner's run, its parameters and the table as they were."""
    import math

    from core.plugins import V, X, register_controller

    def nan_law(own, held, T, par, state):
        return math.nan

    def two(own, held):
        return 0.0

    def runaway(own, held, T, par, state):
        return 20.0 * own[V] + 3000.0 * own[X]

    r = Runner(scenario="free")
    r.set_params(architecture="pd_law")
    r.start()
    try:
        time.sleep(0.3)
        before, t0 = r.view.params, r.view.t
        for name, law, kw in (("nan_law", nan_law, {}), ("two", two, {}),
                              ("runaway", runaway, {"sides": ("force", "force")})):
            with pytest.raises(ValueError, match=f"controller plugin '{name}'"):
                register_controller(name, law, **kw)
            assert name not in core.plugin_table.architectures()
        time.sleep(0.3)
        v = r.view
        assert v.t > t0 and v.fault == "" and v.params == before
        assert all(math.isfinite(x) for x in v.state.values())
    finally:
        r.stop()
