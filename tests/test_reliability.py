"""Issue 24's items, each against a real server where it is a server's (the session one,
or its own where the attack leaves damage), the CLI through its entry point, the GUI
through viser's message path. Each test names the item it covers."""

from __future__ import annotations

import asyncio
import base64
import json
import os
import signal
import socket
import threading
import time

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

import core
from app.cli import main as cli
from core.input_log import MAX_PARAM_SETS, InputRecorder
from tools.launch import free_port, start_server

JSON = {"content-type": "application/json"}


def feel_url(server) -> str:
    return server.url.replace("http://", "ws://") + "/ws/feel"


def close_code(ws, timeout: float = 5.0) -> int | None:
    """Read until the server closes; its close code (None: it did not within timeout)."""
    end = time.monotonic() + timeout
    try:
        while time.monotonic() < end:
            ws.recv(timeout=max(0.01, end - time.monotonic()))
    except ConnectionClosed as e:
        return e.rcvd.code if e.rcvd is not None else -1
    except TimeoutError:
        return None
    return None


def stuck_feel_socket(port: int) -> socket.socket:
    """A feel client that completes the handshake and never reads again."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /ws/feel HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
               "Sec-WebSocket-Version: 13\r\n\r\n").encode())
    assert s.recv(1024).startswith(b"HTTP/1.1 101")
    return s


# -- 1: the feel feed ---------------------------------------------------------------------------
def test_1_a_large_feel_message_closes_the_feed_as_it_arrives_and_the_api_answers(server):
    with connect(feel_url(server), max_size=None) as ws:
        ws.recv(timeout=5)
        t = time.monotonic()
        ws.send("x" * (256 * 1024))  # old: taken whole (up to 16 MiB), decoded, answered
        assert close_code(ws) == 1009
        assert time.monotonic() - t < 3.0
    assert server.client.get("/api/state").status_code == 200


def test_1_a_binary_frame_is_refused_with_a_close_code_and_a_huge_integer_with_an_error(server):
    with connect(feel_url(server)) as ws:
        ws.recv(timeout=5)
        ws.send(b"\x00\x01")
        assert close_code(ws) == 1003  # old: the feed dropped, no close code
    with connect(feel_url(server)) as ws:
        ws.send('{"target_m": 1' + "0" * 400 + "}")  # old: OverflowError, the feed dropped
        errors = []
        end = time.monotonic() + 5
        while not errors and time.monotonic() < end:
            m = json.loads(ws.recv(timeout=5))
            errors += [m["error"]] if "error" in m else []
        assert errors and "target_m" in errors[0], errors
        ws.recv(timeout=5)  # still flowing
    assert server.client.get("/api/state").json()["operator"] == "hand"


def test_1_the_feed_runs_at_its_nominal_rate(server):
    from app.web.feel import FEED_HZ

    with connect(feel_url(server)) as ws:
        ws.recv(timeout=5)
        t0, n = time.monotonic(), 0
        while time.monotonic() - t0 < 3.0:
            ws.recv(timeout=5)
            n += 1
        rate = n / (time.monotonic() - t0)
    assert rate >= 0.85 * FEED_HZ, f"{rate:.1f} messages/s"  # old: 30-40 of the 60


@pytest.mark.server
def test_1_never_reading_feel_clients_do_not_lock_the_page_out():
    from app.web.feel import FEEL_PING_S, MAX_CLIENTS

    srv = start_server("--scenario", "free")
    stuck = []
    try:
        stuck = [stuck_feel_socket(srv.port) for _ in range(MAX_CLIENTS)]
        deadline, got = time.monotonic() + 2 * FEEL_PING_S + 6.0, None
        while got is None and time.monotonic() < deadline:
            ws = connect(srv.url.replace("http://", "ws://") + "/ws/feel")
            try:
                got = json.loads(ws.recv(timeout=2))
            except (ConnectionClosed, TimeoutError):
                time.sleep(0.5)  # old: 1013 for as long as the 8 stay connected
            finally:
                ws.close()
        assert got is not None and "t" in got
    finally:
        for s in stuck:
            s.close()
        srv.stop()


# -- 2: the input log ---------------------------------------------------------------------------
def test_2_the_input_log_is_capped_and_few_are_sent_at_once(server):
    c = server.client
    with httpx.Client(base_url=server.url, timeout=10) as c2:
        for k in range(MAX_PARAM_SETS + 30):  # each PATCH logs the whole parameter set
            assert c2.patch("/api/params", json={"w2": 5.0 + (k % 2)}).status_code == 200
    log = c.get("/api/input-log", params={"seconds": 30}).json()
    sets = sum(1 for i in log["inputs"] if i["kind"] == "params")
    assert 0 < sets <= MAX_PARAM_SETS, sets  # old: every one of them
    core.InputLog.from_json(log)  # still a log that replays
    codes, barrier = [], threading.Barrier(12)

    def get():
        with httpx.Client(base_url=server.url, timeout=20) as h:
            barrier.wait()
            r = h.get("/api/input-log", params={"seconds": 30})
            codes.append((r.status_code, r.headers.get("retry-after")))

    ts = [threading.Thread(target=get) for _ in range(12)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(60)
    assert len(codes) == 12 and {s for s, _ in codes} <= {200, 503}, codes
    assert (503, "1") in codes and (200, None) in codes, codes  # old: all 200, however many


# -- 3: replay --------------------------------------------------------------------------------
def _log() -> dict:
    sim = core.Simulation(core.SimParams(), "free", operator="hand")
    rec = InputRecorder(sim)
    sim.step(100)
    sim.set_operator_target(0.02)
    rec.record("target", 0.02)
    sim.step(50)
    return rec.log().to_json()


def _crafted(d: dict) -> list:
    """Logs an attacker could write: every field missing, mistyped, huge or nested."""
    bad_values = [None, True, "x", -1, 1e400, 10 ** 400, [], {}, [[[]]], "A" * 5000]
    out = [[], "text", 5, None, {"format": "yanksim-input-log/1"}]
    for key in d:
        if key == "version":  # free text, may be absent
            continue
        out.append({k: v for k, v in d.items() if k != key})
        out += [{**d, key: v} for v in bad_values if (key, v) not in (("params", {}), ("inputs", []))]
    item = {"step": d["end_step"], "kind": "target", "value": 0.01}
    for k in item:
        out += [{**d, "inputs": [{**item, k: v}]} for v in bad_values]
    out += [{**d, "inputs": [item, {**item, "step": 0}]},  # out of order
            {**d, "inputs": [{**item, "value": 5.0}]},  # beyond the master's travel
            {**d, "inputs": [{**item, "kind": "params", "value": {"controller.y1": "x"}}]},
            {**d, "inputs": [{**item, "kind": "params", "value": {"nonsense": 1}}]},
            {**d, "inputs": [{**item, "kind": "operator", "value": "ghost"}]},
            {**d, "end_step": 10 ** 7}, {**d, "end_step": 10 ** 30}, {**d, "start_step": -5},
            {**d, "params": {**d["params"], "T_s": "fast"}}]
    return out


def test_3_crafted_logs_are_errors_with_exit_2_never_tracebacks(tmp_path, capsys):
    logs = _crafted(_log())
    assert len(logs) > 100
    for k, d in enumerate(logs):
        p = tmp_path / f"log{k}.json"
        p.write_text(json.dumps(d))
        code = cli.main(["replay", str(p)])  # the entry point, in process (a subprocess each: minutes)
        err = capsys.readouterr().err
        assert code == 2 and err.startswith("yanksim: error: "), (k, str(d)[:200], code, err)
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    assert cli.main(["replay", str(p)]) == 2 and "too deeply" in capsys.readouterr().err


def test_3_replay_refuses_what_is_beyond_its_limits_before_any_work(tmp_path):
    import subprocess
    import sys

    from core.input_log import MAX_REPLAY_INPUTS, MAX_REPLAY_STEPS

    d = _log()
    cases = {"end": {**d, "end_step": d["start_step"] + MAX_REPLAY_STEPS + 1},
             "inputs": {**d, "inputs": [{"step": d["end_step"], "kind": "target", "value": 0.01}]
                        * (MAX_REPLAY_INPUTS + 1)},
             "params": {**d, "inputs": [{"step": d["end_step"], "kind": "params", "value": d["params"]}]
                        * 2001}}
    for name, log in cases.items():
        p = tmp_path / f"{name}.json"
        p.write_text(json.dumps(log))
        t = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(p)], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 2 and r.stderr.startswith("yanksim: error: "), (name, r.stderr[-500:])
        assert "Traceback" not in r.stderr and time.monotonic() - t < 30, name
    ok = tmp_path / "ok.json"
    ok.write_text(json.dumps(d))
    assert cli.main(["replay", str(ok), "--out", str(tmp_path / "nodir" / "x.csv")]) == 2
    assert cli.main(["replay", str(ok)]) == 0


# -- 4: a refused hand target changes nothing -----------------------------------------------
def test_4_a_refused_target_leaves_the_operator_as_it_was(server):
    c = server.client
    for kind in ("hammer", "robot"):
        assert c.put("/api/operator", json={"kind": kind}).status_code == 200
        r = c.put("/api/operator", json={"target_m": 1e9})
        assert r.status_code == 422 and "nothing changed" in r.text, r.text
        assert c.get("/api/state").json()["operator"] == kind  # old: "hand"
    with connect(feel_url(server)) as ws:
        ws.send(json.dumps({"target_m": -3.0}))
        end = time.monotonic() + 5
        while time.monotonic() < end and "error" not in (m := json.loads(ws.recv(timeout=5))):
            pass
        assert "error" in m
    assert c.get("/api/state").json()["operator"] == "robot"
    assert c.put("/api/operator", json={"target_m": 0.01}).status_code == 200
    assert c.get("/api/state").json()["operator"] == "hand"  # a good one still takes over


# -- 5: the Channel folder's controls --------------------------------------------------------
def test_5_channel_sliders_and_checkboxes_take_only_what_their_rules_allow():
    import viser

    from app.gui.panel import Panel
    from app.live.runner import Runner
    from tools import viser_wire

    port = free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    runner = Runner(scenario="free")
    runner.start()
    panel = Panel(server, runner)
    ch = panel.channel
    try:
        before = runner.view.params
        attacks = [(ch.delay, 550.0), (ch.delay, "20"), (ch.delay, True), (ch.jitter, 60.0),
                   (ch.loss, 100.0), (ch.impedance, 1e6), (ch.arch, 3), (panel.pause, "no"),
                   (panel.pause, 1), (panel.compare, "yes")]

        async def attack():
            ws = await viser_wire.connect(port)
            await viser_wire.gui_elements(ws, {"Pause"})
            for h, v in attacks:
                await ws.send(viser_wire.gui_update(h._impl.uuid, value=v))
            await ws.send(viser_wire.gui_update(ch.delay._impl.uuid, value=20.0))  # a good one
            refusals, restored, end = [], [], time.monotonic() + 15
            while len(refusals) < len(attacks) and time.monotonic() < end:
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except asyncio.TimeoutError:
                    continue
                for m in viser_wire.decode(frame):
                    if m["type"] == "NotificationShowMessage" and m["props"]["title"] == "Refused":
                        refusals.append(m["props"]["body"])
                    if m["type"] == "GuiUpdateMessage" and m["uuid"] == ch.delay._impl.uuid:
                        restored.append(m["updates"].get("value"))
            await ws.close()
            return refusals, restored

        refusals, restored = viser_wire.run(attack())
        assert len(refusals) == len(attacks), refusals
        assert any("delay_s = 550" in b or "550" in b and "range" in b for b in refusals), refusals
        assert any("'20'" in b and "must be a number" in b for b in refusals), refusals
        assert any(b.startswith("Pause = 'no': must be true or false") for b in refusals), refusals
        assert 0.0 in restored  # the sender's slider put back to the value in force
        time.sleep(0.5)
        p = runner.view.params
        assert p.channel.delay_s == pytest.approx(0.02)  # the good one applied ...
        assert p.replace(delay_s=before.channel.delay_s) == before  # ... and nothing else changed
        assert not runner.view.paused and not runner.view.compare
        assert ch.loss.value == 0.0 and panel.pause.value is False
    finally:
        panel.transparency.worker.stop()
        runner.stop()
        server.stop()


# -- 6: the PATCH trial-run ------------------------------------------------------------------
def test_6_the_divergence_probe_runs_off_the_runner_thread(monkeypatch):
    from app.live.runner import Runner

    r = Runner(scenario="free")
    r.start()
    made = []
    real = core.Simulation

    class Recording(real):
        def __init__(self, *a, **kw):
            made.append(threading.current_thread().name)
            super().__init__(*a, **kw)

    try:
        monkeypatch.setattr(core, "Simulation", Recording)
        r.set_params(w2=7.0)
        r.set_operator("hammer")
        with pytest.raises(ValueError, match="diverges"):
            r.set_params(**{"slave.gravity_mps2": 1e5})
    finally:
        monkeypatch.undo()
        r.stop()
    assert made and "yanksim-runner" not in made, made  # old: every probe on the runner
    assert r.view.params.controller.w2 == 7.0 and r.view.operator == "hammer"


# -- 7: fault recovery with the twin's settings clashing -------------------------------------------
def test_7_recovery_restores_the_last_good_set_even_when_the_twin_clashes_with_it():
    from app.live.pair import SimPair, TwinSpec

    pair = SimPair(core.SimParams(), "free")
    for _ in range(6):
        pair.advance(2000)  # > GOOD_AFTER_S with Table I's (acceleration): the last good set
    good = pair.main.params
    pair.set_params(good.replace(architecture="position-position"))
    pair.set_compare(True, TwinSpec(passivity="wave"))  # fine with position-position only
    pair._recover("injected", "")  # the guard fires ...
    pause = pair._recover("injected", "")  # ... and again at once: restore the last good set
    assert not pause
    assert pair.main.params == good  # old: ValueError here, then Table I's defaults, paused
    assert pair.twin is not None and pair.twin.params.channel.architecture == "acceleration"
    assert "last parameters that ran were restored" in pair.fault and "twin" in pair.fault, pair.fault
    pair.advance(100)  # and it runs


# -- 8: deeply nested JSON ---------------------------------------------------------------------
def test_8_deeply_nested_json_is_a_short_400_with_nothing_in_the_log(server):
    before = server.output()
    body = "[" * 30_000 + "]" * 30_000  # under 64 KB
    for headers in (JSON, {}):
        for _ in range(10):
            r = server.client.patch("/api/params", content=body, headers=headers)
            assert r.status_code == 400 and len(r.text) < 200, r.text[:300]  # old: 500
    r = server.client.patch("/api/params", content='{"y1": [[[[1]]]]}', headers=JSON)
    assert r.status_code == 422  # shallow nesting: the usual answer
    time.sleep(0.3)
    assert "Traceback" not in server.output()[len(before):]


# -- 9: sweep and transparency ---------------------------------------------------------------
def _yanksim(*args, timeout=60):
    import subprocess
    import sys

    t = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "app.cli", *args], capture_output=True, text=True,
                       timeout=timeout)
    return r, time.monotonic() - t


@pytest.mark.parametrize("args,says", [
    (["sweep", "--grid", "w2=0:1:1000000000"], "N='1000000000'"),
    (["sweep", "--grid", "w2=0:1:100000", "--grid", "w1=0:1:100000"], "runs; a study runs at most"),
    (["sweep", "--sample", "w2=0:1", "--runs", "1000000000"], "--runs 1000000000"),
    (["sweep", "--grid", "w2=0,1", "--duration", "3600", "--traces", "x_m,x_s,f_s", "--decimate", "1",
      "--sample", "w1=100:200", "--runs", "100"], "of memory available"),
    (["sweep", "--grid", "w2=0,1", "--out", "no/such/dir/x.nc"], "does not exist"),
    (["sweep", "--grid", "w2=0,1", "--duration", "nan"], "--duration nan"),
    (["transparency", "--points", "1000000000"], "--points 1000000000"),
    (["transparency", "--fmin", "10", "--fmax", "1"], "--fmin must be below --fmax"),
    (["transparency", "--out", "/proc/version/tr"], "--out"),
])
def test_9_study_sizes_and_output_paths_are_checked_before_any_work(args, says):
    r, took = _yanksim(*args)
    assert r.returncode == 2 and r.stderr.startswith("yanksim: error: ") and says in r.stderr, r.stderr[-800:]
    assert "Traceback" not in r.stderr and took < 30


def test_9_the_memory_check_counts_threads_runs_and_traces():
    from app.cli.sweep import check_memory

    with pytest.raises(ValueError, match="2 threads x 1 runs x 36000000 steps"):
        check_memory(2, 3600.0, 1e-4, 0, 10, 8, 2, available=8 << 30)
    assert check_memory(2, 2.0, 1e-4, 0, 10, 8, 2, available=8 << 30) > 0
    check_memory(10, 3600.0, 1e-4, 0, 10, 8, None, available=8 << 30)  # on a cluster: not here


# -- 10: the twin's own settings, and SIGTERM ------------------------------------------------
def test_10_a_422_caused_by_the_twins_setting_says_it_is_the_twins(server):
    c = server.client
    assert c.patch("/api/params", json={"architecture": "position-position"}).status_code == 200
    assert c.put("/api/compare", json={"on": True, "architecture": "force-position"}).status_code == 200
    r = c.patch("/api/params", json={"passivity": "wave"})
    assert r.status_code == 422
    d = r.json()["detail"][0]
    assert d["loc"][-1] == "passivity" and "the twin's own setting" in d["msg"], d


@pytest.mark.server
def test_10_sigterm_exits_cleanly_through_serve():
    s = start_server("--scenario", "free")
    s.client.close()
    s.proc.send_signal(signal.SIGTERM)
    assert s.proc.wait(10) == 0  # old: -15, serve()'s finally never ran
    out = s.output()
    assert "yanksim: stopped" in out and "Traceback" not in out
