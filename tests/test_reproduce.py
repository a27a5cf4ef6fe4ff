"""`yanksim reproduce --quick`: what must hold whatever the tuning."""

import json
import math
import time

import pytest

from app import reproduce


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    t0 = time.perf_counter()
    assert reproduce.run(out=str(out), quick=True) == 0
    return out, json.loads((out / "results.json").read_text()), time.perf_counter() - t0


def test_files_are_written(quick):
    out, R, dt = quick
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) >= 6 and all(p.stat().st_size > 5000 for p in pngs)
    md = (out / "results.md").read_text()
    assert "| figure | quantity | paper | ours |" in md and md.count("\n| ") > 30
    assert dt < 60


def _numbers(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _numbers(v)
    elif isinstance(x, list):
        for v in x:
            yield from _numbers(v)
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield x


def test_every_metric_is_finite(quick):
    _, R, _ = quick
    for row in R["main_table"]:
        for v in _numbers(row["ours"]):
            assert math.isfinite(v), row
    for m in ("P", "PD"):
        assert R["exp1"][m]["fault"] == "" and R["exp2"][m]["fault"] == ""


def test_abg_beats_the_baseline(quick):
    _, R, _ = quick
    cal = R["fig2"]["snr_calibrated"]
    assert cal["abg"] > cal["euler_1000"]
    assert cal["abg_same_estimator"] > cal["euler_1000_same_estimator"]


def test_measured_eq_27_roots_match_the_design(quick):
    _, R, _ = quick
    ro = R["roots"]
    for m in ("P", "PD"):
        slow, fast = ro[f"position_fit_{m}"]
        assert slow == pytest.approx(ro["designed_position"][0], rel=0.03)
        assert fast == pytest.approx(ro["designed_position"][1], rel=0.06)
    sig, om = ro["force_PD_fast"]["fit"]
    assert om == pytest.approx(8.29, rel=0.03) and sig == pytest.approx(-2.5, rel=0.15)
    assert ro["force_P"]["fit"][1] == pytest.approx(75 ** 0.5, rel=0.03)


def test_progress_bar_reaches_the_end():
    import io

    buf = io.StringIO()
    p = reproduce.Progress(3, stream=buf)
    for k in range(3):
        p.step(f"s{k}")
    assert "[" + "#" * 30 + "] 3/3" in buf.getvalue() and buf.getvalue().endswith("\n")
