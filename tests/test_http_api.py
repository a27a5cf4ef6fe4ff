"""The HTTP API against the real server (a `yanksim serve` process on free ports)."""

import math
import time

import numpy as np
import pytest

import core
from tests import conftest


def wait_for(pred, timeout=5.0):
    return conftest.wait_for(pred, timeout)


def test_health_and_page(server):
    h = server.client.get("/api/health").json()
    assert h["ok"] and h["runner_alive"] and h["viser_port"] == server.viser_port
    page = server.client.get("/")
    assert page.status_code == 200 and "yanksim" in page.text and "/docs" in page.text
    assert server.client.get("/openapi.json").json()["info"]["title"] == "yanksim"


def test_state_has_the_contract_fields_and_time_advances(server):
    a = server.client.get("/api/state").json()
    for k in ("t", "x_m", "x_s", "v_m", "v_s", "f_m", "f_s", "yank_m", "yank_s", "nail_depth",
              "force_control", "scenario", "paused", "speed", "rt_factor", "fault"):
        assert k in a
    time.sleep(0.3)
    b = server.client.get("/api/state").json()
    assert b["t"] > a["t"]


def test_params_get_and_partial_patch(server):
    p = server.client.get("/api/params").json()
    assert p["params"]["controller.y1"] == 3000 and p["derived"]["sigma3"] == pytest.approx(1 / 300)
    r = server.client.patch("/api/params", json={"controller.y1": 2500, "w2": 8})
    assert r.status_code == 200
    q = server.client.get("/api/params").json()["params"]
    assert q["controller.y1"] == 2500 and q["controller.w2"] == 8 and q["controller.y2"] == 75
    server.client.patch("/api/params", json={"y1": 3000, "w2": 5})


@pytest.mark.parametrize("body,field,rule", [
    ({"alpha": 3}, "alpha", "eq. 40"),
    ({"gamma": 0.5}, "gamma", "eq. 42"),
    ({"y1": -5}, "y1", "must be > 0"),
    ({"g_dis_radps": 1e6}, "g_dis_radps", "Nyquist"),
    ({"bogus": 1}, "bogus", "unknown name"),
    ({"y11": 1}, "y11", "did you mean 'y1'"),
    ({"y1": "abc"}, "y1", "number"),
    ({"slave.mass_kg": 0}, "mass_kg", "must be > 0"),
])
def test_invalid_params_are_422_naming_field_and_rule_and_change_nothing(server, body, field, rule):
    before = server.client.get("/api/params").json()
    r = server.client.patch("/api/params", json=body)
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert any(field in str(d["loc"]) + d["msg"] for d in detail)
    assert rule in str(detail)
    assert server.client.get("/api/params").json() == before


def test_nan_is_refused(server):
    r = server.client.patch("/api/params", content='{"y2": NaN}',
                            headers={"content-type": "application/json"})
    assert r.status_code == 422 and "y2" in r.text, r.text


def test_force_control_scenario_run_reset(server):
    c = server.client
    assert c.put("/api/force-control", json={"mode": "P"}).status_code == 200
    assert c.get("/api/state").json()["force_control"] == "P"
    assert c.put("/api/force-control", json={"mode": "PID"}).status_code == 422
    assert c.put("/api/force-control", json={"mode": "PD"}).status_code == 200
    assert c.put("/api/scenario", json={"name": "wall"}).status_code == 200
    assert c.get("/api/state").json()["scenario"] == "wall"
    assert c.put("/api/scenario", json={"name": "moon"}).status_code == 422
    assert c.put("/api/run", json={"paused": True, "speed": 0.5}).status_code == 200
    s = c.get("/api/state").json()
    assert s["paused"] and s["speed"] == 0.5
    t0 = s["t"]
    time.sleep(0.2)
    assert c.get("/api/state").json()["t"] == t0
    assert c.put("/api/run", json={"speed": 5.0}).status_code == 422
    assert c.put("/api/run", json={"paused": False, "speed": 1.0}).status_code == 200
    assert c.post("/api/reset").status_code == 200
    assert c.get("/api/state").json()["t"] < 0.5
    c.put("/api/scenario", json={"name": "free"})


def test_operator_target_moves_master_then_slave(server):
    c = server.client
    c.post("/api/reset")
    assert c.put("/api/operator", json={"target_m": 0.02}).status_code == 200
    s = wait_for(lambda: (lambda s: s if s["x_s"] > 0.015 else None)(c.get("/api/state").json()), 5.0)
    assert s and s["x_m"] > 0.015
    assert c.put("/api/operator", json={"target_m": 5.0}).status_code == 422
    assert c.put("/api/operator", json={"target_m": "x"}).status_code == 422
    assert c.put("/api/operator", json={}).status_code == 422
    assert c.put("/api/operator", json={"kind": "constant"}).status_code == 200
    assert c.get("/api/state").json()["operator"] == "constant"
    c.put("/api/operator", json={"target_m": 0.0})
    assert c.get("/api/state").json()["operator"] == "hand"


def test_recording_csv_and_json(server):
    c = server.client
    time.sleep(0.3)
    r = c.get("/api/recording", params={"seconds": 0.2, "format": "csv"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = np.loadtxt(r.text.splitlines()[1:], delimiter=",")
    assert rows.shape == (2000, len(core.CHANNELS))
    assert np.all(np.diff(rows[:, 0]) == pytest.approx(1e-4))
    j = c.get("/api/recording", params={"seconds": 0.1, "format": "json"}).json()
    assert j["samples"] == 1000 and len(j["data"]["x_s"]) == 1000
    assert all(math.isfinite(v) for v in j["data"]["f_s"])
    assert c.get("/api/recording", params={"seconds": 1000}).status_code == 422
    assert c.get("/api/recording", params={"format": "xml"}).status_code == 422


def test_compare_mode(server):
    c = server.client
    assert c.put("/api/compare", json={"on": True}).status_code == 200
    s = c.get("/api/state").json()
    assert s["compare"] is True and s["twin"] == ("P, acceleration" if s["force_control"] == "PD"
                                                  else "PD, acceleration")
    r = c.put("/api/compare", json={"on": True, "force_control": "same", "architecture": "force-position"})
    assert r.status_code == 200
    assert c.get("/api/state").json()["twin"] == f"{s['force_control']}, force-position"
    r = c.put("/api/compare", json={"on": True, "passivity": "damper"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "passivity"]
    assert "passivity='damper': must be one of" in r.json()["detail"][0]["msg"]
    assert c.get("/api/state").json()["twin"] == f"{s['force_control']}, force-position"  # unchanged
    assert c.put("/api/compare", json={"on": False, "force_control": "other", "architecture": "same"}
                 ).status_code == 200
    assert c.get("/api/state").json()["twin"] == ""


def test_api_docs_work_offline(server):
    page = server.client.get("/docs")
    assert page.status_code == 200 and "/docs-assets/swagger-ui-bundle.js" in page.text
    assert "cdn" not in page.text.lower()
    js = server.client.get("/docs-assets/swagger-ui-bundle.js")
    assert js.status_code == 200 and len(js.content) > 100_000
    assert server.client.get("/redoc").status_code == 200
    assert server.client.get("/docs-assets/../core/params.py").status_code == 404
