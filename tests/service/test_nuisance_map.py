"""The nuisance map through the real service: a stream of a swaying tree gets a map whose
hot cells lie on the tree and a suggested mask over it that PATCH takes as it is; the
picture is a PNG of one pixel per cell; bad queries are 422, a stream without frames 409."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np

from tracker import nuisance_scene

from .conftest import Server, wait_until

TREE = (0.3, 0.0, 0.75, 0.62)  # nuisance_scene("branches")'s crown, relative


def _tree_video(media_dir: Path) -> None:
    scene = nuisance_scene("branches", seconds=20.0, amplitude_px=6.0, freq_hz=0.6)
    scene.write_video(media_dir / "tree.mp4", fps=25.0)


def test_a_swaying_tree_gets_a_suggested_mask_over_it(server: Server, media_dir: Path) -> None:
    _tree_video(media_dir)
    body = {"url": "file:tree.mp4", "loop": True, "realtime": False}
    sid = server.http.post("/v1/streams", json=body).json()["id"]

    def suggested() -> dict[str, Any] | None:
        r = server.http.get(f"/v1/streams/{sid}/nuisance")
        if r.status_code == 409:
            assert "Retry-After" in r.headers
            return None
        assert r.status_code == 200, r.text
        doc: dict[str, Any] = r.json()
        return doc if doc["suggested_masks"] else None

    # 36 s of the tree (900 frames, as fast as they decode), then the map.
    wait_until(lambda: server.stream(sid)["counters"]["frames_processed"] >= 900, 90, "frames")
    doc = wait_until(suggested, 30, "a suggested mask")
    assert doc["rows"] == len(doc["levels"]) and doc["cols"] == len(doc["levels"][0])
    mask = doc["suggested_masks"][0]
    assert mask["kind"] == "mask" and mask["name"] == "nuisance-1"
    xs, ys = [p[0] for p in mask["points"]], [p[1] for p in mask["points"]]
    # On the crown, and most of it.
    assert TREE[0] - 0.05 <= min(xs) and max(xs) <= TREE[2] + 0.05 and max(ys) <= TREE[3] + 0.05
    assert (max(xs) - min(xs)) * (max(ys) - min(ys)) > 0.5 * (TREE[2] - TREE[0]) * TREE[3]
    # Every suggestion lies on the crown.
    for m in doc["suggested_masks"]:
        assert max(p[1] for p in m["points"]) <= TREE[3] + 0.05, m
    r = server.http.patch(f"/v1/streams/{sid}", json={"zones": doc["suggested_masks"]})
    assert r.status_code == 200, r.text
    assert r.json()["zones"][0]["kind"] == "mask"

    png = server.http.get(f"/v1/streams/{sid}/nuisance.png")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    img = cv2.imdecode(np.frombuffer(png.content, np.uint8), cv2.IMREAD_UNCHANGED)
    assert img.shape[:2] == (doc["rows"], doc["cols"]) and img.shape[2] == 4
    crown = img[
        : int(TREE[3] * doc["rows"]), int(TREE[0] * doc["cols"]) : int(TREE[2] * doc["cols"])
    ]
    ground = img[2 * doc["rows"] // 3 :]
    # The crown shows; on the ground at most a lone cell or two (a point drifting at the
    # frame's edge), which no suggestion takes.
    assert np.count_nonzero(crown[..., 3]) >= 10 and np.count_nonzero(ground[..., 3]) <= 3


def test_nuisance_queries_are_checked(server: Server, demo_video: Path, closed_port: int) -> None:
    sid = server.http.post("/v1/streams", json={"url": "file:demo.mp4"}).json()["id"]
    assert server.http.get(f"/v1/streams/{sid}/nuisance?level=0").status_code == 422
    assert server.http.get(f"/v1/streams/{sid}/nuisance?min_turns=-1").status_code == 422
    assert server.http.get("/v1/streams/nope/nuisance").status_code == 404
    assert server.http.get("/v1/streams/nope/nuisance.png").status_code == 404
    server.wait_state(sid, "stopped")  # the file ended: its map stays, with nothing hot
    r = server.http.get(f"/v1/streams/{sid}/nuisance")
    assert r.status_code == 200 and r.json()["suggested_masks"] == []
    # A camera that never sent a frame has no map yet.
    url = f"rtsp://127.0.0.1:{closed_port}/cam"
    down = server.http.post("/v1/streams", json={"url": url}).json()["id"]
    for path in ("nuisance", "nuisance.png"):
        r = server.http.get(f"/v1/streams/{down}/{path}")
        assert r.status_code == 409 and "Retry-After" in r.headers, r.text
        assert "no nuisance map" in r.json()["detail"]


# The travel and appearance rules switched off, for the stream they are compared against.
RULES_OFF = {"track_min_travel_fraction": 0.0, "appearance_check": False}
RULES_ON = {"track_min_travel_fraction": 0.25, "appearance_check": True}


def test_the_rules_hold_back_a_swaying_tree_and_count_what_they_suppressed(
    server: Server, media_dir: Path
) -> None:
    _tree_video(media_dir)
    ids = {}
    for label, rules in (("off", RULES_OFF), ("on", RULES_ON)):
        body = {"url": "file:tree.mp4", "realtime": False, "name": label, "tracker": rules}
        r = server.http.post("/v1/streams", json=body)
        assert r.status_code == 201, r.text
        ids[label] = r.json()["id"]
    for sid in ids.values():
        server.wait_state(sid, "stopped", timeout_s=90)

    def events(sid: str) -> list[dict[str, Any]]:
        r = server.http.get("/v1/events", params={"stream": sid, "limit": 500})
        assert r.status_code == 200, r.text
        return list(r.json()["events"])

    off, on = events(ids["off"]), events(ids["on"])
    counters = {k: server.stream(sid)["counters"] for k, sid in ids.items()}
    # Without the rules the tree raises events; with them far fewer, and the candidates
    # they held back are counted (in /metrics too).
    assert len(off) >= 4 and len(on) <= len(off) / 4, (len(off), len(on))
    assert counters["on"]["suppressed"] >= 4 and counters["off"]["suppressed"] == 0
    assert all(e["person"] is None for e in off)
    assert all(e["person"] is not None for e in on)  # the check looked at each
    metrics = server.http.get("/metrics").text
    assert f'flowsentry_stream_suppressed_total{{stream_id="{ids["on"]}"}}' in metrics
