"""Many writers at once: every write goes through the runner's one command path."""

import random
import threading
import time

import numpy as np
import pytest

from app.live.pair import MODE_SWITCHES_KEPT
from app.live.runner import Runner


def test_concurrent_commands_while_the_runner_runs():
    r = Runner(scenario="wall", period_s=0.002)
    r.start()
    last: dict = {}
    errors = []

    def writer(name, values, seed):
        rnd = random.Random(seed)
        for v in values:
            try:
                if rnd.random() < 0.2:  # interleave refused changes: they must never land
                    with pytest.raises(ValueError):
                        r.set_params(**{name: -1.0})
                r.set_params(**{name: v})
                last[name] = v
            except Exception as e:  # pragma: no cover - reported below
                errors.append(e)
            time.sleep(rnd.random() * 0.002)

    def toggler():
        for k in range(60):
            r.set_force_control("P" if k % 2 else "PD")
            time.sleep(0.001)
        last["mode"] = "P"  # k = 59 is odd

    threads = [threading.Thread(target=writer, args=(n, vals, i)) for i, (n, vals) in enumerate((
        ("y1", np.linspace(1000, 4000, 60)), ("w1", np.linspace(100, 300, 60)),
        ("y2", np.linspace(50, 100, 60)), ("alpha", np.linspace(0.3, 0.7, 60))))]
    threads.append(threading.Thread(target=toggler))
    t0 = r.view.t
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    time.sleep(0.05)
    p = r.view.params
    r.stop()
    assert not errors
    assert (p.controller.y1, p.controller.w1, p.controller.y2, p.filter.alpha) == (
        last["y1"], last["w1"], last["y2"], last["alpha"])  # every accepted change visible
    assert p.controller.force_control == "P"
    assert len(r.view.mode_switches) == MODE_SWITCHES_KEPT  # the runner keeps the last 50
    assert r.view.t > t0 and r.view.errors == 0 and r.view.fault == ""
    assert np.all(np.isfinite(r.samples(1.0)))


def test_concurrent_http_patches_and_mode_switches(server):
    import httpx

    results = {}

    def patcher(field, values):
        with httpx.Client(base_url=server.url) as c:
            for v in values:
                assert c.patch("/api/params", json={field: float(v)}).status_code == 200
            results[field] = float(values[-1])

    def switcher():
        with httpx.Client(base_url=server.url) as c:
            for k in range(30):
                assert c.put("/api/force-control", json={"mode": "PD" if k % 2 else "P"}).status_code == 200
        results["mode"] = "PD"

    ts = [threading.Thread(target=patcher, args=(f, np.linspace(a, b, 30)))
          for f, a, b in (("y1", 2000, 3000), ("w2", 1, 5), ("g_dis_radps", 800, 1000))]
    ts.append(threading.Thread(target=switcher))
    for t in ts:
        t.start()
    for t in ts:
        t.join(60)
    p = server.client.get("/api/params").json()["params"]
    assert p["controller.y1"] == results["y1"] and p["controller.w2"] == results["w2"]
    assert p["observers.g_dis_radps"] == results["g_dis_radps"]
    assert server.client.get("/api/state").json()["force_control"] == "PD"
    assert server.client.get("/api/health").json()["runner_alive"]
