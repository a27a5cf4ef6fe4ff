"""core.transparency: the hybrid matrix and Z_t of the linearised sampled loop, checked
against the nonlinear simulation (core.analysis.impedance_measurement) and closed forms."""

import importlib
import math

import numpy as np
import pytest

import core
from core.analysis.impedance_measurement import measure
from core.params import SimParams

TR = importlib.import_module("core.analysis.transparency")  # the module (core.transparency is the function)

CHECK_DELAY_S = 0.001
CHECK_WALL = {"wall_stiffness_Npm": 2000.0, "wall_damping_Nspm": 20.0}


def agreement(params):
    """(max |dB|, max |deg|, frequencies above the encoder's resolution, measurement)."""
    m = measure(params, "wall")
    tr = TR.transparency(params, m.frequencies_hz, "wall")
    assert tr.ok and not m.fault and not m.contact_lost
    above = m.counts >= 1.0
    ratio = m.Z_t[above] / tr.Z_t[above]
    return (float(np.max(np.abs(20 * np.log10(np.abs(ratio))))),
            float(np.max(np.abs(np.degrees(np.angle(ratio))))), int(np.sum(above)), m)


@pytest.mark.parametrize("delay_s", [0.0, CHECK_DELAY_S])
@pytest.mark.parametrize("arch", core.ARCHITECTURES)
def test_transmitted_impedance_matches_the_nonlinear_simulation(arch, delay_s):
    p = SimParams().replace(architecture=arch, delay_s=delay_s, **CHECK_WALL)
    db, deg, n_above, m = agreement(p)
    assert n_above >= 8 and m.frequencies_hz.min() <= 0.5 and m.frequencies_hz.max() >= 100.0
    assert db <= 1.0 and deg <= 5.0, (db, deg)


def test_the_delay_is_in_the_model():
    """The same loop with and without the channel's delay: the model must move with it
    (otherwise the delayed check above would pass by the delay not mattering)."""
    p0 = SimParams().replace(architecture="four-channel", **CHECK_WALL)
    f = [10.0, 35.0, 50.0]
    z0 = TR.transparency(p0, f, "wall").Z_t
    z1 = TR.transparency(p0.replace(delay_s=0.005), f, "wall").Z_t
    assert np.max(np.abs(20 * np.log10(np.abs(z1 / z0)))) > 3.0


def test_static_transparency_and_the_devices_mass_above_the_loop():
    """Every architecture transmits force and velocity statically (h12 = 1, h21 = -1 at
    0.5 Hz, within 2 %), and far above its bandwidth the operator pushes the master's
    mass alone: |h11| -> w m_master (within 10 % at 2 kHz)."""
    for arch in core.ARCHITECTURES:
        tr = TR.transparency(SimParams().replace(architecture=arch), [0.5, 2000.0], "free")
        assert abs(tr.H[0, 0, 1] - 1) < 0.02 and abs(tr.H[0, 1, 0] + 1) < 0.02, arch
        w = 2 * math.pi * 2000.0
        assert abs(abs(tr.H[1, 0, 0]) / (w * 0.3) - 1) < 0.1, (arch, tr.H[1, 0, 0])
        assert np.allclose(tr.Z_t, tr.H[:, 0, 0])  # free space: Z_t = h11


def test_hybrid_matrix_of_a_rigid_rod_and_llewellyn():
    """A rigid mass M between the ports: Y = [[1, -1], [1, -1]] / (jwM) gives H =
    [[jwM, 1], [-1, 0]] (lossless: eta = 1, the edge of absolute stability); a series
    damper R > 0 is passive (stable), a negative one is not."""
    w, M = 10.0, 0.6
    Y = np.array([[1, -1], [1, -1]]) / (1j * w * M)
    H = TR.hybrid_from_admittance(Y[None])[0]
    assert np.allclose(H, [[1j * w * M, 1], [-1, 0]])
    Hr = np.array([[[5.0 + 1j, 1], [-1, 0]], [[-5.0 + 1j, 1], [-1, 0]]])
    assert list(TR.absolutely_stable(Hr)) == [True, False]
    assert np.isclose(TR.llewellyn_eta(Hr)[0], 1.0)
    Ze = 7.0 + 3j
    assert np.isclose(TR.transmitted_impedance(H, Ze), 1j * w * M + Ze)  # a rod adds its mass


def test_load_is_an_external_force_the_rfob_sees():
    """PlantParams.load_N enters eq. (6) as part of f_e (against +x): a load of -1.5 N on
    the master is the constant operator's +1.5 N push, sample for sample, RFOB included;
    on the slave it is read by the slave's RFOB."""
    a = core.simulate("free", duration=0.2, operator="constant", constant_force_N=1.5)
    b = core.simulate("free", duration=0.2, operator="none", **{"master.load_N": -1.5})
    assert np.allclose(a.x_m, b.x_m, rtol=0, atol=1e-12) and np.allclose(a.f_m, b.f_m, rtol=0, atol=1e-9)
    assert np.ptp(a.x_m) > 1e-3 and a.f_m[-1] < -1.0  # it moved, and the RFOB felt the push
    s = core.simulate("free", duration=0.2, operator="none", **{"slave.load_N": 1.5})
    assert s.f_s[-1] > 1.0 and np.ptp(s.x_s) > 1e-3


def test_bad_input_is_refused_by_name():
    p = SimParams()
    with pytest.raises(ValueError, match=r"frequencies=.*\(0, 5000\) Hz"):
        TR.transparency(p, [0.0, 10.0])
    with pytest.raises(ValueError, match=r"frequencies="):
        TR.transparency(p, [6000.0])
    with pytest.raises(ValueError, match=r"environment='mud'"):
        TR.transparency(p, [1.0], "mud")
    with pytest.raises(ValueError, match=r"stiffness_Npm=-1"):
        TR.transparency(p, [1.0], ("wall", -1.0, 0.0))
    with pytest.raises(ValueError, match=r"load_N=nan"):
        p.replace(**{"slave.load_N": float("nan")})


def test_no_equilibrium_is_nan_not_a_number():
    """A constant load on a free device has no rest equilibrium: the linearisation says
    so and every cell is NaN."""
    tr = TR.transparency(SimParams().replace(**{"master.load_N": 1.0}), [1.0, 10.0], "free")
    assert not tr.ok and tr.residual > TR.MAX_RESIDUAL
    assert np.all(np.isnan(tr.Z_t)) and not np.any(tr.llewellyn)


def test_cli_writes_the_plots_and_numbers(tmp_path):
    import json

    from app.cli.main import main

    out = tmp_path / "tr"
    assert main(["transparency", "--architecture", "position-position", "--set", "delay_s=0.002",
                 "--points", "20", "--out", str(out)]) == 0
    d = json.loads((out / "transparency.json").read_text())
    assert d["architecture"] == "position-position" and d["delay_s"] == pytest.approx(0.002) and d["ok"]
    want = TR.transparency(SimParams().replace(architecture="position-position", delay_s=0.002),
                           TR.frequency_grid(0.5, 1000.0, 20), "wall")
    assert np.allclose(d["Z_t_db"], want.magnitude_db())
    assert (out / "transparency.png").stat().st_size > 10_000
    assert len((out / "transparency.csv").read_text().splitlines()) == 21
    assert main(["transparency", "--set", "w2=-1", "--out", str(out)]) == 2  # refused by its rule


@pytest.mark.slow  # nonlinear delay searches: about 40 s
def test_zwidth_linear_critical_delay_matches_the_simulation():
    """One Z-width point: the linear critical delay of the acceleration PD loop on the steel
    wall within a period of the nonlinear simulation's first unstable delay, and a
    force-position point unstable without delay in both."""
    from core.analysis import zwidth

    c = zwidth.check_points(points=((("acceleration", "PD", 1.0), 1e5), (("force-position", "PD", 1.0), 1e5)))
    a, fp = c
    assert a["verified"] and abs(a["linear_periods"] - a["nonlinear_unstable"]) <= 1.0
    assert fp["linear_delay_s"] == 0.0 and fp["nonlinear_unstable"] == 0


def test_the_committed_agreement_table_holds_the_tolerance_and_says_its_numbers():
    """results.md's agreement table (app.reports.transparency, run by yanksim reproduce):
    every architecture at 0 and 1 ms within 1 dB and 5 degrees at >= 8 frequencies above
    the encoder's resolution, and each row printed from those numbers."""
    import json
    from pathlib import Path

    from app.reports.transparency import markdown

    root = Path(__file__).resolve().parent.parent
    R = json.loads((root / "docs" / "results" / "results.json").read_text())["transparency"]
    rows = R["agreement"]
    assert {(r["architecture"], r["delay_s"]) for r in rows} == {
        (a, d) for a in core.ARCHITECTURES for d in (0.0, CHECK_DELAY_S)}
    md = markdown(R)
    for r in rows:
        assert r["n_above"] >= 8 and r["max_db"] <= 1.0 and r["max_deg"] <= 5.0, r["architecture"]
        assert (f"| {r['architecture']} | {1e3 * r['delay_s']:g} | {r['n_above']} of {len(r['counts'])} | "
                f"{r['max_db']:.2f} | {r['max_deg']:.2f} |") in md
    assert md in (root / "docs" / "results" / "results.md").read_text()


def test_root_counts_share_the_circle_and_give_the_numbers_a_fresh_loop_gives():
    """unstable_roots keeps G on its base circle per loop (core.analysis.delay_analysis
    BrokenLoop.circle_gain) and mirrors its lower half from the upper: counts at several
    delays of one loop equal those of a loop that never counted before, and the winding
    of det(I - z^-d G) on the whole circle solved point by point; a loop whose matrices
    changed is not served the old G."""
    import dataclasses

    from core.analysis import delay_analysis as da
    from core.analysis import zwidth

    p, sc = zwidth.point_setup(SimParams(), "acceleration", "PD", 1.0, 1e5, 20.0)
    loop = da.broken_loop(p, sc, settle_s=5 * p.T_s)
    delays = (0, 40, 60)
    shared = [da.unstable_roots(loop, d) for d in delays]
    assert len(loop._circles) == 1  # one base circle served all three delays
    assert shared == [da.unstable_roots(dataclasses.replace(loop), d) for d in delays]
    assert shared[0] == (0, True) and shared[2][0] > 0
    # the whole circle point by point, dense where the drift mode sits near z = 1
    th = np.union1d(np.linspace(-math.pi, math.pi, 8193), np.linspace(-0.02, 0.02, 4001))
    z = (1.0 + 1e-10) * np.exp(1j * th)
    G = loop.gain_z(z)
    P = int(np.sum(np.abs(np.linalg.eigvals(loop.A)) > abs(z[0])))
    for d, (n, ok) in zip(delays, shared, strict=True):
        f = np.linalg.det(np.eye(8)[None] - (z ** -d)[:, None, None] * G)
        step = np.angle(np.append(f[1:], f[0]) / f)
        assert ok and np.max(np.abs(step)) < math.pi / 4  # that sampling resolves f
        assert n == P - round(np.sum(step) / (2 * math.pi))
    loop.B = 3.0 * loop.B  # another loop gain: counted anew, not from the kept G
    assert da.unstable_roots(loop, 0) == da.unstable_roots(dataclasses.replace(loop), 0)
    assert len(loop._circles) == 2
