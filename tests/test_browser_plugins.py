"""A controller plugin in the real page (issue 25): `yanksim serve --plugin
tests/plugins/pd_law.py`, headless Chromium at 1280x720. The Channel folder's
Architecture dropdown offers pd_law; choosing it shows the plugin's parameter fields,
a typed kp reaches the server (read back through the API), a kf outside its rule is
refused in the page and changes nothing, and the run goes on: the slave follows. The
contact plugin soft_contact: choosing its scenario shows its parameter fields in the
Environment folder, a typed k reaches the server, one outside its rule is refused."""

from __future__ import annotations

import pytest

from tests import conftest
from tests.conftest import open_page

FOLDER = "Channel (delay, architecture, passivity)"


@pytest.fixture(scope="module")
def page(plugin_server, browser):
    pg, frame = open_page(browser, plugin_server, (1280, 720), ready_text=FOLDER)
    yield pg, frame
    plugin_server.client.patch("/api/params", json={"architecture": "acceleration", "pd_law.kp": 3000.0,
                                                    "pd_law.kf": 0.25, "soft_contact.k": 2000.0})
    plugin_server.client.put("/api/scenario", json={"name": "free"})
    pg.close()


def params(server):
    return server.client.get("/api/params").json()["params"]


def box_of(frame, label):
    """The text box of a number field by its label (each field is its own form)."""
    return frame.locator(f"xpath=//label[normalize-space(.)='{label}']"
                         "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first


def type_into(box, text):
    box.scroll_into_view_if_needed()
    box.click()
    box.press("Control+a")
    box.press_sequentially(text, delay=0)
    box.press("Enter")


def test_choosing_the_plugin_and_typing_its_gain_reaches_the_server_and_the_run_goes_on(plugin_server, page):
    pg, frame = page
    s = plugin_server
    arch = frame.get_by_label("Architecture", exact=True)
    if not arch.is_visible():  # the folder is closed: open it
        frame.get_by_text(FOLDER, exact=True).click()
    kp = box_of(frame, "kp [1/s^2]")
    assert not kp.is_visible()  # the plugin's fields show only while it is in use
    arch.scroll_into_view_if_needed()
    arch.click()
    frame.get_by_role("option", name="pd_law").click()
    assert conftest.wait_for(lambda: params(s)["channel.architecture"] == "pd_law", 5.0), params(s)
    kp.wait_for(state="visible", timeout=5000)
    assert kp.input_value() == "3000"
    type_into(kp, "2000")
    assert conftest.wait_for(lambda: params(s)["pd_law.kp"] == 2000.0, 5.0), params(s)["pd_law.kp"]
    # a value outside the plugin's rule: refused in the page, nothing changes
    before = params(s)
    type_into(box_of(frame, "kf [1/kg]"), "100")
    frame.get_by_text("pd_law.kf=100.0: must be finite, >= 0 and <= 10").first.wait_for(timeout=5000)
    assert params(s) == before
    assert conftest.wait_for(lambda: box_of(frame, "kf [1/kg]").input_value() == "0.25", 4.0)
    # the run goes on with the plugin: the slave follows the hand
    t0 = s.client.get("/api/state").json()["t"]
    assert s.client.put("/api/operator", json={"target_m": 0.02}).status_code == 200
    assert conftest.wait_for(lambda: abs(s.client.get("/api/state").json()["x_s"] - 0.02) < 2e-3, 8.0)
    st = s.client.get("/api/state").json()
    assert st["t"] > t0 and st["fault"] == "" and not st["paused"]
    # back to a built-in: the plugin's fields hide again
    arch.click()
    frame.get_by_role("option", name="acceleration").click()
    assert conftest.wait_for(lambda: params(s)["channel.architecture"] == "acceleration", 5.0)
    kp.wait_for(state="hidden", timeout=5000)


def test_the_contact_plugins_scenario_shows_its_fields_and_a_typed_k_reaches_the_server(plugin_server, page):
    pg, frame = page
    s = plugin_server
    scenario = frame.get_by_label("Scenario", exact=True)
    if not scenario.is_visible():  # the folder is closed: open it
        frame.get_by_text("Scenario and run", exact=True).click()
    k = box_of(frame, "k [N/m]")
    assert not k.is_visible()  # a contact's fields show only in its environment
    scenario.scroll_into_view_if_needed()
    scenario.click()
    frame.get_by_role("option", name="soft_contact").click()
    assert conftest.wait_for(lambda: s.client.get("/api/state").json()["scenario"] == "soft_contact", 30.0)
    k.wait_for(state="visible", timeout=10000)
    assert k.input_value() == "2000" and not box_of(frame, "contact exponent n").is_visible()
    type_into(k, "3500")
    assert conftest.wait_for(lambda: params(s)["soft_contact.k"] == 3500.0, 5.0), params(s)["soft_contact.k"]
    before = params(s)
    type_into(k, "1e6")  # beyond the plugin's rule: refused in the page, nothing changes
    told = "soft_contact.k=1000000.0: must be finite, > 0 and <= 100000"
    frame.get_by_text(told).first.wait_for(timeout=5000)
    assert params(s) == before
    assert conftest.wait_for(lambda: k.input_value() == "3500", 4.0)
    st = s.client.get("/api/state").json()
    assert st["fault"] == "" and not st["paused"]
    # another scenario: the fields hide again
    scenario.click()
    frame.get_by_role("option", name="free").click()
    assert conftest.wait_for(lambda: s.client.get("/api/state").json()["scenario"] == "free", 10.0)
    k.wait_for(state="hidden", timeout=5000)
