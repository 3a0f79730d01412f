"""Live sources against real servers: RTSP (gst-rtsp-server) killed and restarted, hung
with SIGSTOP; HTTP MJPEG (ffmpeg)."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable

from service.sources import _OptionsGate

from .conftest import RtspServer, Server, accepts, collect, wait_until, worker_pids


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
    make_server: Callable[..., Server], rtsp: Callable[..., RtspServer]
) -> None:
    # The reopen after the read deadline hangs too, for up to 30 s: a DELETE that waited for
    # it would take that long.
    server = make_server(open_timeout_s=30.0)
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
        assert elapsed < 10.0, f"DELETE took {elapsed:.2f} s on a source hung for 30 s"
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


def test_a_crashed_worker_process_is_restarted(make_server: Callable[..., Server]) -> None:
    server = make_server(worker_processes=1)
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    server.wait_state(sid, "running")
    (pid,) = wait_until(worker_pids, what="the worker process")
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        collect(ws, lambda m: m["type"] == "frame")
        os.kill(pid, signal.SIGKILL)  # as if a decoder had crashed
        down = collect(ws, lambda m: m["type"] == "status" and m["state"] == "reconnecting")[-1]
        assert "worker process exited" in down["detail"]
        collect(ws, lambda m: m["type"] == "status" and m["state"] == "running", 30)
        collect(ws, lambda m: m["type"] == "frame")
    assert server.http.get("/healthz").status_code == 200
    assert server.http.get("/readyz").json()["ready"] is True
    assert wait_until(worker_pids, what="a new worker process") != [pid]


def test_tcp_and_udp_cameras_side_by_side(server: Server, rtsp: Callable[..., RtspServer]) -> None:
    """Both kinds open at once through the options gate (no deadlock, all run). Which
    transport FFmpeg used is not visible from here; the gate itself is tested below."""
    cam = rtsp()
    ids = [
        server.http.post("/v1/streams", json={"url": cam.url, "rtsp_transport": t}).json()["id"]
        for t in ("udp", "tcp", "udp", "tcp")
    ]
    for sid in ids:
        try:
            server.wait_state(sid, "running", timeout_s=40)
        except AssertionError:
            # The test camera (gst-rtsp-server) used to abort about once in 15 such starts
            # (shared media; docker/camera/rtsp_camera.py now serves each client its own)
            # and every stream saw "connection refused". Should the camera die again, that
            # is the fixture's failure, not the service's: restart it on its port and the
            # streams must reconnect and run (their reconnect is the service's own).
            if accepts(cam.port):
                raise
            print(
                f"RTSP camera refuses connections (exit {cam.proc.poll()}); restarted",
                file=sys.stderr,
            )
            cam.kill()
            cam = rtsp(cam.port)
            server.wait_state(sid, "running", timeout_s=40)
    assert [server.stream(s)["rtsp_transport"] for s in ids] == ["udp", "tcp", "udp", "tcp"]


def test_options_gate_keeps_udp_opens_alone() -> None:
    gate = _OptionsGate()
    log: list[str] = []
    in_shared = threading.Event()
    release_shared = threading.Event()

    def tcp_open() -> None:
        with gate.shared():
            log.append("tcp in")
            in_shared.set()
            release_shared.wait(5)
            log.append("tcp out")

    def udp_open() -> None:
        with gate.exclusive():
            log.append("udp in")
            log.append("udp out")

    t1 = threading.Thread(target=tcp_open)
    t1.start()
    assert in_shared.wait(5)
    t2 = threading.Thread(target=udp_open)
    t2.start()
    t2.join(0.3)
    assert t2.is_alive() and log == ["tcp in"]  # the UDP open waits for the TCP one
    release_shared.set()
    t1.join(5)
    t2.join(5)
    assert log == ["tcp in", "tcp out", "udp in", "udp out"]
    with gate.shared(), gate.shared():  # TCP opens do not wait for each other
        pass
