"""The Channel folder (app.gui.sections.channel) in the real page: its controls reach the
simulation through the one command path, and the API's changes show in them."""

from __future__ import annotations

import pytest

from tests import conftest
from tests.conftest import open_page


@pytest.fixture(scope="module")
def page(server, browser):
    pg, frame = open_page(browser, server, (1400, 1400),
                          ready_text="Channel (delay, architecture, passivity)")
    yield pg, frame
    server.client.patch("/api/params", json={"delay_s": 0.0, "architecture": "acceleration",
                                             "passivity": "off"})
    pg.close()


def channel(server):
    p = server.client.get("/api/params").json()["params"]
    return {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith("channel.")}


def choose(frame, label, option):
    """Open a dropdown of the folder and pick an option."""
    box = frame.get_by_label(label, exact=True)
    box.scroll_into_view_if_needed()
    box.click()
    frame.get_by_role("option", name=option).click()


def wait_for(pred, timeout=5.0):
    return conftest.wait_for(pred, timeout)


def test_the_architecture_dropdown_switches_the_simulation(server, page):
    pg, frame = page
    choose(frame, "Architecture", "four-channel")
    assert wait_for(lambda: channel(server)["architecture"] == "four-channel")
    server.client.patch("/api/params", json={"architecture": "acceleration"})


def test_the_delay_slider_sets_the_delay_in_milliseconds(server, page):
    pg, frame = page
    # the delay slider: 0-500 ms (y2's is 1-500)
    slider = frame.locator('[role=slider][aria-valuemin="0"][aria-valuemax="500"]')
    slider.scroll_into_view_if_needed()
    slider.focus()
    for _ in range(5):
        slider.press("ArrowRight")
    assert wait_for(lambda: channel(server)["delay_s"] == pytest.approx(0.005)), channel(server)
    # an API change shows in the control
    server.client.patch("/api/params", json={"delay_s": 0.02})
    assert wait_for(lambda: slider.get_attribute("aria-valuenow") == "20")


def test_wave_on_the_acceleration_scheme_is_refused_and_changes_nothing(server, page):
    pg, frame = page
    server.client.patch("/api/params", json={"architecture": "acceleration", "passivity": "off"})
    choose(frame, "Passivity", "wave")
    frame.get_by_text("Refused").first.wait_for(timeout=5000)
    assert channel(server)["passivity"] == "off"
    choose(frame, "Passivity", "tdpa")
    assert wait_for(lambda: channel(server)["passivity"] == "tdpa")


def test_the_twin_dropdown_sets_what_the_compare_twin_runs(server, page):
    pg, frame = page
    c = server.client
    assert c.put("/api/compare", json={"on": True}).status_code == 200
    choose(frame, "Twin architecture", "force-position")
    mode = c.get("/api/state").json()["force_control"]
    other = "P" if mode == "PD" else "PD"
    assert wait_for(lambda: c.get("/api/state").json()["twin"] == f"{other}, force-position")
