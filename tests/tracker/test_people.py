"""Known answers for the person scale, the detections made from blobs with it, and the
tracker on large articulated walkers (one walker is one track with one box; two walkers side
by side are two; a walker in view at the first frame is reported within a second), and the
synthetic walkers' own texture far away and their clothes' tones."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from tracker import Tracker, boxes
from tracker.detections import detect
from tracker.foreground import Blob
from tracker.scale import PersonScale
from tracker.synth import MID_GRAY, Scene, SceneObject, clothes_tones, random_scene
from tracker.types import Box

# Boxes of people stand on a ground plane: h = 0.5 * (bottom - 40), w = 0.4 h.
SLOPE, INTERCEPT, ASPECT = 0.5, -20.0, 0.4


def _person(x: float, bottom: float) -> Box:
    h = SLOPE * bottom + INTERCEPT
    return boxes.standing(x, bottom, (ASPECT * h, h))


def _learned(frame_height: int = 240, pieces: bool = True) -> PersonScale:
    """A scale fed with 8 people at rows 120-230, and pieces of people (legs: half as tall,
    at the same rows) among them, as the object layer lets some through."""
    scale = PersonScale(frame_height)
    rng = np.random.default_rng(0)
    for track in range(8):
        for _ in range(8):
            bottom = float(rng.uniform(120, 230))
            b = _person(0.0, bottom)
            jitter = float(rng.normal(1.0, 0.04))
            scale.add(track, bottom, boxes.height(b) * jitter, boxes.width(b) * jitter)
            if pieces and rng.random() < 0.3:
                scale.add(track, bottom, boxes.height(b) / 2, boxes.width(b))
    scale.fit()
    return scale


def test_scale_recovers_the_ground_plane_line_despite_pieces() -> None:
    scale = _learned()
    assert scale.ready
    for bottom in (130.0, 180.0, 220.0):
        want = SLOPE * bottom + INTERCEPT
        assert scale.height_at(bottom) == pytest.approx(want, rel=0.08), bottom
    assert scale.aspect == pytest.approx(ASPECT, rel=0.1)


def test_scale_needs_several_tracks_and_does_not_extrapolate() -> None:
    scale = PersonScale(240)
    for k in range(60):
        scale.add(1, 150.0 + k % 10, 55.0, 22.0)  # one track only
    scale.fit()
    assert not scale.ready and not scale.knows(150.0)
    learned = _learned()
    assert learned.knows(180.0)
    assert not learned.knows(20.0)  # far above the rows it has seen


def test_scale_rejects_samples_that_no_line_describes() -> None:
    scale = PersonScale(240)
    rng = np.random.default_rng(1)
    for track in range(8):
        for _ in range(8):
            scale.add(track, float(rng.uniform(100, 230)), float(rng.uniform(10, 120)), 10.0)
    scale.fit()
    assert not scale.ready


def test_holds_one_person() -> None:
    scale = _learned()
    one = _person(100.0, 200.0)
    assert scale.holds_one(one)
    two_wide = (one[0], one[1], one[2] + boxes.width(one), one[3])
    assert not scale.holds_one(two_wide)


class _Mask:
    """A frame's foreground mask as :func:`tracker.detections.detect` reads it."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.labels = np.zeros(shape, np.int32)

    def paint(self, box: Box, label: int) -> None:
        x1, y1, x2, y2 = (int(round(v)) for v in box)
        self.labels[y1:y2, x1:x2] = label

    def blobs(self) -> list[Blob]:
        out = []
        for k in range(1, int(self.labels.max()) + 1):
            ys, xs = np.nonzero(self.labels == k)
            box = (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
            out.append(Blob(box, float(len(xs))))
        return out

    def mask_of(
        self, indices: list[int], box: Box
    ) -> tuple[npt.NDArray[np.uint8], tuple[float, float], int]:
        x1, y1, x2, y2 = (int(v) for v in box)
        crop = self.labels[y1:y2, x1:x2]
        return np.isin(crop, [k + 1 for k in indices]).astype(np.uint8), (x1, y1), 1


def test_pieces_of_one_person_become_one_detection() -> None:
    m = _Mask((240, 320))
    p = _person(100.0, 200.0)  # 40 x 80
    h = boxes.height(p)
    m.paint((p[0], p[1], p[2], p[1] + 0.45 * h), 1)  # head and torso
    m.paint((p[0] + 4, p[1] + 0.6 * h, p[2] - 4, p[3]), 2)  # legs, a gap above them
    blobs = m.blobs()
    assert len(blobs) == 2
    joined = detect(blobs, _learned(), m.mask_of, (320, 240))
    assert len(joined) == 1 and sorted(joined[0].blobs) == [0, 1]
    assert joined[0].box == pytest.approx(p, abs=1.0)
    alone = detect(blobs, PersonScale(240), m.mask_of, (320, 240))  # scale not learned yet
    assert len(alone) == 2


def test_two_people_in_one_blob_become_two_detections() -> None:
    m = _Mask((240, 320))
    a, b = _person(100.0, 200.0), _person(140.0, 200.0)  # touching: one blob
    m.paint(a, 1)
    m.paint(b, 1)
    blobs = m.blobs()
    assert len(blobs) == 1
    dets = detect(blobs, _learned(), m.mask_of, (320, 240))
    assert len(dets) == 2 and all(d.split for d in dets)
    found = sorted((d.box for d in dets), key=lambda x: x[0])
    assert found[0] == pytest.approx(a, abs=2.0) and found[1] == pytest.approx(b, abs=2.0)
    # one person, a blob as wide as one: not split
    m2 = _Mask((240, 320))
    m2.paint(a, 1)
    assert len(detect(m2.blobs(), _learned(), m2.mask_of, (320, 240))) == 1


def test_a_large_walker_is_one_track_with_one_box() -> None:
    # 130 px tall in a 240 px frame: head, torso and swinging legs each with their own
    # contrast, so the background model sees it in pieces.
    walker = SceneObject(1, (48, 130), ((0, 10.0, 80.0), (150, 270.0, 80.0)), walker=True)
    scene = Scene(width=320, height=240, frames=150, objects=(walker,))
    tracker = Tracker()
    ids: set[int] = set()
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        if i < 15:
            continue
        gt = scene.ground_truth(i)[0].box
        on = [t for t in r.tracks if boxes.intersection_area(t.box, gt) > 0]
        assert len(on) == 1, (i, r.tracks)
        assert boxes.iou(on[0].box, gt) >= 0.5, (i, on[0].box, gt)
        ids.add(on[0].id)
    assert len(ids) == 1


def test_a_walker_in_view_at_the_first_frame_is_reported_within_a_second() -> None:
    # The background model's first frame has the walker in it (a camera switched on with a
    # person in view); at 25 fps, a second is 25 frames.
    walker = SceneObject(1, (40, 110), ((0, 60.0, 100.0), (100, 260.0, 100.0)), walker=True)
    scene = Scene(width=320, height=240, frames=100, objects=(walker,))
    tracker = Tracker()
    first = None
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        gt = scene.ground_truth(i)[0].box
        if any(boxes.iou(t.box, gt) >= 0.5 for t in r.tracks):
            first = i
            break
    assert first is not None and first <= 25, first
    # ... and no ghost where it stood: nothing reported at its first position afterwards
    start = scene.ground_truth(0)[0].box
    for i in range(first + 1, len(scene)):
        r = tracker.step(scene.frame(i))
        if i >= 40:
            assert not any(boxes.iou(t.box, start) >= 0.3 for t in r.tracks), (i, r.tracks)


def _pair_scene(gap: float) -> Scene:
    """Six people cross alone at several rows (the scale is learned), then two walk side by
    side, ``gap`` of a person's width apart."""

    def walker(oid: int, bottom: float, f0: int, x0: float, x1: float) -> SceneObject:
        h = 0.6 * (bottom - 40)
        path = ((f0, x0, bottom - h), (f0 + 70, x1, bottom - h))
        return SceneObject(oid, (int(round(0.4 * h)), int(round(h))), path, walker=True)

    rows = (200, 150, 230, 170, 210, 120)
    objs = [
        walker(k + 1, r, 25 * k, -60.0 if k % 2 == 0 else 340.0, 340.0 if k % 2 == 0 else -60.0)
        for k, r in enumerate(rows)
    ]
    w = 0.4 * 0.6 * 160
    for oid, x in ((7, -60.0), (8, -60.0 + w * (1 + gap))):
        h = 0.6 * 160
        path = ((160, x, 200 - h), (260, x + 360, 200 - h))
        objs.append(SceneObject(oid, (int(round(w)), int(round(h))), path, walker=True))
    return Scene(width=320, height=240, frames=260, objects=tuple(objs))


def test_two_walkers_side_by_side_are_two() -> None:
    scene = _pair_scene(gap=0.1)
    tracker = Tracker()
    checked = 0
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        pair = [g for g in scene.ground_truth(i) if g.id in (7, 8)]
        inside = len(pair) == 2 and all(g.box[0] > 2 and g.box[2] < 318 for g in pair)
        if not inside:
            continue
        checked += 1
        matched = [max((boxes.iou(t.box, g.box) for t in r.tracks), default=0.0) for g in pair]
        assert min(matched) >= 0.5, (i, r.tracks, [g.box for g in pair])
        owners = {t.id for g in pair for t in r.tracks if boxes.iou(t.box, g.box) >= 0.5}
        assert len(owners) == 2, (i, r.tracks)
    assert checked > 40


def test_a_walker_far_away_keeps_the_texture_of_its_clothes() -> None:
    # A walker on a ground plane walks away from 150 to 54 px tall: its torso is as
    # textured as when it was near (its clothes are cut at its size, not shrunk and
    # averaged flat, which left 0.81 of the texture at a third of the size).
    ratios = []
    for seed in range(10):
        walker = SceneObject(
            1, (50, 150), ((0, 160.0, 290.0), (80, 160.0, 130.0)), walker=True, ground=(0.6, 40.0)
        )
        scene = Scene(width=320, height=300, frames=81, seed=seed, objects=(walker,))
        spread = []
        for f in (0, 80):
            x1, y1, x2, y2 = walker.truth_box(f)
            h, w = y2 - y1, x2 - x1
            torso = scene.frame(f)[
                int(y1 + 0.2 * h) : int(y1 + 0.5 * h), int(x1 + 0.2 * w) : int(x2 - 0.2 * w)
            ]
            spread.append(float(torso.astype(np.float32).std()))
        ratios.append(spread[1] / spread[0])
    assert round(walker.truth_box(80)[3] - walker.truth_box(80)[1]) == 54
    assert float(np.mean(ratios)) >= 0.9, ratios


def test_random_walkers_dress_as_dark_as_real_people() -> None:
    # On PETS09 and MOT17-09 18-60 % of a torso's pixels and 32 % of the legs' are darker
    # than 32 gray levels (benchmarks/clothes.py); the random scenes' walkers, drawn at
    # 128 plus or minus 60 before, had none. Now their clothes come from a mixture of
    # dark, middle and light (``CLOTHES``), as the two clips measure.
    dark, pixels = 0, 0
    for seed in range(8):
        scene = random_scene(seed)
        for f in range(0, scene.frames, 30):
            frame = scene.frame(f)
            for g in scene.ground_truth(f):
                x1, y1, x2, y2 = (int(v) for v in g.box)
                w = x2 - x1
                middle = frame[y1 + (y2 - y1) // 6 : y2, x1 + w // 4 : x2 - w // 4]
                dark += int((middle < 32).sum())
                pixels += middle.size
    assert 0.12 < dark / pixels < 0.5, dark / pixels
    levels = np.array([clothes_tones(np.random.default_rng(k)) for k in range(400)]) + MID_GRAY
    assert 0.4 < float((levels[:, 1] < 40).mean()) < 0.6  # torsos: half of them dark
    assert float((levels > 150).mean()) > 0.1  # and light clothes too
