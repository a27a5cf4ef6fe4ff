"""The nonlinear stability verdicts of core.analysis.delay_analysis (issue 20, items 2-3): the
classifier on synthetic signals, the two rows the old slope-sign classifier got wrong,
an independent closed loop with explicit delay registers against the linear critical
delay, and the wave-variable runs taken to steady state."""

import math

import numpy as np
import pytest

from core.analysis import delay_analysis as DA

T = 1e-4


def _signal(kind: str, seconds: float = 20.0, noise: float = 0.27, seed: int = 1):
    t = np.arange(int(seconds / T)) * T
    rng = np.random.default_rng(seed)
    env = {"decays": 5.0 * np.exp(-0.5 * t), "slow": 5.0 * np.exp(-0.05 * t), "steady": 5.0 + 0 * t,
           "grows": 0.1 * np.exp(0.3 * t)}[kind]
    return env * np.sin(2 * math.pi * 5.0 * t) + noise * rng.uniform(-1, 1, len(t))


CASES = [("decays", "decays", True), ("slow", "decays", False), ("steady", "limit cycle", True),
         ("grows", "grows", False)]


@pytest.mark.parametrize("kind, outcome, settled", CASES)
def test_the_classifier_tells_decay_from_a_limit_cycle_from_growth(kind, outcome, settled):
    c = DA.classify(_signal(kind), T, noise_N=0.27)
    assert c["outcome"] == outcome and c["settled"] == settled, c
    if kind == "steady":
        assert abs(c["amplitude_N"] - 5.0) < 0.5
    if kind == "slow":  # the rate it reports is the envelope's (noise taken off)
        assert -0.08 < c["rate_1ps"] < -0.03


@pytest.fixture(scope="module")
def base():
    return DA._default_params()


def test_four_channel_on_the_wall_at_15_ms_is_a_limit_cycle_on_the_slave_force_limit(base):
    """The old classifier called it stable (nonlinear 27.5 ms): the kernel settles into a
    steady ~5.3 N oscillation with the slave at its force limit part of the time."""
    p = base.replace(architecture="four-channel", force_control="PD", passivity="off")
    S0 = DA.settled(p, "wall")
    noise = DA.noise_floor(p, "wall", S0)
    v = DA.tapped_run(p, "wall", S0, 150, noise, loop=DA.broken_loop(p, "wall"))
    assert v.outcome == "limit cycle" and not v.stable, v
    assert v.amplitude_N > 10 * noise
    assert 0.1 < v.fractions["saturation_s"] < 0.5 and v.fractions["contact_loss"] == 0.0


def test_hand_pressed_spring_with_p_force_control_at_100_ms_decays(base):
    """Linearised: stable for every delay (peak loop gain 0.99), a ~10 s mode at 100 ms;
    the old 3.5 s run called it unstable. Run for that mode's time constants, it decays."""
    p = base.replace(architecture="acceleration", force_control="P", passivity="off")
    loop = DA.broken_loop(p, "spring")
    mode = DA.slowest_mode(loop, 1000)
    assert 5.0 < mode.tau_s < 30.0, mode
    S0 = DA.settled(p, "spring")
    v = DA.tapped_run(p, "spring", S0, 1000, DA.noise_floor(p, "spring", S0), loop=loop)
    assert v.outcome == "decays" and v.run_s >= 40.0, v


def _explicit_closed_loop(A, B, C, D, d):
    """x[k+1] = A x[k] + B r[k], s[k] = C x[k] + D r[k], r[k] = s[k - d]: the state
    [x, s[k-1], ..., s[k-d]] and its matrix, written here from scratch."""
    n, m = A.shape[0], B.shape[1]
    size = [n] + [m] * d
    blocks = [[np.zeros((size[i], size[j])) for j in range(d + 1)] for i in range(d + 1)]
    blocks[0][0] = A
    blocks[0][d] = B          # the oldest register is what arrives now
    blocks[1][0] = C          # the newest register: what is sent now
    blocks[1][d] = D
    for i in range(2, d + 1):
        blocks[i][i - 1] = np.eye(m)  # every register moves one period older
    return np.block(blocks)


@pytest.mark.parametrize("arch, d_expect", [("acceleration", 47),
                                             pytest.param("four-channel", 73, marks=pytest.mark.slow)])
def test_linear_critical_delay_agrees_with_an_explicit_delay_line(base, arch, d_expect):
    """The kernel's period Jacobian with the channel broken, closed through d explicit
    shift registers: its spectral radius crosses 1 between d_int - 1 and d_int of
    linear_critical_delay (which solves det(I - z^-d G(z)) = 0 instead). Four-channel's
    loop has its eigenvalues of G in +-mu pairs, which the crossing search once missed
    (it gave 358 periods)."""
    p = base.replace(architecture=arch, force_control="PD", passivity="off")
    loop = DA.broken_loop(p, "wall")
    cd = DA.linear_critical_delay(loop)
    assert cd.d_int == d_expect and cd.d_int - 1 < cd.d_real <= cd.d_int
    rho = [np.max(np.abs(np.linalg.eigvals(_explicit_closed_loop(loop.A, loop.B, loop.C, loop.D, d))))
           for d in (cd.d_int - 1, cd.d_int)]
    assert rho[0] < 1.0 < rho[1], rho
    # and the slowest mode the verdicts size their runs on is that loop's
    mode = DA.slowest_mode(loop, 30, n_max=0)  # by root counts, not by eigenvalues
    lam = np.linalg.eigvals(_explicit_closed_loop(loop.A, loop.B, loop.C, loop.D, 30))
    sigma = math.log(np.max(np.abs(lam))) / loop.T
    assert abs(mode.sigma_1ps - sigma) < 0.15 * abs(sigma) + 0.01, (mode, sigma)


def test_wave_variables_at_500_ms_on_the_wall_end_on_the_master_end_stop():
    """The 500 ms wall drift (about 120 mm) is the master on its end stop: the waves in
    flight alone would part the devices by F/k_c + D F/b, more than the travel allows."""
    (w,) = DA.wave_sweep(delays=(0.5,), scenarios=("wall",))
    assert w["settled"] and not w["fault"] and w["min_wave_energy_J"] >= -1e-12
    assert w["end_stop"] == "master"
    assert w["predicted_drift_m"] > w["drift_m"] + 0.02
    (w0,) = DA.wave_sweep(delays=(0.1,), scenarios=("wall",))
    assert w0["settled"] and w0["end_stop"] == ""
    assert abs(w0["drift_m"] - w0["predicted_drift_m"]) < 0.02 * w0["predicted_drift_m"]


def _row(arch, sc, lin, nl_s, nl_u, vu, vs):
    return {"architecture": arch, "force_control": "PD", "scenario": sc, "linear_d_int": lin,
            "linear_s": lin * T,
            "linear_d_real": lin - 0.5, "peak_gain": 0.9 if lin < 0 else 1.2, "nonlinear_stable": nl_s,
            "nonlinear_unstable": nl_u, "nonlinear_s": nl_u * T, "max_delay_s": 0.55, "T_s": T,
            "verdict_unstable": vu, "verdict_stable": vs, "verdict_at_linear": None}


def _v(d, outcome, amp, fr, settled=True, text=None):
    return {"d": d, "outcome": outcome, "amplitude_N": amp, "settled": settled, "fractions": fr,
            "text": text or f"{outcome}, amplitude {amp:.2g} N"}


def test_the_report_names_the_nonlinearity_and_says_what_a_user_sees():
    from app.reports.delay import disagreements, user_sees

    sat = {"saturation_s": 0.23, "saturation_m": 0.0, "contact_loss": 0.0, "end_stop": 0.0}
    none = dict.fromkeys(sat, 0.0)
    rows = [_row("four-channel", "wall", 73, 50, 51, _v(51, "limit cycle", 5.4, sat),
                 _v(50, "decays", 0.1, none)),
            _row("acceleration", "spring", -1, 5500, -1, None,
                 _v(5500, "decays", 0.4, none, settled=False, text="decays (marginal, did not settle)"))]
    para = " ".join(disagreements(rows))
    assert "four-channel PD on the wall: linearised 7.3 ms, simulated 5.1 ms" in para
    assert "the slave's actuator saturation (23 % of the samples)" in para
    assert "acceleration PD on the spring" not in para  # both say stable for every delay
    seen = user_sees(rows)
    assert "four-channel PD on the wall: 5.4 N from 5.1 ms" in seen
    assert "acceleration PD on the spring still decays (marginal, did not settle)" in seen
