"""Faults, each against the real components: a camera back at another resolution, a file
cut half-way, a stream deleted while it connects, an MJPEG camera that drops and comes
back, the preview's limits, /readyz following the worker processes, a store on a full or
read-only disk, the service killed with SIGKILL while it writes; and the reconnect
backoff as exact arithmetic."""

from __future__ import annotations

import os
import re
import signal
import sqlite3
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest

from service.worker import Backoff

from .conftest import MjpegServer, Proc, RtspServer, Server, collect, wait_until, worker_pids

# --- the reconnect backoff ------------------------------------------------------------


def test_backoff_doubles_to_the_cap_within_its_jitter() -> None:
    low = Backoff(0.5, 30.0, uniform=lambda a, b: a)
    high = Backoff(0.5, 30.0, uniform=lambda a, b: b)
    # Bases 0.5, 1, 2, 4, 8, 16, then 30 (32 capped); the delay is base x 0.8 .. base x 1.2,
    # never above the cap.
    lows = [0.4, 0.8, 1.6, 3.2, 6.4, 12.8, 24.0, 24.0]
    highs = [0.6, 1.2, 2.4, 4.8, 9.6, 19.2, 30.0, 30.0]
    assert [low.next_delay() for _ in range(8)] == pytest.approx(lows)
    assert [high.next_delay() for _ in range(8)] == pytest.approx(highs)
    high.reset()
    assert high.next_delay() == pytest.approx(0.6)
    drawn: list[tuple[float, float]] = []
    Backoff(1.0, 8.0, jitter=0.25, uniform=lambda a, b: drawn.append((a, b)) or 1.0).next_delay()
    assert drawn == [(0.75, 1.25)]


def test_backoff_jitter_stays_in_its_bounds() -> None:
    b = Backoff(2.0, 10.0)  # the real random draw
    for base in (2.0, 4.0, 8.0):
        assert 0.8 * base <= b.next_delay() <= 1.2 * base
    assert all(8.0 <= b.next_delay() <= 10.0 for _ in range(50))  # base 10: capped at 10


# --- sources ---------------------------------------------------------------------------


def test_camera_back_at_another_resolution(server: Server, rtsp: Callable[..., RtspServer]) -> None:
    cam = rtsp()
    sid = server.http.post("/v1/streams", json={"url": cam.url}).json()["id"]
    with server.ws(f"/v1/streams/{sid}/ws?points=true") as ws:
        collect(ws, lambda m: m["type"] == "frame" and m["width"] == 320, 30)
        cam.kill()
        collect(ws, lambda m: m["type"] == "status" and m["state"] == "reconnecting")
        rtsp(cam.port, size="640x480")
        collect(ws, lambda m: m["type"] == "status" and m["state"] == "running", 60)
        # The tracker restarted at the new size: it answers in the new frame's pixels
        # (points beyond the old width). Not its tracks: the camera's plain ball is reported
        # in a few per cent of its frames at 640x480 (docs/tracker.md, Known limitations),
        # and once (CI, 2026-12-24) in none of 1,500 after the reconnect.
        frames = collect(
            ws,
            lambda m: (
                m["type"] == "frame"
                and m["width"] == 640
                and any(x >= 320 for x, _ in m.get("points", {}).get("xy", []))
            ),
            60,
        )
        t0 = time.monotonic()
        frames += collect(ws, lambda m: time.monotonic() - t0 > 3.0)
    new = [m for m in frames if m["type"] == "frame" and m["width"] == 640]
    assert new and all(m["height"] == 480 for m in new)
    assert all(
        0 <= x <= 640 and 0 <= y <= 480 for m in new for x, y in m.get("points", {}).get("xy", [])
    )
    assert all(
        0 <= t["box"][0] < t["box"][2] <= 640 and 0 <= t["box"][1] < t["box"][3] <= 480
        for m in new
        for t in m["tracks"]
    )
    assert server.stream(sid)["state"] == "running"


def _cut(src: Path, dst: Path, fraction: float) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * fraction)])
    return dst


def test_a_file_cut_half_way(server: Server, media_dir: Path, demo_video_master: Path) -> None:
    """MPEG-TS (packets, no index): the first half plays, then the stream stops at the cut.
    MP4 (index at the end, as VideoWriter writes it): unreadable, failed with the reason."""
    ts = media_dir / "full.ts"
    subprocess.run(
        ["ffmpeg", "-loglevel", "error", "-y", "-i", str(demo_video_master), "-c:v", "mpeg2video"]
        + ["-q:v", "4", str(ts)],
        check=True,
        timeout=120,
    )
    cut_ts = _cut(ts, media_dir / "cut.ts", 0.5)
    cut_mp4 = _cut(demo_video_master, media_dir / "cut.mp4", 0.5)
    a = server.http.post("/v1/streams", json={"url": f"file:{cut_ts.name}", "realtime": False})
    b = server.http.post("/v1/streams", json={"url": f"file:{cut_mp4.name}"})
    s = server.wait_state(a.json()["id"], "stopped", timeout_s=60)
    assert s["detail"] == "end of file"
    assert 60 < s["counters"]["frames_processed"] < 240  # about half of the 300 frames
    s = server.wait_state(b.json()["id"], "failed")
    assert "cut.mp4" in s["detail"]
    assert server.http.get("/readyz").json()["ready"] is True  # no worker process died


def test_delete_while_connecting(
    make_server: Callable[..., Server], rtsp: Callable[..., RtspServer]
) -> None:
    server = make_server(open_timeout_s=30.0)
    cam = rtsp()
    cam.pause()  # accepts the TCP connection, never answers: the open hangs for 30 s
    try:
        sid = server.http.post("/v1/streams", json={"url": cam.url}).json()["id"]
        assert server.stream(sid)["state"] == "starting"
        t0 = time.monotonic()
        assert server.http.delete(f"/v1/streams/{sid}").status_code == 204
        assert time.monotonic() - t0 < 10.0  # far from the 30 s the open may hang
        assert server.http.get(f"/v1/streams/{sid}").status_code == 404
        assert sid not in server.http.get("/readyz").json()["workers"]
        other = server.http.post("/v1/streams", json={"url": "synthetic://demo"}).json()["id"]
        server.wait_state(other, "running")
    finally:
        cam.resume()


def test_mjpeg_camera_drops_and_comes_back(
    server: Server, mjpeg_server: Callable[..., MjpegServer]
) -> None:
    cam = mjpeg_server()
    sid = server.http.post("/v1/streams", json={"url": cam.url}).json()["id"]
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        collect(ws, lambda m: m["type"] == "frame", 30)
        cam.kill()
        down = collect(ws, lambda m: m["type"] == "status" and m["state"] == "reconnecting")
        assert down[-1]["detail"]
        mjpeg_server(cam.port)
        collect(ws, lambda m: m["type"] == "status" and m["state"] == "running", 60)
        collect(ws, lambda m: m["type"] == "frame" and m["tracks"], 60)
    assert server.stream(sid)["counters"]["reconnects"] >= 1


# --- the preview -----------------------------------------------------------------------


def _preview_parts(client: httpx.Client, url: str, seconds: float) -> list[int]:
    """The sizes of the JPEG parts received from ``url`` within ``seconds``."""
    sizes: list[int] = []
    buf = b""
    deadline = time.monotonic() + seconds
    with client.stream("GET", url) as r:
        assert r.status_code == 200, r.read()
        assert r.headers["content-type"].startswith("multipart/x-mixed-replace")
        for chunk in r.iter_bytes():
            buf += chunk
            # Whole header lines only: a chunk may end inside the number.
            found = list(re.finditer(rb"Content-Length: (\d+)\r\n", buf))
            sizes += [int(m.group(1)) for m in found]
            if found:
                buf = buf[found[-1].end() :]
            if time.monotonic() > deadline:
                break
    return sizes


def test_preview_rate_quality_and_auth(make_server: Callable[..., Server]) -> None:
    server = make_server(api_key="k3y", preview_max_fps=5)
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    server.wait_state(sid, "running")
    url = f"/v1/streams/{sid}/preview.mjpg"
    # The rate is capped at FLOWSENTRY_PREVIEW_MAX_FPS (5) even when 25 are asked for.
    n = len(_preview_parts(server.http, url + "?fps=25", 3.0))
    assert 1 <= n <= 5 * 3 + 2, n
    small = _preview_parts(server.http, url + "?fps=5&quality=10", 2.0)
    large = _preview_parts(server.http, url + "?fps=5&quality=95", 2.0)
    assert small and large and max(small) < min(large), (small, large)
    assert server.http.get(url + "?quality=5").status_code == 422
    assert server.http.get("/v1/streams/nope/preview.mjpg").status_code == 404
    anon = httpx.Client(base_url=server.base, timeout=10)
    assert anon.get(url).status_code == 401
    ticket = server.http.post("/v1/ws-ticket").json()["ticket"]
    assert _preview_parts(anon, f"{url}?ticket={ticket}", 1.0)
    assert anon.get(f"{url}?ticket={ticket}").status_code == 401  # spent
    anon.close()


# --- readiness and the worker processes ------------------------------------------------


def test_readyz_follows_the_worker_process(make_server: Callable[..., Server]) -> None:
    server = make_server(worker_processes=1)
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    server.wait_state(sid, "running")
    assert server.http.get("/readyz").status_code == 200
    (pid,) = wait_until(worker_pids, what="the worker process")
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        collect(ws, lambda m: m["type"] == "frame")
        wait_until(lambda: server.http.get("/v1/events").json()["events"], 10, "an event")
        t = time.time()
        os.kill(pid, signal.SIGKILL)
        collect(ws, lambda m: m["type"] == "status" and "worker process exited" in m["detail"])
        # The pool waits 0.5 s before it restarts the process: not ready meanwhile.
        r = server.http.get("/readyz")
        assert r.status_code == 503 and r.json()["workers"] == {sid: False}
        collect(ws, lambda m: m["type"] == "status" and m["state"] == "running", 30)
    r = server.http.get("/readyz")
    assert r.status_code == 200 and r.json()["workers"] == {sid: True}

    # The events the dead process left open were ended when they were last seen.
    def ended_before() -> list[dict[str, object]]:
        events = server.http.get("/v1/events").json()["events"]
        before = [e for e in events if e["start_time"] < t]
        return before if all(e["end_time"] is not None for e in before) else []

    wait_until(ended_before, 10, "the open events ended")


# --- the store on a full or read-only disk ---------------------------------------------


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 512 KiB tmpfs of its own, so that it can be filled or made read-only."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root (CI runs as root)")
    d = tmp_path / "disk"
    d.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(d)], check=True)
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], check=False)


def _fill(disk: Path) -> Path:
    filler = disk / "filler"
    with filler.open("wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 4096)
        except OSError:
            pass  # ENOSPC: full
    return filler


def test_store_on_a_full_then_read_only_disk(
    make_server: Callable[..., Server], small_disk: Path
) -> None:
    db = small_disk / "streams.db"
    server = make_server(db=db)
    create = {"url": "synthetic://demo", "loop": True}
    kept = server.http.post("/v1/streams", json={**create, "name": "kept"}).json()["id"]
    server.wait_state(kept, "running")
    filler = _fill(small_disk)

    r = server.http.post("/v1/streams", json=create)
    assert r.status_code == 503 and "cannot be written" in r.json()["detail"], r.text
    assert server.http.patch(f"/v1/streams/{kept}", json={"name": "x"}).status_code == 503
    assert server.http.delete(f"/v1/streams/{kept}").status_code == 503
    s = server.stream(kept)
    assert s["name"] == "kept" and s["state"] == "running"  # nothing changed, it runs on
    assert [x["id"] for x in server.http.get("/v1/streams").json()["streams"]] == [kept]
    before = s["counters"]["frames_processed"]
    wait_until(lambda: server.stream(kept)["counters"]["frames_processed"] > before + 10)
    assert "disk is full" in server.http.get("/readyz").json()["store_error"]

    filler.unlink()  # space again: writes work, the error clears
    added = server.http.post("/v1/streams", json={**create, "name": "added"})
    assert added.status_code == 201
    assert server.http.get("/readyz").json()["store_error"] == ""
    server.stop()
    stored = {kept: "kept", added.json()["id"]: "added"}

    # A read-only file system (remounted while no server has the file open): the streams
    # are restored and run; writes are refused with the reason.
    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    ro = make_server(db=db)
    names = {x["id"]: x["name"] for x in ro.http.get("/v1/streams").json()["streams"]}
    assert names == stored
    ro.wait_state(kept, "running")
    r = ro.http.post("/v1/streams", json=create)
    assert r.status_code == 503 and "read-only" in r.json()["detail"], r.text
    assert "read-only" in ro.http.get("/readyz").json()["store_error"]
    ro.stop()
    subprocess.run(["mount", "-o", "remount,rw", str(small_disk)], check=True)

    again = make_server(db=db)
    assert {x["id"]: x["name"] for x in again.http.get("/v1/streams").json()["streams"]} == stored


# --- SIGKILL while writing -------------------------------------------------------------


def test_sigkill_during_writes_loses_nothing_acknowledged(env: dict[str, str]) -> None:
    """Creates, renames and deletes run against the real service until it is killed with
    SIGKILL mid-write; after a restart every acknowledged change is there (the one in
    flight may or may not be) and SQLite's integrity check passes."""
    env["FLOWSENTRY_DEMO"] = "0"
    p = Proc(env)
    acked: dict[str, str] = {}  # id -> name, as the service acknowledged
    in_flight: list[tuple[str, str, str]] = []  # (operation, stream id, name)
    done = [0]

    def writer() -> None:
        http = httpx.Client(base_url=p.base, timeout=5)
        try:
            for i in range(1, 100_000):
                ids = sorted(acked)
                if len(ids) < 10:
                    in_flight[:] = [("create", "", f"s{i}")]
                    body = {"url": f"file:none{i}.mp4", "name": f"s{i}"}  # fails: no CPU used
                    r = http.post("/v1/streams", json=body)
                    r.raise_for_status()
                    acked[r.json()["id"]] = f"s{i}"
                elif i % 3:
                    sid = ids[i % len(ids)]
                    in_flight[:] = [("rename", sid, f"r{i}")]
                    http.patch(f"/v1/streams/{sid}", json={"name": f"r{i}"}).raise_for_status()
                    acked[sid] = f"r{i}"
                else:
                    sid = ids[i % len(ids)]
                    in_flight[:] = [("delete", sid, "")]
                    http.delete(f"/v1/streams/{sid}").raise_for_status()
                    del acked[sid]
                in_flight.clear()
                done[0] = i
        except httpx.HTTPError:
            pass  # the service is gone
        finally:
            http.close()

    th = threading.Thread(target=writer)
    th.start()
    wait_until(lambda: done[0] >= 60, 60, "60 acknowledged writes")
    os.killpg(p.proc.pid, signal.SIGKILL)  # lands wherever the writer is
    p.proc.wait(10)
    th.join(20)
    assert done[0] >= 60 and not th.is_alive()

    with sqlite3.connect(env["FLOWSENTRY_DB"]) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    p = Proc(env)
    try:
        got = {s["id"]: s["name"] for s in httpx.get(p.base + "/v1/streams").json()["streams"]}
    finally:
        p.stop()
    for sid in set(got) | set(acked):
        if got.get(sid) == acked.get(sid):
            continue
        # Only the write the kill interrupted may differ, and only by having happened.
        assert in_flight, (sid, got, acked)
        op, op_sid, name = in_flight[0]
        if op == "create":
            assert sid not in acked and got[sid] == name, (sid, got, acked)
        else:
            assert sid == op_sid and got.get(sid) == (name or None), (sid, got, acked, op)
