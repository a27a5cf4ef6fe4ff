"""core.analysis.contact_modes: the wall-at-rest linearisation against the nonlinear kernel, and
NaN (never a fallback) where a cell cannot be computed."""

import dataclasses
import math

import numpy as np
import pytest

from core.analysis import contact_modes as cm
from core.analysis import linearize as L


@pytest.fixture(scope="module")
def stiff():
    return {m: cm.linearise(m, 1e5) for m in ("P", "PD")}


def test_the_statics_are_the_equilibrium(stiff):
    for c in stiff.values():
        assert c.converged and c.residual <= 1e-10 and c.equilibrium.iterations == 0
        s = c.equilibrium.state[0]
        assert s.slave.x == pytest.approx(0.03) and s.slave.f == pytest.approx(5.8) and s.master.u == -5.8


@pytest.mark.parametrize("mode", ["P", "PD"])
def test_linear_settling_is_what_the_nonlinear_kernel_does(stiff, mode):
    c = stiff[mode]
    assert c.stable and c.settling_s > 0
    assert cm.nonlinear_settling(c) == pytest.approx(c.settling_s, rel=0.01)


def test_settling_follows_the_contact_mode(stiff):
    # the response settles within a few time constants of the contact mode: ~ ln(A/5 %) / decay
    for c in stiff.values():
        assert 1.0 / c.decay_rate < c.settling_s < 6.0 / c.decay_rate
        assert c.s_error < 1e-4 and c.max_cond < L.MAX_MODE_COND


def test_an_unstable_cell_never_settles():
    c = cm.linearise("PD", 1e5, 20.0)  # a 20x faster yank filter destabilises this wall
    assert c.converged and not c.stable and c.spectral_radius > 1.0 and c.zeta < 0
    assert math.isnan(c.settling_s) and cm.settling_or_inf(c) == math.inf
    assert cm.nonlinear_settling(c, duration=1.0) == math.inf


def test_a_cell_that_cannot_converge_is_nan_not_a_fallback(monkeypatch):
    # inject a Newton iteration that stops at once from a wrong guess
    real_guess, real_eq = cm.rest_guess, L.equilibrium

    def off(sim):
        S = real_guess(sim)
        S[0].slave.x += 1e-4
        return S

    monkeypatch.setattr(cm, "rest_guess", off)
    monkeypatch.setattr(cm.L, "equilibrium", lambda S, P, **kw: real_eq(S, P, **{**kw, "max_iter": 0}))
    c = cm.linearise("PD", 1e5)
    assert not c.converged and c.residual > 1e-10
    for v in (c.zeta, c.decay_rate, c.settling_s, c.s.real):
        assert math.isnan(v)
    assert math.isnan(cm.settling_or_inf(c))
    with pytest.raises(ValueError, match="did not converge"):
        cm.nonlinear_settling(c)


def test_bad_cell_input_is_a_clear_error():
    with pytest.raises(ValueError, match="k=-1.0: the wall stiffness"):
        cm.rest_setup("PD", -1.0)
    with pytest.raises(ValueError, match="scale=0"):
        cm.rest_setup("PD", 1e5, 0)


def _cell(base, settling, stable=True, converged=True):
    return dataclasses.replace(base, settling_s=settling, stable=stable, converged=converged)


def test_regions_name_each_run_of_stiffnesses(stiff):
    p, d = stiff["P"], stiff["PD"]
    ks = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    P = [_cell(p, 1.0) for _ in ks]
    PD = [[_cell(d, 0.5), _cell(d, 0.6), _cell(d, 1.0), _cell(d, 2.0), _cell(d, math.nan, stable=False),
           _cell(d, math.nan, converged=False)]]
    m = cm.ContactMap(ks, np.array([1.0]), P, PD)
    r = cm.regions(m)
    assert [(x["k_lo"], x["k_hi"], x["verdict"]) for x in r] == [
        (1.0, 2.0, "PD faster"), (3.0, 3.0, "alike"), (4.0, 4.0, "P faster"), (5.0, 5.0, "PD unstable"),
        (6.0, 6.0, "not computed")]
    assert r[0]["ratio_min"] == 0.5 and r[0]["ratio_max"] == 0.6
    assert m.pd_over_p()[0, 4] == math.inf and math.isnan(m.pd_over_p()[0, 5])


def test_agreement_counts_signs_and_errors():
    pts = [cm.CheckPoint(1.0, 1.0, 1.0, 0.5, 1.1, 0.5),        # PD faster in both, P off by 10 %
           cm.CheckPoint(2.0, 1.0, 1.0, 2.0, 1.0, 0.9),        # the signs disagree
           cm.CheckPoint(3.0, 1.0, 1.0, math.inf, 1.0, math.inf)]  # PD never settles, in both
    a = cm.agreement(pts)
    assert (a["points"], a["compared"], a["sign_agree"]) == (3, 3, 2)
    assert a["settling_runs_compared"] == 5 and a["both_never_settle"] == 1 and a["one_never_settles"] == 0
    assert a["settling_rel_error_max"] == pytest.approx((2.0 - 0.9) / 0.9)  # linear 2.0 s, nonlinear 0.9 s


def test_two_computations_of_a_map_are_identical():
    a = cm.contact_map([1e3, 1e5], [1.0, 10.0])
    b = cm.contact_map([1e3, 1e5], [1.0, 10.0])
    for mode in ("P", "PD"):
        for name in ("zeta", "decay_rate", "settling_s"):
            assert np.array_equal(a.field(mode, name), b.field(mode, name), equal_nan=True)
