"""The API's contract is read from core and documented: one list of channels, the modes
and operator kinds from core, one version string, a description on every operation
and model, an icon on both ports; and the app's public objects carry docstrings."""

from __future__ import annotations

import ast
import importlib
import importlib.metadata
import inspect
from pathlib import Path

import httpx
import pytest

import core
from app.live.pair import OPERATOR_KINDS
from app.web.schemas import State
from tools.launch import ROOT

APP_MODULES = ["app.web.api", "app.web.control", "app.web.http_guard", "app.web.pages", "app.web.recordings",
               "app.web.schemas", "app.web.viser_port", "app.live.commands", "app.web.connections",
               "app.gui.downloads", "app.web.hosts", "tools.launch", "app.live.pacer", "app.live.pair",
               "app.live.runner", "app.live.workers", "app.server", "app.live.stats", "app.prose",
               "app.resources"]


def test_state_model_is_core_channel_list_plus_the_run_status():
    fields = State.model_fields
    for channel, doc in core.CHANNEL_DOC.items():
        assert fields[channel].description == doc
    assert list(fields)[:len(core.CHANNELS)] == list(core.CHANNELS)


def test_modes_and_operator_kinds_come_from_core(server):
    spec = server.client.get("/openapi.json").json()["components"]["schemas"]
    assert spec["ForceControl"]["properties"]["mode"]["enum"] == list(core.params.FORCE_CONTROL_MODES)
    assert spec["OperatorIn"]["properties"]["kind"]["enum"] == list(OPERATOR_KINDS)  # core's, via one helper
    assert spec["ScenarioIn"]["properties"]["name"]["enum"] == list(core.SCENARIOS)


def test_one_version_string(server):
    v = importlib.metadata.version("yanksim")
    assert server.client.get("/api/health").json()["version"] == v
    assert server.client.get("/openapi.json").json()["info"]["version"] == v
    sources = [p for p in (ROOT / "app").glob("*.py")]
    assert not [p.name for p in sources if f'"{v}"' in p.read_text()]  # not retyped anywhere


def test_every_operation_and_model_is_described(server):
    spec = server.client.get("/openapi.json").json()
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            assert len(op.get("description", "")) > 20, f"{method.upper()} {path} has no description"
    for name, schema in spec["components"]["schemas"].items():
        if name in ("HTTPValidationError", "ValidationError"):
            continue  # FastAPI's own
        assert schema.get("description"), f"schema {name} has no description"
        for prop, s in schema.get("properties", {}).items():
            assert s.get("description"), f"{name}.{prop} has no description"


@pytest.mark.parametrize("which", ["api", "viser"])
def test_the_site_icon_is_served_on_both_ports(server, which):
    port = server.port if which == "api" else server.viser_port
    r = httpx.get(f"http://127.0.0.1:{port}/favicon.ico")
    assert r.status_code == 200 and r.headers["content-type"] == "image/x-icon"
    assert r.content == (ROOT / "static" / "favicon.ico").read_bytes()


@pytest.mark.parametrize("module", APP_MODULES)
def test_public_objects_of_the_app_are_documented(module):
    mod = importlib.import_module(module)
    assert mod.__doc__, module
    missing = []
    for name, obj in vars(mod).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module:
            continue
        if inspect.isfunction(obj) or inspect.isclass(obj):
            if not inspect.getdoc(obj):
                missing.append(name)
            if inspect.isclass(obj):
                for m, f in vars(obj).items():
                    if not m.startswith("_") and (inspect.isfunction(f) or isinstance(f, property)) \
                            and not (f.__doc__ or "").strip():
                        missing.append(f"{name}.{m}")
    assert not missing, f"{module}: no docstring on {missing}"


def test_tools_do_not_import_test_fixtures():
    for path in sorted(Path(ROOT, "tools").glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n == "tests" or n.startswith("tests.") for n in names), path.name
