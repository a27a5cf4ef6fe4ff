"""core.analysis.force_loop: eq. (28) with the yank filter in the loop."""

import math

import numpy as np
import pytest

from core.analysis import force_loop as fl
from core.analysis.linearize import abg_rate_gain
from core.physics.controller import error_roots


def test_an_ideal_differentiator_gives_eq_28_back():
    # a filter 1000x faster is a perfect differentiator at 8 rad/s: the designed root
    r = fl.reduced_root(complex(-2.4, 8.0), scale=1000.0)
    assert r.converged and r.residual < 1e-9
    assert r.root == pytest.approx(complex(error_roots(75.0, 5.0)[0]), rel=1e-3)


def test_table_i_filter_moves_both_pairs():
    c = fl.root_continuation([1.0, 3.0, 10.0, 30.0, 100.0])
    force, filt = c["force_root"][0], c["filter_root"][0]
    assert c["converged"]
    # the filter's own pair (-4.99 + 13.24j) becomes the loop's least-damped mode, eq. (28)'s
    # pair (-2.5 + 8.29j) is slowed and slower still
    assert -filt.real / abs(filt) < -force.real / abs(force)
    assert filt.imag > fl.filter_pole().imag and force.imag < fl.designed_root().imag
    for s in (force, filt):  # both are roots of s^2 + w2 s G(s) + y2 (the rational form)
        g = abg_rate_gain(0.5, 0.0005, 0.000002, 1e-4, s)[0]
        assert abs(s * s + 5.0 * s * g + 75.0) < 1e-6 * 75.0


def test_a_root_that_does_not_converge_is_nan():
    r = fl.reduced_root(fl.designed_root(), max_iter=1)
    assert not r.converged and math.isnan(r.root.real)


def test_continuation_starts_at_the_designed_pair_and_the_filter_poles():
    c = fl.root_continuation(np.geomspace(1.0, 300.0, 6))
    assert c["converged"] and c["scale"][0] == 1.0
    assert c["force_root"][-1] == pytest.approx(fl.designed_root(), rel=0.01)
    assert abs(c["filter_root"][-1] - fl.filter_pole(300.0)) < 0.05 * abs(fl.filter_pole(300.0))
    assert abs(c["filter_root"][0] - c["force_root"][0]) > 1.0  # the two branches never merge
