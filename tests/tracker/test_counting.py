"""Counting lines (tracker/counting.py): the one rule the service counts with and the
evaluation scores with; known answers on boxes whose paths are known."""

from __future__ import annotations

import dataclasses
import random
import statistics

import pytest
from flowsentry_eval import counting

from service.zones import Analytics
from tracker import Track, Tracker, TrackerConfig, demo_scene
from tracker.boxes import centre
from tracker.counting import Line, LineState, _usual_height, count_tracks
from tracker.synth import Scene, SceneObject

W, H = 320, 240
GATE = Line("gate", (0.5, 0.0), (0.5, 1.0), inbound="left")  # left of a->b (down) = right


def _box(x: float, bottom: float, h: float = 60.0) -> tuple[float, float, float, float]:
    return (x - 10.0, bottom - h, x + 10.0, bottom)


def test_a_walker_across_the_line_counts_once_each_way() -> None:
    there = [(f, _box(20.0 + 10 * f, 200.0)) for f in range(28)]  # x 20 -> 290
    back = [(28 + f, _box(290.0 - 10 * f, 200.0)) for f in range(28)]
    c = count_tracks({1: there + back}, GATE, W, H)
    assert (c.into, c.out) == (1, 1)
    # x = 160 (frame 14) is on the line, inside the band; two frames beyond it: frame 16.
    assert [e[2] for e in c.events] == ["in", "out"] and c.events[0][0] == 16


def test_box_jitter_along_a_line_is_no_crossing_with_the_band() -> None:
    floor = Line("floor", (0.0, 0.5), (1.0, 0.5))  # y = 120
    # Walking along the line, the bottom edge jittering by 3 % of the box height across it
    # (a foot in, then out of the mask), two frames each way.
    path = [(f, _box(10.0 + 3 * f, 120.0 + (1.8 if (f // 2) % 2 else -1.8))) for f in range(90)]
    exact = count_tracks({1: path}, dataclasses.replace(floor, band=0.0), W, H)
    assert exact.into + exact.out > 20
    assert count_tracks({1: path}, floor, W, H).as_dict() == {"in": 0, "out": 0}
    # ... while a real crossing of the same line still counts with the band.
    down = [(f, _box(100.0, 100.0 + 2 * f)) for f in range(20)]
    assert count_tracks({2: down}, floor, W, H).as_dict() == {"in": 0, "out": 1}


def test_a_bottom_edge_jumping_while_the_top_stays_is_no_crossing() -> None:
    floor = Line("floor", (0.0, 0.5), (1.0, 0.5))  # y = 120

    # Walking along just above the line, 60 px tall; for 8 frames the box takes in a
    # shadow below it (the bottom 30 px lower, the top in place), twice.
    def box(f: int) -> tuple[float, float, float, float]:
        stretched = 30 <= f < 38 or 70 <= f < 78
        return _box(10.0 + 3 * f, 110.0 + (30.0 if stretched else 0.0), 90.0 if stretched else 60.0)

    path = [(f, box(f)) for f in range(100)]
    bottom_only = count_tracks({1: path}, dataclasses.replace(floor, height_frames=0), W, H)
    assert bottom_only.as_dict() == {"in": 2, "out": 2}
    assert count_tracks({1: path}, floor, W, H).as_dict() == {"in": 0, "out": 0}


def test_a_walker_towards_the_camera_across_a_line_counts_once() -> None:
    # Walking down the picture across y = 120, growing from 40 to 100 px as they come
    # nearer: both the bottom and the top plus the usual height cross, one count.
    floor = Line("floor", (0.0, 0.5), (1.0, 0.5))
    path = [(f, _box(160.0, 60.0 + 3 * f, 40.0 + 1.0 * f)) for f in range(60)]
    c = count_tracks({1: path}, floor, W, H)
    assert c.as_dict() == {"in": 0, "out": 1}
    # The second estimate lags the bottom edge (the usual height is yesterday's): counted
    # later than with the bottom alone, within the evaluation's matching window.
    alone = count_tracks({1: path}, dataclasses.replace(floor, height_frames=0), W, H)
    assert alone.as_dict() == {"in": 0, "out": 1}
    assert 0 <= c.events[0][0] - alone.events[0][0] <= counting.MATCH_FRAMES


def test_the_usual_height_is_the_median_of_the_last_heights() -> None:
    rng = random.Random(7)
    state, seen = LineState(), []
    for _ in range(500):
        h = rng.choice([rng.uniform(10.0, 200.0), 50.0])  # repeated values too
        seen.append(h)
        assert _usual_height(state, h, 25) == pytest.approx(statistics.median(seen[-25:]))
    assert len(state.heights) == len(state.ranked) == 25


def test_the_service_counts_with_the_same_rule() -> None:
    scene = demo_scene()
    line = Line("gate", (0.6, 0.6), (0.6, 1.0))
    a = Analytics([], [line])
    tracks: dict[int, list[tuple[int, tuple[float, float, float, float]]]] = {}
    for i in range(len(scene)):
        now = [Track(g.id, g.box, "moving", 0, 10, i) for g in scene.ground_truth(i)]
        a.update(now, scene.width, scene.height, i / 25.0)
        for t in now:
            tracks.setdefault(t.id, []).append((i, t.box))
    c = count_tracks(tracks, line, scene.width, scene.height)
    assert a.counts["gate"] == c.as_dict() == {"in": 1, "out": 1}


def test_a_line_crossed_while_the_track_was_confirmed_counts_from_its_origin() -> None:
    # A walker in view from frame 0, 6 px a frame: born at frame 2, first reported some
    # frames later; the line at x = 48 lies between, and the truth crosses it at frame 3.
    walker = SceneObject(1, (16, 40), ((0, 20.0, 60.0), (40, 260.0, 60.0)), walker=True)
    scene = Scene(width=320, height=200, frames=40, objects=(walker,))
    line = Line("v15", (0.15, 0.0), (0.15, 1.0))
    tracker, service = Tracker(TrackerConfig()), Analytics([], [line])
    seen: dict[int, list[tuple[int, tuple[float, float, float, float]]]] = {}
    origins: dict[int, tuple[float, float, float, float] | None] = {}
    for i in range(scene.frames):
        tracks = tracker.step(scene.frame(i)).tracks
        service.update(list(tracks), scene.width, scene.height, i / 25.0)
        for t in tracks:
            if t.id in origins:
                assert t.origin is None  # in the first report only
            origins.setdefault(t.id, t.origin)
            seen.setdefault(t.id, []).append((i, t.box))
    ((tid, path),) = seen.items()
    origin = origins[tid]
    assert origin is not None and centre(origin)[0] < 48.0 < centre(path[0][1])[0]
    assert count_tracks(seen, line, scene.width, scene.height).as_dict() == {"in": 0, "out": 0}
    counted = count_tracks(seen, line, scene.width, scene.height, origins)
    assert counted.as_dict() == service.counts["v15"] == {"in": 1, "out": 0}


def test_an_origin_counts_only_where_both_estimates_of_the_feet_were() -> None:
    floor = Line("floor", (0.0, 0.5), (1.0, 0.5))  # y = 120
    below = [(f, _box(100.0, 150.0 + 2 * f)) for f in range(10)]  # first reported below it
    whole = _box(100.0, 110.0)  # born above the line, whole
    head = (90.0, 90.0, 110.0, 110.0)  # born above it as a head: its top + 60 px is below
    assert count_tracks({1: below}, floor, W, H, {1: whole}).as_dict() == {"in": 0, "out": 1}
    assert count_tracks({1: below}, floor, W, H, {1: head}).as_dict() == {"in": 0, "out": 0}
    assert count_tracks({1: below}, floor, W, H, {1: None}).as_dict() == {"in": 0, "out": 0}


def test_the_truth_wobbling_along_a_line_is_no_crossing() -> None:
    # An annotated box whose bottom wobbles a pixel either side of a line it walks along
    # (MOT17-09's boxes do) crosses it with the exact rule, not with the truth's band.
    floor = Line("floor", (0.0, 0.5), (1.0, 0.5))  # y = 120
    path = [(f, _box(10.0 + 3 * f, 120.0 + (1.0 if (f // 3) % 2 else -1.0))) for f in range(90)]
    exact = counting.score({1: path}, {}, [dataclasses.replace(floor, band=0.0)], W, H)
    assert exact["crossings"] == 0  # the scorer's truth has its own band, whatever the line's
    wobbly = count_tracks({1: path}, dataclasses.replace(floor, band=0.0), W, H)
    assert wobbly.into + wobbly.out > 10


def test_matched_crossings_do_not_net_out_errors() -> None:
    # The truth crosses in at frame 16; the tracker counts one "in" 60 frames later (a false
    # one) and misses the true one: the accuracy nets the two out, the matching does not.
    there = [(f, _box(20.0 + 10 * f, 200.0)) for f in range(28)]
    late = [(f + 60, b) for f, b in there]
    s = counting.score({1: there}, {7: late}, [GATE], W, H)
    assert s["crossings"] == s["counted"] == 1 and s["accuracy"] == 1.0
    assert s["matched"] == 0
    near = [(f + 3, b) for f, b in there]
    assert counting.score({1: there}, {7: near}, [GATE], W, H)["matched"] == 1


def test_boxes_alone_count_what_an_outside_counter_counts() -> None:
    # The product's rule (band, second estimate of the feet) hides a bottom edge stepping
    # across a line it walks along; counted on the boxes alone, as PAPER.md writes the
    # rule, every step is a crossing, and the truth (a straight walk) has none.
    floor = Line("floor", (0.0, 0.5), (1.0, 0.5))  # y = 120
    truth = [(f, _box(10.0 + 3 * f, 117.0)) for f in range(90)]
    steps = [(f, _box(10.0 + 3 * f, 120.0 + (1.8 if (f // 3) % 2 else -1.8))) for f in range(90)]
    s = counting.score({1: truth}, {7: steps}, [floor], W, H)
    assert s["crossings"] == s["counted"] == 0 and s["accuracy"] is None
    assert s["boxes_crossings"] == 0 and s["boxes_accuracy"] is None
    alone = count_tracks({7: steps}, counting.plain_line(floor), W, H)
    assert alone.into + alone.out > 20
    # With a true crossing in the truth the boxes-alone accuracy sees the extra counts.
    down = [(f, _box(100.0, 100.0 + 2 * f)) for f in range(20)]
    s = counting.score({1: truth, 2: down}, {7: steps, 8: down}, [floor], W, H)
    assert s["accuracy"] == 1.0 and s["boxes_crossings"] == 1
    assert s["boxes_accuracy"] < -10
