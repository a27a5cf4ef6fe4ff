"""The same study in-process and on a 2-worker Dask LocalCluster: identical numbers."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import core
from core.studies import designs
from core.studies.sweep import load

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    # two worker processes of one thread each, on the loopback, no dashboard
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as c:
        yield c


DESIGN = designs.grid(w2=[0.0, 5.0, 20.0]) * designs.lhs(
    {"wall_stiffness_Npm": designs.Range(1e3, 1e6, log=True), "filter_scale": designs.Range(1.0, 10.0)},
    6, seed=7)
KW = {"metrics": ("settling", "settling_env", "peak_force", "overshoot"), "duration": 0.6,
      "traces": ("f_s", "f_env"), "decimate": 5}


def test_dask_and_in_process_studies_are_identical(cluster):
    here = core.study("wall", DESIGN, threads=2, batch=4, **KW)
    with distributed.Client(cluster) as client:
        there = core.study("wall", DESIGN, client=client, block=3, batch=2, **KW)
    xr.testing.assert_equal(there, here)  # every variable and coordinate, NaN where NaN
    for name in ("settling", "peak_force", "traces"):
        assert np.array_equal(there[name].values, here[name].values, equal_nan=True)
    assert there.attrs["engine"].startswith("dask tcp://127.0.0.1:")
    # both workers worked, and each compiled or loaded the kernel once for all its blocks
    loads = json.loads(there.attrs["kernel_loads"])
    assert len(loads) == 2 and sum(w["blocks"] for w in loads.values()) == 6
    assert max(w["blocks"] for w in loads.values()) >= 2
    for w in loads.values():
        assert w["compiled"] + w["loaded_from_cache"] == 1, loads


def test_a_scheduler_address_is_enough_and_the_array_sweep_runs_there_too(cluster):
    grid = {"w2": [0.0, 5.0], "wall_stiffness_Npm": [1e4, 1e5]}
    here = core.sweep("wall", grid, duration=0.3, channels=("f_s", "x_m"), decimate=3)
    there = core.sweep("wall", grid, duration=0.3, channels=("f_s", "x_m"), decimate=3,
                       client=cluster.scheduler_address)
    assert there.runs == here.runs and np.array_equal(there.data, here.data)
    assert np.array_equal(there.faults, here.faults)


def test_yanksim_sweep_on_the_cluster_writes_the_same_file(cluster, tmp_path):
    args = ["sweep", "--scenario", "wall", "--grid", "force_control=P,PD", "--grid",
            "wall_stiffness_Npm=1e4:1e6:log:3", "--duration", "0.4", "--metric", "peak_force",
            "--metric", "settling"]
    outs = []
    for extra, name in (([], "here.nc"), (["--scheduler", cluster.scheduler_address], "there.nc")):
        p = subprocess.run([sys.executable, "-m", "app.cli", *args, *extra, "--out", str(tmp_path / name)],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        outs.append(load(tmp_path / name))
    xr.testing.assert_equal(outs[0], outs[1])
    assert outs[1].attrs["engine"] == f"dask {cluster.scheduler_address}"


def test_a_plugin_loaded_from_a_file_runs_on_the_workers(cluster):
    """The workers load the caller's plugin files (core.plugins.origins) before a block."""
    from pathlib import Path

    core.plugins.load(Path(__file__).parent / "plugins" / "pd_law.py")
    grid = {"pd_law.kf": [0.1, 0.25]}
    base = core.SimParams().replace(architecture="pd_law")
    here = core.sweep("soft_contact", grid, duration=0.3, params=base, channels=("f_env",))
    there = core.sweep("soft_contact", grid, duration=0.3, params=base, channels=("f_env",),
                       client=cluster.scheduler_address)
    assert np.array_equal(there.data, here.data) and not np.array_equal(here.data[0], here.data[1])
