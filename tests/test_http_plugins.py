"""The HTTP API of a server started with ``--plugin`` (issue 25): the plugin's
architecture and dotted parameters are chosen and set like the built-ins, a value
outside the plugin's rule is a 422 naming it and the run goes on unchanged, and the
OpenAPI schema publishes them. No route takes code."""

import time

import pytest

from tests import conftest


def wait_for(pred, timeout=5.0):
    return conftest.wait_for(pred, timeout)


@pytest.fixture
def c(plugin_server):
    client = plugin_server.client
    yield client
    client.patch("/api/params", json={"architecture": "acceleration", "pd_law.kp": 3000.0, "pd_law.kd": 200.0,
                                      "pd_law.kf": 0.25})
    client.put("/api/compare", json={"on": False, "architecture": "same"})
    client.put("/api/scenario", json={"name": "free"})


def test_get_params_lists_the_plugins_parameters_at_their_defaults(c):
    p = c.get("/api/params").json()["params"]
    assert {k: p[k] for k in ("pd_law.kp", "pd_law.kd", "pd_law.kf")} == {
        "pd_law.kp": 3000.0, "pd_law.kd": 200.0, "pd_law.kf": 0.25}
    assert p["soft_contact.k"] == 2000.0


def test_the_plugin_architecture_and_a_parameter_are_set_over_http(c):
    r = c.patch("/api/params", json={"architecture": "pd_law", "pd_law.kp": 2000.0})
    assert r.status_code == 200, r.text
    p = r.json()["params"]
    assert p["channel.architecture"] == "pd_law" and p["pd_law.kp"] == 2000.0
    assert c.get("/api/params").json()["params"]["pd_law.kp"] == 2000.0
    # and the run goes on with it: the slave follows the hand
    assert c.put("/api/operator", json={"target_m": 0.02}).status_code == 200
    assert wait_for(lambda: abs(c.get("/api/state").json()["x_s"] - 0.02) < 2e-3, 8.0), \
        c.get("/api/state").json()


def test_a_value_outside_the_plugins_rule_is_a_422_naming_it_and_changes_nothing(c):
    assert c.patch("/api/params", json={"architecture": "pd_law"}).status_code == 200
    before = c.get("/api/params").json()["params"]
    t0 = c.get("/api/state").json()["t"]
    r = c.patch("/api/params", json={"pd_law.kf": 100.0})
    assert r.status_code == 422
    d = r.json()["detail"][0]
    assert d["loc"] == ["body", "pd_law.kf"] and "pd_law.kf=100" in d["msg"] and "<= 10" in d["msg"]
    for bad in ({"pd_law.kp": "3000"}, {"pd_law.kp": None}, {"pd_law.kp": True}, {"pd_law.nope": 1.0}):
        assert c.patch("/api/params", json=bad).status_code == 422, bad
    assert c.get("/api/params").json()["params"] == before
    time.sleep(0.3)
    s = c.get("/api/state").json()
    assert s["t"] > t0 and not s["paused"] and s["fault"] == ""
    assert c.get("/api/health").json()["runner_alive"]


def test_the_twin_and_the_contact_scenario_take_the_plugins(c):
    assert c.put("/api/compare", json={"on": True, "force_control": "same",
                                       "architecture": "pd_law"}).status_code == 200
    assert "pd_law" in c.get("/api/state").json()["twin"]
    r = c.put("/api/scenario", json={"name": "soft_contact"})
    assert r.status_code == 200, r.text
    assert wait_for(lambda: c.get("/api/state").json()["scenario"] == "soft_contact")
    assert c.put("/api/compare", json={"on": True, "architecture": "no_such_law"}).status_code == 422


def test_the_openapi_schema_publishes_the_plugin_parameters_with_their_rules(c):
    spec = c.get("/openapi.json").json()["components"]["schemas"]
    props = spec["ParamsPatch"]["properties"]
    assert props["pd_law.kf"]["minimum"] == 0.0 and props["pd_law.kf"]["maximum"] == 10.0
    assert props["pd_law.kp"]["exclusiveMinimum"] == 0.0
    assert "force gain" in props["pd_law.kf"]["description"] and "1/kg" in props["pd_law.kf"]["description"]
    assert "pd_law" in props["architecture"]["enum"]
    assert "soft_contact" in spec["ScenarioIn"]["properties"]["name"]["enum"]
