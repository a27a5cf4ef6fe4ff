"""Ctrl-C and SIGTERM stop the runner and both servers within 2 s and free the ports,
also with a websocket client that never reads (issue 9, item 12)."""

import signal
import socket
import time

import pytest

from tools import viser_wire
from tools.launch import start_server


def port_free(port: int) -> bool:
    """Can a server bind it again (as servers do, with SO_REUSEADDR)?"""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


@pytest.mark.server
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_everything_within_2_s(sig):
    s = start_server("--scenario", "wall")
    assert not port_free(s.port) and not port_free(s.viser_port)
    s.client.close()
    t = time.monotonic()
    s.proc.send_signal(sig)
    s.proc.wait(10)
    took = time.monotonic() - t
    out = s.output()
    assert took < 2.0, f"took {took:.2f} s"
    assert port_free(s.port) and port_free(s.viser_port)
    assert "Traceback" not in out


@pytest.mark.server
def test_12_a_client_that_never_reads_does_not_hold_the_shutdown():
    s = start_server("--scenario", "nail")
    stuck = viser_wire.stuck_socket(s.viser_port)
    s.client.put("/api/operator", json={"kind": "hammer"})
    time.sleep(3.0)  # the server's writes to it back up
    s.client.close()
    took = s.stop()
    stuck.close()
    assert took < 2.0, f"took {took:.2f} s"  # the old server took 6-8 s
    assert port_free(s.port) and port_free(s.viser_port)


@pytest.mark.server
def test_default_binds_localhost_only():
    s = start_server("--scenario", "free")
    try:
        import subprocess

        ss = subprocess.run(["ss", "-tlnH"], capture_output=True, text=True).stdout
        lines = [ln for ln in ss.splitlines() if f":{s.port} " in ln or f":{s.viser_port} " in ln]
        assert len(lines) >= 2
        assert all("127.0.0.1:" in ln for ln in lines), lines
    finally:
        s.stop()
