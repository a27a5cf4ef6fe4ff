"""Studies in-process: designs, the batched kernel, labelled results, metrics, errors."""

import itertools
import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import core
from core.physics.kernel import advance_scripted
from core.records import new_params, new_samples, new_state
from core.studies import designs
from core.studies.batch import advance_batch, vector_report
from core.studies.sweep import METRICS, Metric, StudyInterrupted, load, parameter_unit, run_params, save

UNLIMITED = core.SimParams().replace(**{"master.force_limit_N": 1e9, "slave.force_limit_N": 1e9})


# -- designs ---------------------------------------------------------------------------
def test_grid_runs_in_c_order_like_itertools_product():
    d = designs.grid(w2=[0.0, 5.0, 20.0], wall_stiffness_Npm=[1e4, 1e5])
    assert d.shape == (3, 2) and d.dims == ("w2", "wall_stiffness_Npm") and d.n_runs == 6
    expect = [dict(w2=a, wall_stiffness_Npm=b) for a, b in itertools.product([0.0, 5.0, 20.0], [1e4, 1e5])]
    assert d.runs() == expect


def test_latin_hypercube_has_one_point_in_every_stratum_of_every_parameter():
    n = 50
    d = designs.lhs({"w2": designs.Range(0.0, 20.0), "k": designs.Range(1e3, 1e6, log=True)}, n, seed=3)
    u_w2 = d.samples["w2"] / 20.0
    u_k = np.log(d.samples["k"] / 1e3) / np.log(1e3)
    for u in (u_w2, u_k):
        assert sorted(np.floor(u * n).astype(int)) == list(range(n))
    # a seed reproduces it, another seed does not
    again = designs.lhs({"w2": designs.Range(0.0, 20.0), "k": designs.Range(1e3, 1e6, log=True)}, n, seed=3)
    other = designs.lhs({"w2": designs.Range(0.0, 20.0), "k": designs.Range(1e3, 1e6, log=True)}, n, seed=4)
    assert np.array_equal(again.samples["w2"], d.samples["w2"])
    assert not np.array_equal(other.samples["w2"], d.samples["w2"])


def test_random_design_is_uniform_in_its_range_and_seeded():
    d = designs.random({"w2": (2.0, 4.0)}, 4000, seed=0)
    x = d.samples["w2"]
    assert x.min() >= 2.0 and x.max() <= 4.0
    assert abs(x.mean() - 3.0) < 0.03 and abs(x.var() - 4.0 / 12) < 0.02  # U(2, 4)
    assert np.array_equal(designs.random({"w2": (2.0, 4.0)}, 4000, seed=0).samples["w2"], x)


def test_a_grid_times_a_sample_runs_every_cell_at_every_point():
    d = designs.grid(force_control=["P", "PD"]) * designs.lhs({"w2": (0, 20)}, 3, seed=1)
    assert d.dims == ("force_control", "run") and d.shape == (2, 3) and d.kind == "lhs"
    runs = d.runs()
    assert [r["force_control"] for r in runs] == ["P"] * 3 + ["PD"] * 3
    assert [r["w2"] for r in runs[:3]] == [r["w2"] for r in runs[3:]]


@pytest.mark.parametrize("make,message", [
    (lambda: designs.Range(1.0, 1.0), "range [1.0, 1.0]: must have lo < hi"),
    (lambda: designs.Range(0.0, 1.0, log=True), "log range [0.0, 1.0]: must have lo > 0"),
    (lambda: designs.lhs({"w2": (0, 1)}, 0), "n=0: must be an integer >= 1"),
    (lambda: designs.grid(w2=[1.0, 1.0]), "axis 'w2' = [1.0, 1.0]: values must be distinct"),
    (lambda: designs.grid(w2=[]), "axis 'w2': must have at least one value"),
    (lambda: designs.grid(w2=[1.0]) * designs.grid(w2=[2.0]) * designs.lhs({"w2": (0, 1)}, 2),
     "a parameter is either a grid axis or sampled"),
])
def test_bad_designs_are_refused_by_name(make, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        make()


# -- the batched kernel ------------------------------------------------------------------
def _lanes(scenario, changes):
    S, P = new_state(len(changes)), new_params(len(changes))
    for i, kw in enumerate(changes):
        sim = core.Simulation(run_params(UNLIMITED if kw.get("y2", 0) > 1e4 else core.SimParams(), kw),
                              scenario, buffer=1)
        S[i], P[i] = sim.S[0], sim.P[0]
    return S, P, sim.script


@pytest.mark.parametrize("scenario", list(core.SCENARIOS))
def test_batched_kernel_is_the_single_run_kernel_bit_for_bit(scenario):
    # different gains, filters, stiffnesses and both modes in one batch, and a lane that
    # faults after 13 steps (y2 = 1e5 without saturation): the others must not notice
    changes = [{"force_control": "P"}, {"w2": 20.0, "filter_scale": 3.0},
               {"wall_stiffness_Npm": 1e6, "y1": 2000.0}, {"y2": 1e5, "force_control": "P"},
               {"slave.mass_kg": 0.4, "alpha": 0.8}]
    n = 4000
    S, P, script = _lanes(scenario, changes)
    out = np.zeros((len(changes), n), core.records.SAMPLE).view(np.recarray)
    faulted = advance_batch(S, P, out, 0, n, *script)
    single_faults = []
    for i in range(len(changes)):
        S1, P1, _ = _lanes(scenario, changes[i:i + 1])
        one = new_samples(n)
        got = advance_scripted(S1, P1, one, 0, n, *script)
        assert np.array_equal(out[i, :got].view(np.float64), one[:got].view(np.float64)), changes[i]
        assert S[i].tobytes() == S1[0].tobytes(), changes[i]  # the whole final state
        single_faults.append(int(S1[0].fault))
    assert faulted == sum(f != 0 for f in single_faults)
    if scenario == "wall":  # the contact makes lane 3 run away at once
        assert single_faults == [0, 0, 0, 3, 0] and S[3].fault_step < 20


def test_vector_report_tells_a_vectorised_loop_from_a_scalar_one():
    from numba import njit

    @njit(cache=True)
    def scale(a, b):  # independent iterations over contiguous arrays: LLVM vectorises this
        for i in range(a.shape[0]):
            a[i] = 2.5 * b[i] + 1.0

    @njit(cache=True)
    def chain(x, n):  # each step needs the last: nothing to vectorise
        for _ in range(n):
            x = x * 0.5 + 1.0
        return x

    scale(np.zeros(8), np.ones(8))
    chain(1.0, 3)
    assert vector_report(scale)["packed"] > 0
    c = vector_report(chain)
    assert c["packed"] == 0 and c["scalar"] > 0


# -- studies -----------------------------------------------------------------------------
GRID = {"w2": [0.0, 5.0, 20.0], "wall_stiffness_Npm": [1e4, 1e5]}


def final_slave_force(r):
    """f_s at the end of the run [N]."""
    return float(r.f_s[-1])


@pytest.fixture(scope="module")
def ds():
    return core.study("wall", GRID, metrics=(*METRICS, final_slave_force), duration=1.0,
                      traces=("f_s", "x_s"), decimate=10)


def test_study_metrics_are_those_of_core_simulate(ds):
    r = core.simulate("wall", "PD", duration=1.0, w2=20.0, wall_stiffness_Npm=1e4)
    cell = ds.sel(w2=20.0, wall_stiffness_Npm=1e4)
    onset = core.metrics.contact_onsets(r.f_env, r.t)[0]
    assert float(cell.settling) == core.metrics.settling_time(r.t, r.f_s, band=0.05, t0=onset)
    assert float(cell.peak_force) == r.f_env.max()
    assert float(cell.final_slave_force) == r.f_s[-1]
    assert float(cell.overshoot) == core.metrics.overshoot_pct(r.x_m, start=r.x_m[0])
    assert np.array_equal(cell.traces.sel(channel="f_s").values, r.f_s[::10])
    # the P run is w2 = 0 in the same code path
    p = core.simulate("wall", "P", duration=1.0, wall_stiffness_Npm=1e5)
    assert float(ds.peak_force.sel(w2=0.0, wall_stiffness_Npm=1e5)) == p.f_env.max()


def test_study_dataset_is_labelled(ds):
    assert ds.settling.dims == ("w2", "wall_stiffness_Npm") and ds.settling.shape == (3, 2)
    assert list(ds.w2.values) == [0.0, 5.0, 20.0]
    assert ds.wall_stiffness_Npm.attrs["units"] == "N/m" and ds.w2.attrs["units"] == "1/s"
    assert ds.settling.attrs["units"] == "s" and ds.peak_force.attrs["units"] == "N"
    assert ds.traces.dims == ("w2", "wall_stiffness_Npm", "channel", "time")
    assert ds.time.values[1] == pytest.approx(1e-3) and ds.sizes["time"] == 1000
    # the fixed parameters are attributes, the swept ones are not
    assert ds.attrs["param.controller.y1"] == 3000.0 and ds.attrs["scenario"] == "wall"
    assert "param.controller.w2" not in ds.attrs and "param.environment.wall_stiffness_Npm" not in ds.attrs
    assert ds.done.all() and (ds.fault == 0).all() and ds.attrs["interrupted"] == 0


def test_the_numbers_do_not_depend_on_threads_blocks_batch_or_kernel(ds):
    for kw in ({"threads": 1, "block": 1, "batch": 1}, {"threads": 2, "block": 5, "batch": 3},
               {"threads": 2, "kernel": "single"}):
        other = core.study("wall", GRID, metrics=(*METRICS, final_slave_force), duration=1.0,
                           traces=("f_s", "x_s"), decimate=10, **kw)
        xr.testing.assert_equal(other, ds)


def test_netcdf_round_trip_is_exact(ds, tmp_path):
    save(ds, tmp_path / "s.nc")
    back = load(tmp_path / "s.nc")
    xr.testing.assert_identical(back, ds)


def test_sampled_design_has_a_run_dimension_with_its_parameters_as_coordinates():
    d = designs.grid(force_control=["P", "PD"]) * designs.lhs(
        {"w2": designs.Range(1.0, 20.0), "wall_stiffness_Npm": designs.Range(1e4, 1e6, log=True)}, 3, seed=2)
    s = core.study("wall", d, metrics=("peak_force",), duration=0.3)
    assert s.peak_force.dims == ("force_control", "run") and s.attrs["design"] == "lhs"
    assert s.wall_stiffness_Npm.dims == ("run",) and s.attrs["seed"] == 2
    k = float(s.wall_stiffness_Npm[1])
    r = core.simulate("wall", "PD", duration=0.3, w2=float(s.w2[1]), wall_stiffness_Npm=k)
    assert float(s.peak_force.sel(force_control="PD", run=1)) == r.f_env.max()


def test_a_faulted_run_has_no_metrics_and_says_why():
    s = core.study("wall", {"y2": [75.0, 1e5]}, metrics=("peak_force",), force_control="P",
                   duration=0.2, params=UNLIMITED, traces=("x_s",))
    assert int(s.fault.sel(y2=1e5)) == 3 and "3: velocity beyond 20 m/s" in s.fault.attrs["meanings"]
    assert math.isnan(float(s.peak_force.sel(y2=1e5))) and not math.isnan(float(s.peak_force.sel(y2=75.0)))
    tr = s.traces.sel(y2=1e5, channel="x_s").values
    k = int(s.fault_step.sel(y2=1e5))
    assert np.isfinite(tr[:k + 1]).all() and np.isnan(tr[k + 1:]).all()


def test_an_interrupted_study_keeps_what_finished():
    calls = []

    def progress(done, total):
        calls.append((done, total))
        raise KeyboardInterrupt  # Ctrl-C after the first block

    # 20 blocks of 2 runs on one thread: the blocks still queued when Ctrl-C comes are dropped
    with pytest.raises(StudyInterrupted) as e:
        core.study("wall", {"w2": [float(i) for i in range(40)]}, metrics=("peak_force",),
                   duration=1.0, threads=1, block=2, progress=progress)
    part = e.value.result
    done = part.done.values
    assert calls[0] == (2, 40) and part.attrs["interrupted"] == 1
    assert 2 <= done.sum() < 40 and part.attrs["runs_done"] == done.sum()
    assert np.isfinite(part.peak_force.values[done]).all() and np.isnan(part.peak_force.values[~done]).all()
    assert (part.fault.values[~done] == -1).all()


def test_an_error_in_a_block_stops_the_study_without_running_the_rest():
    ran = []

    def boom(r):
        """fails on the first run it sees"""
        ran.append(1)
        raise RuntimeError("metric failed")

    with pytest.raises(RuntimeError, match="metric failed"):
        core.study("wall", {"w2": [float(i) for i in range(40)]}, metrics=(boom,), duration=0.5,
                   threads=1, block=2)
    assert len(ran) <= 4  # the blocks not yet started were dropped, not run


def test_filter_scale_scales_beta_and_gamma():
    p = run_params(core.SimParams(), {"filter_scale": 10.0, "alpha": 0.6})
    assert p.filter.beta == 0.0005 * 10 and p.filter.gamma == 0.000002 * 100 and p.filter.alpha == 0.6


def test_units_come_from_the_names():
    assert [parameter_unit(n) for n in ("environment.wall_stiffness_Npm", "controller.y1", "filter.alpha",
                                        "slave.mass_kg", "operator.hand_target_tau_s",
                                        "observers.g_dis_radps", "wall_damping_Nspm")] == \
        ["N/m", "1/s^2", "1", "kg", "s", "rad/s", "N s/m"]


@pytest.mark.parametrize("kw,message", [
    ({"design": {"alpha": [0.5, 3.0]}},
     r"run 1 \{'alpha': 3.0\}: alpha=3.0: must satisfy 0 < alpha < 2 \(eq. 40\)"),
    ({"design": {"nonsense": [1.0]}}, "'nonsense': unknown parameter"),
    ({"design": {"T_s": [1e-4]}}, "T_s: cannot be swept"),
    ({"metrics": ("settle",)}, "metric 'settle': must be one of"),
    ({"metrics": (lambda r: 1.0,)}, "a function needs a name"),
    ({"duration": -1.0}, r"duration=-1.0: must be a number of seconds in \(0, 3600\]"),
    ({"traces": ("f_q",)}, "channel 'f_q': must be one of"),
    ({"kernel": "gpu"}, "kernel='gpu': must be one of"),
    ({"threads": 0}, "threads=0: must be None or an integer >= 1"),
    ({"client": 42}, "client=42: must be a dask.distributed.Client or a scheduler address"),
])
def test_bad_study_input_is_refused_before_anything_runs(kw, message):
    args = {"design": {"w2": [5.0]}, "duration": 0.1, **kw}
    with pytest.raises(ValueError, match=message):
        core.study("wall", args.pop("design"), **args)


def test_a_user_metric_with_units_and_a_bad_return_value():
    m = Metric("final_x_s_mm", lambda r: 1e3 * float(r.x_s[-1]), "mm", "final slave position")
    s = core.study("wall", {"w2": [5.0]}, metrics=(m,), duration=0.3)
    assert s.final_x_s_mm.attrs["units"] == "mm"
    assert float(s.final_x_s_mm[0]) == 1e3 * core.simulate("wall", duration=0.3).x_s[-1]
    with pytest.raises(ValueError, match="metric 'bad' returned 'x'"):
        core.study("wall", {"w2": [5.0]}, metrics=(Metric("bad", lambda r: "x"),), duration=0.1)


def test_import_core_does_not_import_dask_or_xarray():
    code = "import sys, core; print(sorted(m for m in ('dask', 'distributed', 'xarray') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("scenario", ["wall", "nail"])
def test_the_kernel_writes_the_same_samples_as_records_and_as_channel_rows(scenario):
    """store's two layouts (SAMPLE records for sweeps, channels x time rows for
    core.simulate) hold the same bits in core.CHANNELS order: its row numbers are theirs."""
    from core.physics.kernel import advance

    sim = core.Simulation(core.SimParams(), scenario)
    S0, P = sim.S.copy(), sim.P
    n = 3000
    rec = new_samples(n)
    S = S0.copy()
    assert advance(S, P, rec, 0, n) == n
    rows = np.empty((len(core.CHANNELS), n))
    S = S0.copy()
    assert advance(S, P, rows, 0, n) == n
    for i, c in enumerate(core.CHANNELS):
        assert np.array_equal(rows[i], rec[c]), c
