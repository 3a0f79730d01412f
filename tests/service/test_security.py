"""Secrets, authentication and the API's contract, tried from outside as a user and an
attacker would: the key and URL passwords never reach the log, every route (found from the
app, so a new one is covered without editing this file) refuses a missing or wrong key,
browsers get single-use tickets, and Schemathesis finds nothing against the real server."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi import FastAPI
from fastapi.routing import APIWebSocketRoute
from starlette.routing import WebSocketRoute
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from service.lockout import Lockout
from service.logs import Redact
from service.tickets import Tickets
from service.urls import redact, redact_text

from .conftest import Proc, Server, collect, wait_until

KEY = "k3y-Zq8w"
OPEN_PATHS = {"/healthz", "/readyz", "/metrics"}  # probes and scrapers: no key, by design


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            '"GET /v1/streams/a/ws?token=K HTTP/1.1" 200',
            '"GET /v1/streams/a/ws?token=*** HTTP/1.1" 200',
        ),
        ("/x?points=true&token=K&max_fps=5", "/x?points=true&token=***&max_fps=5"),
        ("/x?ticket=T", "/x?ticket=***"),
        ("/x?TOKEN=K", "/x?TOKEN=***"),
        ("rtsp://admin:pw@cam:554/s", "rtsp://admin:***@cam:554/s"),
        ("could not open http://u:p@h/x: refused", "could not open http://u:***@h/x: refused"),
        ("rtsp://cam/s?tokenize=1", "rtsp://cam/s?tokenize=1"),
        ("rtsp://user@cam/s", "rtsp://user@cam/s"),
        # cameras with their credentials in the query, signed URLs
        (
            "http://cam/videostream.cgi?user=admin&pwd=S",
            "http://cam/videostream.cgi?user=admin&pwd=***",
        ),
        (
            "http://cam/v.cgi?loginuse=a&loginpas=S&res=0",
            "http://cam/v.cgi?loginuse=a&loginpas=***&res=0",
        ),
        ("https://h/s?auth=S;PASS=S", "https://h/s?auth=***;PASS=***"),
        (
            "https://h/v?X-Amz-Signature=S&X-Amz-Date=1",
            "https://h/v?X-Amz-Signature=***&X-Amz-Date=1",
        ),
        ("http://h/x?monkey=1&keyframe=2", "http://h/x?monkey=1&keyframe=2"),
        # request headers as uvicorn's debug log writes them
        ("< authorization: Bearer K", "< authorization: Bearer ***"),
        ("Proxy-Authorization: Basic dTpw", "Proxy-Authorization: Basic ***"),
        ("no authorization needed", "no authorization needed"),
    ],
)
def test_redact_text(text: str, expected: str) -> None:
    assert redact_text(text) == expected
    if "://" in text and " " not in text:
        assert redact(text) == expected  # one rule for URLs shown and texts logged


def test_a_header_split_over_log_arguments_is_redacted() -> None:
    """The websockets library logs a request header as ("< %s: %s", name, value)."""
    record = logging.LogRecord(
        "uvicorn.error",
        logging.DEBUG,
        __file__,
        1,
        "< %s: %s",
        ("authorization", f"Bearer {KEY}"),
        None,
    )
    assert Redact().filter(record) and record.getMessage() == "< authorization: Bearer ***"
    bad = logging.LogRecord("x", logging.INFO, __file__, 1, "bad %d", ("x",), None)
    assert Redact().filter(bad) and (bad.msg, bad.args) == ("bad %d", ("x",))  # left as it was


def test_redact_keeps_what_is_not_a_secret() -> None:
    assert redact("rtsp://:pw@cam/s") == "rtsp://:***@cam/s"
    assert redact("rtsp://user@cam/s?sig=S#f") == "rtsp://user@cam/s?sig=***#f"
    assert redact("synthetic://demo?width=320") == "synthetic://demo?width=320"
    assert redact("http://[::1") == "<unparseable url>"


def test_tickets_are_single_use_and_expire() -> None:
    now = [0.0]
    t = Tickets(ttl_s=30, max_open=2, clock=lambda: now[0])
    a = t.issue()
    assert t.redeem(a) and not t.redeem(a)
    b = t.issue()
    now[0] = 29.9
    assert t.redeem(b)
    c = t.issue()
    now[0] = 29.9 + 30.0
    assert not t.redeem(c) and not t.redeem("made-up")
    x, y, z = t.issue(), t.issue(), t.issue()  # at most two open: the oldest goes
    assert not t.redeem(x) and t.redeem(y) and t.redeem(z)


def _spec_operations(spec: dict[str, Any]) -> Iterable[tuple[str, str]]:
    for path, ops in spec["paths"].items():
        for method in ops:
            yield method.upper(), path


def _websocket_paths(routes: Iterable[Any]) -> list[str]:
    """Every WebSocket route of the app, through included routers and mounts."""
    out: list[str] = []
    for r in routes:
        if isinstance(r, APIWebSocketRoute | WebSocketRoute):
            out.append(r.path)
        inner = getattr(getattr(r, "original_router", None), "routes", None)
        out += _websocket_paths(inner or getattr(r, "routes", None) or [])
    return out


def _ws_close_code(url: str) -> int | None:
    """The close code the server answers ``url`` with (``None``: it streams messages)."""
    with connect(url, open_timeout=10) as ws:
        try:
            ws.recv(timeout=10)
        except ConnectionClosed as e:
            return e.rcvd.code if e.rcvd else None
    return None


def test_every_route_refuses_a_missing_or_wrong_key(make_server: Callable[..., Server]) -> None:
    server = make_server(api_key=KEY, auth_max_failures=0)  # hundreds of failures: no lockout
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    anon = httpx.Client(base_url=server.base, timeout=10)
    spent = server.http.post("/v1/ws-ticket").json()["ticket"]
    assert anon.get("/v1/streams", params={"ticket": spent}).status_code == 200
    wrong: list[dict[str, Any]] = [
        {},
        {"headers": {"Authorization": "Bearer wrong"}},
        {"headers": {"Authorization": f"Basic {KEY}"}},
        {"params": {"token": "wrong"}},
        {"params": {"ticket": spent}},  # already used
    ]
    spec = server.http.get("/openapi.json").json()
    unguarded = set()
    for method, path in _spec_operations(spec):
        url = path.replace("{stream_id}", sid)
        for kw in wrong:
            r = anon.request(method, url, **kw)
            if r.status_code != 401:
                unguarded.add(path)
            else:
                assert r.headers["www-authenticate"] == "Bearer"
    assert unguarded == OPEN_PATHS
    assert server.stream(sid)["name"]  # nothing above deleted or changed it

    app = server._server.config.app
    assert isinstance(app, FastAPI)
    ws_paths = _websocket_paths(app.routes)
    assert "/v1/streams/{stream_id}/ws" in ws_paths
    for path in ws_paths:
        url = server.ws_base + path.replace("{stream_id}", sid)
        for query in ("", "?token=wrong", f"?token={KEY}", f"?ticket={spent}"):
            assert _ws_close_code(url + query) == 4401, (path, query)
        ticket = server.http.post("/v1/ws-ticket").json()["ticket"]
        assert _ws_close_code(f"{url}?ticket={ticket}") is None  # accepted, streaming
        assert _ws_close_code(f"{url}?ticket={ticket}") == 4401  # once only
    anon.close()


def test_no_secret_reaches_the_log(env: dict[str, str], closed_port: int) -> None:
    """The real service, logging at debug level, driven through every operation of its
    spec and its WebSocket with the key in a header, then with tickets; an old client that
    still puts the key in the URL is refused, and its request is logged without it."""
    password = "pw-Xy9Vq"
    env.update(FLOWSENTRY_API_KEY=KEY, FLOWSENTRY_LOG_LEVEL="debug", FLOWSENTRY_DEMO="1")
    p = Proc(env)
    answers: list[str] = []  # every answer's body but the MJPEG preview's endless one

    def keep(r: httpx.Response) -> None:
        if not r.headers.get("content-type", "").startswith("multipart/"):
            answers.append(r.read().decode(errors="replace"))

    try:
        bearer = {"Authorization": f"Bearer {KEY}"}
        http = httpx.Client(
            base_url=p.base, timeout=10, headers=bearer, event_hooks={"response": [keep]}
        )
        assert httpx.get(f"{p.base}/v1/streams", params={"token": KEY}).status_code == 401
        cam = http.post(
            "/v1/streams", json={"url": f"rtsp://admin:{password}@127.0.0.1:{closed_port}/s"}
        ).json()
        # Cameras that take their credentials in the query string.
        cgi = f"http://127.0.0.1:{closed_port}/videostream.cgi?user=admin&pwd={password}"
        for url in (cgi, f"{cgi}&loginuse=admin&loginpas={password}&signature={password}"):
            r = http.post("/v1/streams", json={"url": url, "name": "cgi"})
            assert r.status_code == 201, r.text
            sid = r.json()["id"]
            assert "pwd=***" in r.json()["url"], r.text
            wait_until(lambda sid=sid: http.get(f"/v1/streams/{sid}").json()["detail"], 20)
            with connect(
                f"ws://127.0.0.1:{p.port}/v1/streams/{sid}/ws", additional_headers=bearer
            ) as ws:
                answers += [json.dumps(m) for m in collect(ws, lambda m: m["type"] == "status")]
        # A body that fails validation is not echoed back with the password in it.
        for bad in ({"url": cgi, "loop": "yes"}, [cgi], {"url": cgi + "x" * 4096}):
            assert http.post("/v1/streams", json=bad).status_code == 422
        demo = next(s for s in http.get("/v1/streams").json()["streams"] if s["name"] == "demo")
        with connect(
            f"ws://127.0.0.1:{p.port}/v1/streams/{demo['id']}/ws", additional_headers=bearer
        ) as ws:
            collect(ws, lambda m: m["type"] == "frame")
        ticket = http.post("/v1/ws-ticket").json()["ticket"]
        with connect(f"ws://127.0.0.1:{p.port}/v1/streams/{demo['id']}/ws?ticket={ticket}") as ws:
            collect(ws, lambda m: m["type"] == "frame")
        event = wait_until(
            lambda: [e for e in http.get("/v1/events").json()["events"] if e["has_snapshot"]],
            20,
            "an event with its snapshot",
        )[0]
        spec = http.get("/openapi.json").json()
        for method, path in sorted(_spec_operations(spec), key=lambda o: o[0] == "DELETE"):
            url = path.replace("{stream_id}", cam["id"] if method == "DELETE" else demo["id"])
            url = url.replace("{event_id}", event["id"])
            if path.endswith("preview.mjpg"):
                with http.stream("GET", url) as r:
                    assert r.status_code == 200 and next(r.iter_bytes())
                continue
            body = (
                {"url": "synthetic://demo"} if (method, path) == ("POST", "/v1/streams") else None
            )
            body = {"name": "renamed"} if method == "PATCH" else body
            r = http.request(method, url, json=body)
            assert r.status_code < 400, (method, url, r.text)
        http.close()
    finally:
        out = p.stop()
    assert "?token=***" in out and "ticket=***" in out  # the requests were logged, redacted
    assert KEY not in out and password not in out and ticket not in out
    assert len(answers) > 20 and any("pwd=***" in a for a in answers)
    leaks = [a[:200] for a in answers if password in a]
    assert not leaks, leaks


def test_snapshot_before_the_first_frame_is_409_with_retry_after(
    server: Server, closed_port: int
) -> None:
    sid = server.http.post("/v1/streams", json={"url": f"rtsp://127.0.0.1:{closed_port}/s"}).json()[
        "id"
    ]
    r = server.http.get(f"/v1/streams/{sid}/snapshot.jpg")
    assert r.status_code == 409 and r.headers["retry-after"] == "1"
    assert r.json()["state"] in ("starting", "reconnecting") and "no snapshot" in r.json()["detail"]
    spec = server.http.get("/openapi.json").json()
    assert "409" in spec["paths"]["/v1/streams/{stream_id}/snapshot.jpg"]["get"]["responses"]


@pytest.mark.parametrize("body", [b"\xff\xfe\x00", b'{"url": ', b"not json"])
def test_a_body_that_is_not_json_is_422(server: Server, body: bytes) -> None:
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo"}).json()["id"]
    headers = {"content-type": "application/json"}
    for method, url in (("POST", "/v1/streams"), ("PATCH", f"/v1/streams/{sid}")):
        r = server.http.request(method, url, content=body, headers=headers)
        assert r.status_code == 422, (method, r.status_code, r.text)
        assert r.json()["detail"][0]["type"] == "json_invalid"


def test_405_lists_every_method_of_the_path(server: Server) -> None:
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo"}).json()["id"]
    r = server.http.request("PUT", "/v1/streams")
    assert r.status_code == 405 and r.headers["allow"] == "GET, POST"
    r = server.http.request("OPTIONS", f"/v1/streams/{sid}")
    assert r.status_code == 405 and r.headers["allow"] == "DELETE, GET, PATCH"


def test_schemathesis_finds_nothing(make_server: Callable[..., Server], tmp_path: Path) -> None:
    """Schemathesis (the ``st`` command) against the real server with the key: examples,
    coverage, fuzzing and stateful phases, every check except one, a fixed seed and number
    of examples (about 1,000 requests, ~15 s). Left out: the MJPEG preview, an endless
    response (its own tests are in test_rest.py), and the check that schema-valid bodies are
    accepted: the URL policy (allowed hosts, the media folder) cannot be written as a schema,
    so a valid-looking URL is rightly refused with 422."""
    server = make_server(
        api_key=KEY, allowed_hosts=["127.0.0.1"], max_streams=8, auth_max_failures=0
    )
    server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True})
    st = Path(sys.executable).parent / "st"
    cmd = [str(st), "run", server.base + "/openapi.json", "-H", f"Authorization: Bearer {KEY}"]
    cmd += ["--checks", "all", "--exclude-checks", "positive_data_acceptance"]
    cmd += ["--exclude-path-regex", "preview", "--max-examples", "60", "--seed", "7"]
    cmd += ["--request-timeout", "10", "--no-color", "--report-dir", str(tmp_path)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-2000:]
    assert "passed" in r.stdout and " 0 passed" not in r.stdout


def test_every_answer_carries_the_security_headers(server: Server) -> None:
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo"}).json()["id"]
    csp_paths = ["/", "/static/app.js", "/v1/streams", "/healthz", "/nope"]
    for path in csp_paths:
        r = server.http.get(path)
        assert r.headers["x-content-type-options"] == "nosniff", path
        assert r.headers["x-frame-options"] == "DENY", path
        csp = r.headers["content-security-policy"]
        assert "script-src 'self';" in csp and "frame-ancestors 'none'" in csp, path
        assert "unsafe-inline" not in csp, path
    # A streamed answer gets them too (the preview: read its first bytes only).
    with server.http.stream("GET", f"/v1/streams/{sid}/preview.mjpg") as r:
        assert r.status_code == 200 and "content-security-policy" in r.headers
    # Swagger UI's page loads from a CDN with an inline script: no policy there.
    r = server.http.get("/docs")
    assert r.status_code == 200 and "content-security-policy" not in r.headers
    assert r.headers["x-content-type-options"] == "nosniff"


def test_lockout_counts_failures_per_address_within_the_window() -> None:
    now = [0.0]
    lock = Lockout(max_failures=3, window_s=60.0, clock=lambda: now[0])
    for _ in range(3):
        assert lock.retry_after("10.0.0.1") is None
        lock.failed("10.0.0.1")
        now[0] += 10.0
    assert lock.retry_after("10.0.0.1") == 30  # the first failure leaves the window at 60 s
    assert lock.retry_after("10.0.0.2") is None  # another address is not concerned
    now[0] = 60.5
    assert lock.retry_after("10.0.0.1") is None
    lock.failed("10.0.0.1")
    lock.succeeded("10.0.0.1")  # a success forgets the failures
    lock.failed("10.0.0.1")
    assert lock.retry_after("10.0.0.1") is None
    assert (lock.failures, lock.refused) == (5, 1)
    assert Lockout(max_failures=0).retry_after("x") is None


def test_too_many_failed_authentications_are_refused_with_429(
    make_server: Callable[..., Server],
) -> None:
    server = make_server(api_key=KEY, auth_max_failures=5)
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    anon = httpx.Client(base_url=server.base, timeout=10)
    for _ in range(5):
        assert anon.get("/v1/streams", headers={"Authorization": "Bearer no"}).status_code == 401
    r = anon.get("/v1/streams", headers={"Authorization": "Bearer no"})
    assert r.status_code == 429, r.text
    assert 1 <= int(r.headers["retry-after"]) <= 60
    assert "too many failed authentications" in r.json()["detail"]
    # Locked out, the right key is refused too (guessing cannot go on), and so is the
    # WebSocket; the probes and the scrape stay open.
    assert server.http.get("/v1/streams").status_code == 429
    with (
        server.ws(f"/v1/streams/{sid}/ws", auth=True) as ws,
        pytest.raises(ConnectionClosed) as closed,
    ):
        ws.recv(timeout=10)
    assert closed.value.rcvd is not None and closed.value.rcvd.code == 4429
    metrics = anon.get("/metrics").text
    assert "flowsentry_auth_failures_total 5.0" in metrics
    assert "flowsentry_auth_refused_total 3.0" in metrics
    assert anon.get("/healthz").status_code == 200
    anon.close()


def test_a_node_bound_beyond_loopback_generates_its_key_once(
    env: dict[str, str], tmp_path: Path
) -> None:
    """The image's case (FLOWSENTRY_HOST=0.0.0.0, no key set): the real service generates
    a key, stores it 0600 beside the store, prints it once, requires it, and reads the same
    key again after a restart without printing it."""
    env.update(FLOWSENTRY_HOST="0.0.0.0", FLOWSENTRY_DEMO="0")
    path = tmp_path / "state" / "api_key"
    p = Proc(env)
    try:
        key = path.read_text().strip()
        assert len(key) >= 40 and oct(path.stat().st_mode & 0o777) == "0o600"
        assert httpx.get(f"{p.base}/v1/streams").status_code == 401
        bearer = {"Authorization": f"Bearer {key}"}
        assert httpx.get(f"{p.base}/v1/streams", headers=bearer).status_code == 200
        assert httpx.get(f"{p.base}/healthz").status_code == 200  # the probes stay open
    finally:
        first = p.stop()
    assert first.count(key) == 1 and f"cat {path}" in first, first
    p = Proc(env)
    try:
        assert httpx.get(f"{p.base}/v1/streams", headers=bearer).status_code == 200
        assert httpx.get(f"{p.base}/v1/streams").status_code == 401
    finally:
        second = p.stop()
    assert key not in second and f"read from {path}" in second, second
    assert path.read_text().strip() == key


def test_auth_off_is_an_explicit_logged_choice(env: dict[str, str], tmp_path: Path) -> None:
    env.update(FLOWSENTRY_HOST="0.0.0.0", FLOWSENTRY_DEMO="0", FLOWSENTRY_AUTH="off")
    p = Proc(env)
    try:
        assert httpx.get(f"{p.base}/v1/streams").status_code == 200
    finally:
        out = p.stop()
    assert "authentication is off (FLOWSENTRY_AUTH=off)" in out
    assert not (tmp_path / "state" / "api_key").exists()
    # Both an opt-out and a key: refused at start-up, the key's value not repeated.
    env.update(FLOWSENTRY_API_KEY=KEY)
    r = subprocess.run(
        [sys.executable, "-m", "service"], env=env, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and "FLOWSENTRY_AUTH=off and FLOWSENTRY_API_KEY" in r.stderr
    assert KEY not in r.stderr


def test_a_broken_key_file_stops_the_start_with_its_reason(
    env: dict[str, str], tmp_path: Path
) -> None:
    (tmp_path / "state").mkdir()
    (tmp_path / "state" / "api_key").write_text("\n")
    env.update(FLOWSENTRY_HOST="0.0.0.0", FLOWSENTRY_DEMO="0")
    r = subprocess.run(
        [sys.executable, "-m", "service"], env=env, capture_output=True, text=True, timeout=60
    )
    assert r.returncode != 0
    assert "api_key is empty: delete it to have a new key generated" in r.stdout + r.stderr


def test_a_page_from_another_origin_cannot_open_the_websocket(
    make_server: Callable[..., Server],
) -> None:
    """On an open node (loopback) any web page the user visits could otherwise read the
    cameras' tracks through the user's browser: the upgrade's Origin decides."""
    server = make_server(allowed_origins=["http://dashboard.example:8080"])
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    url = f"{server.ws_base}/v1/streams/{sid}/ws"
    for origin, code in (
        ("http://evil.example", 4403),
        (server.base.replace("127.0.0.1", "localhost"), 4403),  # another host name
        (server.base, None),  # the dashboard served by this node
        ("http://dashboard.example:8080", None),  # configured
    ):
        with connect(url, open_timeout=10, origin=origin) as ws:  # type: ignore[arg-type]
            try:
                ws.recv(timeout=10)
                got = None
            except ConnectionClosed as e:
                got = e.rcvd.code if e.rcvd else -1
        assert got == code, origin
    assert _ws_close_code(url) is None  # a program sends no Origin
