"""The Python API contract: Simulation, simulate, Result, sweep."""

import numpy as np
import pytest

import core
from core import CHANNELS


def test_simulate_returns_every_channel_as_arrays():
    r = core.simulate("wall", "PD", duration=0.2)
    for c in ("t", "x_m", "x_s", "v_m", "v_s", "f_m", "f_s", "yank_m", "yank_s", "f_op",
              "f_env", "nail_depth"):
        a = getattr(r, c)
        assert isinstance(a, np.ndarray) and a.shape == (2000,)
    assert r.t[1] - r.t[0] == pytest.approx(1e-4)
    assert r.f_op[5] < 5.8  # the operator robot's link force builds up
    assert np.mean(core.simulate("wall", "PD", duration=2.0).f_op[-5000:]) == pytest.approx(5.8, rel=0.01)
    assert core.simulate("wall", "PD", duration=0.01, operator="constant").f_op[5] == 5.8  # force source


def test_overrides_reach_the_kernel():
    a = core.simulate("wall", "P", duration=0.3, operator="constant")
    b = core.simulate("wall", "P", duration=0.3, operator="constant", y2=150.0)
    # the free master feels a virtual mass 1/(sigma3 y2) = 4 kg: y2 + 75 adds 1.45 m/s^2
    # (the DOB's 1 ms lag gives both the same small head start)
    t = 0.1
    extra = 0.5 * (1 / 300) * 75.0 * 5.8 * t**2
    assert b.x_m[1000] - a.x_m[1000] == pytest.approx(extra, rel=0.03)
    c = core.simulate("wall", "P", duration=0.1, x_m0=0.01, x_s0=0.005)
    assert c.x_m[0] == pytest.approx(0.01, abs=1e-6) and c.x_s[0] == pytest.approx(0.005, abs=1e-6)


def test_csv_and_npz(tmp_path):
    r = core.simulate("nail", "P", duration=0.05)
    r.to_csv(tmp_path / "r.csv")
    data = np.loadtxt(tmp_path / "r.csv", delimiter=",", comments="#", skiprows=4)
    lines = (tmp_path / "r.csv").read_text().splitlines()
    assert 'pandas.read_csv(path, comment="#")' in lines[0] and lines[2].startswith("# units: t: time [s]")
    import pandas
    df = pandas.read_csv(tmp_path / "r.csv", comment="#")  # as the file's first line says
    assert list(df.columns) == list(CHANNELS) and len(df) == 500
    assert data.shape == (500, len(CHANNELS))
    assert np.allclose(data[:, CHANNELS.index("x_m")], r.x_m, atol=1e-9)
    r.to_npz(tmp_path / "r.npz")
    z = np.load(tmp_path / "r.npz")
    assert np.array_equal(z["f_s"], r.f_s) and "nail" in str(z["meta"])


def test_simulation_step_state_and_commands():
    sim = core.Simulation(core.SimParams(), "free")
    s = sim.step(100)
    assert len(s) == 100 and sim.state["t"] == pytest.approx(99e-4)
    sim.set_operator_target(0.02)
    sim.step(15_000)
    assert sim.state["x_m"] == pytest.approx(0.02, abs=1e-3)
    sim.set_params(y1=2000.0)
    assert sim.params.controller.y1 == 2000.0
    with pytest.raises(ValueError, match="target_m"):
        sim.set_operator_target(float("nan"))
    with pytest.raises(ValueError, match="mode"):
        sim.set_force_control("PID")
    before = sim.snapshot()
    with pytest.raises(ValueError):
        sim.set_params(alpha=5.0)
    assert np.array_equal(before, sim.S) and sim.params.filter.alpha == 0.5
    sim.set_scenario("wall")
    assert sim.t == 0.0 and sim.operator == "robot"


def test_stepping_in_chunks_equals_one_run():
    one = core.simulate("nail", "PD", duration=1.0)
    sim = core.Simulation(core.SimParams(), "nail")
    parts = [sim.step(n) for n in (1, 999, 3000, 6000)]
    joined = np.hstack([p.array() for p in parts])
    assert np.array_equal(joined, one.array())


def test_sweep_runs_the_grid_and_equals_simulate():
    s = core.sweep("wall", {"w2": [0.0, 5.0], "wall_stiffness_Npm": [1e4, 1e5]}, duration=0.5,
                   channels=("f_s", "x_s"))
    assert s.data.shape == (4, 2, 5000) and len(s.runs) == 4
    assert s.runs[3] == {"w2": 5.0, "wall_stiffness_Npm": 1e5}
    ref = core.simulate("wall", "PD", duration=0.5, w2=5.0, wall_stiffness_Npm=1e5)
    assert np.array_equal(s.channel("f_s")[3], ref.f_s)
    d = core.sweep("wall", {"w2": [5.0]}, duration=0.5, channels=("x_s",), decimate=10)
    assert np.array_equal(d.data[0, 0], ref.x_s[::10])


@pytest.mark.parametrize("mode", ["P", "PD"])
def test_sweep_applies_the_scenarios_events_as_simulate_does(mode):
    # drag: the hand target jumps +20 mm at 0.1 s; both drivers must apply it at period 1000
    s = core.sweep("drag", {"hand_stiffness_Npm": [200.0, 400.0]}, force_control=mode, duration=1.0)
    for i, k in enumerate((200.0, 400.0)):
        ref = core.simulate("drag", mode, duration=1.0, hand_stiffness_Npm=k)
        assert np.array_equal(s.data[i], ref.array())  # every channel, sample for sample
    x = s.channel("x_m")[0]
    assert x[:999].max() < 1e-4 < 0.01 < x.max()  # it moved at 0.1 s: the event happened


@pytest.mark.parametrize("value,reason", [(float("nan"), "non-finite state"),
                                          (30.0, "velocity beyond 20 m/s")])
def test_the_guard_stops_the_run_at_the_step_it_happens(value, reason):
    sim = core.Simulation(core.SimParams(), "wall")
    sim.step(100)
    sim.record.slave.v = value  # a state no valid parameter set reaches: the guard's job
    r = sim.step(1000)
    assert r.fault == reason and len(r) == 1


def test_a_stiffness_the_sub_step_cannot_resolve_is_refused():
    with pytest.raises(ValueError, match="wall_stiffness_Npm=1000000000.0: .*omega\\*dt = 5.77"):
        core.simulate("wall", "P", duration=0.1, substeps=1, wall_stiffness_Npm=1e9)
    core.simulate("wall", "P", duration=0.1, substeps=10, wall_stiffness_Npm=1e9)  # resolved
