"""SimParams: Table I defaults, validation that names the field and the rule."""

import math

import pytest

import core
from core.params import parameter_names


def test_table_i_is_the_default():
    c, f = core.SimParams().controller, core.SimParams().filter
    assert (c.y1, c.w1, c.y2, c.w2, c.eta) == (3000, 200, 75, 5, 0.5)
    assert (f.alpha, f.beta, f.gamma) == (0.5, 0.0005, 0.000002)
    assert core.SimParams().T_s == 1e-4


@pytest.mark.parametrize("name,value,rule", [
    ("y1", -1.0, "y1=-1.0: must be > 0"),
    ("w2", -0.1, "w2=-0.1: must be >= 0"),
    ("y2", math.nan, "y2=nan: must be finite"),
    ("w1", math.inf, "w1=inf: must be finite"),
    ("y1", "3000", "y1='3000': must be a real number"),
    ("y1", True, "y1=True: must be a real number"),
    ("g_dis_radps", 40000.0, "Nyquist"),
    ("lp_cutoff_radps", 0.0, "must be > 0"),
    ("alpha", 2.5, "eq. 40"),
    ("gamma", 1.0, "eq. 42"),
    ("force_control", "PID", "must be one of"),
    ("yank_source", "magic", "must be one of"),
    ("substeps", 0, "substeps=0"),
    ("master.mass_kg", 0.0, "mass_kg=0.0: must be > 0"),
    ("slave.velocity_cutoff_radps", 1e6, "Nyquist"),
    ("eta", -2.0, "eta=-2.0"),
])
def test_bad_values_raise_naming_field_value_and_rule(name, value, rule):
    p = core.SimParams()
    with pytest.raises(ValueError, match=rule.replace("(", r"\(").replace(")", r"\)")):
        p.replace(**{name: value})
    assert p == core.SimParams()  # nothing changed


def test_unknown_and_ambiguous_names():
    with pytest.raises(ValueError, match="'bogus': unknown parameter"):
        core.SimParams().replace(bogus=1)
    with pytest.raises(ValueError, match="ambiguous"):
        core.SimParams().replace(mass_kg=1)


def test_replace_by_short_and_dotted_names():
    p = core.SimParams().replace(y1=1000, **{"slave.mass_kg": 0.5}, wall_stiffness_Npm=1e6)
    assert p.controller.y1 == 1000.0 and isinstance(p.controller.y1, float)
    assert p.slave.mass_kg == 0.5 and p.master.mass_kg == 0.3
    assert p.environment.wall_stiffness_Npm == 1e6


def test_eta_keeps_sigma3():
    p = core.SimParams().replace(eta=2.0)
    assert p.controller.eta == pytest.approx(2.0)
    assert p.controller.sigmas[2] == pytest.approx(1 / 300)


def test_every_flat_name_round_trips():
    p = core.SimParams()
    flat = p.flat()
    assert set(flat) <= set(parameter_names())
    assert p.replace(**flat) == p
    assert p.to_dict()["controller"]["eta"] == 0.5


def test_end_stop_order_is_checked():
    with pytest.raises(ValueError, match="x_min_m=0.2: must be < x_max_m"):
        core.SimParams().replace(**{"master.x_min_m": 0.2})


def test_a_damper_the_sub_step_cannot_resolve_is_named_not_its_spring():
    """Found by the parameter fuzz: a hammer damping of 3e4 N s/m broke damping*dt/m <= 1,
    and the refusal named hammer_stiffness_Npm, which the user had not changed."""
    with pytest.raises(ValueError, match=r"^hammer_damping_Nspm=30000\.0: .*damping\*dt/m = 1\.0000"):
        core.SimParams().replace(hammer_damping_Nspm=30000.0)
    with pytest.raises(ValueError, match=r"^nail_damping_Nspm=.*lower the damping"):
        core.SimParams().replace(nail_damping_Nspm=1e5)
    with pytest.raises(ValueError, match=r"^hammer_stiffness_Npm=.*omega\*dt"):
        core.SimParams().replace(hammer_stiffness_Npm=1e11)
