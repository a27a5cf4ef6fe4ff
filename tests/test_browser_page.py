"""The page a student trusts (issue 23, items 3 and 7-9), in real headless Chromium at
1280x720: the Transparency tab says when its analysis leaves passivity control out and
draws no verdict against the live setting; the log sliders show no log10 box; the
passivity observer's ticks are readable; the status explains its late counter; the
page says what it waits for and, after the server went away and came back with other
settings, says so and restores them; a "Reset to defaults" button; a glossary."""

from __future__ import annotations

import math
import time

import pytest

import core
from tests import conftest
from tests.conftest import open_page

# each chart redrawn with its axes first: a chart whose tab was hidden when its last data
# came may not have laid out its ticks yet (what a user sees is drawn when shown)
UPLOTS = """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(u => (
  u.chart.redraw(false, true), {
  title: u.chart.root.querySelector('.u-title') ? u.chart.root.querySelector('.u-title').textContent : '',
  y: u.chart.scales.y ? [u.chart.scales.y.min, u.chart.scales.y.max] : null,
  ticks: (u.chart.axes[1] && u.chart.axes[1]._values)
    ? Array.from(u.chart.axes[1]._values).map(String) : null,
  data: u.chart.data.map(d => Array.from(d, x => (x === null || Number.isNaN(x)) ? null : x))}))"""


@pytest.fixture(scope="module")
def page(server, browser):
    pg, frame = open_page(browser, server, (1280, 720))
    yield pg, frame
    pg.close()


def wait_for(pred, timeout=10.0):
    return conftest.wait_for(pred, timeout)


def chart(frame, title_start):
    found = [c for c in frame.evaluate(UPLOTS) if c["title"].startswith(title_start)]
    return found[0] if found else None


def test_the_overlay_is_gone_once_the_viewer_is_up(server, page):
    pg, frame = page
    assert wait_for(lambda: pg.locator("#overlay").get_attribute("class") == "hidden", 20)


def test_the_transparency_tab_says_passivity_is_left_out_and_marks_no_verdict(server, page):
    pg, frame = page
    c = server.client
    c.put("/api/scenario", json={"name": "wall"})
    assert c.patch("/api/params", json={"delay_s": 0.02, "passivity": "tdpa"}).status_code == 200
    frame.get_by_role("tab", name="Transparency").click()
    assert wait_for(lambda: frame.get_by_text("Left out of this analysis", exact=False).count() >= 1, 60)
    assert frame.get_by_text("passivity='tdpa' left out", exact=False).count() >= 1
    assert wait_for(lambda: frame.get_by_text("Passivity control (tdpa) is on: this curve and the critical "
                                              "delay are for passivity off", exact=False).count() >= 1, 90)
    atlas = chart(frame, "Z-width")
    assert atlas is not None and all(v is None for v in atlas["data"][2]), atlas["data"][2]  # no "you" mark
    # passivity off again: the setting is marked against the curve
    c.patch("/api/params", json={"passivity": "off"})
    assert wait_for(lambda: any(v is not None for v in chart(frame, "Z-width")["data"][2]), 90)
    assert frame.get_by_text("Left out of this analysis", exact=False).count() == 0


def test_log_sliders_show_no_log10_box_and_the_observer_ticks_read_no_minus_zero(server, page):
    pg, frame = page
    label = frame.get_by_text("beta = 5.0e-4", exact=True)
    label.scroll_into_view_if_needed()
    row = label.locator("xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]")
    assert wait_for(lambda: row.locator(".mantine-NumberInput-root").count() == 1
                    and not row.locator(".mantine-NumberInput-root").is_visible())
    assert row.get_by_role("slider").count() == 1  # the slider itself stays
    frame.get_by_role("tab", name="Live charts").click()
    server.client.put("/api/scenario", json={"name": "wall"})
    title = frame.get_by_text("Passivity observer [mJ]", exact=False)

    def drawn():  # a chart of a tab shown before may linger among the test points: the drawn one
        if title.count() >= 1:
            title.first.scroll_into_view_if_needed()  # a chart out of sight may not be drawn
        else:  # the tab's click can be lost while a notification or the panel re-renders
            frame.get_by_role("tab", name="Live charts").click()
        return next((c for c in frame.evaluate(UPLOTS)
                     if c["title"].startswith("Passivity observer [mJ]") and c["ticks"]), None)
    obs = wait_for(drawn, 40)  # a loaded machine: the chart comes with the first samples
    assert obs, ("no passivity observer chart in mJ drawn",
                 [(c["title"][:30], c["y"], c["ticks"], len(c["data"][0]) if c["data"] else 0)
                  for c in frame.evaluate(UPLOTS) if c["title"].startswith("Passivity")])
    assert obs["y"][1] - obs["y"][0] >= 1.0 - 1e-9, obs["y"]
    assert not [t for t in obs["ticks"] if t.strip() in ("-0", "−0")], obs["ticks"]


def test_the_status_explains_its_late_counter_and_the_glossary_names_the_terms(server, page):
    pg, frame = page
    assert wait_for(lambda: frame.get_by_text("runner woke late", exact=False).count() >= 1)
    assert frame.get_by_text("late chunks", exact=False).count() == 0
    folder = frame.get_by_text("Glossary (what the names mean)", exact=True)
    folder.scroll_into_view_if_needed()
    folder.click()
    entry = frame.get_by_text("the criterion for a two-port", exact=False)
    text = wait_for(lambda: entry.count() and entry.first.inner_text())
    for term in ("yank", "RFOB", "PD on", "Z_t", "Z_e", "Llewellyn", "force settling (f_s, 5 %)",
                 "runner woke late"):
        assert term in text, (term, text)


def test_reset_to_defaults_puts_every_setting_back(server, page):
    pg, frame = page
    c = server.client
    c.patch("/api/params", json={"w2": 12.5, "wall_stiffness_Npm": 2e4})
    c.put("/api/compare", json={"on": True})
    c.put("/api/run", json={"speed": 0.5})
    button = frame.get_by_role("button", name="Reset to defaults")
    button.scroll_into_view_if_needed()
    button.click()
    default = core.SimParams().replace(force_control="PD").flat()

    def back():
        p = c.get("/api/params").json()["params"]
        s = c.get("/api/state").json()
        return p == default and not s["compare"] and s["speed"] == 1.0 and not s["paused"]
    assert wait_for(back), c.get("/api/params").json()["params"]


def test_a_server_that_came_back_with_other_settings_is_said_and_restored(server, browser):
    """The page loses the server (its requests fail), the server comes back with its
    settings reset (done here through the API, out of the page's sight): the page says
    so, names what differs, and its button restores the settings it knew."""
    c = server.client
    pg, frame = open_page(browser, server, (1280, 720))
    try:
        assert c.patch("/api/params", json={"w2": 12.5}).status_code == 200
        time.sleep(3.0)  # the page remembers the settings every 2 s

        def down(route):
            route.abort()
        pg.route("**/api/**", down)
        assert wait_for(lambda: "Lost the server" in pg.locator("#phase").inner_text(), 10)
        assert c.patch("/api/params", json={"w2": 5.0}).status_code == 200  # "restarted": defaults
        pg.unroute("**/api/**", down)
        text = wait_for(lambda: pg.locator("#banner").get_attribute("class") != "hidden"
                        and pg.locator("#banner-text").inner_text(), 15)
        assert text and "The server restarted: its settings are back to the defaults" in text, text
        assert "w2" in text, text
        pg.get_by_role("button", name="Restore my last settings").click()
        assert wait_for(lambda: c.get("/api/params").json()["params"]["controller.w2"] == 12.5)
        assert wait_for(lambda: "restored" in pg.locator("#banner-text").inner_text())
        viser_again = conftest.viser_frame(pg)
        viser_again.get_by_label("PD force control (yank)").wait_for(timeout=30_000)
        assert wait_for(lambda: pg.locator("#overlay").get_attribute("class") == "hidden", 30)
    finally:
        pg.close()


def test_the_page_says_it_waits_for_a_server_that_compiles_on_its_first_start(server, browser):
    pg = browser.new_page(viewport={"width": 1024, "height": 768})
    try:
        pg.route("**/api/health", lambda route: route.abort())
        pg.goto(server.url + "/")
        phase = pg.locator("#phase")
        assert wait_for(lambda: "Waiting for the yanksim server" in phase.inner_text())
        assert "compiles the simulator" in pg.locator("#detail").inner_text()
        assert wait_for(lambda: math.isfinite(float(phase.get_attribute("data-elapsed") or "nan"))
                        and float(phase.get_attribute("data-elapsed")) >= 1.0, 5)  # it counts the wait
    finally:
        pg.close()
