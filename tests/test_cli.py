"""The `yanksim` command line (run, bench), as a subprocess: what a user types."""

import json
import subprocess
import sys

import numpy as np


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


def test_bench_json_has_the_figures():
    p = yanksim("bench", "--json", "--quick")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert set(r["steps_per_s"]) == {f"{s}/{m}" for s in ("free", "wall", "spring", "nail", "drag")
                                     for m in ("P", "PD")}
    assert all(v > 0 for v in r["steps_per_s"].values())
    assert r["jit_over_python"] > 1 and r["jit_cached_s"] > 0
