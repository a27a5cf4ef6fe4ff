"""The delay section of `yanksim reproduce` (app.reports.delay), from the full run."""

import re

import pytest


@pytest.fixture(scope="module")
def delay(reproduction):
    out, R, md = reproduction
    return R["delay"], md, out


def test_section_writes_its_figure_and_the_critical_delay_table(delay):
    res, md, out = delay
    assert (out / res["png"]).stat().st_size > 10_000
    assert ("| architecture | force control | contact | linear [ms] | nonlinear [ms] | verdict, first "
            "unstable delay | verdict, last stable delay | saturation s / m, contact lost, end stop [%] "
            "| verified |") in md
    rows = res["critical_delays"]
    assert {(r["architecture"], r["scenario"]) for r in rows} >= {("acceleration", "wall"),
                                                                  ("force-position", "spring")}
    assert all(r["verified"] for r in rows)


def test_numbers_in_the_markdown_come_from_the_results(delay):
    res, md, _ = delay
    wall = next(r for r in res["critical_delays"]
                if r["architecture"] == "acceleration" and r["scenario"] == "wall")
    line = next(ln for ln in md.splitlines() if ln.startswith("| acceleration | PD | wall |"))
    assert f"{1e3 * wall['linear_s']:.1f} ({wall['linear_d_real']:.2f} periods" in line
    nl = wall["nonlinear_stable"], wall["nonlinear_unstable"]
    assert f"{1e3 * wall['nonlinear_s']:.1f} ({nl[0]}/{nl[1]})" in line
    tdpa = res["tdpa"]["figures"]["tdpa"]
    assert f"over the last second the force tracking error is {tdpa['force_error_pct']:.0f} %" in md
    n_wave = len(re.findall(r"^\| (spring|wall) \| \d+ \|", md, flags=re.M))
    assert n_wave == len(res["wave"])


def test_the_reported_results_say_what_the_issue_asks(delay):
    res, _, _ = delay
    f = res["tdpa"]["figures"]
    assert f["off"]["std_f_s_N"] > 2.0 > 0.3 > f["tdpa"]["std_f_s_N"]  # unstable plain, held by TDPA
    for k in ("tdpa", "tdpa, strong motors"):  # issue 20: dissipated, never held
        assert f[k]["min_channel_energy_J"] >= -1e-12 and f[k]["below_zero_pct"] <= 5.0
        assert f[k]["slave_at_limit_pct"] <= 5.0 and f[k]["force_error_pct"] < 25.0
    assert f["tdpa"]["force_error_N"] > f["no delay"]["force_error_N"]  # the price, reported
    assert all(w["min_wave_energy_J"] >= -1e-12 and not w["fault"] for w in res["wave"])
    four = next(r for r in res["critical_delays"]
                if r["architecture"] == "four-channel" and r["scenario"] == "wall")
    assert four["verdict_unstable"]["outcome"] == "limit cycle"  # a limit cycle is not stable
    assert abs(four["nonlinear_unstable"] - four["linear_d_int"]) <= 3


def test_every_row_where_linear_and_nonlinear_disagree_is_named(delay):
    from app.reports.delay import _disagree

    res, md, _ = delay
    rows = res["critical_delays"]
    bad = [r for r in rows if _disagree(r)]
    para = next((ln for ln in md.splitlines() if ln.startswith("**Where the two disagree**")), "")
    for r in rows:
        name = f"{r['architecture']} {r['force_control']} on the {r['scenario']}:"
        assert (name in para) == (r in bad), name
    assert _disagree({"linear_d_int": -1, "nonlinear_unstable": 900})  # none vs found
    assert not _disagree({"linear_d_int": 46, "nonlinear_unstable": 47})
    assert _disagree({"linear_d_int": 72, "nonlinear_unstable": 275})
