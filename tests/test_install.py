"""A non-editable install works: the wheel carries every subpackage and the page's files.

The wheel is built from this tree and installed without dependencies into a fresh venv
that borrows this environment's packages (numpy, numba, viser, ...) through a .pth line
only; the project itself comes from the wheel, never from the tree (the commands run
outside it)."""

from __future__ import annotations

import os
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import httpx
import pytest

from tools.launch import ROOT, start_server

pytestmark = [pytest.mark.slow, pytest.mark.server]
# what the installed commands see: no PYTHONPATH (it could point at this tree)
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(the fresh venv's folder, its bin/yanksim, the wheel) with yanksim installed from
    a wheel of this tree."""
    tmp = tmp_path_factory.mktemp("install")
    wheels = tmp / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT), "-w", str(wheels)],
                   check=True, cwd=tmp, env=ENV)
    (wheel,) = wheels.glob("yanksim-*.whl")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             check=True, capture_output=True, text=True).stdout.strip()
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
                    "--no-index", str(wheel)], check=True, cwd=tmp, env=ENV)
    # then the dependencies from this environment (after: pip would take this tree's
    # editable yanksim for installed): a plain path line, whose folder's .pth files (among
    # them the editable install's finder) are not processed
    Path(purelib, "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    return venv, venv / "bin" / "yanksim", wheel


def test_the_wheel_lists_every_subpackage_and_the_static_files(installed):
    _, _, wheel = installed
    names = zipfile.ZipFile(wheel).namelist()
    packages = sorted({str(p.parent.relative_to(ROOT)) for p in ROOT.glob("[ac][po][pr]*/**/__init__.py")
                       if p.parent.relative_to(ROOT).parts[0] in ("core", "app")})
    assert "core/physics" in packages and "app/web" in packages
    for pkg in packages:
        assert f"{pkg}/__init__.py" in names, pkg
    for f in (ROOT / "static").iterdir():
        assert any(n.endswith(f"data/data/share/yanksim/static/{f.name}") for n in names), f.name


def test_an_installed_yanksim_answers_help_and_runs_headless(installed, tmp_path):
    venv, yanksim, _ = installed
    code = "import app, core; print(app.__file__, core.__file__)"
    where = subprocess.run([str(venv / "bin" / "python"), "-c", code], check=True, capture_output=True,
                           text=True, cwd=tmp_path, env=ENV)
    assert str(ROOT) not in where.stdout and str(venv) in where.stdout  # the wheel's, not the tree's
    h = subprocess.run([str(yanksim), "--help"], capture_output=True, text=True, cwd=tmp_path, env=ENV)
    assert h.returncode == 0 and "serve" in h.stdout
    out = tmp_path / "run.csv"
    r = subprocess.run([str(yanksim), "run", "--scenario", "wall", "--duration", "0.2", "--out", str(out)],
                       capture_output=True, text=True, cwd=tmp_path, timeout=600, env=ENV)
    assert r.returncode == 0, r.stderr
    assert out.read_text().startswith("# yanksim run")


def test_an_installed_server_serves_the_page_and_its_static_files(installed, tmp_path, monkeypatch):
    _, yanksim, _ = installed
    monkeypatch.delenv("PYTHONPATH", raising=False)  # the server process inherits the environment
    s = start_server("--scenario", "free", root=tmp_path, command=[str(yanksim)], wait=300.0)
    try:
        index = s.client.get("/")
        assert index.status_code == 200 and "<iframe" in index.text
        for name in (p.name for p in (ROOT / "static").iterdir()):
            got = s.client.get(f"/static/{name}")
            assert got.status_code == 200 and got.content == (ROOT / "static" / name).read_bytes(), name
        viewer = httpx.get(f"http://127.0.0.1:{s.viser_port}/", timeout=10)
        patch = (ROOT / "static" / "viser_patch.js").read_text()[:60]
        assert viewer.status_code == 200 and patch in viewer.text
    finally:
        s.stop()
