"""The panel's logic without a browser: number parsing and formatting, the filter rule
that names the changed gain, the chart ranges and window, strike scoring against
closed-form signals, the CSV export, the experiments' verdicts read from results.json."""

from __future__ import annotations

import io
import json
import math
import time
import types

import numpy as np
import pytest

import core
from app.gui import charts, experiments, inputs, panel, scene
from core.analysis import strikes
from core.paper import experiment1 as e1


@pytest.mark.parametrize("text,value", [("1e4", 1e4), ("2.5E-3", 2.5e-3), ("-0.5", -0.5), (" 3000 ", 3000.0),
                                        (".5", 0.5), ("+7", 7.0), ("1.e2", 100.0)])
def test_numbers_parse_the_way_a_scientist_types_them(text, value):
    assert inputs.parse_number("y1", text) == value


@pytest.mark.parametrize("text,why", [("1,5", "decimal point as '.' (1.5)"), ("abc", "not a number"),
                                      ("", "not a number"), ("1e400", "finite"), ("nan", "not a number"),
                                      ("1e4x", "not a number")])
def test_what_is_not_a_number_is_refused_with_the_field_and_the_text(text, why):
    with pytest.raises(ValueError, match=r"^y1 = ") as e:
        inputs.parse_number("y1", text)
    assert repr(text.strip()) in str(e.value) and why in str(e.value)


@pytest.mark.parametrize("v", [1e5, 5e-4, 2e-6, 3000.0, 0.35, 10 ** -3.25, 1.0 / 3.0, -0.5, 1e-300,
                               123456789.0])
def test_a_formatted_value_parses_back_to_exactly_that_value(v):
    assert inputs.parse_number("x", inputs.format_number(v)) == v


def test_formatting_is_short_and_log_labels_read_in_their_unit():
    assert inputs.format_number(1e5) == "100000" and inputs.format_number(2e-6) == "2e-6"
    assert inputs.format_number(5e-4) == "0.0005" and inputs.format_number(1e7) == "1e7"
    assert inputs.format_sci(1e5, "N/m") == "1.0e5 N/m" and inputs.format_sci(31622.8, "N/m") == "3.2e4 N/m"
    assert inputs.format_sci(9.96e4, "N/m") == "1.0e5 N/m"
    assert inputs.snap3(10 ** -3.25) == 0.000562


def test_the_filter_rule_names_the_gain_that_was_changed():
    f = core.FilterParams()  # Table I: alpha, beta = 5e-4, gamma = 2e-6
    lo = f.gamma * (2 - f.alpha) / (4 * f.alpha)  # eq. 42 solved for beta
    with pytest.raises(ValueError, match=r"^beta = 1e-6 refused: .* needs beta > ") as e:
        inputs.filter_rule("beta", 1e-6, f)
    assert f"{lo:.6g}" in str(e.value)
    inputs.filter_rule("beta", lo * 1.01, f)  # just inside: accepted by the rule ...
    core.FilterParams(alpha=f.alpha, beta=lo * 1.01, gamma=f.gamma)  # ... and by core
    with pytest.raises(ValueError):
        core.FilterParams(alpha=f.alpha, beta=lo * 0.99, gamma=f.gamma)  # core agrees at the bound
    with pytest.raises(ValueError, match=r"^gamma = 1 refused: .*eq. 42 needs 0 < gamma < "):
        inputs.filter_rule("gamma", 1.0, f)
    with pytest.raises(ValueError, match=r"^alpha = 2.5 refused"):
        inputs.filter_rule("alpha", 2.5, f)
    lo_a = 2 * f.gamma / (4 * f.beta + f.gamma)
    inputs.filter_rule("alpha", lo_a * 1.01, f)
    core.FilterParams(alpha=lo_a * 1.01, beta=f.beta, gamma=f.gamma)


def test_the_chart_window_follows_wall_time():
    assert charts.window_s(1.0) == 4.0 and charts.window_s(0.05) == pytest.approx(0.2)
    assert charts.window_s(0.01) == charts.MIN_WINDOW_S


def test_a_chart_range_never_zooms_below_its_minimum_span_and_holds_still():
    lo, hi = charts.y_range(5.4990, 5.4995, 1.0, None)  # an encoder count of noise at 5.5 mm
    assert hi - lo >= 1.0 and lo < 5.499 and hi > 5.4995
    assert charts.y_range(5.3, 5.7, 1.0, (lo, hi)) == (lo, hi)  # inside: kept
    lo2, hi2 = charts.y_range(0.0, 40.0, 1.0, (lo, hi))  # an impact: widened
    assert lo2 <= 0.0 and hi2 >= 40.0


def _ringing(t0=0.1, f_final=5.8, amp=30.0, zeta=0.1, wn=2 * math.pi * 40, T=1e-4, dur=0.6):
    t = np.arange(0, dur, T)
    tau = t - t0
    wd = wn * math.sqrt(1 - zeta ** 2)
    f = np.where(tau >= 0, f_final + amp * np.exp(-zeta * wn * tau) * np.sin(wd * tau + 1e-3), 0.0)
    return t, np.maximum(f, 0.0), wn, zeta, wd


def test_strike_scores_match_a_damped_oscillation_in_closed_form():
    t, f, wn, zeta, wd = _ringing(f_final=30.0, amp=25.0)
    s = strikes.score_strike(t, f, np.linspace(0, 1e-3, len(t)), 0.1, 0.6)
    assert s.peak_N == pytest.approx(30.0 + 25.0 * math.exp(-zeta * wn * (math.pi / 2) / wd), rel=0.02)
    # the envelope 25 e^(-zeta wn tau) falls below 5 % of the 30 N step at tau = ln(25/1.5)/(zeta wn)
    bound = math.log(25.0 / 1.5) / (zeta * wn)
    assert bound - 1.0 / (wd / (2 * math.pi)) < s.settling_s <= bound + 1e-3
    # full swings beyond the band: one per period until the envelope is inside it
    assert abs(s.oscillations - round(bound * wd / (2 * math.pi))) <= 1
    assert s.depth_gain_m == pytest.approx(1e-3 * (0.6 - 0.1) / 0.6, rel=0.01)


def test_strike_onsets_merge_bounces_and_split_strikes():
    t = np.arange(0, 1.0, 1e-4)
    f = np.zeros_like(t)
    for a, b in ((0.1, 0.11), (0.13, 0.14), (0.5, 0.52)):  # a bounce 20 ms later, then a strike
        f[(t >= a) & (t < b)] = 10.0
    on = strikes.strike_onsets(t, f)
    assert np.allclose(on, [0.1, 0.5], atol=2e-4)
    assert len(strikes.strike_onsets(t[t >= 0.12], f[t >= 0.12], before=0.1099)) == 1  # 0.13 is a bounce


def _view(compare=False):
    p = core.SimParams()
    return types.SimpleNamespace(force_control="PD", scenario=core.SCENARIOS["wall"], operator="robot",
                                 t=1.234, params=p, compare=compare)


def test_the_csv_export_has_the_run_parameters_units_and_twin_and_no_tiny_numbers():
    n = len(core.CHANNELS)
    main = np.ones((n, 5)) * 0.25
    main[3, 2] = 3.5e-46
    main[4, 1] = -1e-320
    twin = np.full((n, 3), 2.0)
    text = panel.csv_text(main, twin, _view(True))
    lines = text.splitlines()
    assert lines[0] == '# yanksim export, read it with pandas.read_csv(path, comment="#"): ' \
                       'the lines starting with # describe the run'
    assert lines[1].startswith("# scenario wall, force control PD, twin in P")
    assert "controller.y1=" in lines[2] and "environment.wall_stiffness_Npm=100000.0" in lines[2]
    for c in core.CHANNELS:
        assert f"{c}: {core.CHANNEL_DOC[c]}" in lines[3]
    header = lines[4].split(",")
    assert header == list(core.CHANNELS) + [f"twin_{c}" for c in core.CHANNELS]
    assert list(_export_rows(text).columns) == header
    rows = [r.split(",") for r in lines[5:]]
    assert len(rows) == 5 and rows[2][3] == "0" and rows[1][4] in ("0", "-0")
    assert rows[0][n] == "" and rows[2][n] == "2" and rows[4][0] == "0.25"
    assert "e-46" not in text and "e-320" not in text
    assert panel.csv_name(_view()).startswith("yanksim_wall_PD_") and panel.csv_name(_view()).endswith(".csv")


def test_every_experiment_verdict_is_formatted_from_results_json(tmp_path):
    r = experiments.load_results()
    assert r, "docs/results/results.json is part of the repository"
    robot = r["exp1"]["operators"]["robot"]
    ex1 = experiments.verdict_text(experiments.PRESETS[0], r)
    assert f"P {robot['P']['settling_5pct_s']['median']:.3g} s" in ex1
    assert f"PD {robot['PD']['settling_5pct_s']['median']:.3g} s" in ex1
    faster = next(p for p in experiments.PRESETS if p.title.startswith("PD settles faster"))
    reg = next(g for g in r["contact"]["regions"] if g["scale"] == 3.0 and g["k_lo"] <= 1000 <= g["k_hi"])
    assert reg["verdict"] == "PD faster"
    assert f"{reg['ratio_min']:.2f}-{reg['ratio_max']:.2f}" in experiments.verdict_text(faster, r)
    unstable = next(p for p in experiments.PRESETS if p.title.startswith("PD unstable"))
    assert "PD unstable" in experiments.verdict_text(unstable, r)
    for p in experiments.PRESETS:  # a missing number says how to get it
        assert experiments.MISSING in experiments.verdict_text(p, {})
        experiments.preset_params(p)  # every preset is valid for core
    bad = tmp_path / "results.json"
    bad.write_text(json.dumps({"exp1": {}}))
    assert experiments.load_results(bad) == {"exp1": {}} and experiments.load_results(tmp_path / "no") == {}


def test_the_window_experiment_sets_up_the_soft_link_near_the_robots_limit_and_says_what_it_shows():
    # issue 20 item 6: a guided experiment of its own, set up in-process through the same
    # command path the panel's button uses
    from app.live.runner import Runner

    preset = next(p for p in experiments.PRESETS if p.title.startswith("Experiment 1's window"))
    runner = Runner(clock=lambda: 100.0)  # not started: commands apply on this thread
    experiments.apply_preset(runner, preset)
    v = runner.view
    o = v.params.operator
    assert (o.robot_link_stiffness_Npm, o.robot_link_damping_Nspm, o.robot_force_gain) == (1e4, 5.5, 2.3)
    assert v.scenario.name == "wall" and v.operator == "robot" and v.compare and v.force_control == "PD"
    assert v.speed == preset.speed and not v.paused
    # the gain it sets lies past the closed-form limit it quotes, inside the window the map shows
    lim = e1.robot_gain_limit(v.params)
    assert f"K_f = {lim:.3g}" in preset.look_for and 1.0 < o.robot_force_gain / lim < 1.6
    # its verdict comes from the operator table's row for these parameters
    m = e1.OPERATOR_MODELS[experiments.WINDOW_MODEL]
    assert m.params == preset.params
    row = {"P": {"settling_5pct_s": {"median": 0.68}, "overshoot_x_m_pct": {"median": 20.0}},
           "PD": {"settling_5pct_s": {"median": 0.41}, "overshoot_x_m_pct": {"median": 27.0}}}
    q = "force settling time {}, median over wall shifts [s]"
    fake = {"exp1": {"operators": {experiments.WINDOW_MODEL: row}, "soft_link": {"gain_limit": lim}},
            "main_table": [{"quantity": q.format(m), "paper": v} for m, v in (("P", 0.76), ("PD", 0.33))]}
    text = experiments.verdict_text(preset, fake)
    assert "P 0.68 s, PD 0.41 s" in text and "t_P / t_PD = 1.66" in text
    assert "PD settles faster" in text and "PD overshoots more" in text


def test_the_camera_backs_off_on_a_narrow_canvas():
    pos1, look = scene.camera_pose(1.0)
    pos_n, _ = scene.camera_pose(0.4)
    d1 = np.linalg.norm(np.subtract(pos1, look))
    dn = np.linalg.norm(np.subtract(pos_n, look))
    assert dn == pytest.approx(d1 * scene.FIT_ASPECT / 0.4)


def test_the_wall_looks_like_what_its_stiffness_is():
    assert scene.wall_look(10.0)[2] == "foam" and scene.wall_look(1e5)[2] == "steel"
    assert scene.wall_look(10.0)[0] != scene.wall_look(1e5)[0] and scene.wall_look(10.0)[1] < 1.0


def test_the_spring_is_drawn_compressing():
    a = scene.spring_points(0.3, 0.8, 0.0, 0.0)
    b = scene.spring_points(0.5, 0.8, 0.0, 0.0)
    assert a[:, :, 0].min() == pytest.approx(0.3) and b[:, :, 0].min() == pytest.approx(0.5)
    assert len(a) == len(b)  # the same turns in less length


def test_the_hammering_hand_drives_the_nail_home_in_several_but_at_most_ten_mouse_like_swings():
    """The 'Hammer the nail yourself' hand, swung as a mouse sends it: the target
    updated at 20 Hz along a raised cosine 0 -> peak -> 0 (the live app smooths it by
    hand_target_tau_s). The wood (issue 23 item 6: R0 = 60 N, R1 = 5000 N/m) takes
    several strikes even from a fast swing, and a typical one drives it home within ten;
    the soft hand of 0.1 (200 N/m limited to 20 N) stalls (< 5 mm after 10). (With the
    old wood, 20 N + 2000 N/m, one fast swing drove the nail home in one strike; the old
    0.8 s swing of this test no longer reaches R0 and is left out.)"""
    def strikes_home(changes: dict, most: int = 14, peak_m: float = 0.08, updates: int = 8):
        p = core.SimParams().replace(**changes)
        sim = core.Simulation(p, "nail")
        sim.set_operator("hand")
        n = int(round(0.05 / p.T_s))
        gains = []
        for k in range(1, most + 1):
            d0 = sim.nail_depth
            for j in range(updates):
                sim.set_operator_target(0.5 * peak_m * (1 - math.cos(2 * math.pi * j / updates)))
                sim.step(n)
            gains.append(sim.nail_depth - d0)
            if sim.nail_depth >= p.environment.nail_length_m - 1e-9:
                return k, sim.nail_depth, gains
        return most + 1, sim.nail_depth, gains

    k, depth, _ = strikes_home({})  # 80 mm in 0.4 s
    assert 3 <= k <= 10, (k, depth)
    k, depth, gains = strikes_home({}, peak_m=0.1, updates=6)  # 100 mm in 0.3 s: a fast one
    assert k >= 3 and max(gains) < 0.6 * core.SimParams().environment.nail_length_m, (k, gains)
    k0, depth0, _ = strikes_home(core.physics.operators.SOFT_HAND, most=10)
    assert k0 > 10 and depth0 < 5e-3, (k0, depth0)


def test_the_status_says_when_a_motor_sits_at_its_force_limit():
    """The default hand pressing the spring scenario's 20 mm asks more than the 10 N
    motors give: the status names both; the soft hand's 3 N press names neither."""
    notes = []
    for kw in ({}, core.physics.operators.SOFT_HAND):
        sim = core.Simulation(core.SimParams().replace(**kw), "spring")
        sim.step(20_000)
        notes.append(panel.saturation_note(sim.state, sim.params))
    assert notes[0] == "  \n**motor at its force limit:** master 10 N, slave 10 N" and notes[1] == ""


def _export_rows(text: str):
    import pandas

    return pandas.read_csv(io.StringIO(text), comment="#")


def test_the_export_reads_main_and_twin_at_the_same_steps_while_the_runner_runs():
    """Issue 23 item 2: a 10 s export (three pieces of COPY_PIECE) copied while the
    runner runs in real time: twin_t == t in every row the twin has, and pandas reads the
    file with comment="#" as its first line says. (Copying the main run and the twin in
    two separate copies shifted the twin by the runner's progress between them.)"""
    from app.live.runner import Runner

    r = Runner(scenario="wall")
    r.start()
    try:
        r.set_compare(True)
        r.set_run(speed=1.0)
        time.sleep(0.3)
        r.single_step(1)  # paused, then stepped: fill the rings fast instead of waiting 10 s
        r.set_run(paused=False)
        deadline = time.monotonic() + 30
        while r.view.t < 10.5 and time.monotonic() < deadline:
            r.single_step(r._pair.chunk_cap)
        r.set_run(paused=False)
        main, twin = panel.export_samples(r, 10.0, True)
        text = panel.csv_text(main, twin, r.view)
    finally:
        r.stop()
    first = text.splitlines()[0]
    assert first.startswith("# yanksim export, read it with pandas.read_csv(path, comment=\"#\")"), first
    df = _export_rows(text)
    assert len(df) == main.shape[1] >= 100_000 - 2
    have = df["twin_t"].notna().to_numpy()
    assert have.sum() > 0.9 * len(df)
    t, tt = df["t"].to_numpy(), df["twin_t"].to_numpy()
    bad = np.nonzero(have & (t != tt))[0]
    assert not len(bad), (len(bad), t[bad[:3]], tt[bad[:3]])


def test_the_pd_unstable_preset_says_what_the_sim_does_a_sustained_oscillation():
    """Issue 23 item 5: the preset promised a divergence-guard reset that never comes.
    The PD run rings at a steady size (the slave's motor at its limit), without a fault;
    P settles; the text says so."""
    p = next(x for x in experiments.PRESETS if x.title.startswith("PD unstable"))
    assert "sustained oscillation" in p.look_for and "guard never trips" in p.look_for
    assert "until the divergence guard resets" not in p.look_for
    ptp = {}
    for mode in ("P", "PD"):
        r = core.simulate("wall", mode, duration=4.0, params=experiments.preset_params(p),
                          operator="constant")
        assert r.fault == "", (mode, r.fault)
        ptp[mode] = [float(np.ptp(r.f_s[(r.t >= a) & (r.t < a + 1)])) for a in (1.0, 3.0)]
    assert ptp["P"][1] < 0.1, ptp
    early, late = ptp["PD"]
    assert late > 1.0 and late > 0.8 * early, ptp  # neither dying out nor growing into a fault


def _score(peak, settle, depth=1e-3):
    return strikes.StrikeScore(peak, settle, 1, depth)


def test_the_scoreboard_keeps_every_strike_per_mode_never_prints_nan_and_says_who_won():
    """Issue 23 items 4, 6, 9: every strike is kept per mode (a small bounce does not hide
    the strikes before it), no cell reads "nan", the settling row carries the one name the
    verdicts use, and one plain line says which mode settled faster and struck softer."""
    from app.gui import impact

    pd = [_score(120.0, 0.08), _score(118.0, math.nan), _score(3.0, 0.01, 0.0)]  # the last: a bounce
    p = [_score(200.0, 0.15), _score(190.0, 0.12), _score(4.0, 0.02, 0.0)]
    history = [(0.5 * k, {"PD": a, "P": b}) for k, (a, b) in enumerate(zip(pd, p, strict=True))]
    text = impact.board_text({"PD": pd, "P": p}, history, "PD", nail=True)
    assert "nan" not in text.lower()
    assert f"median {strikes.SETTLING_NAME} [ms]" in text and "(2 of 3 settled)" in text
    assert "strike 1 (t = 0.00 s)" in text and "strike 3 (t = 1.00 s)" in text  # all strikes listed
    assert "| nail depth gained [mm] | 2.00 | 2.00 |" in text
    line = impact.verdict_line({"PD": pd, "P": p}, "PD")
    assert line == ("**In short:** PD settled faster (median force settling 45 ms against 120 ms); "
                    "PD struck softer (median peak f_env 118 N against 190 N).")
    assert line in text
    none = impact.board_text({"PD": [_score(math.nan, math.nan, math.nan)]}, [], "PD", nail=True)
    assert "nan" not in none.lower() and "n/a" in none
    # the verdicts name the same settling
    r = experiments.load_results()
    assert strikes.SETTLING_NAME in experiments.verdict_text(experiments.PRESETS[0], r)
    assert "f_s" in strikes.SETTLING_DEF and "results.md" in strikes.SETTLING_DEF


def test_the_force_settling_follows_results_md_on_a_step_and_on_a_bounce():
    t = np.arange(0, 0.5, 1e-4)
    step = 10.0 * (1 - np.exp(-t / 0.02) * np.cos(2 * np.pi * 30 * t))  # 0 -> 10 N, decaying ring
    ts = strikes.force_settling(t, step, 0.0)
    env = 10.0 * np.exp(-t / 0.02)  # |ring| inside 5 % of the 10 N step once e^(-t/0.02) < 0.05
    assert ts == pytest.approx(0.02 * math.log(20), abs=0.02) and ts <= 0.02 * math.log(20) + 1e-3
    assert np.all(np.abs(step[t > ts] - 10.0) <= 0.5 + 1e-9) and env[-1] < 0.5
    bounce = 10.0 * np.exp(-t / 0.01) * np.sin(2 * np.pi * 20 * t)  # back to 0: against its largest swing
    assert 0.0 < strikes.force_settling(t, bounce, 0.0) < 0.1


def test_the_twin_impact_curve_is_not_drawn_where_the_twin_has_no_samples_and_a_restart_clears():
    """Issue 23 item 4: the twin struck 100 ms after the main run, so 60 ms after its
    onset its samples end; the curve must stop there (NaN, not drawn), not drop to 0 (a
    contact lost that never was). A restart blanks the chart, the title and the board."""
    import contextlib

    from app.gui import impact

    T, now = 1e-4, 1.16
    t = np.arange(0.0, now + T / 2, T)

    def hit(t0):
        f = np.where(t >= t0, 5.0 + 40.0 * np.exp(-(t - t0) / 0.01), 0.0)
        return np.vstack([t, f, np.where(t >= t0, 1e-4, 0.0), f])
    runs = {False: hit(1.0), True: hit(1.1)}
    view = types.SimpleNamespace(t=now, compare=True, force_control="PD",
                                 scenario=types.SimpleNamespace(name="nail", environment="nail"))

    def samples(seconds, twin=False, channels=None):
        d = runs[twin]
        return d[:, d[0] > now - seconds]
    runner = types.SimpleNamespace(view=view, samples=samples)

    class Gui:
        def add_markdown(self, text, order=None):
            return types.SimpleNamespace(content=text)

        def add_uplot(self, data, series, **kw):
            return types.SimpleNamespace(data=data)

    iv = impact.ImpactView(Gui(), contextlib.nullcontext(), runner)
    iv.frame(runs[False][0], runs[False][1])
    x, y, yt = iv.chart.data
    assert x[0] == pytest.approx(-20.0, abs=0.15) and x[-1] == pytest.approx(150.0, abs=0.15)
    have = np.isfinite(yt)
    assert have.any() and np.nanmax(yt) > 40.0
    assert x[have].max() == pytest.approx(60.0, abs=0.2)  # the twin's samples end 60 ms after its onset
    assert np.all(~have[x > 60.2])  # ... and nothing is drawn after (no 0 N tail)
    assert np.all(yt[have & (x < 0)] == 0.0)  # before its onset: no contact, drawn as 0
    assert "strike 1" in iv.md_title.content
    view.t = 0.01  # the run restarted
    iv.frame(np.array([0.005, 0.01]), np.zeros(2))
    assert iv.md_title.content == impact.WAITING and iv.board.content == "" and iv.strikes == 0
    assert not np.isfinite(iv.chart.data[1]).any()
