"""Known answers on tiny synthetic frames, and invalid input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tracker import Box, Tracker, TrackerConfig, boxes
from tracker.estimator import update_estimator
from tracker.flow import track_points
from tracker.synth import Scene, SceneObject
from tracker.window import MovingWindow


def texture(h: int, w: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 1.5)
    t = (t - t.min()) / (t.max() - t.min())
    return (40 + 180 * t).astype(np.uint8)


def test_lk_recovers_a_known_shift() -> None:
    big = texture(200, 240)
    prev = big[40:160, 40:200]
    cur = big[40 - 3 : 160 - 3, 40 - 2 : 200 - 2]  # content moves by (+2, +3)
    cfg = TrackerConfig()
    pts = cv2.goodFeaturesToTrack(prev, 50, 0.01, 8).reshape(-1, 2).astype(np.float32)
    inner = (pts[:, 0] > 20) & (pts[:, 0] < 140) & (pts[:, 1] > 20) & (pts[:, 1] < 100)
    new, ok = track_points(prev, cur, pts[inner], cfg)
    assert ok.mean() > 0.9
    d = (new - pts[inner])[ok]
    np.testing.assert_allclose(np.median(d, axis=0), [2.0, 3.0], atol=0.1)


def test_window_uses_net_displacement_not_path_length() -> None:
    w = MovingWindow(window_frames=4)
    w.add(np.array([[0.0, 0.0], [0.0, 0.0]], np.float32))
    # point 0 vibrates +-3 px, point 1 walks 1 px per frame
    for k in range(1, 5):
        w.push(np.array([[3.0 if k % 2 else 0.0, 0.0], [float(k), 0.0]], np.float32))
    d = w.displacement()
    np.testing.assert_allclose(d, [0.0, 4.0])
    assert w.detect(4.0).tolist() == [False, True]
    w.push(np.array([[3.0, 0.0], [5.0, 0.0]], np.float32))  # FIFO: oldest is now frame 1
    np.testing.assert_allclose(w.displacement(), [0.0, 4.0])
    # the vector whose length eq. (2) takes: newest minus oldest position
    np.testing.assert_allclose(w.motion(), [[0.0, 0.0], [4.0, 0.0]])


def test_estimator_counts_down_exactly_tau() -> None:
    e = np.zeros(1, np.int32)
    e = update_estimator(e, np.array([True]), 3)
    seq = []
    for _ in range(5):
        e = update_estimator(e, np.array([False]), 3)
        seq.append(int(e[0]))
    assert seq == [2, 1, 0, 0, 0]


def test_estimator_takes_a_tau_per_point() -> None:
    tau = np.array([3, 1], np.int32)
    e = update_estimator(np.zeros(2, np.int32), np.array([True, True]), tau)
    assert e.tolist() == [3, 1]
    e = update_estimator(e, np.array([False, False]), tau)
    assert e.tolist() == [2, 0]


def _walker_scene(**kw: object) -> Scene:
    obj = SceneObject(1, (16, 40), ((0, 20.0, 60.0), (60, 200.0, 60.0)))
    return Scene(width=320, height=200, frames=60, objects=(obj,), **kw)  # type: ignore[arg-type]


def test_walking_object_is_tracked_with_one_stable_id() -> None:
    scene = _walker_scene()
    tracker = Tracker(TrackerConfig())
    ids: list[int] = []
    hits = 0
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        if i >= 15:
            gt = scene.ground_truth(i)[0].box
            cx, cy = gt[0] + 8, gt[1] + 20
            found = [
                t for t in r.tracks if t.box[0] <= cx <= t.box[2] and t.box[1] <= cy <= t.box[3]
            ]
            if found:
                hits += 1
                ids.append(found[0].id)
            for t in r.tracks:  # plain Python values (they go to JSON as they are)
                assert {type(t.id), type(t.n_points), type(t.age)} == {int}
                assert {type(v) for v in t.box} == {float}
            # The same tracks as arrays, in the same order, read-only.
            assert r.xyxy.shape == (len(r.tracks), 4) and r.track_ids.shape == (len(r.tracks),)
            assert r.xyxy.tolist() == [list(t.box) for t in r.tracks]
            assert r.track_ids.tolist() == [t.id for t in r.tracks]
            assert not (r.xyxy.flags.writeable or r.track_ids.flags.writeable)
    assert hits >= 40
    assert len(set(ids)) == 1


@pytest.mark.parametrize("jitter", [0.0, 2.0])
def test_static_scene_reports_nothing(jitter: float) -> None:
    scene = Scene(width=320, height=200, frames=60, jitter_px=jitter, noise_sigma=2.0)
    tracker = Tracker(TrackerConfig())
    moving = 0
    for frame in scene:
        r = tracker.step(frame)
        assert r.tracks == ()
        moving += int(r.points.moving.sum())
    assert moving == 0


def test_static_jitter_without_compensation_does_light_up() -> None:
    # The counterpart of the test above: without camera compensation jitter of 4 px makes
    # points move, so that test can fail.
    scene = Scene(width=320, height=200, frames=60, jitter_px=4.0)
    cfg = TrackerConfig(compensate_camera_motion=False, distance_threshold_px=2.0)
    tracker = Tracker(cfg)
    assert sum(int(tracker.step(f).points.moving.sum()) for f in scene) > 0


def test_stopped_object_stays_reported_while_seen_then_goes() -> None:
    # The estimator (eq. 4 at track level) holds a track that stopped, and its countdown
    # does not run while the foreground still shows it standing; once the background model
    # has absorbed it (its points, held tau frames by the point estimator, expired by then),
    # the track goes (the paper's estimator alone: without the stay rule).
    tau = 12
    obj = SceneObject(1, (16, 40), ((0, 20.0, 60.0), (40, 180.0, 60.0)))  # stops at frame 40
    scene = Scene(width=320, height=200, frames=200, objects=(obj,))
    cfg = TrackerConfig(estimation_frames=tau, window_frames=10, track_stay_ratio=0.0)
    tracker = Tracker(cfg)
    states = []
    for frame in scene:
        r = tracker.step(frame)
        states.append([(t.state, t.estimator_frames_left) for t in r.tracks])
    last_moving = max(i for i, s in enumerate(states) if any(st == "moving" for st, _ in s))
    # the window still sees displacement for a few frames after the stop
    assert 40 <= last_moving <= 40 + cfg.window_frames
    gone = next(i for i in range(last_moving, len(states)) if not states[i])
    assert gone > last_moving + tau  # held at least as long as the paper's estimator holds
    for k in range(last_moving + 1, gone):
        assert states[k] == [("estimated", tau)], (k, states[k])
    assert all(s == [] for s in states[gone:]), "reported again after it was let go"


def _stop_and_go(stay_ratio: float) -> tuple[Scene, list[list[Box]]]:
    # Walks in, stands from frame 40 to 160 (long past the background model's absorption),
    # walks on and out of view at frame 230.
    obj = SceneObject(
        1, (16, 40), ((0, 20.0, 60.0), (40, 150.0, 60.0), (160, 150.0, 60.0), (230, 330.0, 60.0))
    )
    scene = Scene(width=320, height=200, frames=280, objects=(obj,))
    tracker = Tracker(TrackerConfig(track_stay_ratio=stay_ratio))
    return scene, [[t.box for t in tracker.step(frame).tracks] for frame in scene]


def test_stay_rule_keeps_a_standing_object_and_lets_its_place_go() -> None:
    # Without the rule the track goes once the background model has let the object go;
    # with it, the box stays on the object while it stands, and nothing stays behind on
    # the place it left.
    scene, plain = _stop_and_go(0.0)
    _, staying = _stop_and_go(0.5)
    standing = range(100, 160)
    assert not all(plain[i] for i in standing), "the plain estimator held it all along"
    for i in standing:
        truth = scene.ground_truth(i)[0].box
        assert len(staying[i]) == 1 and boxes.iou(staying[i][0], truth) >= 0.5, (i, staying[i])
    place = scene.ground_truth(150)[0].box
    for i in range(200, 280):
        assert all(boxes.iou(b, place) < 0.1 for b in staying[i]), (i, staying[i])


def test_occluded_object_keeps_its_id() -> None:
    obj = SceneObject(1, (16, 40), ((0, 10.0, 60.0), (80, 290.0, 60.0)))
    scene = Scene(
        width=320, height=200, frames=80, objects=(obj,), occluders=((140, 40, 160, 120),)
    )
    tracker = Tracker(TrackerConfig())
    before: set[int] = set()
    after: set[int] = set()
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        x = scene.ground_truth(i)[0].box[0]
        near = {t.id for t in r.tracks if t.box[0] - 20 <= x <= t.box[2] + 20}
        if 80 <= x <= 120:
            before |= near
        if 175 <= x <= 230:
            after |= near
    assert before, "the object was not tracked before the occluder"
    assert before & after, f"id changed behind the occluder: before {before}, after {after}"


def test_lighting_step_is_flagged_not_tracked() -> None:
    scene = Scene(width=320, height=200, frames=40, lighting_steps=((20, 60.0),))
    tracker = Tracker(TrackerConfig())
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        if i == 20:
            assert "lighting_change" in r.flags
        assert r.tracks == ()


@pytest.mark.parametrize(
    "frame",
    [np.zeros((50, 60), np.uint8), np.full((50, 60, 3), 128, np.uint8), np.zeros((2, 2), np.uint8)],
)
def test_blank_and_tiny_frames_give_empty_results(frame: np.ndarray) -> None:
    tracker = Tracker()
    for _ in range(3):
        r = tracker.step(frame)
        assert r.tracks == ()
        assert r.points.xy.shape[1] == 2
        assert np.isfinite(r.points.xy).all()


def test_single_frame_and_reset() -> None:
    tracker = Tracker()
    r = tracker.step(texture(60, 80))
    assert r.frame_index == 0 and r.tracks == () and len(r.points) > 0
    with pytest.raises(ValueError, match="80x60"):
        tracker.step(texture(70, 90))
    tracker.reset()
    assert tracker.step(texture(70, 90)).frame_index == 0


def test_results_do_not_alias_internal_buffers() -> None:
    tracker = Tracker()
    r = tracker.step(texture(60, 80))
    assert r.xyxy.shape == (0, 4) and r.track_ids.shape == (0,)  # no track yet
    with pytest.raises(ValueError):
        r.points.xy[0, 0] = 5.0
    xy = r.points.xy.copy()
    tracker.step(texture(60, 80, seed=1))
    np.testing.assert_array_equal(r.points.xy, xy)


def test_a_caller_that_refills_one_frame_buffer_gets_the_same_tracks() -> None:
    # A camera reader may hand over the same array every frame, refilled in place.
    frames = list(_walker_scene())
    fresh, reused = Tracker(), Tracker()
    buf = np.empty_like(frames[0])
    for frame in frames:
        want = fresh.step(frame.copy())
        np.copyto(buf, frame)
        got = reused.step(buf)
        assert [(t.id, t.box) for t in got.tracks] == [(t.id, t.box) for t in want.tracks]
        np.testing.assert_array_equal(got.points.xy, want.points.xy)
    assert want.tracks  # the walker is tracked at the end


@pytest.mark.parametrize(
    ("frame", "exc", "match"),
    [
        (np.zeros((10, 10), np.float32), TypeError, "uint8"),
        (np.zeros((10, 10, 4), np.uint8), ValueError, r"\(H, W\)"),
        (np.zeros(10, np.uint8), ValueError, "shape"),
        ([[0, 1], [2, 3]], TypeError, "ndarray"),
    ],
)
def test_bad_frames_raise(frame: object, exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match):
        Tracker().step(frame)  # type: ignore[arg-type]


def test_config_type_is_checked() -> None:
    with pytest.raises(TypeError, match="TrackerConfig"):
        Tracker({"max_corners": 10})  # type: ignore[arg-type]


def test_scene_copied_with_replace_after_rendering_keeps_its_frame_size() -> None:
    # dataclasses.replace shares the texture cache; a jittered copy of a scene already
    # rendered once needs a larger background than the one cached (regression).
    import dataclasses

    base = Scene(width=320, height=200, frames=5)
    base.frame(0)
    jittered = dataclasses.replace(base, jitter_px=2.0)
    assert {jittered.frame(i).shape for i in range(5)} == {(200, 320)}
    assert base.frame(0).shape == (200, 320)


@pytest.mark.parametrize("jitter_px", [0.0, 3.0])
@pytest.mark.parametrize("frame", [3, 17, 40])
def test_a_walkers_truth_is_the_extent_of_what_is_drawn(frame: int, jitter_px: float) -> None:
    # A walker on a ground plane, legs swinging: its ground-truth box is the box of the
    # pixels the figure changed (the torso's width, not its sprite's), as an annotator
    # would draw it; on a shaking camera the figure and its truth shake together.
    walker = SceneObject(
        1, (40, 100), ((0, 60.0, 200.0), (60, 260.0, 210.0)), walker=True, ground=(0.6, 30.0)
    )
    scene = Scene(width=320, height=240, frames=60, objects=(walker,), jitter_px=jitter_px)
    empty = Scene(width=320, height=240, frames=60, jitter_px=jitter_px)
    diff = np.abs(scene.frame(frame).astype(int) - empty.frame(frame).astype(int)) > 0
    ys, xs = np.nonzero(diff)
    drawn = (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
    truth = scene.ground_truth(frame)[0].box
    assert max(abs(a - b) for a, b in zip(drawn, truth, strict=True)) <= 1.5
    sprite = walker.box(frame)
    assert (truth[2] - truth[0]) < 0.8 * (sprite[2] - sprite[0])


def test_large_frames_are_processed_reduced_and_answered_in_their_own_pixels() -> None:
    # 800x600 with the default processing width (384): processed at 400x300 (factor 2).
    obj = SceneObject(1, (40, 100), ((0, 60.0, 200.0), (60, 540.0, 200.0)))
    scene = Scene(width=800, height=600, frames=60, objects=(obj,))
    tracker = Tracker()
    ious = []
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        assert (r.width, r.height) == (800, 600)
        if len(r.points.xy):
            assert r.points.xy[:, 0].max() < 800 and r.points.xy[:, 1].max() < 600
        if i >= 15 and r.tracks:
            gt = scene.ground_truth(i)[0].box
            b = r.tracks[0].box
            iw = max(0.0, min(b[2], gt[2]) - max(b[0], gt[0]))
            ih = max(0.0, min(b[3], gt[3]) - max(b[1], gt[1]))
            inter = iw * ih
            union = (b[2] - b[0]) * (b[3] - b[1]) + (gt[2] - gt[0]) * (gt[3] - gt[1]) - inter
            ious.append(inter / union)
    assert len(ious) >= 40 and np.median(ious) > 0.7  # boxes in 800x600 pixels


def test_camera_motion_is_reported_in_the_frames_own_pixels() -> None:
    big = texture(700, 900, seed=3)
    prev, cur = big[50:650, 50:850], big[52:652, 46:846]  # content moves by (+4, -2)
    for width in (384, 10_000):  # reduced by 2, and processed at full size
        tracker = Tracker(TrackerConfig(processing_width_px=width))
        tracker.step(prev)
        m = tracker.step(cur).global_motion
        assert m.valid
        assert m.dx == pytest.approx(4.0, abs=0.15) and m.dy == pytest.approx(-2.0, abs=0.15)
        assert m.matrix[0][2] == m.dx and m.scale == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize(("width", "moves"), [(384, False), (192, True)])
def test_alpha_shrinks_with_frames_narrower_than_the_processing_width(
    width: int, moves: bool
) -> None:
    # The same motion in pixels: 0.3 px a frame, 3 px over the 10-frame window. alpha is
    # 4 px at 384 wide and 2 px at 192 wide.
    obj = SceneObject(1, (24, 40), ((0, 60.0, 40.0), (40, 72.0, 40.0)))
    scene = Scene(width=width, height=144, frames=40, objects=(obj,))
    tracker = Tracker()
    moving = 0
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        if i >= 20:
            moving += int(r.points.moving.sum())
    assert (moving > 0) == moves
