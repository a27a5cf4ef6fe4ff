"""The paper's law written as a plugin (examples/plugins/paper_law.py, what the benchmark
tools/bench_plugin.py times)
gives the built-in "acceleration" architecture's outputs bit for bit, P (its w2 = 0
against force_control="P") and PD, on the wall and the nail, without and with 10 ms of
delay: so the benchmark compares the same arithmetic and the plugin path adds no error."""

import numpy as np
import pytest

import core
from tools import bench_plugin


@pytest.fixture(scope="module")
def paper_law():
    return bench_plugin.register()


@pytest.mark.parametrize("delay_s", [0.0, 0.01])
@pytest.mark.parametrize("scenario", ["wall", "nail"])
@pytest.mark.parametrize("mode", ["P", "PD"])
def test_the_paper_law_as_a_plugin_is_the_built_in_bit_for_bit(paper_law, mode, scenario, delay_s):
    built_in = core.simulate(scenario, mode, duration=1.0, delay_s=delay_s)
    extra = {f"{paper_law.name}.w2": 0.0} if mode == "P" else {}
    plugin = core.simulate(scenario, duration=1.0, delay_s=delay_s, architecture=paper_law.name, **extra)
    assert built_in.fault == plugin.fault == ""
    assert np.max(np.abs(built_in.f_env)) > 1.0  # it met the contact: the force terms were at work
    assert bench_plugin.identical(built_in, plugin)
    assert np.array_equal(built_in.f_s, plugin.f_s) and np.array_equal(built_in.x_m, plugin.x_m)


def test_its_p_mode_differs_from_its_pd_mode(paper_law):
    """The check has teeth: w2 changes the run."""
    pd = core.simulate("wall", duration=0.5, architecture=paper_law.name)
    p = core.simulate("wall", duration=0.5, architecture=paper_law.name, **{f"{paper_law.name}.w2": 0.0})
    assert not bench_plugin.identical(pd, p)
