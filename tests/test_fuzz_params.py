"""Property tests of parameter validation: any value of any type either gives a valid,
finite parameter set or a ValueError that names the field; nothing else, ever."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import core
from core.params import parameter_names

NAMES = parameter_names()
values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
                   st.text(max_size=5), st.booleans(), st.none(), st.lists(st.integers(), max_size=2),
                   st.sampled_from(["P", "PD", "abg", "euler_lp"]))


@settings(max_examples=400, deadline=None)
@given(changes=st.dictionaries(st.sampled_from(NAMES + ["bogus", "mass_kg"]), values, max_size=4))
def test_replace_is_valid_or_a_named_value_error(changes):
    base = core.SimParams()
    try:
        p = base.replace(**changes)
    except ValueError as e:
        msg = str(e)
        assert any(k.split(".")[-1] in msg for k in changes) or "eta" in msg or "substeps" in msg \
            or "x_max_m" in msg or "omega*dt" in msg, msg
        return
    for k, v in p.flat().items():
        if isinstance(v, float):
            assert math.isfinite(v), k
    f = p.filter
    core.filters.check_alpha_beta_gamma(f.alpha, f.beta, f.gamma)


@settings(max_examples=25, deadline=None)
@given(y1=st.floats(10, 1e5), w1=st.floats(1, 2000), y2=st.floats(0.1, 2000), w2=st.floats(0, 200),
       mode=st.sampled_from(["P", "PD"]), scenario=st.sampled_from(list(core.SCENARIOS)))
def test_any_valid_gains_give_a_finite_run(y1, w1, y2, w2, mode, scenario):
    r = core.simulate(scenario, mode, duration=0.2, y1=y1, w1=w1, y2=y2, w2=w2)
    assert r.fault == "" and np.all(np.isfinite(r.array()))


@settings(max_examples=60, deadline=None)
@given(signal=st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=300),
       alpha=st.floats(0.01, 1.99), fb=st.floats(0.01, 0.99), fg=st.floats(0.01, 0.99))
def test_the_filter_is_finite_on_any_bounded_signal(signal, alpha, fb, fg):
    beta = fb * (4 - 2 * alpha)
    gamma = fg * 4 * alpha * beta / (2 - alpha)
    q, qd, qdd = core.filters.alpha_beta_gamma(signal, 1e-4, alpha, beta, gamma)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
