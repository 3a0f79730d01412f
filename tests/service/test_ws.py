"""WebSocket: frames with the right boxes on a known scene, status and track events,
thinning, close codes, and a slow client that must not slow anyone else."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from service.av_source import AvSource
from tracker import Tracker, TrackerConfig
from tracker.synth import demo_scene

from .conftest import Server, collect, conforms, wait_until


def _offline_boxes(video: Path) -> list[list[tuple[int, list[float], str]]]:
    """The library's tracks on the frames as the service decodes them (PyAV, reduced to
    the processing size)."""
    cfg = TrackerConfig()
    source = AvSource.for_file(video, cfg)
    source.open()
    tracker = Tracker(cfg)
    out = []
    while (frame := source.read()) is not None:
        r = tracker.step(frame.image, frame.full_size)
        out.append([(t.id, [round(v, 1) for v in t.box], t.state) for t in r.tracks])
    source.close()
    return out


def test_frames_carry_the_trackers_boxes(server: Server, demo_video: Path) -> None:
    # Not real time: the tracker sees every frame, so its output is deterministic.
    r = server.http.post("/v1/streams", json={"url": "file:demo.mp4", "realtime": False})
    sid = r.json()["id"]
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        msgs = collect(ws, lambda m: m["type"] == "status" and m["state"] == "stopped", 40)
    frames = [m for m in msgs if m["type"] == "frame"]
    s = server.stream(sid)
    assert s["counters"]["frames_dropped"] == 0 and s["counters"]["frames_processed"] == 300
    assert len(frames) >= 200  # the first ones may precede the subscription
    m = frames[-1]
    assert m["stream_id"] == sid and (m["width"], m["height"]) == (320, 240)
    assert isinstance(m["ts"], float) and abs(m["ts"] - time.time()) < 60
    assert m["latency_ms"] >= 0 and set(m["global_motion"]) >= {"dx", "dy", "valid"}
    # In order; a frame the client was too slow for may be dropped (not real time, the
    # worker outruns it), and then a lag message reports it.
    seqs = [f["seq"] for f in frames]
    assert seqs == sorted(set(seqs))
    missing = seqs[-1] - seqs[0] + 1 - len(seqs)
    reported = sum(m["dropped"] for m in msgs if m["type"] == "lag")
    assert missing <= reported, (missing, reported)

    # Exactly what the library computes on the same decoded frames.
    offline = _offline_boxes(demo_video)
    for f in frames:
        got = [(t["id"], t["box"], t["state"]) for t in f["tracks"]]
        assert got == offline[f["frame_index"]], f["frame_index"]

    # And the boxes are on the walkers (centre-hit rule, after a warm-up).
    scene = demo_scene(frames=300)
    hits = total = good = boxes = 0
    for f in frames:
        if f["frame_index"] < 30:
            continue
        every = scene.ground_truth(f["frame_index"])
        gts = [g for g in every if g.visible > 0.5]
        bx = [t["box"] for t in f["tracks"]]

        def inside(b: list[float], g: Any) -> bool:
            cx, cy = (g.box[0] + g.box[2]) / 2, (g.box[1] + g.box[3]) / 2
            return b[0] <= cx <= b[2] and b[1] <= cy <= b[3]

        total += len(gts)
        hits += sum(any(inside(b, g) for b in bx) for g in gts)
        boxes += len(bx)
        good += sum(any(inside(b, g) for g in every) for b in bx)  # held behind the pillar too
    assert hits / total > 0.7 and good / max(boxes, 1) > 0.7, (hits, total, good, boxes)

    # Track events: every id seen in frames was announced.
    new_ids = {m["track"]["id"] for m in msgs if m["type"] == "event" and m["kind"] == "new"}
    seen = {t["id"] for f in frames[5:] for t in f["tracks"]}
    assert seen and seen <= new_ids | {t["id"] for t in frames[0]["tracks"]}
    ends = [m for m in msgs if m["type"] == "event" and m["kind"] == "end"]
    assert all(set(e["track"]) >= {"id", "box", "state"} for e in ends)


def test_status_first_then_points_and_max_fps(server: Server) -> None:
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]
    server.wait_state(sid, "running")
    with server.ws(f"/v1/streams/{sid}/ws?points=true") as ws:
        first = json.loads(ws.recv(timeout=5))
        assert first["type"] == "status" and first["state"] == "running"
        # The worker starts adding points once it learns of this subscriber (a frame or two).
        m = collect(
            ws, lambda m: m["type"] == "frame" and len(m.get("points", {}).get("xy", [])) > 0
        )[-1]
        p = m["points"]
        assert len(p["xy"]) == len(p["moving"]) == len(p["estimator"]) == len(p["track_id"])
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        m = collect(ws, lambda m: m["type"] == "frame")[-1]
        assert "points" not in m
    with server.ws(f"/v1/streams/{sid}/ws?max_fps=5") as ws:
        t0 = time.monotonic()
        msgs = collect(ws, lambda m: time.monotonic() - t0 > 3.0)
        n = sum(m["type"] == "frame" for m in msgs)
        assert 8 <= n <= 20, n  # 25 fps thinned to 5 fps over ~3 s


def test_close_codes(make_server: Callable[..., Server]) -> None:
    server = make_server(api_key="k3y", max_subscribers=1)
    sid = server.http.post("/v1/streams", json={"url": "synthetic://demo", "loop": True}).json()[
        "id"
    ]

    def close_of(path: str, auth: bool = False) -> tuple[int, str]:
        with server.ws(path, auth) as ws, pytest.raises(ConnectionClosed):
            while True:
                ws.recv(timeout=5)
        assert ws.close_code is not None
        return ws.close_code, ws.close_reason or ""

    assert close_of(f"/v1/streams/{sid}/ws")[0] == 4401
    assert close_of(f"/v1/streams/{sid}/ws?token=k3y")[0] == 4401  # never the key in a URL
    assert close_of("/v1/streams/nope/ws", auth=True)[0] == 4404
    with server.ws(f"/v1/streams/{sid}/ws", auth=True) as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "status"
        assert close_of(f"/v1/streams/{sid}/ws", auth=True)[0] == 4429
        assert server.http.delete(f"/v1/streams/{sid}").status_code == 204
        with pytest.raises(ConnectionClosed):
            while True:
                ws.recv(timeout=5)
        assert (ws.close_code, ws.close_reason) == (1000, "stream deleted")


def test_slow_client_loses_frames_not_the_others(make_server: Callable[..., Server]) -> None:
    server = make_server(subscriber_queue=16)
    # Large messages (many points, ~40 kB each at 50 fps) fill the socket buffers quickly.
    body = {
        "url": "synthetic://demo?fps=50&width=640&height=480",
        "loop": True,
        "tracker": {"max_corners": 1000, "min_distance_px": 5},
    }
    sid = server.http.post("/v1/streams", json=body).json()["id"]
    server.wait_state(sid, "running")
    # The slow client: a small receive buffer, and it does not read for a while.
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 65536)
    sock.connect(("127.0.0.1", int(server.base.rsplit(":", 1)[1])))
    with connect(
        f"{server.ws_base}/v1/streams/{sid}/ws?points=true", sock=sock, max_queue=1
    ) as slow:
        with server.ws(f"/v1/streams/{sid}/ws") as fast:
            # 300 frames of ~40 kB are ~12 MB: more than the socket buffers between the
            # server and the stalled client can hold (~4.5 MB here), whatever the frame rate.
            n = 0

            def enough(m: dict[str, Any]) -> bool:
                nonlocal n
                n += m["type"] == "frame"
                return n >= 300

            msgs = collect(fast, enough, 120)
        frames = [m for m in msgs if m["type"] == "frame"]
        assert not [m for m in msgs if m["type"] == "lag"], "the fast client must not lose messages"
        seqs = [m["seq"] for m in frames]
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
        # The slow client was cut to its queue; it is told how much it lost.
        lag = collect(slow, lambda m: m["type"] == "lag", 30)[-1]
        conforms("lag", json.dumps(lag))
        assert lag["dropped"] > 10 and lag["dropped_total"] >= lag["dropped"]
    wait_until(lambda: server.stream(sid)["counters"]["subscribers"] == 0, what="unsubscribe")
