"""`yanksim sweep` as a user types it: designs, output file, progress, errors, Ctrl-C."""

import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import core
from core.studies.sweep import load


def yanksim(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "app.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_a_grid_sweep_writes_a_labelled_file_and_shows_progress(tmp_path):
    out = tmp_path / "study.nc"
    p = yanksim("sweep", "--scenario", "wall", "--grid", "w2=0,5,20", "--grid",
                "wall_stiffness_Npm=1e4:1e6:log:3", "--metric", "settling", "--metric", "peak_force",
                "--duration", "0.5", "--progress", "on", "--out", str(out))
    assert p.returncode == 0, p.stderr
    # done, time left, rate (tqdm writes s/run below one run a second: a cold kernel cache)
    assert re.search(r"9/9 \[[0-9:]+<[0-9:]+, +[0-9.]+(run/s|s/run)\]", p.stderr), p.stderr
    assert "9 of 9 runs done, 0 faulted" in p.stdout and f"written: {out}" in p.stdout
    ds = load(out)
    assert ds.settling.dims == ("w2", "wall_stiffness_Npm")
    assert list(ds.data_vars)[:2] == ["settling", "peak_force"]
    assert np.allclose(ds.wall_stiffness_Npm.values, [1e4, 1e5, 1e6], rtol=1e-12, atol=0)
    r = core.simulate("wall", "PD", duration=0.5, w2=20.0, wall_stiffness_Npm=float(ds.wall_stiffness_Npm[1]))
    assert float(ds.peak_force.sel(w2=20.0)[1]) == r.f_env.max()


def test_a_latin_hypercube_at_every_grid_cell_with_fixed_parameters(tmp_path):
    out = tmp_path / "lhs.nc"
    p = yanksim("sweep", "--grid", "force_control=P,PD", "--sample", "w2=1:20", "--sample",
                "wall_stiffness_Npm=1e4:1e6:log", "--runs", "4", "--seed", "5", "--set", "y1=2500",
                "--metric", "peak_force", "--duration", "0.3", "--out", str(out))
    assert p.returncode == 0, p.stderr
    ds = load(out)
    assert ds.peak_force.dims == ("force_control", "run") and ds.sizes["run"] == 4
    assert list(ds.force_control.values) == ["P", "PD"] and ds.attrs["seed"] == 5
    assert ds.attrs["param.controller.y1"] == 2500.0 and ds.attrs["design"] == "lhs"
    k = sorted(np.floor(4 * np.log(ds.wall_stiffness_Npm.values / 1e4) / np.log(100)).astype(int))
    assert k == [0, 1, 2, 3]  # one point per stratum


@pytest.mark.parametrize("args,message", [
    (["--grid", "w2"], "--grid 'w2': must be NAME=v1,v2,... or NAME=lo:hi:N or NAME=lo:hi:log:N"),
    (["--grid", "w2=0:5"], "--grid 'w2=0:5': must be NAME=v1,v2,..."),
    (["--grid", "w2=0:5:x"], "--grid 'w2=0:5:x': N='x' must be an integer in [1, 100000]"),
    (["--grid", "w2=a:5:3"], "--grid 'w2=a:5:3': lo='a' must be a number"),
    (["--grid", "wall_stiffness_Npm=0:1e6:log:4"], "log range [0.0, 1000000.0]: must have lo > 0"),
    (["--grid", "w2=1,1"], "--grid 'w2=1,1': values must be distinct"),
    (["--grid", "w2=1,,2"], "--grid 'w2=1,,2': empty value"),
    (["--grid", "w2=1", "--grid", "w2=2"], "--grid 'w2=2': w2 is already an axis"),
    (["--grid", "nonsense=1,2"], "'nonsense': unknown parameter"),
    (["--grid", "alpha=0.5,3"], "run 1 {'alpha': 3.0}: alpha=3.0: must satisfy 0 < alpha < 2 (eq. 40)"),
    (["--sample", "w2=5:1"], "--sample 'w2=5:1': range [5.0, 1.0]: must have lo < hi"),
    (["--sample", "w2=1"], "--sample 'w2=1': must be NAME=lo:hi or NAME=lo:hi:log"),
    (["--grid", "w2=1", "--runs", "5"], "--runs 5: only with --sample"),
    (["--grid", "w2=1", "--metric", "nope"], "metric 'nope': must be one of"),
    (["--grid", "w2=1", "--out", "x.csv"], "--out 'x.csv': must end in .nc"),
    (["--grid", "w2=1", "--threads", "2", "--scheduler", "tcp://127.0.0.1:1"],
     "--threads 2: only without --scheduler"),
    ([], "give at least one --grid NAME=... or --sample NAME=lo:hi"),
])
def test_bad_arguments_exit_2_naming_the_value_and_the_rule(args, message, capsys):
    from app.cli.main import main

    assert main(["sweep", "--duration", "0.1", *args]) == 2  # in-process: main() is what the script runs
    err = capsys.readouterr().err
    assert err.startswith("yanksim: error: ") and message in err, err


def test_ctrl_c_stops_and_keeps_the_finished_runs(tmp_path):
    out, err = tmp_path / "part.nc", tmp_path / "err.txt"
    with open(err, "w") as fe:
        p = subprocess.Popen([sys.executable, "-m", "app.cli", "sweep", "--grid", "w2=0:20:40",
                              "--duration", "5", "--threads", "1", "--batch", "4", "--metric", "peak_force",
                              "--progress", "on", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=fe, text=True)
        deadline = time.monotonic() + 90
        while not re.search(r"\b[1-9][0-9]*/40\b", err.read_text()):  # some runs finished
            assert p.poll() is None and time.monotonic() < deadline, err.read_text()
            time.sleep(0.1)
        p.send_signal(signal.SIGINT)
        stdout, _ = p.communicate(timeout=60)
    assert p.returncode == 130, err.read_text()
    assert "(interrupted)" in stdout and f"written: {out}" in stdout
    ds = load(out)
    done = ds.done.values
    assert 0 < done.sum() < 40 and ds.attrs["interrupted"] == 1
    assert np.isfinite(ds.peak_force.values[done]).all() and np.isnan(ds.peak_force.values[~done]).all()
    assert (ds.fault.values[~done] == -1).all()
