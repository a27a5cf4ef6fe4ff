"""Property tests of parameter validation: any value of any type either gives a valid,
finite parameter set or a ValueError that names the field; nothing else, ever."""

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import core
from core.params import parameter_names

NAMES = parameter_names()
# a cross-field rule names one field whatever change broke it: the fields it depends on
_DAMPINGS = {"wall_damping_Nspm", "nail_damping_Nspm", "stop_damping_Nspm", "hand_damping_Nspm",
             "robot_link_damping_Nspm"}
_STIFFNESSES = {"wall_stiffness_Npm", "nail_stiffness_Npm", "wood_stiffness_Npm", "spring_stiffness_Npm",
                "stop_stiffness_Npm", "hand_stiffness_Npm", "hammer_stiffness_Npm",
                "robot_link_stiffness_Npm"}
_CUTOFFS = {"g_dis_radps", "g_reac_radps", "lp_cutoff_radps", "velocity_cutoff_radps"}
PARTNERS = {"beta": {"alpha"}, "gamma": {"alpha", "beta"}, "x_min_m": {"x_max_m"}, "hammer_period_s": {"T_s"},
            "delay_s": {"jitter_s", "T_s"},
            **{k: {"substeps", "T_s", "mass_kg"} | _DAMPINGS for k in _STIFFNESSES},
            **{k: {"substeps", "T_s", "mass_kg"} for k in ("coulomb_N", "coulomb_n_N")},
            **{k: {"T_s"} for k in _CUTOFFS},
            # the Hunt-Crossley rule: local stiffness n k d^(n-1) and damper lambda k d^n
            "hc_stiffness_Npmn": {"substeps", "T_s", "mass_kg", "hc_exponent"},
            "hc_damping_spm": {"substeps", "T_s", "mass_kg", "hc_exponent", "hc_stiffness_Npmn"}}


def named_field(msg: str) -> str:
    """The parameter a refusal names: every message starts with ``name=value:`` or
    ``'name': ...`` (dotted names give their last part)."""
    m = re.match(r"'?([A-Za-z_][\w.]*)'?[=:]", msg)
    assert m, f"the message does not start by naming a field: {msg!r}"
    return m.group(1).split(".")[-1]


def test_named_field_matches_the_name_as_a_word():
    assert named_field("beta=5.0: must satisfy 0 < beta < 4 - 2*alpha") == "beta"
    assert named_field("'slave.mass_kg': ambiguous") == "mass_kg"
    # the old check accepted "eta" anywhere in a message about beta; a word is a word
    assert named_field("beta=5.0: must satisfy") != "eta"


def assert_names_a_changed_field(msg: str, changes: dict) -> None:
    """The refusal names one of the changed fields, or a field a cross-field rule ties to one."""
    named = named_field(msg)
    changed = {k.split(".")[-1] for k in changes}
    assert named in changed or PARTNERS.get(named, set()) & changed, msg


@pytest.mark.parametrize("changes", [
    {"beta": -1.0}, {"beta": 3.5}, {"alpha": 2.5}, {"gamma": 1.0}, {"alpha": 0.001}, {"x_max_m": -1.0},
    {"substeps": 1, "wall_stiffness_Npm": 1e9}, {"slave.mass_kg": 1e-6}, {"eta": -2.0}, {"y1": 0.0},
    {"bogus": 1.0}, {"mass_kg": 1.0}, {"T_s": 1e-2}, {"force_control": "PID"}])
def test_each_rule_names_its_field(changes):
    with pytest.raises(ValueError) as e:
        core.SimParams().replace(**changes)
    assert_names_a_changed_field(str(e.value), changes)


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
        assert_names_a_changed_field(str(e), changes)
        return
    for k, v in p.flat().items():
        if isinstance(v, float):
            assert math.isfinite(v), k
    f = p.filter
    core.physics.filters.check_alpha_beta_gamma(f.alpha, f.beta, f.gamma)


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
    q, qd, qdd = core.physics.filters.alpha_beta_gamma(signal, 1e-4, alpha, beta, gamma)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
