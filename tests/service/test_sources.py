"""Live sources against real servers: RTSP (gst-rtsp-server) killed and restarted, hung
with SIGSTOP; HTTP MJPEG (ffmpeg)."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from pathlib import Path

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


def _worker_pids() -> list[int]:
    """The service's worker processes: children of this (test) process started by
    multiprocessing's spawn."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmd = (d / "cmdline").read_bytes()
        except (OSError, IndexError, ValueError):
            continue
        if ppid == os.getpid() and b"spawn_main" in cmd:
            pids.append(int(d.name))
    return pids


def test_a_crashed_worker_process_is_restarted(make_server: Callable[..., Server]) -> None:
    server = make_server(worker_processes=1)
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    server.wait_state(sid, "running")
    (pid,) = wait_until(_worker_pids, what="the worker process")
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        collect(ws, lambda m: m["type"] == "frame")
        os.kill(pid, signal.SIGKILL)  # as if a decoder had crashed
        down = collect(ws, lambda m: m["type"] == "status" and m["state"] == "reconnecting")[-1]
        assert "worker process exited" in down["detail"]
        collect(ws, lambda m: m["type"] == "status" and m["state"] == "running", 30)
        collect(ws, lambda m: m["type"] == "frame")
    assert server.http.get("/healthz").status_code == 200
    assert server.http.get("/readyz").json()["ready"] is True
    assert wait_until(_worker_pids, what="a new worker process") != [pid]
