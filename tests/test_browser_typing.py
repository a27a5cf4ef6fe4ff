"""Typed at full speed, applied as shown (issue 23, item 1), in real headless Chromium.

viser's client sends a text box's value through one throttled sender (50 ms) that it
shares with the form's submit: typing fast and pressing Enter at once made the submit
overwrite the last keystrokes, so the server applied what it had last heard ("7.25"
ran as 7). Every number field of the panel is typed into here with no delay between
the keys and Enter pressed at once, two different values each; each time the value the
API reports as applied must be exactly the typed one, and the box must show it.
"""

from __future__ import annotations

import time

import pytest

from tests import conftest
from tests.conftest import open_page

# (field label, API parameter or special, two values typed in turn)
TRIES = (
    ("y1, position P [1/s^2]", "controller.y1", ("2512.5", "3456.25")),
    ("w1, position D [1/s]", "controller.w1", ("187.5", "212.25")),
    ("y2, force P [1/s^2]", "controller.y2", ("72.5", "81.25")),
    ("w2, force D (yank) [1/s]", "controller.w2", ("7.25", "12.5")),
    ("eta = k_es/k_em", "eta", ("0.625", "0.4375")),
    ("alpha", "filter.alpha", ("0.5125", "0.4875")),
    ("beta", "filter.beta", ("0.000625", "0.00055")),
    ("gamma", "filter.gamma", ("0.0000025", "1.75e-6")),
    ("DOB cut-off g_dis [rad/s]", "observers.g_dis_radps", ("1234.5", "987.25")),
    ("RFOB cut-off g_reac [rad/s]", "observers.g_reac_radps", ("1125.5", "876.75")),
    ("hand stiffness [N/m]", "operator.hand_stiffness_Npm", ("1234.5", "876.25")),
    ("hand damping [N s/m]", "operator.hand_damping_Nspm", ("12.75", "8.125")),
    ("hand force limit [N]", "operator.hand_force_limit_N", ("87.5", "112.25")),
    ("wall stiffness [N/m]", "environment.wall_stiffness_Npm", ("12345.5", "23456.75")),
    ("Speed [x real time]", "speed", ("0.625", "0.875")),
    ("Seconds to export [s]", "seconds", ("12.5", "17.25")),
)


@pytest.fixture(scope="module")
def page(server, browser):
    pg, frame = open_page(browser, server, (1280, 720))
    yield pg, frame
    pg.close()


def box_of(frame, label):
    box = frame.locator(f"xpath=//label[normalize-space(.)='{label}']"
                        "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first
    box.scroll_into_view_if_needed()
    return box


def applied(server, frame, key):
    """The value now in force for ``key``, read from the API (the export's seconds from
    the export link's text, which the server writes from the applied value)."""
    if key == "speed":
        return server.client.get("/api/state").json()["speed"]
    if key == "seconds":
        link = frame.get_by_role("link", name="Export CSV (last", exact=False)
        return float(link.inner_text().split("last ")[1].split(" s")[0])
    p = server.client.get("/api/params").json()["params"]
    if key == "eta":  # kept as k_es/k_em: equal to the typed value to the last bits
        eta = p["controller.k_es_n_Npm"] / p["controller.k_em_n_Npm"]
        return float(f"{eta:.12g}")
    return p[key]


def test_every_number_field_typed_at_full_speed_applies_exactly_what_was_typed(server, page):
    pg, frame = page
    mismatches, tries = [], 0
    for round_ in (0, 1):
        for label, key, values in TRIES:
            text = values[round_]
            want = float(text)
            box = box_of(frame, label)
            box.click()
            box.press("Control+a")
            box.press_sequentially(text, delay=0)  # no delay between keys ...
            box.press("Enter")  # ... and Enter at once
            tries += 1
            got = conftest.wait_for(lambda k=key, w=want: applied(server, frame, k) == w and w, 4.0)
            value = applied(server, frame, key)
            if value != want:
                mismatches.append((label, text, value))
                continue
            shown = conftest.wait_for(lambda b=box, t=text: b.input_value() == f"{float(t):g}" or
                                      float(b.input_value()) == float(t), 4.0)
            if not (got and shown):
                mismatches.append((label, text, box.input_value()))
    time.sleep(0.2)
    print(f"typed at full speed: {tries} tries, {len(mismatches)} mismatches: {mismatches}")
    assert tries == 2 * len(TRIES) and not mismatches, mismatches
