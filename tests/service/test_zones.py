"""Zones and lines (service/zones.py): exact crossings, occupancy and dwell on walkers whose
paths are known, masks, bad definitions refused with 422, and the WebSocket frames of a real
stream carrying what the same engine computes on the library's tracks."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from service.av_source import AvSource
from service.zones import Analytics, Line, Zone, line_problem, polygon_problem
from tracker import Track, Tracker, TrackerConfig, demo_scene

from .conftest import Server, collect, wait_until

FPS = 25.0
# In the demo scene walker 1 walks along y = 0.82 (its feet): right from x 0.09 to 0.47
# (frames 0-90), stands there (90-150), right again to 0.89 (240), then back left. Walker 2
# walks along y = 0.36, left to x 0.10 (150), then right.
STOP_ZONE = Zone("stop", ((0.40, 0.70), (0.55, 0.70), (0.55, 0.95), (0.40, 0.95)), loiter_s=2.0)
GATE = Line("gate", (0.6, 0.6), (0.6, 1.0), inbound="left")  # left of a->b (down) = right


def _gt_tracks(scene: Any, i: int, state: str = "moving") -> list[Track]:
    return [Track(g.id, g.box, state, 0, 10, i) for g in scene.ground_truth(i)]  # type: ignore[arg-type]


def _run(zones: list[Zone], lines: list[Line]) -> list[tuple[dict[int, Any], dict[str, Any]]]:
    scene = demo_scene()
    a = Analytics(zones, lines)
    out = []
    for i in range(len(scene)):
        tracks = a.visible(tuple(_gt_tracks(scene, i)), scene.width, scene.height)
        out.append(a.update(tracks, scene.width, scene.height, i / FPS))
    return out


def test_a_line_counts_each_crossing_of_its_segment_once_and_by_direction() -> None:
    frames = _run([], [GATE])
    counts = [f[1]["lines"]["gate"] for f in frames]
    assert counts[-1] == {"in": 1, "out": 1}  # walker 1 over and back; walker 2 passes
    # x = 0.6 on the line's extension (y 0.36), which does not count.
    first_in = next(i for i, c in enumerate(counts) if c["in"] == 1)
    first_out = next(i for i, c in enumerate(counts) if c["out"] == 1)
    assert 165 < first_in < 185 and 245 < first_out < 265
    assert all(c["in"] <= 1 and c["out"] <= 1 for c in counts)


def test_a_crossing_made_while_the_track_is_not_reported_still_counts() -> None:
    """The tracker may stop reporting a track for a few frames (a box implausible for a
    frame, a hold that lapsed) and report it again with the same id: a crossing across the
    gap counts, as flowsentry_eval counts the same track; after a restart nothing carries."""
    scene = demo_scene()
    gap = range(168, 178)  # walker 1 crosses x = 0.6 in here
    for forget, want in ((False, {"in": 1, "out": 1}), (True, {"in": 0, "out": 1})):
        a = Analytics([], [GATE])
        counts: dict[str, int] = {}
        for i in range(len(scene)):
            if forget and i == gap.stop:
                a.forget_tracks()  # the tracker restarted: no track state carries over
            tracks = [t for t in _gt_tracks(scene, i) if not (t.id == 1 and i in gap)]
            counts = a.update(tracks, scene.width, scene.height, i / FPS)[1]["lines"]["gate"]
        assert counts == want, (forget, counts)


def test_a_zone_is_occupied_while_its_walker_stands_in_it_and_loiters_after_its_dwell() -> None:
    frames = _run([STOP_ZONE], [])
    occ = [f[1]["zones"]["stop"]["occupancy"] for f in frames]
    inside = [i for i, o in enumerate(occ) if o]
    assert occ[120] == 1 and frames[120][1]["zones"]["stop"]["tracks"] == [1]
    assert frames[120][0][1]["zones"] == ["stop"] and frames[120][0][2]["zones"] == []
    entered = inside[0]
    assert 70 < entered < 85  # walker 1 reaches x 0.40 near frame 75, plus the inertia
    loiter = [i for i, f in enumerate(frames) if "stop" in f[0].get(1, {}).get("loitering", [])]
    assert loiter[0] == entered + int(STOP_ZONE.loiter_s * FPS)
    # One stay from arrival to departure, no flapping at the edges (inertia 3).
    first_stay = [i for i in inside if i < 200]
    assert first_stay == list(range(entered, first_stay[-1] + 1))


def test_a_held_track_keeps_its_zone_and_the_direction_follows_the_walk() -> None:
    scene = demo_scene()
    a = Analytics([STOP_ZONE], [])
    for i in range(0, 130):
        state = "estimated" if i >= 100 else "moving"  # the estimator holds it, same box
        per, where = a.update(_gt_tracks(scene, i, state), scene.width, scene.height, i / FPS)
        if i == 60:
            d = per[1]["direction"]
            assert d["angle_deg"] == 0.0 and d["speed_px_s"] == pytest.approx(
                0.38 * 320 / 90 * FPS, rel=0.1
            )  # x 0.09 -> 0.47 in 90 frames, to the right
            assert per[2]["direction"]["angle_deg"] == 180.0  # walker 2 walks left
    assert where["zones"]["stop"]["occupancy"] == 1
    assert per[1]["direction"]["speed_px_s"] == 0.0


def test_a_mask_hides_what_is_in_it() -> None:
    mask = Zone("tv", ((0.0, 0.0), (1.0, 0.0), (1.0, 0.5), (0.0, 0.5)), kind="mask")
    scene = demo_scene()
    a = Analytics([mask], [])
    tracks = a.visible(tuple(_gt_tracks(scene, 30)), scene.width, scene.height)
    assert [t.id for t in tracks] == [1]  # walker 2's feet are at y 0.36
    assert not a.active  # a mask alone adds nothing to the messages


def test_counts_reset_on_request() -> None:
    a = Analytics([], [GATE])
    scene = demo_scene()
    for i in range(len(scene)):
        a.update(_gt_tracks(scene, i), scene.width, scene.height, i / FPS)
    assert a.counts["gate"] == {"in": 1, "out": 1}
    a.reset_counts()
    assert a.counts["gate"] == {"in": 0, "out": 0}


def test_geometry_checks() -> None:
    assert polygon_problem([(0, 0), (1, 0), (1, 1), (0, 1)]) is None
    assert "intersects itself" in (polygon_problem([(0, 0), (1, 1), (1, 0), (0, 1)]) or "")
    assert "no area" in (polygon_problem([(0, 0), (0.5, 0.5), (1, 1)]) or "")
    assert "[0, 1]" in (polygon_problem([(0, 0), (1.2, 0), (1, 1)]) or "")
    assert "3 to 100" in (polygon_problem([(0, 0), (1, 1)]) or "")
    assert line_problem((0.1, 0.1), (0.9, 0.9)) is None
    assert "length" in (line_problem((0.5, 0.5), (0.5, 0.5)) or "")


BAD = [
    ({"zones": [{"name": "bow", "points": [[0, 0], [1, 1], [1, 0], [0, 1]]}]}, "intersects"),
    ({"zones": [{"name": "out", "points": [[0, 0], [1.5, 0], [1, 1]]}]}, "less than or equal"),
    ({"lines": [{"name": "dot", "a": [0.5, 0.5], "b": [0.5, 0.5]}]}, "no length"),
    (
        {
            "zones": [
                {
                    "name": "many",
                    "points": [
                        [0.5 + 0.4 * math.cos(k / 1e3), 0.5 + 0.4 * math.sin(k / 1e3)]
                        for k in range(10_000)
                    ],
                }
            ]
        },
        "at most 100",
    ),
    ({"zones": [{"name": "a b", "points": [[0, 0], [1, 0], [1, 1]]}]}, "pattern"),
    (
        {
            "lines": [
                {"name": "g", "a": [0, 0], "b": [1, 1]},
                {"name": "g", "a": [0, 1], "b": [1, 0]},
            ]
        },
        "unique",
    ),  # fmt: skip
]


@pytest.mark.parametrize(("extra", "words"), BAD)
def test_bad_definitions_get_a_clear_422(server: Server, extra: dict[str, Any], words: str) -> None:
    r = server.http.post("/v1/streams", json={"url": "synthetic://demo", **extra})
    assert r.status_code == 422, r.text
    assert words in r.text
    assert server.http.get("/v1/streams").json()["streams"] == []


def _offline(video: Path, zones: list[Zone], lines: list[Line]) -> dict[int, dict[str, Any]]:
    """Per frame index: the zones and lines part of the frame message, from the library's
    tracks on the frames as the service decodes them (times: frame index / 50 fps)."""
    cfg = TrackerConfig()
    src = AvSource.for_file(video, cfg)
    src.open()
    tracker, a, out = Tracker(cfg), Analytics(zones, lines), {}
    while (frame := src.read()) is not None:
        r = tracker.step(frame.image, frame.full_size)
        tracks = a.visible(r.tracks, r.width, r.height)
        per, where = a.update(tracks, r.width, r.height, 0.0)
        out[frame.index] = {"lines": where["lines"], "zones": where["zones"], "per": per}
    src.close()
    return out


def test_the_websocket_frames_carry_zones_and_line_counts(server: Server, demo_video: Path) -> None:
    zone = {"name": "stop", "points": [list(p) for p in STOP_ZONE.points]}
    line = {"name": "gate", "a": list(GATE.a), "b": list(GATE.b), "inbound": "left"}
    body = {"url": "file:demo.mp4", "realtime": False, "zones": [zone], "lines": [line]}
    r = server.http.post("/v1/streams", json=body)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    assert (
        r.json()["zones"][0]["points"][0] == [0.4, 0.7]
        and r.json()["lines"][0]["inbound"] == "left"
    )
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        msgs = collect(ws, lambda m: m["type"] == "status" and m["state"] == "stopped", 40)
    frames = [m for m in msgs if m["type"] == "frame"]
    assert len(frames) >= 200
    offline = _offline(demo_video, [STOP_ZONE], [GATE])
    for f in frames:
        want = offline[f["frame_index"]]
        assert f["lines"] == want["lines"] and f["zones"] == want["zones"], f["frame_index"]
        for t in f["tracks"]:
            assert t["zones"] == want["per"][t["id"]]["zones"]
    assert frames[-1]["lines"]["gate"]["in"] >= 1  # walker 1 was tracked over the gate
    assert any(f["zones"]["stop"]["occupancy"] for f in frames)


def test_zones_change_live_and_counts_reset_on_request(
    make_server: Callable[..., Server],
) -> None:
    server = make_server()
    line = {"name": "gate", "a": list(GATE.a), "b": list(GATE.b)}
    body = {"url": "synthetic://demo?fps=100", "loop": True, "lines": [line]}
    sid = server.http.post("/v1/streams", json=body).json()["id"]
    with server.ws(f"/v1/streams/{sid}/ws") as ws:
        # Walker 1 crosses the gate once each way per 3 s loop (300 frames at 100 fps).
        collect(ws, lambda m: m["type"] == "frame" and m["lines"]["gate"]["in"] >= 1, 60)
        assert server.http.post(f"/v1/streams/{sid}/counters/reset").status_code == 204
        collect(ws, lambda m: m["type"] == "frame" and m["lines"]["gate"] == {"in": 0, "out": 0})
        zone = {"name": "stop", "points": [list(p) for p in STOP_ZONE.points]}
        r = server.http.patch(f"/v1/streams/{sid}", json={"zones": [zone]})
        assert r.status_code == 200 and r.json()["zones"][0]["name"] == "stop"
        assert r.json()["lines"][0]["name"] == "gate"  # lines unchanged
        got = collect(ws, lambda m: m["type"] == "frame" and "stop" in m.get("zones", {}), 30)
        assert "gate" in got[-1]["lines"]
        r = server.http.patch(f"/v1/streams/{sid}", json={"zones": [], "lines": []})
        assert r.status_code == 200 and r.json()["zones"] == r.json()["lines"] == []
        collect(ws, lambda m: m["type"] == "frame" and "lines" not in m, 30)
    assert server.http.post("/v1/streams/nope/counters/reset").status_code == 404
    bad = {"zones": [{"name": "bow", "points": [[0, 0], [1, 1], [1, 0], [0, 1]]}]}
    r = server.http.patch(f"/v1/streams/{sid}", json=bad)
    assert r.status_code == 422 and "intersects" in r.text
    # Stored: a service started on the same store has the stream with its zones.
    zone = {"name": "stop", "points": [list(p) for p in STOP_ZONE.points]}
    assert server.http.patch(f"/v1/streams/{sid}", json={"zones": [zone]}).status_code == 200
    server.stop()
    again = make_server()
    assert [z["name"] for z in again.stream(sid)["zones"]] == ["stop"]
    assert again.stream(sid)["lines"] == []


def test_line_counts_go_on_after_a_restart(make_server: Callable[..., Server]) -> None:
    server = make_server()
    line = {"name": "gate", "a": list(GATE.a), "b": list(GATE.b)}
    body = {"url": "synthetic://demo?fps=100", "loop": True, "lines": [line]}
    sid = server.http.post("/v1/streams", json=body).json()["id"]
    counted = wait_until(
        lambda: (c := server.stream(sid)["counters"]["lines"]).get("gate", {}).get("in") and c,
        30,
        "a crossing in the counters",
    )
    server.stop()  # the shutdown stores the counts
    again = make_server()
    with again.ws(f"/v1/streams/{sid}/ws") as ws:
        first = collect(ws, lambda m: m["type"] == "frame")[-1]
    assert first["lines"]["gate"]["in"] >= counted["gate"]["in"] >= 1
