"""Start a `yanksim serve` process on free ports and wait until it answers; the headless
Chromium settings. Used by the test suite's fixtures and by the measuring scripts in
``tools/`` (which must not import test fixtures).
"""

from __future__ import annotations

import atexit
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"  # Debian's; Playwright drives it and never downloads one
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Served:
    """A running server process: its ports, base URL and an HTTP client for it."""

    def __init__(self, proc: subprocess.Popen, port: int, viser_port: int, log: Path):
        self.proc, self.port, self.viser_port, self.log = proc, port, viser_port, log
        self.url = f"http://127.0.0.1:{port}"
        self.client = httpx.Client(base_url=self.url, timeout=10.0)

    def output(self) -> str:
        """Everything the server printed so far (stdout and stderr)."""
        return self.log.read_text(errors="replace")

    def stop(self) -> float:
        """SIGTERM, and the seconds it took to exit."""
        t = time.monotonic()
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait(20)
        return time.monotonic() - t


def start_server(*args: str, wait: float = 60.0, root: Path | str | None = None,
                 nofile: int | None = None, command: list[str] | None = None) -> Served:
    """`python -m app.cli serve` with ``args`` on free ports; returns once the runner is alive.

    ``root``: the checkout to run (default: this one; the attack script measures an older
    tree this way), the server's working folder. ``nofile``: the server's descriptor limit
    (soft and hard), to reproduce a machine with a small ``ulimit -n``. ``command``: what
    runs instead of ``python -m app.cli`` (an installed ``yanksim``, say).
    """
    port, vport = free_port(), free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cwd = Path(root) if root is not None else ROOT

    def child_setup():  # runs in the child before exec
        try:  # Linux: the server gets SIGTERM if the process that started it dies
            import ctypes

            ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except OSError:
            pass
        if nofile is not None:
            import resource

            resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))

    # A file, not a pipe: a server that logs a lot must never block on a full pipe.
    fd, log = tempfile.mkstemp(prefix="yanksim-serve-", suffix=".log")
    proc = subprocess.Popen([*(command or [sys.executable, "-m", "app.cli"]), "serve", "--port", str(port),
                             "--viser-port", str(vport), *args], cwd=cwd, env=env,
                            stdout=fd, stderr=subprocess.STDOUT,
                            preexec_fn=child_setup)
    os.close(fd)
    atexit.register(lambda: Path(log).unlink(missing_ok=True))
    s = Served(proc, port, vport, Path(log))
    deadline = time.monotonic() + wait
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {s.output()}")
        try:
            if s.client.get("/api/health").json()["runner_alive"]:
                return s
        except (httpx.HTTPError, ValueError, KeyError):
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("server did not come up")
