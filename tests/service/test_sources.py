"""Live sources against real servers: RTSP (gst-rtsp-server) killed and restarted, hung
with SIGSTOP; HTTP MJPEG (ffmpeg)."""

from __future__ import annotations

import time
from collections.abc import Callable

from .conftest import RtspServer, Server, collect, wait_until


def test_rtsp_reconnects_after_server_restart(
    server: Server, rtsp: Callable[..., RtspServer]
) -> None:
    cam = rtsp()
    sid = server.http.post("/v1/streams", json={"url": cam.url}).json()["id"]
    server.wait_state(sid, "running", timeout_s=30)
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        collect(ws, lambda m: m["type"] == "frame" and m["width"] == 320)
        cam.kill()
        down = collect(ws, lambda m: m["type"] == "status" and m["state"] == "reconnecting")[-1]
        assert down["detail"]
        cam = rtsp(cam.port)  # the same camera comes back
        msgs = collect(ws, lambda m: m["type"] == "status" and m["state"] == "running", 60)
        assert msgs[-1]["state"] == "running"
        collect(ws, lambda m: m["type"] == "frame")
    s = server.stream(sid)
    assert s["counters"]["reconnects"] >= 1 and s["state"] == "running"


def test_rtsp_udp_transport(server: Server, rtsp: Callable[..., RtspServer]) -> None:
    cam = rtsp()
    r = server.http.post("/v1/streams", json={"url": cam.url, "rtsp_transport": "udp"})
    assert r.json()["rtsp_transport"] == "udp"
    sid = r.json()["id"]
    server.wait_state(sid, "running", timeout_s=30)
    wait_until(lambda: server.stream(sid)["counters"]["frames_processed"] > 10, what="frames")


def test_hung_rtsp_server_is_detected_and_delete_is_prompt(
    server: Server, rtsp: Callable[..., RtspServer]
) -> None:
    cam = rtsp()
    other = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True})
    sid = server.http.post("/v1/streams", json={"url": cam.url}).json()["id"]
    server.wait_state(sid, "running", timeout_s=30)
    cam.pause()  # SIGSTOP: the TCP connection stays open, nothing arrives
    try:
        s = server.wait_state(sid, "reconnecting", timeout_s=20)
        assert s["detail"]
        # The API and the other stream are unaffected.
        before = server.stream(other.json()["id"])["counters"]["frames_processed"]
        wait_until(
            lambda: server.stream(other.json()["id"])["counters"]["frames_processed"] > before + 10,
            what="the other stream to keep going",
        )
        t0 = time.monotonic()
        assert server.http.delete(f"/v1/streams/{sid}").status_code == 204
        elapsed = time.monotonic() - t0
        assert elapsed < 2.0, f"DELETE took {elapsed:.2f} s on a hung source"
        assert server.http.get(f"/v1/streams/{sid}").status_code == 404
    finally:
        cam.resume()


def test_http_mjpeg(server: Server, mjpeg: str) -> None:
    r = server.http.post("/v1/streams", json={"url": mjpeg})
    sid = r.json()["id"]
    server.wait_state(sid, "running", timeout_s=30)
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        # The clip's walkers are tracked through the MJPEG stream.
        m = collect(ws, lambda m: m["type"] == "frame" and len(m["tracks"]) > 0, 30)[-1]
    assert (m["width"], m["height"]) == (320, 240)
