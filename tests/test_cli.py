"""The `yanksim` command line (run, bench), as a subprocess: what a user types."""

import json
import subprocess
import sys

import numpy as np
import pytest

import core


def yanksim(*args):
    return subprocess.run([sys.executable, "-m", "app.cli", *args], capture_output=True, text=True)


def test_run_prints_a_summary_and_writes_csv(tmp_path):
    out = tmp_path / "wall.csv"
    p = yanksim("run", "--scenario", "wall", "--force-control", "P", "--duration", "1",
                "--set", "w1=150", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "peak_f_env_N" in p.stdout and "force_settling_s" in p.stdout
    data = np.loadtxt(out, delimiter=",", skiprows=4)  # 3 comment lines (the units among them), a header
    assert data.shape[0] == 10_000
    assert out.read_text().splitlines()[2].startswith("# units: t: time [s]")


def test_run_writes_npz(tmp_path):
    out = tmp_path / "nail.npz"
    p = yanksim("run", "--scenario", "nail", "--duration", "0.2", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert np.load(out)["x_s"].shape == (2000,)


def test_bad_set_is_a_clear_error():
    p = yanksim("run", "--set", "alpha=3")
    assert p.returncode == 2 and "alpha=3.0: must satisfy 0 < alpha < 2 (eq. 40)" in p.stderr
    p = yanksim("run", "--set", "nonsense")
    assert p.returncode == 2 and "NAME=VALUE" in p.stderr


@pytest.mark.slow  # the whole benchmark: about a minute
def test_bench_json_has_the_figures():
    p = yanksim("bench", "--json", "--quick")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert set(r["steps_per_s"]) == {f"{s}/{m}" for s in core.SCENARIOS for m in ("P", "PD")}  # every one
    assert {"free", "wall", "spring", "nail", "drag", "hunt_crossley"} <= set(core.SCENARIOS)
    assert all(v > 0 for v in r["steps_per_s"].values())
    assert r["jit_over_python"] > 1 and r["jit_cached_s"] > 0


def test_help_shows_defaults_and_no_markup():
    """Issue 23 item 9: every subcommand's help gives its defaults and no raw backticks."""
    for cmd in ("run", "serve", "replay", "sweep", "transparency", "reproduce", "bench", "params"):
        p = yanksim(cmd, "--help")
        assert p.returncode == 0, (cmd, p.stderr)
        assert "`" not in p.stdout, cmd
    assert "(default: wall)" in yanksim("run", "--help").stdout
    assert "(default: 127.0.0.1)" in yanksim("serve", "--help").stdout


def test_force_control_is_accepted_in_any_case():
    for text in ("p", "Pd", "pd"):
        p = yanksim("run", "--force-control", text, "--duration", "0.05")
        assert p.returncode == 0, (text, p.stderr)
        assert f"force_control: {text.upper()}" in p.stdout
    p = yanksim("run", "--force-control", "pid")
    assert p.returncode == 2 and "'pid': must be one of P, PD (any case)" in p.stderr


def test_params_lists_every_name_with_default_and_rule():
    import core

    p = yanksim("params")
    assert p.returncode == 0, p.stderr
    names = [ln.split()[0] for ln in p.stdout.splitlines() if ln.strip()]
    # (the built-ins: plugins other tests registered in this process are not the child's)
    assert names == [n for n in core.SimParams().flat() if core.plugin_table.param(n) is None]
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("environment.wall_stiffness_Npm "))
    assert "100000.0" in line and "> 0" in line
    assert "one of acceleration, position-position" in yanksim("params", "--grep", "architecture").stdout
    bad = yanksim("params", "--grep", "nothing-like-this")
    assert bad.returncode == 2 and "no parameter name contains it" in bad.stderr


def test_a_mistyped_option_is_answered_with_its_subcommands_usage():
    p = yanksim("run", "--duraton", "1")
    assert p.returncode == 2
    assert p.stderr.startswith("usage: yanksim run ") and "unrecognized arguments: --duraton 1" in p.stderr
