"""Fixtures: a real `yanksim serve` process on free ports, and headless Chromium.

Launching lives in :mod:`app.launch`, which the measuring scripts in ``tools/`` use too.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from app.launch import CHROMIUM, CHROMIUM_ARGS, ROOT, Served, free_port, start_server

ARTIFACTS = ROOT / "tests" / "artifacts"
__all__ = ["ARTIFACTS", "CHROMIUM", "CHROMIUM_ARGS", "Served", "free_port", "start_server"]


@pytest.fixture(scope="session")
def server():
    s = start_server("--scenario", "free")
    yield s
    if s.proc.poll() is None:
        s.stop()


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
    changed = {k: v for k, v in default.items() if now.get(k) != v}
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

    from app import reproduce

    out = tmp_path_factory.mktemp("repro")
    assert reproduce.run(out=str(out), readme=None) == 0
    return out, json.loads((out / "results.json").read_text()), (out / "results.md").read_text()
