"""The Replay folder in the real page: one click replays the last 10 s of the hand input
through the other mode and shows both runs' figures (app.gui.sections.replay)."""

from __future__ import annotations

import time

from tests.conftest import viser_frame


def test_replay_button_shows_the_same_hand_through_the_other_mode(server, browser):
    c = server.client
    c.put("/api/scenario", json={"name": "spring"})
    for x in (0.04, 0.05, 0.035):
        time.sleep(0.3)
        c.put("/api/operator", json={"target_m": x})
    mode = c.get("/api/state").json()["force_control"]
    other = "P" if mode == "PD" else "PD"
    pg = browser.new_page(viewport={"width": 1400, "height": 1400})
    try:
        pg.goto(server.url + "/")
        frame = viser_frame(pg)
        button = frame.get_by_role("button", name="Replay last 10 s in the other mode")
        button.wait_for(timeout=30_000)
        button.evaluate("b => b.scrollIntoView()")  # the live charts keep the panel moving
        button.click(force=True)
        summary = frame.get_by_text(f"replay ({other})")
        summary.wait_for(timeout=30_000)
        text = frame.get_by_text(f"live ({mode})").locator("xpath=..").inner_text()
        # named apart from the strikes' median peak f_env
        assert "peak slave force f_s" in text and "N" in text, text
    finally:
        pg.close()
