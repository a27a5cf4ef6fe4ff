"""The real page in headless Chromium (Debian's, driven by Playwright): it renders, the
master's handle can be dragged, the P/PD toggle and the filter preset reach the
simulation. Number fields, charts, experiments and layout: tests/test_browser_*.py."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest

from tests.conftest import ARTIFACTS, PROJECT_JS, open_page, viser_frame


@pytest.fixture(scope="module")
def page(server, browser):
    pg, frame = open_page(browser, server)
    yield pg, frame
    pg.close()


def state(server):
    return server.client.get("/api/state").json()


def test_page_renders_a_3d_scene(server, page):
    pg, frame = page
    time.sleep(1.0)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    png = pg.screenshot(path=str(ARTIFACTS / "page.png"), timeout=120_000)  # software WebGL on a busy machine
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png))
    box = frame.evaluate("(() => { const r = window.__viserMutable.canvas.getBoundingClientRect();"
                         " return [r.left, r.top, r.width, r.height]; })()")
    frame_box = pg.locator("iframe").bounding_box()
    x0, y0 = int(frame_box["x"] + box[0]), int(frame_box["y"] + box[1])
    canvas = img[y0:y0 + int(box[3]), x0:x0 + int(box[2]), :3]
    assert canvas.size > 0
    # a rendered scene has many distinct colours; a blank canvas has one
    colours = np.unique((canvas * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) > 50 and canvas.std() > 0.02


def test_dragging_the_handle_moves_master_then_slave(server, page):
    pg, frame = page
    server.client.put("/api/scenario", json={"name": "free"})
    time.sleep(0.5)
    x0 = state(server)["x_m"]
    fb = pg.locator("iframe").bounding_box()
    hx, hy = frame.evaluate(PROJECT_JS, ["/master/handle", 0.0])
    tx, ty = frame.evaluate(PROJECT_JS, ["/master/handle", 0.3])  # 30 mm further along the rail
    sx, sy = fb["x"] + hx, fb["y"] + hy
    dx_screen = (tx - hx, ty - hy)
    pg.mouse.move(sx, sy)
    pg.mouse.down()
    for k in range(1, 21):
        pg.mouse.move(sx + dx_screen[0] * k / 20, sy + dx_screen[1] * k / 20)
        time.sleep(0.05)
    time.sleep(0.3)
    target = state(server)["target"]
    pg.mouse.up()
    assert target > x0 + 0.01, "the drag should move the hand target ~30 mm forward"
    s = None
    t = time.monotonic()
    while time.monotonic() - t < 5:
        s = state(server)
        if s["x_m"] > x0 + 0.01 and s["x_s"] > x0 + 0.01:
            break
        time.sleep(0.1)
    assert s["x_m"] > x0 + 0.01 and s["x_s"] > x0 + 0.01
    assert s["operator"] == "hand"


def test_clicking_the_toggle_switches_p_and_pd(server, page):
    pg, frame = page
    box = frame.get_by_label("PD force control (yank)")
    assert state(server)["force_control"] == "PD"
    box.click()
    t = time.monotonic()
    while state(server)["force_control"] != "P" and time.monotonic() - t < 5:
        time.sleep(0.05)
    assert state(server)["force_control"] == "P"
    box.click()
    t = time.monotonic()
    while state(server)["force_control"] != "PD" and time.monotonic() - t < 5:
        time.sleep(0.05)
    assert state(server)["force_control"] == "PD"


def test_an_api_change_shows_in_the_gui(server, page):
    pg, frame = page
    server.client.put("/api/force-control", json={"mode": "P"})
    box = frame.get_by_label("PD force control (yank)")
    t = time.monotonic()
    while box.is_checked() and time.monotonic() - t < 5:
        time.sleep(0.05)
    assert not box.is_checked()
    server.client.put("/api/force-control", json={"mode": "PD"})
    t = time.monotonic()
    while not box.is_checked() and time.monotonic() - t < 5:
        time.sleep(0.05)
    assert box.is_checked()


def _drag_plan(frame, page, dx_world):
    fb = page.locator("iframe").bounding_box()
    hx, hy = frame.evaluate(PROJECT_JS, ["/master/handle", 0.0])
    tx, ty = frame.evaluate(PROJECT_JS, ["/master/handle", dx_world])
    return fb["x"] + hx, fb["y"] + hy, tx - hx, ty - hy


def test_two_clients_dragging_at_once_the_latest_update_wins(server, browser, page):
    pg_a, frame_a = page
    server.client.put("/api/scenario", json={"name": "free"})
    time.sleep(0.5)
    pg_b = browser.new_page(viewport={"width": 1400, "height": 900})
    try:
        pg_b.goto(server.url + "/")
        frame_b = viser_frame(pg_b)
        time.sleep(1.0)
        ax, ay, adx, ady = _drag_plan(frame_a, pg_a, 0.1)  # A: 10 mm forward
        bx, by, bdx, bdy = _drag_plan(frame_b, pg_b, 0.4)  # B: 40 mm forward
        pg_a.mouse.move(ax, ay)
        pg_a.mouse.down()
        pg_b.mouse.move(bx, by)
        pg_b.mouse.down()
        seen_a = []
        for k in range(1, 16):
            pg_a.mouse.move(ax + adx * k / 15, ay + ady * k / 15)
            time.sleep(0.06)
            seen_a.append(state(server)["target"])
            pg_b.mouse.move(bx + bdx * k / 15, by + bdy * k / 15)
            time.sleep(0.06)
        time.sleep(0.5)
        final = state(server)["target"]
        pg_a.mouse.up()
        pg_b.mouse.up()
        assert final == pytest.approx(0.04, abs=0.006)  # B moved last: B's hand it is
        assert any(0.002 < v < 0.02 for v in seen_a)  # A was heard too, while it moved
    finally:
        pg_b.close()


def test_the_api_docs_render_offline(server, browser):
    pg = browser.new_page()
    try:
        pg.goto(server.url + "/docs")
        pg.get_by_text("/api/params").first.wait_for(timeout=20_000)
        assert pg.get_by_text("/api/force-control").count() >= 1
    finally:
        pg.close()


def test_a_filter_preset_scales_beta_and_gamma(server, page):
    pg, frame = page
    frame.get_by_label("Yank filter bandwidth").click()
    frame.get_by_role("option", name="Table I x10 (22.7 Hz)").click()
    t = time.monotonic()
    while time.monotonic() - t < 5:
        f = server.client.get("/api/params").json()["params"]
        if f["filter.beta"] != 0.0005:
            break
        time.sleep(0.05)
    assert f["filter.beta"] == pytest.approx(0.005) and f["filter.gamma"] == pytest.approx(2e-4)
    server.client.patch("/api/params", json={"beta": 0.0005, "gamma": 0.000002})
