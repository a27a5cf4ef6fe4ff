"""Controller and contact plugins (core.plugins): every path a built-in architecture
takes, and every way a bad plugin is refused without touching a running simulation."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import core
from core.analysis import delay_analysis
from core.analysis.zwidth import critical_delay
from core.input_log import InputRecorder, replay
from core.physics.guard import FAULTS, PLUGIN_OUTPUT
from core.plugins import Param, V, X, register_contact, register_controller, unregister

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "plugins" / "paper_law.py"
PD = ROOT / "tests" / "plugins" / "pd_law.py"


@pytest.fixture(scope="module", autouse=True)
def plugins():
    core.plugins.load(PAPER)
    core.plugins.load(PD)
    yield


@pytest.fixture
def scratch():
    """Names registered by a test, unregistered after it."""
    names = []
    yield names
    for n in names:
        if n in core.plugin_table.controllers() or n in core.plugin_table.contacts():
            unregister(n)


def _pd_master(own, held, T, par, state):
    return -par[0] * (own[X] - held[X]) - par[1] * (own[V] - held[V])


def _pd_slave(own, held, T, par, state):
    return par[0] * (held[X] - own[X]) + par[1] * (held[V] - own[V])


# -- the table and the names ----------------------------------------------------------------
def test_a_loaded_plugin_is_an_architecture_with_dotted_parameters():
    assert "pd_law" in core.plugin_table.architectures()
    assert "soft_contact" in core.plugin_table.environments() and "soft_contact" in core.SCENARIOS
    p = core.SimParams().replace(architecture="pd_law", **{"pd_law.kp": 1500.0})
    assert p.channel.architecture == "pd_law"
    flat = p.flat()
    assert flat["pd_law.kp"] == 1500.0 and flat["pd_law.kd"] == 200.0  # set, default
    assert "pd_law.kp" in core.params.parameter_names()
    assert core.params.constraints("pd_law.kf") == {"ge": 0.0, "le": 10.0}
    assert "pd_law" in core.params.constraints("channel.architecture")["choices"]
    # a flat dict goes back through replace (what the input log does)
    assert core.SimParams().replace(**{k: v for k, v in flat.items()}).plugin_values == p.plugin_values


def test_loading_again_runs_nothing_and_a_name_is_never_taken_twice(scratch):
    assert core.plugins.load(PD) == ["pd_law", "soft_contact"]
    with pytest.raises(ValueError, match="'pd_law': already registered"):
        register_controller("pd_law", _pd_master, _pd_slave, params=[Param("kp", 1.0), Param("kd", 1.0)])
    with pytest.raises(ValueError, match="taken by a built-in"):
        register_controller("acceleration", _pd_master)


def test_unknown_or_bad_plugin_parameters_are_refused_by_name():
    with pytest.raises(ValueError, match="'pd_law.zz': unknown parameter"):
        core.SimParams().replace(**{"pd_law.zz": 1.0})
    with pytest.raises(ValueError, match=r"pd_law.kf=100.0: must be finite, >= 0 and <= 10"):
        core.SimParams().replace(**{"pd_law.kf": 100.0})
    with pytest.raises(ValueError, match=r"pd_law.kp=nan"):
        core.SimParams().replace(**{"pd_law.kp": math.nan})
    with pytest.raises(ValueError, match="architecture='nope'"):
        core.SimParams().replace(architecture="nope")


# -- the paths --------------------------------------------------------------------------------
def test_simulate_runs_the_plugin_and_its_parameters_change_the_run():
    a = core.simulate("wall", duration=1.0, architecture="pd_law")
    b = core.simulate("wall", duration=1.0, architecture="pd_law", **{"pd_law.kf": 0.1})
    assert not a.fault and np.all(np.isfinite(a.array()))
    assert a.f_s[-1] == pytest.approx(5.8, rel=0.03)  # it holds the robot's push on the wall
    assert not np.array_equal(a.f_m, b.f_m)
    base = core.simulate("wall", duration=1.0)
    assert not np.array_equal(a.f_s, base.f_s)  # a law of its own, not the built-in


def test_the_paper_law_plugin_is_bit_identical_through_every_analysis():
    """The same law, built in and as a plugin: the same numbers out of the linearised
    analyses, so they read the plugin as they read the built-in."""
    base = core.SimParams()
    plug = base.replace(architecture="paper_law")
    t_b = core.transparency(base, frequencies=[1.0, 10.0, 100.0])
    t_p = core.transparency(plug, frequencies=[1.0, 10.0, 100.0])
    assert t_p.architecture == "paper_law" and t_p.ok
    assert np.array_equal(t_b.H, t_p.H)
    sc = core.get_scenario("wall")
    d = base.replace(delay_s=0.0)
    lb, lp = (delay_analysis.linear_critical_delay(delay_analysis.broken_loop(q, sc, settle_s=0.5))
              for q in (d, d.replace(architecture="paper_law")))
    assert lb.d_real == lp.d_real and lb.d_int == lp.d_int
    zb = critical_delay(base, "acceleration", "PD", k=1e4, d=20.0)
    zp = critical_delay(base, "paper_law", "PD", k=1e4, d=20.0)
    assert zb["delay_s"] == zp["delay_s"] and zp["verified"]


def test_simulation_switches_to_a_plugin_live_and_back():
    sim = core.Simulation(core.SimParams(), "wall")
    a = sim.step(2000)
    sim.set_params(architecture="pd_law", **{"pd_law.kp": 2000.0})
    b = sim.step(2000)
    sim.set_params(architecture="acceleration")
    c = sim.step(2000)
    assert not sim.fault and np.all(np.isfinite(np.hstack([a.array(), b.array(), c.array()])))
    assert sim.params.flat()["pd_law.kp"] == 2000.0


def test_a_study_grids_over_a_plugin_parameter():
    ds = core.study("wall", {"pd_law.kf": [0.1, 0.25]}, metrics=("peak_force",), duration=0.5,
                    params=core.SimParams().replace(architecture="pd_law"))
    got = ds["peak_force"].values
    one = core.simulate("wall", duration=0.5, architecture="pd_law", **{"pd_law.kf": 0.1}).f_env
    assert got.shape == (2,) and got[0] == float(one.max()) and got[0] != got[1]


def test_replay_of_a_plugin_run_is_bit_identical_and_can_swap_the_law():
    sim = core.Simulation(core.SimParams().replace(architecture="pd_law"), "free", operator="hand")
    rec = InputRecorder(sim, checkpoint_steps=10**9)
    outs = []
    for k in range(30):
        if k == 5:
            sim.set_operator_target(0.02)
            rec.record("target", 0.02)
        if k == 15:
            sim.set_params(**{"pd_law.kd": 100.0})
            rec.record("params")
        outs.append(sim.step(200).array())
    live = np.hstack(outs)
    log = json.loads(json.dumps(rec.log().to_json()))
    assert np.array_equal(replay(log).array(), live)
    other = replay(log, architecture="acceleration")
    assert np.array_equal(other.target, live[core.CHANNELS.index("target")])
    assert not np.array_equal(other.x_s, live[core.CHANNELS.index("x_s")])


def test_a_law_keeps_its_state_and_the_linearisation_sees_it(scratch):
    """An integral term in the state: the slave's steady error in free motion against its
    Coulomb friction goes to zero, and the state is one of the linearised memories."""

    def slave(own, held, T, par, state):
        e = held[X] - own[X]
        state[0] += T * e
        return par[0] * e + par[1] * (held[V] - own[V]) + par[2] * state[0]

    register_controller("pid_s", _pd_master, slave, n_state=1,
                        params=[Param("kp", 3000.0), Param("kd", 200.0), Param("ki", 2e4, ge=0.0)])
    scratch.append("pid_s")
    sim = core.Simulation(core.SimParams().replace(architecture="pid_s"), "drag")
    sim.step(20000)
    assert abs(sim.record.link.law_s0) > 0
    names = core.analysis.linearize.memory_fields(sim.P)
    assert "link.law_m0" in names and "link.law_s0" in names


# -- contact plugins --------------------------------------------------------------------------
def _wall(x, v, dt, par, state):
    pen = x - par[0]
    if pen <= 0.0:
        return 0.0
    f = par[1] * pen + par[2] * v
    return f if f > 0.0 else 0.0


def test_a_contact_plugin_of_the_wall_law_is_bit_identical_to_the_built_in_wall(scratch):
    e = core.EnvironmentParams()
    register_contact("wall2", _wall, params=[Param("x_w", e.wall_m), Param("k", e.wall_stiffness_Npm),
                                             Param("d", e.wall_damping_Nspm)])
    scratch.append("wall2")
    a = core.simulate("wall", duration=1.0).array()
    b = core.simulate("wall", duration=1.0, environment="wall2").array()
    assert np.array_equal(a, b)
    z = core.analysis.transparency.environment_of(core.SimParams(), "wall2")
    assert z.stiffness_Npm == pytest.approx(e.wall_stiffness_Npm, rel=1e-6)
    assert z.damping_Nspm == pytest.approx(e.wall_damping_Nspm, rel=1e-6)


def test_the_soft_contact_holds_the_push_where_its_spring_says():
    r = core.simulate("soft_contact", duration=3.0, architecture="pd_law")
    assert not r.fault
    assert r.f_env[-1] == pytest.approx(5.8, rel=0.05)
    # f = k (x - x_c) + d v, x read by the 500 nm encoder (2000 N/m x 1 um = 2 mN)
    assert r.f_env[-1] == pytest.approx(2000.0 * (r.x_s[-1] - 0.03) + 5.0 * r.v_s[-1], abs=3e-3)


# -- bad plugins ------------------------------------------------------------------------------
def test_bad_plugins_are_refused_while_a_simulation_runs_on(scratch):
    sim = core.Simulation(core.SimParams(), "wall")
    sim.step(1000)
    before = sim.params

    def nan_law(own, held, T, par, state):
        return math.nan

    def three(own, held, T):
        return 0.0

    def tuple_law(own, held, T, par, state):
        return (1.0, 2.0)

    def helper(x):
        return 2.0 * x

    def calls_python(own, held, T, par, state):
        return helper(own[X])

    def runaway(own, held, T, par, state):
        return 20.0 * own[V] + 3000.0 * own[X]  # a force law of negative damping and stiffness

    def bad_force(x, v, dt, par, state):
        return math.inf if x > 0.03 else 0.0

    cases = [
        (lambda: register_controller("bad1", nan_law), r"controller plugin 'bad1': refused.*"
                                                         + re.escape(FAULTS[PLUGIN_OUTPUT])),
        (lambda: register_controller("bad2", three), r"'bad2'.*takes 3 arguments; the signature is law\("),
        (lambda: register_controller("bad3", tuple_law), r"'bad3'.*returns UniTuple.*not one number"),
        (lambda: register_controller("bad8", calls_python), r"'bad8'.*does not compile as law\(.*"
                                                              r"Untyped global name 'helper'"),
        (lambda: register_controller("bad4", runaway, sides=("force", "force")),
         r"controller plugin 'bad4': refused as diverging"),
        (lambda: register_controller("bad5", _pd_master, params=[Param("kp", -1.0, gt=0.0)]),
         r"kp \(its default\)=-1.0: must be finite, > 0"),
        (lambda: register_contact("bad6", bad_force), r"contact plugin 'bad6': refused"),
        (lambda: register_controller("bad7", _pd_master, sides=("acceleration", "torque")), r"sides="),
    ]
    for make, message in cases:
        with pytest.raises(ValueError, match=message):
            make()
        r = sim.step(200)  # the running simulation goes on, untouched
        assert not sim.fault and np.all(np.isfinite(r.array()))
    assert sim.params == before
    for n in ("bad1", "bad2", "bad3", "bad4", "bad5", "bad6", "bad7", "bad8"):
        assert n not in core.plugin_table.architectures() and n not in core.plugin_table.environments()
        assert n not in core.SCENARIOS


def test_a_law_that_turns_non_finite_later_stops_with_the_plugin_fault(scratch):
    def late_nan(own, held, T, par, state):
        state[0] += T
        return math.nan if state[0] > 0.05 else 0.0

    register_controller("late_nan", late_nan, n_state=1, check=False)
    scratch.append("late_nan")
    r = core.simulate("free", duration=0.2, architecture="late_nan")
    assert r.fault == FAULTS[PLUGIN_OUTPUT]
    assert 0.049 < r.t[-1] < 0.052


def test_a_plugin_file_that_fails_is_named(tmp_path):
    f = tmp_path / "broken.py"
    f.write_text("raise RuntimeError('boom')\n")
    with pytest.raises(ValueError, match=r"plugin='.*broken.py': importing it raised RuntimeError: boom"):
        core.plugins.load(f)
    empty = tmp_path / "empty.py"
    empty.write_text("x = 1\n")
    with pytest.raises(ValueError, match="registers no plugin"):
        core.plugins.load(empty)
    with pytest.raises(ValueError, match="no such file"):
        core.plugins.load(tmp_path / "missing.py")


def test_the_live_transparency_tab_linearises_a_contact_plugin_and_the_nail():
    from app.live.workers import environment_for

    z = environment_for(core.SimParams(), "soft_contact")
    assert z.kind == "wall" and z.stiffness_Npm == pytest.approx(2000.0, rel=1e-6)
    assert z.damping_Nspm == pytest.approx(5.0, rel=1e-6)
    e = core.EnvironmentParams()
    assert environment_for(core.SimParams(), "nail") == core.analysis.transparency.Environment(
        "wall", e.nail_stiffness_Npm, e.nail_damping_Nspm)


def test_a_worker_loads_without_probing_and_a_forgotten_file_loads_again(scratch, tmp_path):
    f = tmp_path / "law.py"
    f.write_text("from core.plugins import register_controller, X, V\n"
                 "def law(own, held, T, par, state):\n"
                 "    return -3000.0 * (own[X] - held[X]) - 200.0 * (own[V] - held[V])\n"
                 "register_controller('worker_law', law, law)\n")
    runs = []
    real = core.plugins._probe
    core.plugins._probe = lambda owner, r: runs.append(owner) or real(owner, r)
    try:
        core.plugins.load_all([str(f)])
        assert runs == [] and "worker_law" in core.plugin_table.architectures()
        unregister("worker_law")
        assert str(f.resolve()) not in core.plugins.origins()
        core.plugins.load(f)  # loads again, and probes
        assert runs == ["controller plugin 'worker_law'"]
    finally:
        core.plugins._probe = real
        scratch.append("worker_law")


def test_a_run_names_its_law_and_refuses_a_plugin_parameter_it_would_not_use(tmp_path):
    with pytest.raises(ValueError, match=r"pd_law.kf: set, but the architecture is 'acceleration'.*"
                                         r"add architecture='pd_law'"):
        core.simulate("wall", duration=0.1, **{"pd_law.kf": 0.5})
    with pytest.raises(ValueError, match=r"soft_contact.k: set, but the slave meets 'wall'"):
        core.simulate("wall", duration=0.1, **{"soft_contact.k": 3000.0})
    with pytest.raises(ValueError, match=r"'pd_law.kpp': unknown parameter \(did you mean 'pd_law.kp'\?"):
        core.SimParams().replace(**{"pd_law.kpp": 1.0})
    r = core.simulate("wall", duration=0.1, architecture="pd_law", **{"pd_law.kf": 0.5})
    assert r.architecture == "pd_law" and r.plugin_values == "pd_law.kf=0.5"
    r.to_csv(tmp_path / "r.csv")
    head = (tmp_path / "r.csv").read_text().splitlines()[:3]
    assert any("architecture=pd_law pd_law.kf=0.5" in ln for ln in head)
    with pytest.raises(ValueError, match="'acceleration': a built-in, not a plugin"):
        unregister("acceleration")
    with pytest.raises(ValueError, match="'zzz': not registered"):
        unregister("zzz")
