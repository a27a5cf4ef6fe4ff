"""The whole `yanksim reproduce`, as a fresh clone runs it: every promised number is a
number, the maps are those committed in docs/results, and every text that quotes them
(results.md, the README's Results block, the GUI hint) is generated from the data."""

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from app.gui import experiments
from app.reports import markdown as report
from app.reports import reproduce

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "docs" / "results" / "results.json"


@pytest.fixture(scope="module")
def full(reproduction):
    out, R, _ = reproduction
    return out, R


@pytest.fixture(scope="module")
def committed():
    return json.loads(COMMITTED.read_text())


def _finite(v) -> bool:
    return v is not None and math.isfinite(v)


def test_files_are_written(full):
    out, R = full
    pngs = sorted(p.name for p in out.glob("*.png"))
    want = [R["fig2"]["png"], R["exp1"]["png"], *R["exp2"]["png"], R["contact"]["png"], R["drag"]["png"],
            R["roots"]["png"], R["delay"]["png"], *R["transparency"]["png"]]
    assert sorted(want) == pngs and all((out / p).stat().st_size > 5000 for p in pngs)
    assert (out / "results.md").read_text() == report.markdown(R)


def test_no_table_or_sentence_lacks_a_number_it_promises(full):
    # "n/a" is what a formatter writes for a missing number: none may be missing
    _, R = full
    for name, text in (("results.md", report.markdown(R)), ("README block", report.readme_block(R, "x"))):
        bad = [line for line in text.splitlines() if "n/a" in line or "nan" in line.lower().split()]
        assert not bad, f"{name}: {bad[:3]}"


def _numbers(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _numbers(v)
    elif isinstance(x, list):
        for v in x:
            yield from _numbers(v)
    else:
        yield x


def test_every_number_of_the_main_table_is_a_number(full):
    _, R = full
    for row in R["main_table"]:
        for v in _numbers(row["ours"]):
            assert _finite(v), row
    assert R["exp1"]["fault"] == "" and R["exp2"]["P"]["fault"] == "" and R["exp2"]["PD"]["fault"] == ""


def test_every_operator_model_gives_its_figures(full):
    _, R = full
    assert len(R["exp1"]["operators"]) >= 7
    for name, c in R["exp1"]["operators"].items():
        for mode in ("P", "PD"):
            assert c[mode]["faults"] == 0, name
            for k in ("settling_5pct_s", "settling_10pct_s", "overshoot_x_m_pct", "peak_f_env_N",
                      "peak_f_s_N"):
                s = c[mode][k]
                assert _finite(s["median"]) and s["min"] <= s["median"] <= s["max"], (name, mode, k)
        assert c["winner"] in ("P", "PD") and _finite(c["ratio_P_over_PD"])


def test_every_map_cell_is_computed(full):
    _, R = full
    c = R["contact"]
    for mode in ("P", "PD"):
        cells = c[mode]
        conv = np.array(cells["converged"], bool)
        assert conv.all(), f"{mode}: {np.count_nonzero(~conv)} cells did not converge"
        for name in ("zeta", "decay_rate", "residual", "condition", "s_error"):
            v = np.array(cells[name], float)
            assert np.isfinite(v).all(), (mode, name)
        stable = np.array(cells["stable"], bool)
        ts = np.array([np.nan if v is None else v for v in np.ravel(cells["settling_s"])], float)
        assert np.isfinite(ts[np.ravel(stable)]).all() and np.isnan(ts[~np.ravel(stable)]).all()
        assert (np.array(cells["residual"], float) <= 1e-10).all()
    assert np.array(c["P"]["stable"]).all()  # P is stable on every wall
    assert not np.array(c["PD"]["stable"]).all()  # and fast filters are not: the map shows where


def test_the_linear_map_is_what_the_nonlinear_kernel_does(full):
    _, R = full
    a = R["contact"]["check"]["agreement"]
    assert a["points"] >= 20 and a["compared"] == a["points"]
    assert a["sign_agree"] == a["compared"]
    assert a["settling_rel_error_max"] < 0.02 and a["one_never_settles"] == 0
    big = R["contact"]["check_large"]["agreement"]
    assert big["compared"] == big["points"] and _finite(big["settling_rel_error_median"])


def _cells(R, mode, name):
    return np.array([np.nan if v is None else v for v in np.ravel(R["contact"][mode][name])], float)


def test_the_maps_are_the_committed_ones(full, committed):
    # a fresh run on this machine gives the maps in docs/results: two runs, the same maps
    _, R = full
    # the grids to the last bits numpy's power rounds (a log grid moved by 1 ulp between
    # numpy releases: 316.2277660168379 against ...796), then the same cells
    for grid in ("stiffness_Npm", "filter_scale"):
        assert np.allclose(R["contact"][grid], committed["contact"][grid], rtol=1e-13, atol=0), grid
    for mode in ("P", "PD"):
        assert R["contact"][mode]["stable"] == committed["contact"][mode]["stable"]
        # eigenvalues to rounding: another numpy/LAPACK build moves PD's slow, nearly
        # defective modes by up to 1.6e-6 relative (measured: 0.56305639 -> 0.56305728 1/s);
        # a settling time may move by one 100 us sample if it rounds a final value
        # differently right at a band edge
        for name, atol in (("zeta", 1e-9), ("decay_rate", 1e-9), ("settling_s", 1.5e-4)):
            a, b = _cells(R, mode, name), _cells(committed, mode, name)
            assert np.array_equal(np.isnan(a), np.isnan(b)), (mode, name)
            assert np.allclose(a, b, rtol=1e-5, atol=atol, equal_nan=True), (mode, name)
    key = lambda r: (r["scale"], float(f"{r['k_lo']:.12g}"), float(f"{r['k_hi']:.12g}"), r["verdict"])  # noqa: E731
    assert [key(r) for r in R["contact"]["regions"]] == [key(r) for r in committed["contact"]["regions"]]


def test_the_readme_block_is_generated_from_the_committed_results(committed):
    text = (ROOT / "README.md").read_text()
    assert report.readme_block_of(text) == report.readme_block(committed, "docs/results")


def test_results_md_is_generated_from_the_committed_results(committed):
    assert (ROOT / "docs" / "results" / "results.md").read_text() == report.markdown(committed)


def test_the_gui_hint_is_generated_from_the_committed_results(committed):
    from app.gui.panel import WALL

    spec = next(s for s in WALL if s.name == "wall_stiffness_Npm")
    assert spec.hint == experiments.wall_hint(committed) and "PD settles" in spec.hint


def test_the_readme_block_is_rewritten_between_its_markers(tmp_path, committed):
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n{report.README_START}\nold text\n{report.README_END}\nafter\n")
    report.write_readme_block(readme, committed, tmp_path / "docs" / "results")
    text = readme.read_text()
    assert text.startswith("# x\n\nbefore\n") and text.endswith(f"{report.README_END}\nafter\n")
    assert report.readme_block_of(text) == report.readme_block(committed, "docs/results")
    (tmp_path / "bare.md").write_text("no markers")
    with pytest.raises(ValueError, match="markers"):
        report.write_readme_block(tmp_path / "bare.md", committed, tmp_path)


def test_only_the_repositorys_own_results_dir_targets_its_readme(tmp_path):
    assert reproduce.readme_path(ROOT / "docs" / "results") == ROOT / "README.md"
    assert reproduce.readme_path(tmp_path / "docs" / "results") is None


def test_abg_beats_the_baseline(full):
    _, R = full
    cal = R["fig2"]["snr_calibrated"]
    assert cal["abg"] > cal["euler_1000"]
    assert cal["abg_same_estimator"] > cal["euler_1000_same_estimator"]
    assert R["fig2"]["calibration"]["converged"]


def test_measured_eq_27_and_28_roots_match_the_design(full):
    _, R = full
    ro = R["roots"]
    for m in ("P", "PD"):
        slow, fast = ro[f"position_fit_{m}"]
        assert slow == pytest.approx(ro["designed_position"][0], rel=0.03)
        assert fast == pytest.approx(ro["designed_position"][1], rel=0.06)
    sig, om = ro["force_PD_fast"]["fit"]
    assert om == pytest.approx(8.29, rel=0.03) and sig == pytest.approx(-2.5, rel=0.15)
    assert ro["force_P"]["fit"][1] == pytest.approx(75 ** 0.5, rel=0.03)
    assert ro["force_PD_tableI"]["reduced_model_converged"]


def test_progress_bar_reaches_the_end():
    buf = io.StringIO()
    p = reproduce.Progress(3, stream=buf)
    for k in range(3):
        p.step(f"s{k}")
    assert "[" + "#" * 30 + "] 3/3" in buf.getvalue() and buf.getvalue().endswith("\n")
