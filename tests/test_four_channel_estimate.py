"""The four-channel's acceleration estimate (core.physics.architectures): its cut-off g_a as a
parameter (ChannelParams.accel_cutoff_radps) and the transparency limit it sets, Z_t =
Z_e + m_n (1 + kappa) s^2/(s + g_a) (issue 20, item 5)."""

import math

import numpy as np
import pytest

import core
from core.analysis.transparency import band_edge_hz, four_channel_closed_form, transparency
from core.params import constraints, parameter_names
from core.physics.architectures import ACCEL_DAMPING_NSPM

FOUR = core.SimParams().replace(architecture="four-channel")
F_HZ = np.geomspace(0.5, 60.0, 160)


def test_the_default_is_the_rule_and_reproduces_the_old_coefficient_bit_for_bit():
    for scale, mass in ((1.0, 0.3), (2.0, 0.3), (1.5, 0.45)):
        p = FOUR.replace(position_scale=scale, force_scale=scale, **{"master.mass_n_kg": mass})
        assert p.channel.accel_cutoff_radps == 0.0
        assert p.accel_cutoff_in_use_radps == ACCEL_DAMPING_NSPM / (mass * (1.0 + scale * scale))
        old = 1.0 - math.exp(-ACCEL_DAMPING_NSPM / (mass * (1.0 + scale * scale)) * p.T_s)
        assert core.records.pack(p, "free", "hand")[0].derived.a_acc == old  # exact, not approx
    assert FOUR.accel_cutoff_in_use_radps == 30.0
    p = FOUR.replace(accel_cutoff_radps=300.0)
    assert p.accel_cutoff_in_use_radps == 300.0
    assert core.records.pack(p, "free", "hand")[0].derived.a_acc == 1.0 - math.exp(-300.0 * p.T_s)


def test_the_parameter_is_declared_like_the_others():
    assert "channel.accel_cutoff_radps" in parameter_names() and "accel_cutoff_radps" in parameter_names()
    assert constraints("channel.accel_cutoff_radps") == {"ge": 0.0, "lt": math.pi / core.SimParams().T_s}
    for bad, rule in ((-1.0, ">= 0"), (math.pi / 1e-4, "Nyquist"), (math.nan, "finite"), ("30", "real")):
        with pytest.raises(ValueError, match=rf"^accel_cutoff_radps=.*{rule}"):
            core.SimParams().replace(accel_cutoff_radps=bad)
    with pytest.raises(ValueError, match="accel_cutoff_radps"):  # below Nyquist of a slower loop too
        core.SimParams(T_s=1e-3).replace(accel_cutoff_radps=4000.0)


def test_the_transparency_band_moves_with_the_estimate_as_the_closed_form_says():
    """On the default 1000 N/m spring: at the default g_a = 30 rad/s |Z_t| is within 1 dB of
    |Z_e| below ~4 Hz; at 300 rad/s the band is ~3x wider; the linearised kernel's Z_t is
    the closed form within 0.3 dB up to the band edge and 3 % below 4 Hz."""
    edges = {}
    for g in (0.0, 300.0):
        p = FOUR.replace(accel_cutoff_radps=g)
        tr = transparency(p, F_HZ, "spring")
        assert tr.ok and tr.accel_cutoff_radps == p.accel_cutoff_in_use_radps
        closed = four_channel_closed_form(p, F_HZ, "spring")
        edge = tr.band_edge_hz(1.0)
        closed_edge = band_edge_hz(F_HZ, 20 * np.log10(np.abs(closed / tr.Z_e)), 1.0)
        assert edge == pytest.approx(closed_edge, rel=0.1)
        band = F_HZ <= edge
        assert np.max(np.abs(20 * np.log10(np.abs(tr.Z_t[band] / closed[band])))) < 0.3
        low = F_HZ <= 4.0
        assert np.max(np.abs(tr.Z_t[low] / closed[low] - 1.0)) < 0.03
        edges[g] = edge
    assert 3.0 < edges[0.0] < 4.5
    assert edges[300.0] > 2.5 * edges[0.0]


def test_band_edge_interpolates_the_crossing_and_says_when_there_is_none():
    f = np.array([1.0, 2.0, 4.0, 8.0])
    assert band_edge_hz(f, [0.0, -0.5, 1.5, 3.0], 1.0) == pytest.approx(2.0 * 2 ** 0.5)
    assert band_edge_hz(f, [0.0, 0.1, 0.2, 0.3], 1.0) == math.inf
    assert math.isnan(band_edge_hz(f, [2.0, 0.1, 0.2, 0.3], 1.0))
    assert math.isnan(band_edge_hz(f, [np.nan] * 4, 1.0))


def test_the_transparency_tab_and_the_report_state_the_limit_from_the_data():
    from app.gui.sections.transparency import four_channel_limit_text
    from app.reports import transparency as rt

    for g in (0.0, 300.0):
        p = FOUR.replace(accel_cutoff_radps=g)
        tr = transparency(p, F_HZ, "spring")
        text = four_channel_limit_text(tr)
        ga = p.accel_cutoff_in_use_radps
        assert f"g_a = {ga:.3g} rad/s" in text and f"below {tr.band_edge_hz():.3g} Hz" in text
        assert "Z_t = m s^2/(s + g_a)" in four_channel_limit_text(transparency(p, F_HZ, "free"))
        wall = dict(rt.CHECK_WALL)
        dense = transparency(p.replace(**wall), rt.DENSE_HZ, "wall")
        row = {"architecture": "four-channel", "delay_s": 0.0, "accel_cutoff_radps": dense.accel_cutoff_radps,
               "dense_hz": rt.DENSE_HZ.tolist(), "dense_db": dense.magnitude_db().tolist(),
               "dense_Z_e_db": dense.magnitude_db("Z_e").tolist()}
        par = " ".join(rt.four_channel_limit([row], wall))
        assert f"g_a = {ga:.3g} rad/s" in par and f"below {dense.band_edge_hz():.3g} Hz" in par
    acc = transparency(core.SimParams(), F_HZ, "spring")
    assert four_channel_limit_text(acc) == "" and math.isnan(acc.accel_cutoff_radps)
    assert rt.four_channel_limit([{"architecture": "four-channel", "delay_s": 0.0}], rt.CHECK_WALL) == []
