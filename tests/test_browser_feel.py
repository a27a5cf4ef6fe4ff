"""Sound and gamepad (static/feel.js, app/feel.py) in real headless Chromium, with a
stubbed gamepad (axes the test sets, an actuator that records its calls) and a stubbed
WebAudio (records the clicks and the hum's loudness). The viser scene is not loaded:
feel.js lives in the app's own page and needs only its websocket."""

from __future__ import annotations

import time

import pytest

from core.physics.operators import SOFT_HAND
from tests import conftest

STUBS = """
(() => {
  const calls = [];
  const pad = {
    id: "stub pad", connected: true, axes: [0, 0, 0, 0],
    buttons: Array.from({ length: 17 }, () => ({ value: 0, pressed: false })),
    vibrationActuator: {
      effects: ["dual-rumble"],
      playEffect: (type, p) => { calls.push({ type, ...p }); return Promise.resolve("complete"); },
    },
  };
  window.__pad = pad;
  window.__rumbleCalls = calls;
  navigator.getGamepads = () => [pad];
  class Param { constructor(v) { this.value = v; } setTargetAtTime(v) { this.value = v; } }
  class Node { connect(n) { return n; } start() {} }
  class Ctx {
    constructor() {
      this.sampleRate = 48000; this.currentTime = 0; this.destination = new Node();
      this.baseLatency = 0.005; this.outputLatency = 0.01; this.clicks = []; this.gains = [];
      window.__audio = this;
    }
    createGain() { const g = new Node(); g.gain = new Param(0); this.gains.push(g.gain); return g; }
    createOscillator() { const o = new Node(); o.frequency = new Param(110); return o; }
    createBuffer(c, n) { const d = new Float32Array(n); return { getChannelData: () => d }; }
    createBufferSource() {
      const s = new Node(); s.start = () => this.clicks.push(performance.now()); return s;
    }
    resume() { return Promise.resolve(); }
    suspend() { return Promise.resolve(); }
  }
  window.AudioContext = Ctx;
})();
"""


@pytest.fixture(scope="module")
def page(server, browser):
    port = server.client.get("/api/health").json()["viser_port"]
    ctx = browser.new_context(viewport={"width": 1280, "height": 720})
    ctx.add_init_script(STUBS)
    ctx.route(f"http://127.0.0.1:{port}/**", lambda route: route.abort())  # no 3D scene needed
    pg = ctx.new_page()
    pg.goto(server.url + "/")
    pg.wait_for_function("window.__feel && window.__feel.last !== null", timeout=30_000)
    yield pg
    ctx.close()


def state(server) -> dict:
    return server.client.get("/api/state").json()


def wait_for(pred, timeout=10.0):
    return conftest.wait_for(pred, timeout)


def stick(pg, x: float) -> None:
    pg.evaluate(f"window.__pad.axes[0] = {x}")


def rumbles(pg) -> list[dict]:
    return pg.evaluate("window.__rumbleCalls.slice()")


def test_the_stick_moves_the_master_at_the_frame_rate(server, page):
    pg = page
    c = server.client
    c.put("/api/scenario", json={"name": "free"})
    c.post("/api/reset")
    time.sleep(0.5)
    x0 = state(server)["x_m"]
    span = pg.evaluate("window.__feel.spanM")
    assert span > 0.05  # full stick reaches a scenario's contact from the start
    stick(pg, 0.5)  # half the stick: half of feel.js's span, from where the master was
    assert wait_for(lambda: abs(state(server)["x_m"] - (x0 + 0.5 * span)) < 1e-3), state(server)["x_m"]
    # a stick in motion sends a target every animation frame, not at the mouse's 20 Hz
    pg.evaluate("window.__sweep = setInterval(() => { window.__pad.axes[0] = "
                "0.3 + 0.2 * Math.sin(performance.now() / 100); }, 5)")
    c.post("/api/reset")  # so the input log holds only what comes now
    time.sleep(1.0)
    pg.evaluate("clearInterval(window.__sweep)")
    log = c.get("/api/input-log", params={"seconds": 1.0}).json()
    targets = [i for i in log["inputs"] if i["kind"] == "target"]
    span_s = (log["end_step"] - log["start_step"]) * 1e-4
    assert len(targets) / span_s > 25, f"{len(targets)} targets in {span_s:.2f} s"
    stick(pg, 0.0)
    assert pg.evaluate("window.__feel.status.pad") == "gamepad: stub pad"


def test_free_motion_rumbles_nothing_and_contact_rumbles_with_the_force(server, page):
    pg = page
    c = server.client
    pg.evaluate("document.getElementById('feel').open = true")
    full = pg.locator("#feel-full")
    full.fill("1000")  # the full scale far above these forces: magnitudes stay proportional
    full.dispatch_event("change")
    c.put("/api/scenario", json={"name": "free"})
    c.post("/api/reset")
    stick(pg, 0.6)
    time.sleep(1.0)
    stick(pg, -0.6)
    time.sleep(1.0)
    assert rumbles(pg) == []  # moving freely: nothing to feel
    stick(pg, 0.0)
    time.sleep(1.2)  # the stick at rest for a second hands the hand back

    # a soft spring and the soft hand: the force grows with the push and stays below the
    # motors' 10 N limit (the default hand, 1000 N/m, already presses 10 N at 0.05 m)
    c.patch("/api/params", json={f"operator.{k}": v for k, v in SOFT_HAND.items()})
    c.put("/api/scenario", json={"name": "spring"})
    c.post("/api/reset")
    time.sleep(0.5)
    mags = []
    for u in (0.25, 0.6):  # beyond the dead zone (0.15): the stick takes over from where the master is
        pg.evaluate("window.__rumbleCalls.length = 0")
        stick(pg, u)
        time.sleep(1.5)
        calls = rumbles(pg)
        assert calls and all(r["type"] == "dual-rumble" and r["duration"] > 0 for r in calls), calls
        f_now = state(server)["f_env"]
        mags.append((calls[-1]["strongMagnitude"], f_now))
    (m1, f1), (m2, f2) = mags
    assert f2 > 1.5 * f1 > 0, mags  # pushing further into the spring: more force ...
    assert m2 > 1.5 * m1, mags  # ... and a stronger rumble
    assert m2 == pytest.approx(f2 / 1000, rel=0.2)  # magnitude = force / full scale
    stick(pg, 0.0)


def test_sound_is_off_until_turned_on_then_clicks_on_impacts(server, page):
    pg = page
    c = server.client
    stick(pg, 0.0)
    assert wait_for(lambda: not pg.evaluate("window.__feel.padActive"), timeout=5)  # the pad let go
    assert pg.evaluate("window.__audio === undefined")  # no audio before a user gesture
    pg.evaluate("document.getElementById('feel').open = true")
    pg.locator("#feel-sound").check()  # a click: the user gesture browsers need
    assert pg.evaluate("window.__feel.sound") is True
    c.put("/api/scenario", json={"name": "nail"})
    c.put("/api/operator", json={"kind": "hammer"})  # impacts every swing
    assert wait_for(lambda: pg.evaluate("window.__audio.clicks.length") >= 2, timeout=15)
    lat = pg.evaluate("window.__feel.latencies.slice()")
    assert len(lat) >= 2 and all(0 < v < 2000 for v in lat), lat  # measured, finite, causal
    assert "contact to sound: median" in pg.locator("#feel-latency").inner_text()
    pg.locator("#feel-sound").uncheck()
    n = pg.evaluate("window.__audio.clicks.length")
    time.sleep(2.0)
    assert pg.evaluate("window.__audio.clicks.length") == n  # off means silent
    c.put("/api/operator", json={"kind": "hand"})
