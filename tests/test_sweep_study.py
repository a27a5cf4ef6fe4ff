"""The study in docs/studies: its report is made from the file `yanksim sweep` writes."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "docs" / "studies"


def test_the_committed_report_is_the_one_its_data_makes(tmp_path):
    p = subprocess.run([sys.executable, str(STUDY / "pd_vs_p.py"), "--nc", str(STUDY / "pd_vs_p.nc"),
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    made = (tmp_path / "pd_vs_p.md").read_text()
    assert made == (STUDY / "pd_vs_p.md").read_text()  # numbers in the prose come from the data
    assert "yanksim sweep --scenario wall" in made and (tmp_path / "pd_vs_p.png").stat().st_size > 10_000


def test_the_report_runs_on_a_small_sweep(tmp_path):
    nc = tmp_path / "small.nc"
    p = subprocess.run([sys.executable, "-m", "app.cli", "sweep", "--grid", "w2=0,5", "--grid",
                        "filter_scale=1,3", "--grid", "wall_stiffness_Npm=1e4,1e5", "--duration", "0.8",
                        "--metric", "settling", "--metric", "settling_env", "--out", str(nc)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    p = subprocess.run([sys.executable, str(STUDY / "pd_vs_p.py"), "--nc", str(nc), "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    md = (tmp_path / "pd_vs_p.md").read_text()
    assert "## Answer" in md and "PD cells (w2 > 0, every filter and stiffness): faster in" in md
    assert "8 runs of 0.8 s" in md
