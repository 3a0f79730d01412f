"""REST API against a real uvicorn server: lifecycle, bad input, URL policy, limits, auth."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest

from service.__main__ import openapi_json

from .conftest import Server, wait_until

REPO = Path(__file__).resolve().parents[2]


def test_lifecycle(server: Server, demo_video: Path) -> None:
    h = server.http
    assert h.get("/v1/streams").json() == {"streams": []}
    r = h.post("/v1/streams", json={"url": "file:demo.mp4", "loop": True, "name": "cam 1"})
    assert r.status_code == 201, r.text
    s = r.json()
    sid = s["id"]
    assert r.headers["location"] == f"/v1/streams/{sid}"
    assert s["name"] == "cam 1" and s["loop"] is True and s["url"] == "file:demo.mp4"
    assert s["state"] in ("starting", "running")
    assert s["tracker_config"]["window_frames"] == 10
    server.wait_state(sid, "running")
    wait_until(lambda: server.stream(sid)["counters"]["frames_processed"] > 10, what="frames")
    assert [x["id"] for x in h.get("/v1/streams").json()["streams"]] == [sid]

    # Rename and change a tracker parameter live.
    r = h.patch(f"/v1/streams/{sid}", json={"name": "gate", "tracker": {"window_frames": 6}})
    assert r.status_code == 200, r.text
    assert r.json()["name"] == "gate"
    assert r.json()["tracker"] == {"window_frames": 6}
    assert r.json()["tracker_config"]["window_frames"] == 6
    # null removes an override
    r = h.patch(f"/v1/streams/{sid}", json={"tracker": {"window_frames": None}})
    assert r.json()["tracker"] == {} and r.json()["tracker_config"]["window_frames"] == 10

    snap = h.get(f"/v1/streams/{sid}/snapshot.jpg")
    assert snap.status_code == 200 and snap.headers["content-type"] == "image/jpeg"
    img = cv2.imdecode(np.frombuffer(snap.content, np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (240, 320, 3)
    over = h.get(f"/v1/streams/{sid}/snapshot.jpg", params={"overlay": "true"})
    assert over.status_code == 200

    r = h.delete(f"/v1/streams/{sid}")
    assert r.status_code == 204 and r.content == b""
    assert h.get(f"/v1/streams/{sid}").status_code == 404
    assert h.delete(f"/v1/streams/{sid}").status_code == 404
    assert h.get("/v1/streams").json() == {"streams": []}


def test_end_of_file_is_stopped(server: Server, demo_video: Path) -> None:
    sid = server.http.post("/v1/streams", json={"url": "file:demo.mp4"}).json()["id"]
    s = server.wait_state(sid, "stopped", timeout_s=30)
    assert s["detail"] == "end of file"
    assert s["counters"]["frames_in"] == 300


def test_not_a_video_fails_with_reason(server: Server, media_dir: Path) -> None:
    (media_dir / "notes.mp4").write_text("this is not a video\n")
    r = server.http.post("/v1/streams", json={"url": "file:notes.mp4"})
    assert r.status_code == 201
    s = server.wait_state(r.json()["id"], "failed")
    assert "not a readable video" in s["detail"] or "no decodable frame" in s["detail"]
    r = server.http.post("/v1/streams", json={"url": "file:missing.mp4"})
    s = server.wait_state(r.json()["id"], "failed")
    assert "file not found" in s["detail"]


def test_unreachable_camera_reconnects_with_reason(server: Server, closed_port: int) -> None:
    t0 = time.monotonic()
    r = server.http.post("/v1/streams", json={"url": f"rtsp://127.0.0.1:{closed_port}/none"})
    assert r.status_code == 201
    assert time.monotonic() - t0 < 5  # the request never waits for the source
    s = server.wait_state(r.json()["id"], "reconnecting")
    assert "could not connect" in s["detail"] and "retrying" in s["detail"]
    wait_until(lambda: server.stream(s["id"])["counters"]["reconnects"] >= 2, what="retries")


@pytest.mark.parametrize(
    ("body", "status", "needle"),
    [
        ({"url": "ftp://example.com/x"}, 422, "unsupported url scheme"),
        ({"url": "rtsp:///nohost"}, 422, "needs a host"),
        ({"url": "http://cam:99999/x"}, 422, "malformed"),
        ({"url": ""}, 422, "url"),
        ({}, 422, "url"),
        ({"url": "synthetic://demo", "colour": "red"}, 422, "colour"),
        ({"url": "synthetic://nope"}, 422, "must name a scene"),
        ({"url": "synthetic://demo?fps=0"}, 422, "fps"),
        ({"url": "device:///etc/passwd"}, 422, "/dev/video0"),
        ({"url": "synthetic://demo", "tracker": {"window_frames": 0}}, 422, "window_frames"),
        ({"url": "synthetic://demo", "tracker": {"alpha": 3}}, 422, "alpha"),
        ({"url": "synthetic://demo", "tracker": {"lk_win_size_px": 14}}, 422, "odd"),
        ({"url": "synthetic://demo", "rtsp_transport": "sctp"}, 422, "rtsp_transport"),
        ({"url": "synthetic://demo", "loop": "often"}, 422, "loop"),
    ],
)
def test_bad_input_is_a_clear_4xx(
    server: Server, body: dict[str, object], status: int, needle: str
) -> None:
    r = server.http.post("/v1/streams", json=body)
    assert r.status_code == status, r.text
    assert needle in r.text
    assert server.http.get("/v1/streams").json()["streams"] == []


def test_malformed_json_and_patch_errors(server: Server) -> None:
    r = server.http.post(
        "/v1/streams",
        content=b'{"url": "synthetic://demo"',
        headers={"content-type": "application/json"},
    )
    assert r.status_code == 422 and "json" in r.text.lower()
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo"}).json()["id"]
    r = server.http.patch(f"/v1/streams/{sid}", json={"tracker": {"estimation_frames": -1}})
    assert r.status_code == 422 and "estimation_frames" in r.text
    r = server.http.patch(f"/v1/streams/{sid}", json={"url": "synthetic://demo"})
    assert r.status_code == 422 and "url" in r.text
    assert server.http.patch("/v1/streams/nope", json={"name": "x"}).status_code == 404
    r = server.http.get("/v1/streams/nope/snapshot.jpg")
    assert r.status_code == 404 and "nope" in r.json()["detail"]


def test_stream_limit(make_server: Callable[..., Server]) -> None:
    server = make_server(max_streams=2)
    for _ in range(2):
        assert server.http.post("/v1/streams", json={"url": "synthetic://demo"}).status_code == 201
    r = server.http.post("/v1/streams", json={"url": "synthetic://demo"})
    assert r.status_code == 409 and "FLOWSENTRY_MAX_STREAMS" in r.json()["detail"]


def test_url_policy(make_server: Callable[..., Server], media_dir: Path, tmp_path: Path) -> None:
    server = make_server(allowed_hosts=["cams.example.org", "*.site.local"])
    outside = tmp_path / "outside.mp4"
    outside.write_bytes(b"x")
    (media_dir / "link.mp4").symlink_to(outside)
    (media_dir / "sub").mkdir()
    for url, needle in [
        (f"file://{outside}", "inside the media folder"),
        ("file:../outside.mp4", "'..'"),
        ("file:sub/../../outside.mp4", "'..'"),
        ("file:link.mp4", "inside the media folder"),
        ("file://otherhost/x.mp4", "file:///path"),
        ("rtsp://evil.example.com/x", "not in the allowed hosts"),
        ("http://site.local.evil.com/x", "not in the allowed hosts"),
    ]:
        r = server.http.post("/v1/streams", json={"url": url})
        assert r.status_code == 422, (url, r.text)
        assert needle in r.json()["detail"], (url, r.text)
    for url in (
        "rtsp://cams.example.org:1/x",
        "http://a.site.local:1/x",
        f"file://{media_dir}/sub/x.mp4",
    ):
        assert server.http.post("/v1/streams", json={"url": url}).status_code == 201, url


def test_credentials_are_never_returned(
    server: Server, caplog: pytest.LogCaptureFixture, closed_port: int
) -> None:
    caplog.set_level("DEBUG")
    url = f"rtsp://admin:s3cret@127.0.0.1:{closed_port}/live"
    r = server.http.post("/v1/streams", json={"url": url})
    assert r.status_code == 201
    sid = r.json()["id"]
    assert r.json()["url"] == url.replace("s3cret", "***")
    server.wait_state(sid, "reconnecting")
    texts = [server.http.get("/v1/streams").text, server.http.get(f"/v1/streams/{sid}").text]
    texts.append(server.http.get("/metrics").text)
    assert all("s3cret" not in t for t in texts)
    assert "s3cret" not in caplog.text and "admin:***@" in caplog.text


def test_auth(make_server: Callable[..., Server]) -> None:
    server = make_server(api_key="k3y")
    anon = httpx.Client(base_url=server.base, timeout=10)
    r = anon.get("/v1/streams")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert "FLOWSENTRY_API_KEY" in r.json()["detail"]
    assert anon.get("/v1/streams", headers={"Authorization": "Bearer nope"}).status_code == 401
    assert anon.post("/v1/streams", json={"url": "synthetic://demo"}).status_code == 401
    # The key is never taken from a URL (proxies' logs, browsers' histories).
    assert anon.get("/v1/streams", params={"token": "k3y"}).status_code == 401
    assert server.http.get("/v1/streams").status_code == 200  # Authorization: Bearer k3y
    assert server.http.post("/v1/streams", json={"url": "synthetic://demo"}).status_code == 201
    for path in ("/healthz", "/readyz", "/metrics"):
        assert anon.get(path).status_code == 200, path
    anon.close()


def test_auth_off_needs_nothing(server: Server) -> None:
    anon = httpx.Client(base_url=server.base, timeout=10)
    assert anon.get("/v1/streams").status_code == 200
    anon.close()


def test_health_ready_metrics(server: Server) -> None:
    assert server.http.get("/healthz").json() == {"status": "ok"}
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    server.wait_state(sid, "running")
    r = server.http.get("/readyz")
    assert r.status_code == 200 and r.json() == {
        "ready": True,
        "store": True,
        "store_error": "",
        "workers": {sid: True},
        "mqtt": None,  # no broker configured
    }
    wait_until(lambda: server.stream(sid)["counters"]["frames_processed"] > 25, what="frames")
    text = server.http.get("/metrics").text
    lines = {
        ln.split(" ")[0]: float(ln.split(" ")[1]) for ln in text.splitlines() if ln and ln[0] != "#"
    }
    lab = f'{{stream_id="{sid}"}}'
    assert lines[f"flowsentry_stream_frames_total{lab}"] > 25
    assert 15 < lines[f"flowsentry_stream_fps_in{lab}"] < 35  # paced at 25 fps
    assert lines[f'flowsentry_stream_state{{state="running",stream_id="{sid}"}}'] == 1.0
    assert f'flowsentry_frame_publish_latency_ms_bucket{{le="50.0",stream_id="{sid}"}}' in text
    for name in ("frames_dropped", "reconnects", "subscribers", "decode_ms", "track_ms", "fps_out"):
        assert f"flowsentry_stream_{name}" in text


def test_openapi_is_current() -> None:
    committed = REPO / "openapi" / "openapi.json"
    assert committed.exists(), "run: python -m service --openapi openapi/openapi.json"
    assert json.loads(committed.read_text()) == json.loads(openapi_json()), (
        "openapi/openapi.json is stale: run python -m service --openapi openapi/openapi.json"
    )


def test_openapi_documents_the_api() -> None:
    spec = json.loads(openapi_json())
    paths = spec["paths"]
    assert set(paths["/v1/streams"]) == {"get", "post"}
    assert set(paths["/v1/streams/{stream_id}"]) == {"get", "patch", "delete"}
    assert "/v1/streams/{stream_id}/snapshot.jpg" in paths
    overrides = spec["components"]["schemas"]["TrackerOverrides"]["properties"]
    assert "distance_threshold_px" in overrides and "estimation_frames" in overrides
    assert "StreamOut" in spec["components"]["schemas"]
