"""Record and replay (issue 14): the live runner's input log, downloaded over HTTP,
replays the live run bit for bit, or the same hand through the other mode."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

import core


def _drive(server):
    """Inputs through the API at irregular times, as a user makes them."""
    c = server.client
    assert c.post("/api/reset").status_code == 200
    for k, x in enumerate((0.01, 0.03, 0.005, 0.02)):
        time.sleep(0.15 + 0.05 * k)
        assert c.put("/api/operator", json={"target_m": x}).status_code == 200
        if k == 1:
            assert c.patch("/api/params", json={"w2": 12.5}).status_code == 200
        if k == 2:
            assert c.put("/api/force-control", json={"mode": "P"}).status_code == 200
    time.sleep(0.3)


def test_the_input_log_replays_the_live_run_bit_for_bit(server):
    _drive(server)
    log = server.client.get("/api/input-log", params={"seconds": 10}).json()
    rec = server.client.get("/api/recording", params={"seconds": 10, "format": "json"}).json()
    kinds = [i["kind"] for i in log["inputs"]]
    assert kinds.count("target") == 4 and "params" in kinds
    r = core.replay(log)
    live = {c: np.array(rec["data"][c]) for c in core.CHANNELS}
    # the log ends where it was taken, the recording a little later: compare the overlap
    first = np.searchsorted(live["t"], r.t[0])
    n = min(len(r.t), len(live["t"]) - first)
    assert n > 5000, "the replay and the recording should overlap by at least 0.5 s"
    for c in core.CHANNELS:
        assert np.array_equal(getattr(r, c)[:n], live[c][first:first + n]), c


def test_a_replay_in_the_other_mode_keeps_the_hand_and_changes_the_response(server, tmp_path):
    _drive(server)
    log = server.client.get("/api/input-log", params={"seconds": 10}).json()
    path = tmp_path / "log.json"
    path.write_text(json.dumps(log))
    out = tmp_path / "pd.csv"
    p = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(path), "--force-control", "PD",
                        "--set", "w2=5", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    rows = [ln for ln in out.read_text().splitlines() if not ln.startswith("#")]
    data = np.loadtxt(rows[1:], delimiter=",")  # the # lines, then one header line
    same = core.replay(log)
    # the hand is the same (CSV rounds to its printed digits); the slave's response is not
    assert np.allclose(data[:, core.CHANNELS.index("target")], same.target, rtol=1e-8, atol=1e-12)
    assert not np.allclose(data[:, core.CHANNELS.index("f_s")], same.f_s, atol=1e-6)
    assert "force_control" in p.stdout and "PD" in p.stdout.split("force_control:")[1].split()[0]


def test_the_input_log_is_validated(server, tmp_path):
    assert server.client.get("/api/input-log", params={"seconds": 31}).status_code == 422
    assert server.client.get("/api/input-log", params={"seconds": "nan"}).status_code == 422
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    p = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(bad)], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2 and "format" in p.stderr


@pytest.mark.parametrize("seconds", [0.5, 5.0])
def test_the_log_reaches_back_as_far_as_asked(server, seconds):
    server.client.post("/api/reset")
    time.sleep(seconds + 0.5)
    log = server.client.get("/api/input-log", params={"seconds": seconds}).json()
    T = core.SimParams().T_s
    assert (log["end_step"] - log["start_step"]) * T >= seconds
