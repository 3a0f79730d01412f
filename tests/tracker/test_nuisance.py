"""Nuisance scenes (tracker/synth.py, tracker/nuisance_fx.py), the nuisance map rule
(tracker/nuisance.py) and the seeded random scenes: deterministic, with the truth they
claim, and the rule measured on a swaying tree with and without a walker behind it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from flowsentry_eval.nuisance import read_cdnet, score

from tracker import NuisancePicture, Tracker, TrackerConfig
from tracker.nuisance_fx import NUISANCE_KINDS, Nuisance
from tracker.synth import Scene, nuisance_scene, random_scene


@pytest.mark.parametrize("kind", NUISANCE_KINDS)
def test_every_nuisance_scene_is_deterministic_and_moves_without_objects(kind: str) -> None:
    a, b = nuisance_scene(kind, seconds=4.0), nuisance_scene(kind, seconds=4.0)
    assert len(a) == 100 and all(a.ground_truth(i) == [] for i in range(0, 100, 10))
    frames = [a.frame(i) for i in range(0, 100, 9)]
    assert all(np.array_equal(f, b.frame(i)) for f, i in zip(frames, range(0, 100, 9), strict=True))
    if kind not in ("ir_switch", "headlight", "cloud", "insect"):  # these come later
        assert any(not np.array_equal(frames[0], f) for f in frames[1:])


def test_walkers_cross_the_nuisance_scene_one_after_the_other() -> None:
    s = nuisance_scene("branches", walkers=True)
    assert len(s) == 1500 and len(s.objects) == 6
    assert [g.id for g in s.ground_truth(0)] == [1]  # in view from the first frame
    # On the ground plane: taller the lower they stand.
    rows = sorted((o.box(o.path[0][0])[3], o.extent(o.path[0][0])[1]) for o in s.objects)
    assert all(h1 < h2 for (_, h1), (_, h2) in zip(rows, rows[1:], strict=False))


def test_random_scenes_are_seeded_and_vary() -> None:
    a, b = random_scene(3), random_scene(3)
    assert np.array_equal(a.frame(50), b.frame(50)) and a.ground_truth(50) == b.ground_truth(50)
    sizes = {(random_scene(s).width, random_scene(s).height) for s in range(12)}
    counts = {len(random_scene(s).objects) for s in range(12)}
    assert len(sizes) >= 3 and min(counts) >= 3 and max(counts) <= 8
    for o in a.objects:  # height = slope * (bottom - horizon)
        assert o.ground is not None
        f = o.path[0][0]
        slope, horizon = o.ground
        assert o.extent(f)[1] == pytest.approx(max(slope * (o.box(f)[3] - horizon), 2.0))


def test_a_bad_nuisance_kind_is_refused() -> None:
    with pytest.raises(ValueError, match="kind"):
        Nuisance("fog", (0, 0, 10, 10))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="kind"):
        nuisance_scene("fog")


def _false_frames(scene_walkers: bool, config: TrackerConfig) -> tuple[int, int]:
    """Frames with a box on the tree (no walker there) and frames with a box on a walker,
    over the medium-sway tree scene."""
    s = nuisance_scene("branches", walkers=scene_walkers, amplitude_px=6.0, freq_hz=0.6)
    tr = Tracker(config)
    false = found = 0
    for i in range(len(s)):
        boxes = [t.box for t in tr.step(s.frame(i)).tracks]
        gt = [g.box for g in s.ground_truth(i)]
        for b in boxes:
            cx, cy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
            on = any(g[0] <= cx <= g[2] and g[1] <= cy <= g[3] for g in gt)
            false += int(not on)
            found += int(on)
    return false, found


# Neither the travel rule nor the appearance check: the tracker as it was without them.
NO_RULES = TrackerConfig(track_min_travel_fraction=0.0, appearance_check=False)


@pytest.mark.parametrize(
    "rule",
    [
        pytest.param(TrackerConfig(), id="travel and appearance (the defaults)"),
        pytest.param(NO_RULES.replace(nuisance_travel_fraction=1.0), id="nuisance map"),
    ],
)
def test_a_rule_quiets_a_swaying_tree_and_keeps_a_walker_behind_it(rule: TrackerConfig) -> None:
    off_false, _ = _false_frames(False, NO_RULES)
    on_false, _ = _false_frames(False, rule)
    assert off_false > 0 and on_false < off_false / 2
    _, off_found = _false_frames(True, NO_RULES)
    _, on_found = _false_frames(True, rule)
    assert on_found > 0.9 * off_found  # the walkers, one of them behind the tree, are kept


def _reported(tracker: Tracker, scene: Scene) -> tuple[set[int], int]:
    ids, n_boxes = set(), 0
    for i in range(len(scene)):
        tracks = tracker.step(scene.frame(i)).tracks
        ids |= {t.id for t in tracks}
        n_boxes += len(tracks)
    return ids, n_boxes


def test_a_swaying_branch_is_held_back_and_the_candidates_are_counted() -> None:
    s = nuisance_scene("branches", amplitude_px=6.0, freq_hz=0.6, seconds=20.0)
    plain = Tracker(NO_RULES)
    plain_ids, plain_boxes = _reported(plain, s)
    assert len(plain_ids) >= 10 and plain.suppressed == 0
    # With the defaults: at most one track of the tree over 500 frames, at most one box per
    # 100 frames (measured: 1 track, 1 box, against 20 tracks and 106 boxes), and the
    # candidates held back are counted.
    tracker = Tracker(TrackerConfig())
    ids, n_boxes = _reported(tracker, s)
    assert len(ids) <= 1 and n_boxes <= len(s) / 100
    assert tracker.suppressed >= 10


def _picture(hot_cells: list[tuple[int, int]], turned: float = 40.0) -> NuisancePicture:
    levels = np.zeros((6, 8), np.float32)
    counts = np.zeros((6, 8), np.float32)
    for r, c in hot_cells:
        levels[r, c], counts[r, c] = 0.2, turned
    return NuisancePicture(levels, counts * 5, counts, 40.0, 320, 240)


def test_suggested_masks_cover_groups_of_hot_cells_not_lone_ones() -> None:
    block = [(r, c) for r in range(1, 3) for c in range(2, 5)]  # rows 1-2, columns 2-4
    pic = _picture([*block, (5, 7)])
    (mask,) = pic.suggested_masks(0.1, 15.0)
    xs, ys = [p[0] for p in mask], [p[1] for p in mask]
    # The block spans x 80-200 of 320 and y 40-120 of 240 (cells of 40 px), within a cell.
    assert min(xs) == pytest.approx(0.25, abs=0.02) and max(xs) == pytest.approx(0.625, abs=0.02)
    assert min(ys) == pytest.approx(1 / 6, abs=0.02) and max(ys) == pytest.approx(0.5, abs=0.02)
    assert pic.suggested_masks(0.3, 15.0) == []  # not hot enough
    assert _picture(block, turned=5.0).suggested_masks(0.1, 15.0) == []  # too few turns
    assert NuisancePicture.empty().suggested_masks(0.1, 1.0) == []


def test_the_tracker_reports_its_map_in_frame_cells() -> None:
    tr = Tracker(TrackerConfig())
    assert tr.nuisance().width == 0
    s = nuisance_scene("branches", seconds=2.0, width=640, height=480)
    for i in range(len(s)):
        tr.step(s.frame(i))
    pic = tr.nuisance()
    assert (pic.width, pic.height) == (640, 480) and pic.cell_px == 32.0  # 16 px at 320
    assert pic.levels.shape == (15, 20) and not pic.levels.flags.writeable


def test_a_plain_object_without_points_of_its_own_is_still_confirmed() -> None:
    """A uniform disc (no corner inside it that LK can follow: the RTSP simulator's ball, a
    plain-painted vehicle) travels by its box, not by its points' flow."""
    rng = np.random.default_rng(0)
    ground = (100 + rng.normal(0, 2, (240, 320))).clip(0, 255).astype(np.uint8)
    yy, xx = np.mgrid[:240, :320]
    tracker = Tracker(TrackerConfig())
    seen = []
    for i in range(100):
        frame = ground.copy()
        cx = 40 + 2.5 * i
        frame[(xx - cx) ** 2 + (yy - 120) ** 2 <= 12**2] = 200
        tracks = tracker.step(frame).tracks
        seen += [t for t in tracks if t.box[0] - 4 <= cx <= t.box[2] + 4]
    assert len(seen) >= 50  # reported for most of its way, within the first second
    assert all(t.person is not True for t in seen)  # a disc is no person


def test_ripples_come_out_as_slivers_that_the_elongation_setting_drops() -> None:
    # Rippling water's foreground, stacked by the vertical closing, is slivers a few pixels
    # wide. With any shape allowed (the default) they become tracks (measured: 11 tracks
    # and 836 boxes over these 500 frames); with object_max_elongation 6 none (measured).
    s = nuisance_scene("water", seconds=20.0)
    loose_ids, _ = _reported(Tracker(TrackerConfig()), s)
    ids, n_boxes = _reported(Tracker(TrackerConfig(object_max_elongation=6.0)), s)
    assert len(loose_ids) >= 3
    assert len(ids) <= 1 and n_boxes <= len(s) / 100


@pytest.mark.parametrize("carried", [True, False])
def test_no_box_stays_on_the_ghost_of_a_car_that_was_in_the_first_frame(
    cdnet_highway: Path, carried: bool
) -> None:
    """Started at frame 4 of CDnet `highway`, a car of the first frame is in the background
    model; where it drove off, the road shows as foreground (a ghost) for seconds. A
    passing car's track slid onto it and stood there, held by its points and then by the
    stay rule, for 200 frames (`track_stand_carried` off); standing needs points that
    came with the track."""
    frames, labels = read_cdnet(cdnet_highway)
    tracker = Tracker(TrackerConfig(track_stand_carried=carried))
    pred = {i: [(t.id, t.box) for t in tracker.step(frames[i]).tracks] for i in range(4, 301)}
    false_boxes = score(labels, pred, list(range(4, 301)))["false_boxes_per_100"]
    assert false_boxes < 30 if carried else false_boxes > 60, false_boxes


@pytest.mark.parametrize("hold_reported", [True, False])
def test_no_track_is_first_reported_as_held(hold_reported: bool) -> None:
    """A branch or a piece confirmed at the end of its motion used to be reported as a held
    ("estimated") box that had never been reported moving (`track_hold_reported` off; on
    random scene 16 two such tracks, in scenes 0-39 four, in three scenes). The estimator
    holds only what was announced moving."""
    scene = random_scene(16)
    tracker = Tracker(TrackerConfig(track_hold_reported=hold_reported))
    first: dict[int, str] = {}
    for frame in scene:
        for t in tracker.step(frame).tracks:
            first.setdefault(t.id, t.state)
    held_first = [tid for tid, state in first.items() if state == "estimated"]
    assert len(first) > 3
    assert held_first == [] if hold_reported else held_first, first


@pytest.mark.parametrize("reach", [0.0, 0.02])
def test_a_car_keeps_to_its_own_foreground_with_the_fragment_reach(
    cdnet_highway: Path, reach: float
) -> None:
    """On CDnet `highway` a car's track took in the foreground of the trees at the edge and of
    the next car whenever they lay inside its prediction, and its box grew to twice the car
    and kept growing (regions found by one box from frame 0: 0.31, measured). With
    `track_fragment_reach` a fragment of a wide object must touch its detection (0.38)."""
    frames, labels = read_cdnet(cdnet_highway)
    tracker = Tracker(TrackerConfig(track_fragment_reach=reach))
    pred = {i: [(t.id, t.box) for t in tracker.step(f).tracks] for i, f in enumerate(frames)}
    found = score(labels, pred, list(range(len(frames))))["found"]
    assert found > 0.35 if reach else found < 0.34, found
