"""The pages in headless Chromium: the API docs load nothing from outside this server,
and the panel's single step says what it does while the simulation runs."""

from __future__ import annotations

import time

import pytest

from tests.conftest import open_page


def _requests_of(browser, url: str, wait_for: str) -> list[str]:
    pg = browser.new_page()
    seen: list[str] = []
    pg.on("request", lambda req: seen.append(req.url))
    try:
        pg.goto(url)
        pg.get_by_text(wait_for).first.wait_for(timeout=20_000)
        time.sleep(1.0)  # late requests (logos, fonts, validators) too
    finally:
        pg.close()
    return seen


@pytest.mark.parametrize("page,text", [("/redoc", "/api/params"), ("/docs", "/api/params"),
                                       ("/", "API docs")])
def test_pages_load_nothing_from_outside_this_server(server, browser, page, text):
    urls = _requests_of(browser, server.url + page, text)
    assert urls and urls[0].startswith(server.url)
    # the scene is loaded under the other loopback name (its own renderer process)
    own = (server.url, *(f"{scheme}://{host}:{server.viser_port}" for scheme in ("http", "ws")
                         for host in ("127.0.0.1", "localhost")),
           "data:", "blob:")
    outside = [u for u in urls if not u.startswith(own)]
    assert not outside, outside


@pytest.fixture
def panel(server, browser):
    pg, frame = open_page(browser, server)
    yield pg, frame
    pg.close()
    server.client.put("/api/run", json={"paused": False})


def test_single_step_while_running_pauses_steps_and_says_so(server, panel):
    pg, frame = panel
    c = server.client
    c.put("/api/run", json={"paused": False})
    assert not c.get("/api/state").json()["paused"]
    frame.get_by_role("button", name="Single step (1 ms)").click()
    note = frame.get_by_text("paused, then stepped 1 ms", exact=False).first
    note.wait_for(timeout=10_000)
    assert "Untick Pause to run again" in note.inner_text()
    s = c.get("/api/state").json()
    assert s["paused"]
    assert frame.get_by_label("Pause").is_checked()
    t0 = s["t"]
    frame.get_by_role("button", name="Single step (1 ms)").click()  # paused: it just steps
    deadline = time.monotonic() + 5
    while c.get("/api/state").json()["t"] == t0 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert c.get("/api/state").json()["t"] == pytest.approx(t0 + 1e-3, abs=1e-6)
