"""Local by default, bounded inputs, no file paths, no CORS."""

from app.server import host_warning
from app.web.http_guard import MAX_BODY_BYTES


def test_only_other_hosts_warn():
    assert host_warning("127.0.0.1") is None and host_warning("localhost") is None
    w = host_warning("0.0.0.0")
    assert w and "WARNING" in w and "0.0.0.0" in w and "127.0.0.1" in w


def test_cli_defaults_are_localhost():
    from app.cli.main import build_parser

    a = build_parser().parse_args(["serve"])
    assert a.host == "127.0.0.1" and a.port == 8000 and a.viser_port == 8080


def test_oversized_bodies_are_refused_unread(server):
    big = '{"y1": 3000, "pad": "' + "x" * (MAX_BODY_BYTES + 10) + '"}'
    r = server.client.patch("/api/params", content=big, headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert server.client.get("/api/params").json()["params"]["controller.y1"] == 3000


def test_no_cors_opening(server):
    r = server.client.get("/api/state", headers={"Origin": "http://evil.example"})
    assert "access-control-allow-origin" not in {k.lower() for k in r.headers}
    pre = server.client.options("/api/params", headers={
        "Origin": "http://evil.example", "Access-Control-Request-Method": "PATCH"})
    assert "access-control-allow-origin" not in {k.lower() for k in pre.headers}


def test_no_endpoint_takes_a_path(server):
    for p in ("/static/../../etc/passwd", "/static/..%2f..%2fpyproject.toml", "/static/pyproject.toml"):
        r = server.client.get(p)
        assert r.status_code == 404
    spec = server.client.get("/openapi.json").json()
    for ops in spec["paths"].values():
        for op in ops.values():
            for prm in op.get("parameters", []):
                assert prm["name"] not in ("path", "file", "filename", "dir")


def test_recordings_are_bounded(server):
    assert server.client.get("/api/recording", params={"seconds": 31}).status_code == 422


def test_host_policy_answers_the_names_it_was_started_for():
    from app.web.hosts import HostPolicy

    p = HostPolicy("127.0.0.1", ports=(8000, 8080))
    for ok in ("127.0.0.1", "127.0.0.1:8000", "localhost:8080", "LOCALHOST", "[::1]:8000", None):
        assert p.host_ok(ok), ok
    for bad in ("evil.example", "evil.example:8000", "127.0.0.1.evil.example", "[::2]:8000", ""):
        assert not p.host_ok(bad), bad
    assert HostPolicy("0.0.0.0").hosts == HostPolicy().hosts  # any interface: names must be allowed
    assert HostPolicy("10.1.2.3").host_ok("10.1.2.3:8000")
    assert HostPolicy("0.0.0.0", allow=["lab-pc"]).host_ok("lab-pc:8000")


def test_host_policy_answers_only_pages_of_this_server():
    from app.web.hosts import HostPolicy

    p = HostPolicy("127.0.0.1", ports=(8000, 8080))
    assert p.origin_ok(None)  # not a browser
    for ok in ("http://127.0.0.1:8000", "http://localhost:8080", "http://[::1]:8000"):
        assert p.origin_ok(ok), ok
    for bad in ("http://evil.example", "http://127.0.0.1:9999", "null", "file://", "http://127.0.0.1",
                "ftp://127.0.0.1:8000", "http://[bad"):
        assert not p.origin_ok(bad), bad
    why = p.refusal("evil.example", None)
    assert "evil.example" in why and "--allow-host" in why


def test_cli_takes_allowed_hosts_and_connection_limits():
    from app.cli.main import build_parser

    a = build_parser().parse_args(["serve", "--allow-host", "lab-pc", "--allow-host", "lab-pc.local",
                                   "--max-connections", "64", "--head-timeout", "2"])
    assert a.allow_host == ["lab-pc", "lab-pc.local"] and a.max_connections == 64 and a.head_timeout == 2.0
