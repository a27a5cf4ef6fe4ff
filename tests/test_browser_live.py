"""The live page as a student uses it (issue 11), in real headless Chromium at 1280x720:
number fields that apply exactly what they show, refusals that name the value and the
rule, the log sliders' labels, the charts' axes, ranges and window, the impact view and
its scoreboard, the guided experiments, the scene's labels and operator drawing, reset
view, and the CSV export."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

import core
from app.gui import experiments
from tests import conftest
from tests.conftest import PROJECT_JS, open_page

FIELD = {"y1": "y1, position P [1/s^2]", "beta": "beta", "gamma": "gamma", "speed": "Speed [x real time]",
         "hand_k": "hand stiffness [N/m]", "wall": "wall stiffness [N/m]", "seconds": "Seconds to export [s]"}


@pytest.fixture(scope="module")
def page(server, browser):
    pg, frame = open_page(browser, server, (1280, 720), accept_downloads=True)
    yield pg, frame
    pg.close()


def params(server) -> dict:
    return server.client.get("/api/params").json()["params"]


def state(server) -> dict:
    return server.client.get("/api/state").json()


def wait_for(pred, timeout=8.0):
    return conftest.wait_for(pred, timeout)


def field(frame, name):
    """The text input of a panel field (viser's label is not tied to the input's id)."""
    label = FIELD.get(name, name)
    box = frame.locator(f"xpath=//label[normalize-space(.)='{label}']"
                        "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first
    box.scroll_into_view_if_needed()
    return box


def type_in(frame, name, text):
    box = field(frame, name)
    box.fill(text)
    box.press("Enter")
    return box


def refusal(frame, *needles, timeout=8.0):
    """The text of a shown 'Refused' notification that contains every needle."""
    def find():
        for el in frame.get_by_text("Refused", exact=True).all():
            body = el.locator("xpath=../..").inner_text()
            if all(n in body for n in needles):
                return body
        return ""
    return wait_for(find, timeout)


def close_notifications(frame):
    for b in frame.locator(".mantine-Notification-closeButton, [class*=Notification] button").all():
        try:
            b.click(timeout=500)
        except Exception:
            pass


# -- inputs ---------------------------------------------------------------------------
def test_typed_scientific_notation_is_applied_exactly_and_shown_as_applied(server, page):
    pg, frame = page
    box = type_in(frame, "y1", "1e4")
    assert wait_for(lambda: params(server)["controller.y1"] == 1e4), params(server)["controller.y1"]
    assert wait_for(lambda: box.input_value() == "10000")
    box = type_in(frame, "beta", "2.5E-3")
    assert wait_for(lambda: params(server)["filter.beta"] == 2.5e-3)
    # Table I's value is reachable exactly, and the log slider's label says it in its unit
    type_in(frame, "beta", "0.0005")
    assert wait_for(lambda: params(server)["filter.beta"] == 0.0005)
    assert wait_for(lambda: frame.get_by_text("beta = 5.0e-4", exact=True).count() == 1)


def test_an_api_change_shows_in_the_field_and_the_log_label(server, page):
    pg, frame = page
    server.client.put("/api/scenario", json={"name": "wall"})
    server.client.patch("/api/params", json={"wall_stiffness_Npm": 31622.776601683792})
    assert wait_for(lambda: field(frame, "wall").input_value() == "31622.776601683792")
    assert wait_for(lambda: frame.get_by_text("wall stiffness = 3.2e4 N/m", exact=True).count() == 1)


@pytest.mark.parametrize("name,text,needles", [
    ("y1", "1,5", ["y1 = '1,5'", "decimal point"]),
    ("y1", "abc", ["y1 = 'abc'", "not a number"]),
    ("speed", "0.001", ["speed=0.001", "[0.01, 1.0]"]),
    ("hand_k", "-5", ["hand_stiffness_Npm", "-5"]),
])
def test_a_refused_value_names_itself_and_the_rule_and_the_field_returns(server, page, name, text, needles):
    pg, frame = page
    before = params(server)
    box = type_in(frame, name, text)
    assert refusal(frame, *needles), f"no refusal naming {needles}"
    shown = {"y1": "3000", "speed": "1", "hand_k": f"{core.SimParams().operator.hand_stiffness_Npm:g}"}[name]
    assert wait_for(lambda: box.input_value() == shown), box.input_value()
    assert params(server) == before and state(server)["speed"] == 1.0
    close_notifications(frame)


def test_changing_beta_is_refused_by_beta_s_own_bound(server, page):
    pg, frame = page
    f = core.FilterParams()
    lo = f.gamma * (2 - f.alpha) / (4 * f.alpha)
    type_in(frame, "beta", "1e-6")
    body = refusal(frame, "beta = 1e-6 refused", f"beta > {lo:.6g}")
    assert body and not body.startswith("gamma")
    assert params(server)["filter.beta"] == f.beta
    close_notifications(frame)


# -- charts ---------------------------------------------------------------------------
UPLOTS = """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(u => ({
  title: u.chart.root.querySelector('.u-title') ? u.chart.root.querySelector('.u-title').textContent : '',
  x: [u.chart.scales.x.min, u.chart.scales.x.max],
  y: u.chart.scales.y ? [u.chart.scales.y.min, u.chart.scales.y.max] : null,
  axes: [...u.chart.root.querySelectorAll('.u-label')].map(e => e.textContent),
  n: u.chart.data[0].length, series: u.chart.series.map(s => s.label),
  data: u.chart.data.map(d => Array.from(d))}))"""


def charts(frame, title_start):
    return [c for c in frame.evaluate(UPLOTS) if c["title"].startswith(title_start)]


def open_tab(frame, name):
    frame.get_by_role("tab", name=name).click()


def test_live_charts_one_unit_per_axis_labelled_time_and_a_minimum_range(server, page):
    pg, frame = page
    server.client.put("/api/scenario", json={"name": "free"})
    open_tab(frame, "Live charts")
    titles = wait_for(lambda: [c["title"] for c in frame.evaluate(UPLOTS)])
    for t in ("Position [mm]", "Force: f_m on -f_s = transparent [N]", "Yank [N/s]",
              "Position error e_p = x_m - x_s [mm]", "Force error e_f = f_m + f_s [N]"):
        assert t in titles, titles
    time.sleep(1.5)  # at rest: the noise is drawn inside each chart's minimum span
    spans = {"Position [": 1.0, "Force: ": 2.0, "Yank": 50.0, "Position error": 0.2, "Force error": 2.0}
    for start, span in spans.items():
        (c,) = charts(frame, start)
        assert c["y"][1] - c["y"][0] >= span * 0.999, (start, c["y"])
        assert "t - now [s]" in c["axes"], c["axes"]
        assert c["n"] <= 2 * 250  # decimated: bandwidth bounded


def test_the_chart_window_follows_wall_time_in_slow_motion(server, page):
    pg, frame = page
    open_tab(frame, "Live charts")
    server.client.put("/api/run", json={"speed": 0.05})
    assert wait_for(lambda: charts(frame, "Position [")[0]["x"][0] == pytest.approx(-0.2, abs=1e-9))
    assert wait_for(lambda: frame.get_by_text("= 200 ms simulated at 0.05x", exact=False).count() >= 1)
    frame.get_by_role("button", name="Reset chart zoom").click()
    server.client.put("/api/run", json={"speed": 1.0})
    assert wait_for(lambda: charts(frame, "Position [")[0]["x"][0] == pytest.approx(-4.0, abs=1e-9))


def test_every_strike_is_captured_at_full_rate_with_the_twin_and_scored(server, page):
    pg, frame = page
    c = server.client
    c.put("/api/scenario", json={"name": "nail"})
    c.put("/api/compare", json={"on": True})
    c.put("/api/operator", json={"kind": "hammer"})
    open_tab(frame, "Impact view")
    assert wait_for(lambda: frame.get_by_text(re.compile(r"strike \d+ at t =")).count() >= 1, 15)
    (imp,) = wait_for(lambda: [x for x in charts(frame, "Impact") if x["n"] > 1000], 10)
    x, f, f_twin = (np.array(d) for d in imp["data"][:3])
    assert x[0] == pytest.approx(-20.0, abs=0.15) and x[-1] == pytest.approx(150.0, abs=0.15)
    assert np.allclose(np.diff(x), 0.1, atol=1e-6)  # every 10 kHz sample, ms since the onset
    assert f[x < 0].max() == 0.0 and f[x > 0].max() > 1.0  # frozen on a contact onset
    assert np.nanmax(f_twin) > 1.0  # the P twin's strike, overlaid
    assert not np.any(f_twin[np.isfinite(f_twin)][-1:] == 0.0) or np.all(np.isfinite(f_twin))  # no 0 tail
    assert "(P)" in " ".join(imp["series"]) or "twin" in " ".join(imp["series"])
    cell = frame.get_by_text("median peak f_env [N]")
    board = wait_for(lambda: cell.count() and cell.locator("xpath=ancestor::table").inner_text(), 10)
    for row in ("median force settling (f_s, 5 %) [ms]", "median oscillations", "nail depth gained [mm]",
                "strikes scored", "PD", "P (twin)"):
        assert row in board, board
    assert "nan" not in board.lower()
    assert wait_for(lambda: frame.get_by_text("In short:", exact=False).count() >= 1, 10)
    # a reset clears the previous run's strikes from the view and the board (issue 23 item 4)
    frame.get_by_role("button", name="Reset (pulls the nail out)").click()
    assert wait_for(lambda: frame.get_by_text("waiting for the first contact", exact=False).count() == 1, 8)
    assert frame.get_by_text("median peak f_env [N]").count() == 0
    c.put("/api/operator", json={"target_m": 0.0})
    c.put("/api/scenario", json={"name": "wall"})
    assert frame.get_by_text(re.compile(r"strike \d+ at t =")).count() == 0


# -- experiments ----------------------------------------------------------------------
def test_an_experiment_sets_everything_in_one_click_and_shows_its_verdict(server, page):
    pg, frame = page
    preset = next(p for p in experiments.PRESETS if p.title.startswith("PD settles faster"))
    box = frame.get_by_label("Experiment", exact=True)
    box.scroll_into_view_if_needed()
    box.click()
    frame.get_by_role("option", name=preset.title).click()
    r = experiments.load_results()
    reg = next(g for g in r["contact"]["regions"] if g["scale"] == 3.0 and g["k_lo"] <= 1000 <= g["k_hi"])
    ratio = f"{reg['ratio_min']:.2f}-{reg['ratio_max']:.2f}"
    assert wait_for(lambda: frame.get_by_text(ratio, exact=False).count() >= 1)
    frame.get_by_role("button", name="Set it up").click()

    def applied():
        p, s = params(server), state(server)
        return (p["environment.wall_stiffness_Npm"] == 1000.0 and p["filter.beta"] == pytest.approx(1.5e-3)
                and s["scenario"] == "wall" and s["operator"] == "constant" and s["compare"]
                and s["speed"] == 0.25 and s["force_control"] == "PD")
    assert wait_for(applied), (params(server), state(server))



def test_a_mouse_swinging_the_handle_drives_the_nail_home_in_several_but_at_most_twelve_swings(server, page):
    """The 'Hammer the nail yourself' experiment set up by its button, then the handle
    swung by the real mouse: four pointer positions a swing along a raised cosine to 90 mm
    and back, as fast as the page takes them. Held there, the default hand would press
    the nail with 40 N, below the wood's R0 (60 N), so every millimetre comes from a
    strike, and the wood takes more than one (issue 23 item 6: one fast swing used to
    drive it home at once). The swing was 70 mm and at most 10 of them, derived from the
    old R0 = 20 N; with the harder wood 70 mm took 12 swings through the real page here
    (6 in core.Simulation), so it is 90 mm and at most 12."""
    pg, frame = page
    c = server.client
    preset = next(p for p in experiments.PRESETS if p.title.startswith("Hammer the nail yourself"))
    box = frame.get_by_label("Experiment", exact=True)
    box.scroll_into_view_if_needed()
    box.click()
    frame.get_by_role("option", name=preset.title).click()
    frame.get_by_role("button", name="Set it up").click()
    hand = core.SimParams().operator
    assert wait_for(lambda: state(server)["scenario"] == "nail" and state(server)["operator"] == "hand"
                    and params(server)["operator.hand_force_limit_N"] == hand.hand_force_limit_N)
    e = core.SimParams().environment
    strike_mm = 90.0
    time.sleep(1.0)  # the reset settles
    fb = pg.locator("iframe").bounding_box()
    hx, hy = frame.evaluate(PROJECT_JS, ["/master/handle", 0.0])
    tx, ty = frame.evaluate(PROJECT_JS, ["/master/handle", 0.1])  # 10 mm along the rail
    per_mm = ((tx - hx) / 10.0, (ty - hy) / 10.0)
    sx, sy = fb["x"] + hx, fb["y"] + hy
    swings, depth = 0, 0.0
    pg.mouse.move(sx, sy)
    pg.mouse.down()
    while swings < 14 and depth < e.nail_length_m - 1e-9:
        for j in (1, 2, 3, 4):
            x = strike_mm * 0.5 * (1.0 - np.cos(np.pi * j / 2))
            pg.mouse.move(sx + per_mm[0] * x, sy + per_mm[1] * x)
            time.sleep(0.05)
        swings += 1
        wait_for(lambda: state(server)["nail_depth"] >= e.nail_length_m - 1e-9, 0.3)
        depth = state(server)["nail_depth"]
    pg.mouse.up()
    log = c.get("/api/input-log", params={"seconds": 30}).json()
    targets = [i["value"] for i in log["inputs"] if i["kind"] == "target"]
    assert max(targets) > 0.9 * strike_mm / 1e3  # the mouse swung the hand that far
    print(f"mouse swings to drive the nail home: {swings}")
    assert depth >= e.nail_length_m - 1e-9 and 2 <= swings <= 12, (swings, depth)

# -- scene ----------------------------------------------------------------------------
NODE = "([n]) => { const o = window.__viserMutable.nodeRefFromName[n]; return o ? o.visible : null; }"


def test_the_robot_replaces_the_hand_spring_and_the_reset_says_what_it_does(server, page):
    pg, frame = page
    c = server.client
    c.put("/api/scenario", json={"name": "wall"})  # its operator is the robot ...
    c.put("/api/operator", json={"kind": "robot"})
    assert wait_for(lambda: frame.evaluate(NODE, ["/robot"]) is True)
    assert frame.evaluate(NODE, ["/hand_spring"]) is False and frame.evaluate(NODE, ["/ghost_hand"]) is False
    assert frame.get_by_role("button", name="Reset (back off the wall)").count() == 1
    hdr = pg.locator("#status")
    assert wait_for(lambda: "wall" in hdr.inner_text()) and "nail" not in hdr.inner_text()
    c.put("/api/scenario", json={"name": "nail"})
    assert wait_for(lambda: frame.get_by_role("button", name="Reset (pulls the nail out)").count() == 1)
    assert wait_for(lambda: "nail" in hdr.inner_text())
    c.put("/api/operator", json={"target_m": 0.0})
    assert wait_for(lambda: frame.evaluate(NODE, ["/hand_spring"]) is True)
    assert frame.evaluate(NODE, ["/robot"]) is False


def test_the_compare_twin_is_labelled_with_its_mode_and_shown(server, page):
    pg, frame = page
    server.client.put("/api/compare", json={"on": True})
    assert wait_for(lambda: frame.evaluate(NODE, ["/twin"]) is True)
    assert wait_for(lambda: frame.get_by_text("twin (P, magenta): x_s", exact=False).count() >= 1)
    server.client.put("/api/compare", json={"on": False})


CAM = "() => { const c = window.__viserMutable.camera; return [c.position.x, c.position.y, c.position.z]; }"


def test_reset_view_brings_the_camera_back(server, page):
    pg, frame = page
    home = frame.evaluate(CAM)
    box = frame.evaluate("(() => { const r = window.__viserMutable.canvas.getBoundingClientRect();"
                         " return [r.left, r.top, r.width, r.height]; })()")
    fb = pg.locator("iframe").bounding_box()
    x, y = fb["x"] + box[0] + 0.5 * box[2], fb["y"] + box[1] + 0.9 * box[3]  # empty floor: orbits
    pg.mouse.move(x, y)
    pg.mouse.down()
    pg.mouse.move(x + 120, y - 60, steps=8)
    pg.mouse.up()
    moved = wait_for(lambda: np.linalg.norm(np.subtract(frame.evaluate(CAM), home)) > 0.05)
    assert moved
    frame.get_by_role("button", name="Reset view").click()
    assert wait_for(lambda: np.allclose(frame.evaluate(CAM), home, atol=1e-3)), (frame.evaluate(CAM), home)


# -- export ---------------------------------------------------------------------------
def test_one_click_exports_a_csv_with_units_parameters_and_the_twin(server, page, tmp_path):
    pg, frame = page
    server.client.put("/api/scenario", json={"name": "wall"})
    server.client.put("/api/compare", json={"on": True})
    time.sleep(1.2)
    type_in(frame, "seconds", "1")
    btn = frame.get_by_role("link", name="Export CSV (last 1 s)")
    btn.wait_for(timeout=8000)
    btn.scroll_into_view_if_needed()
    with pg.expect_download(timeout=30_000) as dl:
        btn.click()
    d = dl.value
    assert re.fullmatch(r"yanksim_wall_PD_\d{8}-\d{6}\.csv", d.suggested_filename), d.suggested_filename
    path = tmp_path / d.suggested_filename
    d.save_as(path)
    lines = path.read_text().splitlines()
    assert 'pandas.read_csv(path, comment="#")' in lines[0]
    assert lines[1].startswith("# scenario wall, force control PD, twin in P")
    assert "# units: t: time [s]" in lines[3] and "controller.y1=3000" in lines[2]
    header = lines[4].split(",")
    assert header[:len(core.CHANNELS)] == list(core.CHANNELS) and "twin_f_s" in header
    body = np.array([[float(x) if x else np.nan for x in r.split(",")] for r in lines[5:]])
    assert body.shape[0] == pytest.approx(1.0 / 1e-4, abs=2)
    import pandas
    df = pandas.read_csv(path, comment="#")  # as the first line says
    assert list(df.columns) == header and len(df) == body.shape[0]
    twin = df["twin_t"].notna()
    assert twin.sum() > 0.5 * len(df)
    assert (df["twin_t"][twin] == df["t"][twin]).all(), (df["twin_t"] - df["t"])[twin].describe()  # every row
    tiny = np.abs(body[np.isfinite(body)])
    assert not np.any((tiny > 0) & (tiny < 1e-15))
    # a bad request names the rule; it does not export
    r = server.client.get(f"http://127.0.0.1:{server.viser_port}/export.csv?seconds=1e9")
    assert r.status_code == 400 and "seconds = 1e+09: must be in [1, 30]" in r.text

