"""The page at the sizes a student's screen has (1024x768, 1280x720, 1600x1000): the
header does not wrap and the scene shows both rails whole between the panels; and a tab
opened while the server is down comes up by itself when it answers again."""

from __future__ import annotations

import time

import pytest

from tests.conftest import PROJECT_JS, viser_frame

CANVAS = ("(() => { const r = window.__viserMutable.canvas.getBoundingClientRect();"
          " return [r.left, r.top, r.width, r.height]; })()")


@pytest.mark.parametrize("width,height", [(1024, 768), (1280, 720), (1600, 1000)])
def test_the_scene_fits_between_the_panels_and_the_header_stays_on_one_line(server, browser, width, height):
    pg = browser.new_page(viewport={"width": width, "height": height})
    try:
        pg.goto(server.url + "/")
        frame = viser_frame(pg)
        frame.get_by_label("PD force control (yank)").wait_for(timeout=30_000)
        hh = pg.evaluate("(() => { const h = document.querySelector('header');"
                         " return [h.scrollHeight, h.getBoundingClientRect().height]; })()")
        assert hh[0] <= 41 and hh[1] <= 41, hh
        time.sleep(1.5)  # the client reports its canvas; the camera is fitted to it
        left, top, w, h = frame.evaluate(CANVAS)
        assert w >= 280, f"scene only {w:.0f} px wide"
        # both rails' ends (2.1 world units long, centred at x = 0.5) are on the canvas
        for rail in ("/rail-0.45", "/rail+0.45"):
            for dx in (-1.0, 1.0):
                x, y = frame.evaluate(PROJECT_JS, [rail, dx])
                assert left <= x <= left + w and top <= y <= top + h, (width, rail, dx, x, y, left, w)
    finally:
        pg.close()


def test_a_tab_opened_while_the_server_is_down_comes_up_when_it_answers(server, browser):
    pg = browser.new_page(viewport={"width": 1280, "height": 720})
    refused = {"n": 0}

    def health(route):
        if refused["n"] < 2:  # the server is down for the first two tries
            refused["n"] += 1
            route.abort()
        else:
            route.continue_()

    try:
        pg.route("**/api/health", health)
        pg.goto(server.url + "/")
        status = pg.locator("#status")
        status.get_by_text("server unreachable: retrying").wait_for(timeout=10_000)
        frame = viser_frame(pg)  # it retried and the viewer answered
        frame.get_by_label("PD force control (yank)").wait_for(timeout=30_000)
        assert refused["n"] == 2
        deadline = time.monotonic() + 10
        while "unreachable" in status.inner_text() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert "unreachable" not in status.inner_text()
    finally:
        pg.close()


@pytest.mark.parametrize("scenario", ["drag", "spring"])
def test_the_scripted_steps_of_drag_and_spring_run_live(server, scenario):
    """The live runner leaves a scenario's events to core (they looked like `free`)."""
    c = server.client
    c.put("/api/scenario", json={"name": scenario})
    (t_event, x_event), = __import__("core").SCENARIOS[scenario].events
    deadline = time.monotonic() + 10
    while c.get("/api/state").json()["t"] < t_event + 0.3 and time.monotonic() < deadline:
        time.sleep(0.05)
    s = c.get("/api/state").json()
    assert s["target"] == pytest.approx(x_event, abs=1e-3) and s["x_s"] > 0.5 * min(x_event, 0.03)
