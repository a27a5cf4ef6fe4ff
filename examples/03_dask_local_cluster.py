"""A study on a Dask cluster: here a LocalCluster of two worker processes on this machine
(on other machines: `dask scheduler`, then `dask worker tcp://HOST:8786` on each, and
pass the address as client=). The result is the same Dataset, bit for bit, as in process."""

import os
import time

import xarray as xr
from distributed import Client, LocalCluster

import core

QUICK = bool(os.environ.get("YANKSIM_EXAMPLE_QUICK"))

if __name__ == "__main__":  # worker processes import this file: start the cluster only here
    design = core.studies.designs.grid(force_control=["P", "PD"]) * core.studies.designs.lhs(
        {"wall_stiffness_Npm": core.studies.designs.Range(1e3, 1e6, log=True),
         "filter_scale": core.studies.designs.Range(1.0, 10.0)}, 4 if QUICK else 50, seed=1)
    kw = {"metrics": ("settling", "peak_force"), "duration": 0.5 if QUICK else 2.0}
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None)
    with cluster, Client(cluster) as client:
        t = time.perf_counter()
        on_cluster = core.study("wall", design, client=client, **kw)
        print(f"{design.n_runs} runs on 2 Dask workers in {time.perf_counter() - t:.1f} s")
    here = core.study("wall", design, **kw)
    print("identical to the in-process study:", on_cluster.equals(here))
    xr.testing.assert_equal(on_cluster, here)
    print(on_cluster.settling.median("run").to_series())
