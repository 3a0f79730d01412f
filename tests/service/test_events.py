"""Object events (service/events.py, service/recorder.py, service/api/events.py): the
lifecycle on walkers whose paths are known, then a real server that stores them, serves them
filtered and paged with their snapshots, and keeps them within the retention."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from service.events import (
    MAX_KEPT,
    SNAPSHOT_EVERY_S,
    SNAPSHOT_GAIN,
    STILL_S,
    Events,
    view_score,
)
from service.messages import TrackAnalytics
from service.zones import Analytics
from tracker import Track, boxes, demo_scene

from .conftest import Server, collect, wait_until
from .test_zones import FPS, GATE, STOP_ZONE, _gt_tracks

ZONE = {"name": "stop", "points": [list(p) for p in STOP_ZONE.points], "loiter_s": 2.0}
LINE = {"name": "gate", "a": list(GATE.a), "b": list(GATE.b), "inbound": "left"}


def _lifecycle(held: range = range(0)) -> list[tuple[int, dict[str, Any]]]:
    """(frame, message) of the demo scene's ground-truth walkers through the stop zone and
    the gate; walker 1 held by the estimator (same box, "estimated") during ``held``."""
    scene = demo_scene()
    a, ev = Analytics([STOP_ZONE], [GATE]), Events("s1")
    out = []
    for i in range(len(scene)):
        tracks = [
            t if t.id != 1 or i not in held else Track(t.id, t.box, "estimated", 5, 5, i)
            for t in _gt_tracks(scene, i)
        ]
        per, _ = a.update(tracks, scene.width, scene.height, i / FPS)
        out += [(i, m) for m in ev.step(tracks, per, i / FPS, scene.width, scene.height)]
    out += [(len(scene), m) for m in ev.end_all(len(scene) / FPS)]
    return out


def _changes(msgs: list[tuple[int, dict[str, Any]]], track: int) -> list[tuple[int, Any]]:
    return [
        (i, c)
        for i, m in msgs
        if m["event"]["track_id"] == track and m["kind"] == "update"
        for c in m["changes"]
    ]


def test_an_event_begins_once_its_track_has_been_reported_min_frames() -> None:
    """A track reported in fewer than ``min_frames`` frames (a glimpse, a sliver of a
    swaying tree) makes no event; one reported longer makes one that starts at its first
    report and carries what happened before it was announced."""
    ev = Events("s1", min_frames=5)
    box = (10.0, 10.0, 30.0, 60.0)
    gate: TrackAnalytics = {
        "zones": [],
        "loitering": [],
        "direction": None,
        "crossed": [{"line": "gate", "direction": "in"}],
    }
    msgs = []
    for i in range(12):
        tracks = [Track(1, box, "moving", 4, 4, i)] if i < 4 else []  # 4 frames: a glimpse
        tracks += [Track(2, box, "moving", 4, 4, i)] if i < 10 else []
        per = {2: gate} if i == 2 else {}
        msgs += [(i, m) for m in ev.step(tracks, per, i / FPS, 320, 240)]
    msgs += [(12, m) for m in ev.end_all(12 / FPS)]
    assert [(i, m["kind"], m["event"]["track_id"]) for i, m in msgs] == [
        (4, "new", 2),
        (10, "end", 2),
    ]
    first = msgs[0][1]["event"]
    assert first["start_time"] == 0.0
    assert [c["line"] for c in first["crossings"]] == ["gate"]  # crossed while pending
    assert Events("s1").min_frames == 1  # the class's default: every report at once


def test_one_event_per_walker_with_its_zone_loitering_and_crossing() -> None:
    msgs = _lifecycle()
    kinds = [(m["event"]["track_id"], m["kind"]) for _, m in msgs if m["kind"] != "update"]
    assert kinds == [(1, "new"), (2, "new"), (1, "end"), (2, "end")]
    changes = _changes(msgs, 1)
    entered = next(i for i, c in changes if c == {"what": "entered", "zone": "stop"})
    left = next(i for i, c in changes if c == {"what": "left", "zone": "stop"})
    loiter = next(i for i, c in changes if c == {"what": "loitering", "zone": "stop"})
    assert loiter == entered + int(STOP_ZONE.loiter_s * FPS) < left
    crossings = [(i, c) for i, c in changes if c["what"] == "crossed"]
    assert [c["direction"] for _, c in crossings] == ["in", "out"]
    assert _changes(msgs, 2) == []  # walker 2 passes by the gate's extension only
    end = next(m["event"] for _, m in msgs if m["kind"] == "end" and m["track"]["id"] == 1)
    assert end["entered_zones"] == ["stop"] and end["current_zones"] == []
    assert [c["direction"] for c in end["crossings"]] == ["in", "out"]
    assert end["end_time"] == end["last_seen"] and end["start_time"] == 0.0
    assert end["max_area"] >= end["area"] > 0
    ts = [p[0] for p in end["positions"]]
    assert len(ts) == 20 and all(b - a >= 0.5 - 1e-9 for a, b in zip(ts, ts[1:], strict=False))
    assert ts[-1] >= end["last_seen"] - 0.5  # the latest places


def test_a_held_walker_becomes_stationary_then_moving_and_stays_one_event() -> None:
    held = range(100, 140)
    msgs = _lifecycle(held)
    changes = _changes(msgs, 1)
    still = [i for i, c in changes if c["what"] == "stationary"]
    moving = [i for i, c in changes if c["what"] == "moving"]
    assert still == [held.start + round(STILL_S * FPS)]
    assert moving == [held.stop + round(STILL_S * FPS)]
    # Held in the zone, it never left it (walker 1 stands in it during 90-150).
    assert [c for i, c in changes if c["what"] == "left" and i < 150] == []
    assert sum(m["kind"] == "new" and m["track"]["id"] == 1 for _, m in msgs) == 1


def test_the_snapshot_is_the_best_view_taken_at_a_bounded_rate() -> None:
    """An object walking towards the camera grows 2 % a frame for 4 s: a picture at once,
    a better one at most every SNAPSHOT_EVERY_S, and the largest view (within
    SNAPSHOT_GAIN) at the end, each grabbed only when the view is that much better; a
    larger box cut by the frame's edge loses to a smaller one seen whole."""
    ev, taken, grabs = Events("s1"), [], []
    for i in range(100):
        t, half = i / FPS, 20 * 1.02**i
        box = (300 - half / 2, 200 - half, 300 + half / 2, 200 + half)
        ev.step(
            [Track(1, box, "moving", 0, 9, i)],
            {},
            t,
            640,
            480,
            grab=lambda i=i: grabs.append(i) or i,
        )
        taken += [(t, d.picture) for d in ev.snapshots_due(t)]
    ev.end_all(100 / FPS)
    taken += [(100 / FPS, d.picture) for d in ev.snapshots_due(100 / FPS)]
    area = [(2 * 20 * 1.02**i) ** 2 / 2 for i in range(100)]
    assert taken[0] == (0.0, 0) and area[taken[-1][1]] * SNAPSHOT_GAIN >= area[99]
    assert all(area[b] >= area[a] * SNAPSHOT_GAIN for a, b in zip(grabs, grabs[1:], strict=False))
    assert len(grabs) == 34  # frames 0, 3, ..., 99: the area grows 4 % a frame, 10 % a grab
    gaps = [b[0] - a[0] for a, b in zip(taken, taken[1:-1], strict=False)]
    assert gaps and all(g >= SNAPSHOT_EVERY_S - 1e-9 for g in gaps)
    assert len(taken) <= 100 / FPS / SNAPSHOT_EVERY_S + 2
    whole, cut = (100, 100, 200, 300), (0, 100, 130, 360)  # cut: 1.7 x larger, at the edge
    assert view_score(whole, "moving", 640, 480) > view_score(cut, "moving", 640, 480)
    assert view_score(whole, "moving", 640, 480) > view_score(whole, "estimated", 640, 480)
    # A 1920-wide frame tracked at a fifth of its size: a box the tracker cut at its right
    # edge ends up to 5 px short of the frame's, and is cut for the choice too.
    near = (1700.0, 100.0, 1916.0, 900.0)
    assert view_score(near, "moving", 1920, 1080) == boxes.area(near)
    assert view_score(near, "moving", 1920, 1080, edge_px=5.0) == boxes.area(near) / 2


def test_a_crowd_keeps_at_most_max_kept_pictures_and_every_object_gets_one() -> None:
    """Twelve objects growing 2 % a frame (each wants a new picture every few frames): at
    most MAX_KEPT pictures are kept between frames, and each object has its first picture
    at once and more later."""
    ev, per_object = Events("s1"), Counter[str]()
    for i in range(100):
        tracks = []
        for k in range(12):
            half = 5 * 1.02**i
            x = 30 + 50 * k
            tracks.append(
                Track(k + 1, (x - half / 2, 400 - 2 * half, x + half / 2, 400), "moving", 0, 9, i)
            )
        ev.step(tracks, {}, i / FPS, 640, 480, grab=lambda i=i: [i])  # a new object per frame
        due = ev.snapshots_due(i / FPS)
        per_object.update(d.event_id for d in due)
        if i == 0:
            assert len(due) == 12  # every first picture at once
        kept = {id(lv.best[0]) for lv in ev._live.values() if lv.best}
        assert len(kept) <= MAX_KEPT, i
    assert len(per_object) == 12 and min(per_object.values()) >= 2


def _post(server: Server, **extra: Any) -> str:
    body = {"url": "file:demo.mp4", "realtime": False, "zones": [ZONE], "lines": [LINE]}
    r = server.http.post("/v1/streams", json={**body, **extra})
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def _events(server: Server, **params: Any) -> dict[str, Any]:
    r = server.http.get("/v1/events", params=params)
    assert r.status_code == 200, r.text
    return dict(r.json())


def test_events_are_stored_and_served_filtered_and_paged(server: Server, demo_video: Path) -> None:
    t0 = time.time()
    sid = _post(server)
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        msgs = collect(ws, lambda m: m["type"] == "status" and m["state"] == "stopped", 60)
    sent = {m["event"]["id"]: m for m in msgs if m["type"] == "event"}
    assert sent and all(m["kind"] == "end" for m in sent.values())  # the file ended
    page = wait_until(
        lambda: (
            (p := _events(server, stream=sid))
            and len(p["events"]) == len(sent)
            and all(e["kind"] == "end" for e in p["events"])
            and p
        ),
        10,
        "every event stored as it ended",
    )
    stored = {e["id"]: e for e in page["events"]}
    assert set(stored) == set(sent) and page["next"] is None
    for event_id, m in sent.items():
        want = {k: v for k, v in m["event"].items() if k != "has_snapshot"}
        assert {k: v for k, v in stored[event_id].items() if k in want} == want
    starts = [e["start_time"] for e in page["events"]]
    assert starts == sorted(starts, reverse=True)  # newest first
    # One event read on its own is the one listed; its snapshot may have been written in
    # between (the flag is set once the picture is stored), never unwritten.
    listed = page["events"][0]
    single = server.http.get(f"/v1/events/{listed['id']}").json()
    assert {k: v for k, v in single.items() if k != "has_snapshot"} == {
        k: v for k, v in listed.items() if k != "has_snapshot"
    }
    assert single["has_snapshot"] or not listed["has_snapshot"]
    # Filters.
    in_stop = _events(server, zone="stop")["events"]
    assert in_stop and all("stop" in e["entered_zones"] for e in in_stop)
    assert len(in_stop) == sum("stop" in e["entered_zones"] for e in stored.values())
    assert _events(server, zone="nowhere")["events"] == []
    assert len(_events(server, kind="end")["events"]) == len(sent)
    assert _events(server, kind="new")["events"] == []
    assert _events(server, stream="other")["events"] == []
    assert _events(server, until=t0 - 1)["events"] == []
    assert len(_events(server, since=t0 - 1)["events"]) == len(sent)
    assert _events(server, since=time.time() + 60)["events"] == []
    # Paging: one at a time, every event once, in the same order.
    seen, cursor = [], None
    while True:
        p = _events(server, limit=1, **({} if cursor is None else {"cursor": cursor}))
        seen += [e["id"] for e in p["events"]]
        if (cursor := p["next"]) is None:
            break
    assert seen == [e["id"] for e in page["events"]]
    # Refused with a reason.
    for bad in ({"kind": "begin"}, {"limit": 0}, {"cursor": "x"}, {"since": "nan"}):
        r = server.http.get("/v1/events", params=bad)
        assert r.status_code == 422, (bad, r.text)
    assert server.http.get("/v1/events/nope").status_code == 404
    assert "flowsentry_events_dropped_total 0.0" in server.http.get("/metrics").text


def test_each_event_has_a_snapshot_of_its_object(server: Server, demo_video: Path) -> None:
    sid = _post(server)
    server.wait_state(sid, "stopped", timeout_s=60)
    events = wait_until(
        lambda: (
            (p := _events(server, stream=sid)["events"])
            and all(e["has_snapshot"] and e["end_time"] is not None for e in p)
            and p
        ),
        10,
        "every event ended, with its snapshot",
    )
    for e in events:
        r = server.http.get(f"/v1/events/{e['id']}/snapshot.jpg")
        assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
        assert r.headers["cache-control"] == "max-age=86400"  # ended: it will not change
        image = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR)
        assert (image.shape[1], image.shape[0]) == (e["width"], e["height"])
        # The box is drawn in green where the object was (the largest view: within the
        # latest box's size, somewhere on its path). Its lines straddle the box's edges:
        # the green spans the box plus one line's thickness (service/worker.py).
        green = (image[:, :, 1] > 150) & (image[:, :, 0] < 90) & (image[:, :, 2] < 90)
        ys, xs = np.nonzero(green)
        assert len(xs) > 50, e["id"]
        line = max(2, round(max(image.shape[:2]) / 400))
        w, h = xs.max() - xs.min() - line, ys.max() - ys.min() - line
        assert e["max_area"] * 0.5 <= w * h <= e["max_area"] * 1.5, (w, h, e["max_area"])
    assert server.http.get("/v1/events/nope/snapshot.jpg").status_code == 404


def test_retention_keeps_the_newest_events_and_their_pictures_only(
    make_server: Callable[..., Server], demo_video: Path, tmp_path: Path
) -> None:
    server = make_server(events_max=2)
    sid = _post(server)
    server.wait_state(sid, "stopped", timeout_s=60)
    sid2 = _post(server)
    server.wait_state(sid2, "stopped", timeout_s=60)
    time.sleep(2.5)  # two flushes
    events = _events(server)["events"]
    assert len(events) == 2 and {e["stream_id"] for e in events} == {sid2}
    pictures = sorted(p.stem for p in server.settings.snapshot_dir.glob("*.jpg"))
    assert pictures == sorted(e["id"] for e in events)


def test_old_events_go_even_when_nothing_new_is_written(
    make_server: Callable[..., Server], demo_video: Path
) -> None:
    server = make_server(events_max_age_days=5 / 86400)  # 5 s
    sid = _post(server)
    server.wait_state(sid, "stopped", timeout_s=60)  # no event after this
    wait_until(lambda: _events(server)["events"], 10, "the events stored")
    wait_until(lambda: not _events(server)["events"], 15, "the old events removed")
    # Their pictures go right after their rows (the same pass of the retention, which a
    # GET may see half way).
    wait_until(
        lambda: not list(server.settings.snapshot_dir.glob("*.jpg")), 5, "their pictures removed"
    )


def test_events_outlive_a_restart_and_a_deleted_stream_ends_its_events(
    make_server: Callable[..., Server],
) -> None:
    server = make_server()
    body = {"url": "synthetic://demo?fps=50", "loop": True, "zones": [ZONE]}
    sid = server.http.post("/v1/streams", json=body).json()["id"]
    live = wait_until(
        lambda: [e for e in _events(server, stream=sid)["events"] if e["end_time"] is None],
        20,
        "a live event stored",
    )
    server.stop()  # events left open by a stop are ended at the next start
    again = make_server()
    old = [e for e in _events(again, stream=sid)["events"] if e["id"] == live[0]["id"]]
    assert old and old[0]["end_time"] is not None and old[0]["kind"] == "end"
    assert old[0]["end_time"] == old[0]["last_seen"] and old[0]["current_zones"] == []
    wait_until(
        lambda: any(e["end_time"] is None for e in _events(again, stream=sid)["events"]),
        20,
        "new events after the restart",
    )
    assert again.http.delete(f"/v1/streams/{sid}").status_code == 204
    left = _events(again, stream=sid)["events"]
    assert left and all(e["end_time"] is not None for e in left)
