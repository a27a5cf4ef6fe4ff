"""The page a browser gets while the server is still starting (the kernels compiling).

`yanksim` compiles its numba kernels before the simulator, the viewer and the API
exist: 10-30 s on a first start, a few seconds from the cache later. Until then a small
server on the same port answers every page request with a page that says so, counts
the seconds and reloads itself as soon as the real page answers; ``/api/*`` gets 503
with the phase and the seconds so far. It answers the same Host names as the real
server (app.web.hosts' rule against DNS rebinding) and nothing else.
"""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from .hosts import HostPolicy

PAGE = """<!doctype html><html lang="en"><head><meta charset="utf-8"><title>yanksim: starting</title>
<style>body{background:#1b1d22;color:#dde;font:16px system-ui,sans-serif;display:flex;
align-items:center;justify-content:center;height:100vh;margin:0}main{max-width:34em}
h1{font-size:1.3em}small{color:#99a}</style></head><body><main>
<h1>yanksim is starting: <span id="phase">%PHASE%</span></h1>
<p id="what">%WHAT%</p><p><b id="secs">%SECS%</b> s so far. This page opens the simulator by
itself when it is ready.</p><small>Nothing to do: leave this tab open.</small></main><script>
const t0 = Date.now() - %SECS% * 1000;
const secs = document.getElementById("secs");
setInterval(() => { secs.textContent = ((Date.now() - t0) / 1000).toFixed(0); }, 500);
async function poll() {
  try {
    const r = await fetch("/api/state", {cache: "no-store"});
    if (r.ok) { location.reload(); return; }
    const s = await r.json();
    document.getElementById("phase").textContent = s.phase;
    document.getElementById("what").textContent = s.what;
  } catch (e) { /* between the two servers: try again */ }
  setTimeout(poll, 1000);
}
setTimeout(poll, 1000);
</script></body></html>"""

WHAT = {
    "compiling the simulator": "The 10 kHz kernel is being compiled to machine code (numba). On a "
                               "first start this takes 10-30 s on a small machine; later starts read "
                               "it from the cache in a few seconds.",
    "starting the 3D viewer and the web server": "The simulator is compiled; the 3D scene and the "
                                                  "panel come up next.",
}


class StartingPage:
    """A server on (host, port) answering the starting page until :meth:`close`.

    ``phase`` (a key of :data:`WHAT`) may be changed while it runs."""

    def __init__(self, host: str, port: int, allow_hosts: tuple[str, ...] = ()):
        self.t0 = time.monotonic()
        self.phase = "compiling the simulator"
        policy = HostPolicy(host, allow_hosts)
        owner = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # quiet: the terminal says what happens
                pass

            def do_GET(self):
                if not policy.host_ok(self.headers.get("Host")):
                    return self._send(403, "text/plain", b"host not served here")
                secs = time.monotonic() - owner.t0
                if self.path.startswith("/api/"):
                    body = json.dumps({"phase": owner.phase, "what": WHAT[owner.phase],
                                       "elapsed_s": round(secs, 1)}).encode()
                    return self._send(503, "application/json", body, retry=True)
                page = (PAGE.replace("%PHASE%", owner.phase).replace("%WHAT%", WHAT[owner.phase])
                        .replace("%SECS%", f"{secs:.0f}"))
                return self._send(503, "text/html; charset=utf-8", page.encode(), retry=True)

            do_HEAD = do_GET

            def _send(self, code, ctype, body, retry=False):
                self.send_response(code)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                if retry:
                    self.send_header("Retry-After", "1")
                self.end_headers()
                if self.command != "HEAD":
                    self.wfile.write(body)

        self._httpd = ThreadingHTTPServer((host, port), Handler)
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="starting-page", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop answering and free the port for the real server."""
        self._httpd.shutdown()
        self._httpd.server_close()
        self._thread.join(timeout=5)
