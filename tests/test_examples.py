"""Every script in examples/ runs (shortened by YANKSIM_EXAMPLE_QUICK) and does what its
docstring says; a new numbered example is picked up without editing this file."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("[0-9][0-9]_*.py"))


def test_there_are_examples():
    assert [p.name[:2] for p in EXAMPLES][:4] == ["01", "02", "03", "04"]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_and_says_what_it_shows(path, tmp_path):
    doc = ast.get_docstring(ast.parse(path.read_text()))
    assert doc and len(doc) > 40, f"{path.name}: needs a docstring saying what it demonstrates"
    env = dict(os.environ, YANKSIM_EXAMPLE_QUICK="1", MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, str(path), str(tmp_path)], capture_output=True, text=True,
                       timeout=300, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip()
    checks = {
        "01_p_vs_pd_wall.py": lambda: p.stdout.count("first contact") == 2,
        "02_sweep_plot.py": lambda: (tmp_path / "settling_vs_stiffness.png").stat().st_size > 5000,
        "03_dask_local_cluster.py": lambda: "identical to the in-process study: True" in p.stdout,
        "04_step_by_step.py": lambda: " P " in p.stdout and "PD" in p.stdout and "fault=none" in p.stdout,
        "06_custom_controller.py": lambda: p.stdout.count("critical delay linear") == 2,
        "07_hunt_crossley.py": lambda: "max |f_env| difference 0 N" in p.stdout,
    }
    assert checks.get(path.name, lambda: True)(), p.stdout


def test_the_plugin_examples_load_as_plugin_files_without_running_their_demonstration(capsys):
    """What ``yanksim serve --plugin examples/06_custom_controller.py`` does: importing
    registers the plugins; the comparison under ``__main__`` does not run."""
    import core

    root = EXAMPLES[0].parent
    assert core.plugins.load(root / "06_custom_controller.py") == ["fd_law"]
    assert core.plugins.load(root / "07_hunt_crossley.py") == ["hc_plugin"]
    assert "fd_law" in core.plugins.architectures() and "hc_plugin" in core.SCENARIOS
    assert capsys.readouterr().out == ""  # nothing printed: no demonstration ran
