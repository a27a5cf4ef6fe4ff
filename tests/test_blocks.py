"""The one writer of generated markdown blocks (app/reports/blocks.py), and the
performance blocks in docs/performance: each is what its tool makes of the committed
measurements, so no number in them is typed."""

import json
from pathlib import Path

import pytest

from app.reports import bench, blocks

ROOT = Path(__file__).resolve().parent.parent
M = ROOT / "docs" / "measurements"


def _load(path):
    return json.loads(Path(path).read_text())


def test_a_block_is_replaced_between_its_markers_and_nothing_else_changes(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text("# x\n\nbefore\n<!-- t:start -->\nold\n<!-- t:end -->\nafter\n"
                   "<!-- u:start -->keep<!-- u:end -->\n")
    blocks.replace_block(doc, "t", "\nnew table\n")
    assert doc.read_text() == ("# x\n\nbefore\n<!-- t:start -->\n\nnew table\n\n<!-- t:end -->\nafter\n"
                               "<!-- u:start -->keep<!-- u:end -->\n")
    assert blocks.read_block(doc, "t") == "new table" and blocks.read_block(doc, "u") == "keep"
    blocks.replace_block(doc, "t", "new table")
    assert blocks.read_block(doc, "t") == "new table"


@pytest.mark.parametrize("text, missing", [("no markers", "<!-- t:start --> and <!-- t:end -->"),
                                           ("<!-- t:start -->\nx\n", "<!-- t:end -->"),
                                           ("x\n<!-- t:end -->\n", "<!-- t:start -->")])
def test_a_missing_marker_is_named_with_the_file_and_nothing_is_written(tmp_path, text, missing):
    doc = tmp_path / "doc.md"
    doc.write_text(text)
    with pytest.raises(ValueError, match="markers") as e:
        blocks.replace_block(doc, "t", "new")
    assert str(doc) in str(e.value) and f"{missing} not found" in str(e.value)
    assert doc.read_text() == text


def test_markers_out_of_order_are_refused(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- t:end -->\n<!-- t:start -->\n")
    with pytest.raises(ValueError, match="out of order"):
        blocks.replace_block(doc, "t", "new")


def test_the_bench_block_is_generated_from_the_committed_bench():
    more = _load(ROOT / "docs" / "studies" / "scaling.json")
    want = bench.markdown(_load(ROOT / "docs" / "studies" / "bench.json"), more)
    assert blocks.read_block(ROOT / bench.DOC, "bench") == want


def test_the_live_blocks_are_generated_from_the_committed_measurements():
    from tools import measure_feel, measure_live
    from tools import measure_live_transparency as mlt

    doc = ROOT / "docs" / "performance" / "live.md"
    assert ROOT / measure_live.DOC == doc == ROOT / measure_feel.DOC == ROOT / mlt.DOC
    live = {"this tree": _load(M / "live_issue11.json"),
            "87a204a (earlier, same tool)": _load(M / "live_87a204a.json")}
    assert blocks.read_block(doc, measure_live.BLOCK) == measure_live.doc_block(live)
    feel = {"no scene": _load(M / "feel_no_scene.json"), "with the scene": _load(M / "feel_with_scene.json")}
    assert blocks.read_block(doc, measure_feel.BLOCK) == measure_feel.doc_block(feel)
    sources = ["c44468b, alone on the machine, 4 rounds=docs/measurements/live_transparency_quiet.json",
               "f1bbf9e, 09:41, 5 rounds=docs/measurements/live_transparency.json",
               "f1bbf9e, 09:45, 5 rounds=docs/measurements/live_transparency_2.json",
               "A/B 1: f1bbf9e=docs/measurements/live_transparency_ab1_after.json",
               "A/B 2: 87a204a (before)=docs/measurements/live_transparency_ab1_before.json",
               "A/B 3: f1bbf9e=docs/measurements/live_transparency_ab2_after.json",
               "A/B 4: 87a204a (before)=docs/measurements/live_transparency_ab2_before.json"]
    runs = {lab: _load(ROOT / path) for lab, path in (s.split("=", 1) for s in sources)}
    assert blocks.read_block(doc, mlt.BLOCK) == mlt.doc_block(runs, sources)
