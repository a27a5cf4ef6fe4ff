"""Fixtures: a real `yanksim serve` process on free ports, and headless Chromium; the
suite's tiers; numba's cache kept valid.

Tiers (markers registered in pyproject.toml, applied here by what a test uses):
``browser`` (headless Chromium), ``server`` (a real ``yanksim serve`` process: the
``server`` fixture, or ``plugin_server``, one started with ``--plugin``), ``slow``
(the whole reproduction, or a test marked so for its long runs). While working run the
fast tier, ``pytest -m "not browser and not slow"``; ``tools/test.sh`` runs everything.

Launching lives in :mod:`tools.launch`, which the measuring scripts in ``tools/`` use too.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tools import numba_cache

numba_cache.use()  # before anything imports numba: a cache keyed by core/'s sources

from tools.launch import CHROMIUM, CHROMIUM_ARGS, ROOT, Served, free_port, start_server  # noqa: E402

ARTIFACTS = ROOT / "tests" / "artifacts"
__all__ = ["ARTIFACTS", "CHROMIUM", "CHROMIUM_ARGS", "PLUGIN", "PROJECT_JS", "Served", "free_port",
           "open_page", "start_server", "viser_frame", "wait_for"]


def pytest_collection_modifyitems(config, items):
    """Mark each test by what it uses: the ``browser`` fixture -> browser, the ``server``
    or ``plugin_server`` fixture -> server, the ``reproduction`` fixture -> slow."""
    for item in items:
        names = getattr(item, "fixturenames", ())
        if "browser" in names:
            item.add_marker(pytest.mark.browser)
        if "server" in names or "plugin_server" in names or "browser" in names:
            item.add_marker(pytest.mark.server)
        if "reproduction" in names:
            item.add_marker(pytest.mark.slow)


def wait_for(pred, timeout: float = 8.0, poll: float = 0.05):
    """Poll ``pred`` until it returns something truthy (returned) or ``timeout`` seconds
    pass (then its last value is returned, so ``assert wait_for(...)`` fails on it)."""
    import time

    t = time.monotonic()
    while time.monotonic() - t < timeout:
        v = pred()
        if v:
            return v
        time.sleep(poll)
    return pred()


@pytest.fixture(scope="session")
def server():
    s = start_server("--scenario", "free")
    yield s
    if s.proc.poll() is None:
        s.stop()


PLUGIN = "tests/plugins/pd_law.py"  # the test plugin: controller pd_law, contact soft_contact


@pytest.fixture(scope="module")
def plugin_server():
    """A `yanksim serve --plugin tests/plugins/pd_law.py` process (the free scenario); its
    tests put back what they change. Per module, not per session: a live server simulates
    all the time, and a second one left running would slow every later test."""
    s = start_server("--scenario", "free", "--plugin", PLUGIN)
    yield s
    if s.proc.poll() is None:
        s.stop()


@pytest.fixture(autouse=True, scope="module")
def _forget_plugins():
    """Plugins a test module registers in this process are forgotten after it, so no
    other module sees them (a plugin is per process: core.plugins)."""
    from core import plugin_table, plugins

    before = set(plugin_table.controllers()) | set(plugin_table.contacts())
    yield
    for name in (set(plugin_table.controllers()) | set(plugin_table.contacts())) - before:
        plugins.unregister(name)


@pytest.fixture(autouse=True)
def _restore_server(request):
    """Tests that use the shared server leave it as they found it: Table I, the free
    scenario, PD, running at 1x, no twin (so no test depends on another's leftovers)."""
    yield
    if "server" not in request.fixturenames:
        return
    s = request.getfixturevalue("server")
    if s.proc.poll() is not None:
        return
    import core

    c = s.client
    default = core.SimParams().flat()
    now = c.get("/api/params").json()["params"]
    # (a plugin this process loaded has parameters the shared server does not know)
    changed = {k: v for k, v in default.items() if k in now and now[k] != v}
    if changed:
        assert c.patch("/api/params", json=changed).status_code == 200, changed
    c.put("/api/compare", json={"on": False, "force_control": "other", "architecture": "same",
                                "passivity": "same"})
    c.put("/api/run", json={"paused": False, "speed": 1.0})
    c.put("/api/scenario", json={"name": "free"})


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: tools/test.sh installs Debian's chromium")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="session")
def reproduction(tmp_path_factory):
    """The whole `yanksim reproduce`, once per session: (out dir, results.json as saved,
    results.md). Every test of a reproduce section reads this one run."""
    import json

    from app.reports import reproduce

    out = tmp_path_factory.mktemp("repro")
    assert reproduce.run(out=str(out), readme=None) == 0
    return out, json.loads((out / "results.json").read_text()), (out / "results.md").read_text()


# Screen pixel (in the iframe) of a scene node's origin, shifted by dx world units along x.
PROJECT_JS = """([name, dx]) => {
  const m = window.__viserMutable;
  const node = m.nodeRefFromName[name];
  node.updateWorldMatrix(true, false);
  const e = node.matrixWorld.elements;
  const cam = m.camera;
  cam.updateMatrixWorld();
  const R = m.nodeRefFromName[""].matrixWorld.elements;  // viser's frame (z up) in three's
  const v = [e[12] + R[0] * dx, e[13] + R[1] * dx, e[14] + R[2] * dx, 1];
  const mul = (M, x) => [0, 1, 2, 3].map(
    r => M[r] * x[0] + M[4 + r] * x[1] + M[8 + r] * x[2] + M[12 + r] * x[3]);
  const p = mul(cam.projectionMatrix.elements, mul(cam.matrixWorldInverse.elements, v));
  const rect = m.canvas.getBoundingClientRect();
  return [rect.left + (p[0] / p[3] + 1) / 2 * rect.width, rect.top + (1 - p[1] / p[3]) / 2 * rect.height];
}"""


def viser_frame(page, timeout=30.0):
    """The page's viser frame once the client shows the master's handle."""
    import time

    t = time.monotonic()
    while time.monotonic() - t < timeout:
        for f in page.frames[1:]:
            try:
                if f.evaluate("!!(window.__viserMutable && window.__viserMutable.nodeRefFromName"
                              " && window.__viserMutable.nodeRefFromName['/master/handle'])"):
                    return f
            except Exception:
                pass
        time.sleep(0.25)
    raise AssertionError("the viser client never showed the master's handle")


def open_page(browser, server, viewport=(1400, 900), ready_label: str | None = "PD force control (yank)",
              ready_text: str | None = None, **options):
    """A new page on the app, once the panel shows ``ready_label`` (a control's label) or
    ``ready_text``: (page, viser frame)."""
    pg = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]}, **options)
    pg.goto(server.url + "/")
    frame = viser_frame(pg)
    ready = frame.get_by_text(ready_text) if ready_text else frame.get_by_label(ready_label)
    ready.wait_for(timeout=30_000)
    return pg, frame
