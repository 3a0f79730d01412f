"""Known answers for the foreground (background model, camera alignment) and the object
layer (merges, fragments, ghosts)."""

from __future__ import annotations

import numpy as np
import pytest
from flowsentry_eval import counting

from tracker import Tracker, TrackerConfig, boxes
from tracker.counting import Line, count_tracks
from tracker.detections import Detection
from tracker.foreground import Foreground
from tracker.lifecycle import TrackMemory
from tracker.objects import ObjectTracker, Observations, _Frame
from tracker.synth import Scene, SceneObject, street_scene


def _shift_matrix(dx: float, dy: float) -> np.ndarray:
    return np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]])


def test_foreground_alignment_follows_integer_shifts_despite_a_noisy_fit() -> None:
    scene = Scene(width=320, height=240, frames=60, jitter_px=3.0)
    rng = np.random.default_rng((scene.seed, 0))
    shifts = []
    for i in range(scene.frames):
        rng = np.random.default_rng((scene.seed, i))
        shifts.append(tuple(int(v) for v in rng.integers(-3, 4, size=2)))
    fg = Foreground(work_width=320)
    noise = np.random.default_rng(5)
    for i, frame in enumerate(scene):
        camera = None
        if i:
            # the whole picture moves by the frame's shift (Scene._shake)
            dx = shifts[i][0] - shifts[i - 1][0] + noise.normal(0, 0.2)
            dy = shifts[i][1] - shifts[i - 1][1] + noise.normal(0, 0.2)
            camera = _shift_matrix(dx, dy)
        fg.update(frame, camera)
        if i:
            truth = (shifts[i][0] - shifts[0][0], shifts[i][1] - shifts[0][1])
            assert fg._offset == truth, i
        if i > 20:
            assert fg.blobs == [], i  # aligned: the still background gives no foreground


def test_foreground_without_alignment_lights_up_under_jitter() -> None:
    # The counterpart: the same frames with no camera motion given make blobs, so the
    # test above can fail.
    scene = Scene(width=320, height=240, frames=60, jitter_px=3.0)
    fg = Foreground(work_width=320)
    blobs = 0
    for i, frame in enumerate(scene):
        fg.update(frame, None)
        blobs += len(fg.blobs) if i > 20 else 0
    assert blobs > 0


def test_vertical_gap_in_a_silhouette_is_closed() -> None:
    bg = np.full((240, 320), 100, np.uint8)
    fg = Foreground(work_width=320)
    for _ in range(30):
        fg.update(bg, None)
    img = bg.copy()
    img[60:100, 150:165] = 200  # torso
    img[102:140, 150:165] = 30  # legs, two rows below, another contrast
    fg.update(img, None)
    big = [b for b in fg.blobs if b.area > 100]
    assert len(big) == 1
    x1, y1, x2, y2 = big[0].box
    assert (x1, y1, x2, y2) == (150.0, 60.0, 165.0, 140.0)


def test_two_walkers_crossing_keep_their_ids() -> None:
    # They walk in from the sides (the background model first learns the empty scene),
    # one passes in front of the other, and they walk on.
    a = SceneObject(1, (16, 40), ((20, -16.0, 80.0), (120, 304.0, 80.0)))
    b = SceneObject(2, (16, 40), ((20, 320.0, 90.0), (120, 0.0, 90.0)))
    scene = Scene(width=320, height=200, frames=120, objects=(a, b))
    tracker = Tracker(TrackerConfig())
    ids: dict[int, dict[int, int]] = {1: {}, 2: {}}
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        for g in scene.ground_truth(i):
            cx, cy = (g.box[0] + g.box[2]) / 2, (g.box[1] + g.box[3]) / 2
            hit = [
                t.id for t in r.tracks if t.box[0] <= cx <= t.box[2] and t.box[1] <= cy <= t.box[3]
            ]
            if len(hit) == 1:
                ids[g.id][i] = hit[0]
    before = {g: ids[g].get(50) for g in (1, 2)}  # well apart, before the crossing (i~70)
    after = {g: ids[g].get(95) for g in (1, 2)}  # well apart again
    assert None not in before.values() and before[1] != before[2], ids
    assert after == before, f"ids swapped or lost in the crossing: {before} -> {after}"


def test_ghost_of_an_object_that_left_its_start_is_not_reported() -> None:
    # The background model first sees the object at its start; once it walks away the
    # uncovered background is "foreground" for a while, but nothing there moves.
    obj = SceneObject(1, (16, 40), ((0, 40.0, 80.0), (60, 280.0, 80.0)))
    scene = Scene(width=320, height=200, frames=60, objects=(obj,))
    tracker = Tracker(TrackerConfig())
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        if i >= 20:
            for t in r.tracks:
                assert t.box[2] > 80.0, (i, t)  # nothing left where the object started


@pytest.mark.parametrize("step", [-40.0, 40.0])
def test_lighting_step_keeps_the_walker(step: float) -> None:
    # The background model restarts from its own image shifted by the step, so the walker
    # stays foreground and keeps its id. Darkening adds nothing; brightening may still cut
    # the walker's silhouette in two for a while (a known limitation, docs/tracker.md).
    obj = SceneObject(1, (16, 40), ((10, -16.0, 80.0), (90, 300.0, 80.0)))
    scene = Scene(width=320, height=200, frames=90, objects=(obj,), lighting_steps=((50, step),))
    tracker = Tracker(TrackerConfig())
    ids_before: set[int] = set()
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        if i == 50:
            assert "lighting_change" in r.flags
        if not scene.ground_truth(i):
            continue  # not in view yet
        g = scene.ground_truth(i)[0].box
        cx, cy = (g[0] + g[2]) / 2, (g[1] + g[3]) / 2
        on = [t.id for t in r.tracks if t.box[0] <= cx <= t.box[2] and t.box[1] <= cy <= t.box[3]]
        if 35 <= i < 50:
            ids_before |= set(on)
        if i >= 55:
            if step < 0:
                assert len(r.tracks) == 1 and on == [r.tracks[0].id], (i, r.tracks)
                assert on[0] in ids_before
            else:  # the walker's first track is still on it
                kept = [t for t in r.tracks if t.id in ids_before]
                assert kept and kept[0].box[0] < g[2] and g[0] < kept[0].box[2], (i, r.tracks)


@pytest.mark.parametrize("gain_compensation", [False, True])
def test_gradual_brightening_that_floods_the_mask_is_flagged(gain_compensation: bool) -> None:
    # +20 gray levels in one frame: under the brightness-step threshold (25), but most of
    # the frame turns "foreground"; the guard flags it instead of making tracks of it. With
    # the global gain divided out (the default) the mask does not flood: no flag is needed.
    scene = Scene(width=320, height=200, frames=60, lighting_steps=((40, 20.0),))
    tracker = Tracker(TrackerConfig(foreground_gain_compensation=gain_compensation))
    flagged = []
    for i, frame in enumerate(scene):
        r = tracker.step(frame)
        assert r.tracks == (), i
        if r.flags:
            flagged.append((i, r.flags))
    assert flagged == ([] if gain_compensation else [(40, ("lighting_change",))])


def test_greedy_assignment_takes_the_best_free_pair_first() -> None:
    from tracker.matching import greedy_assignment

    score = np.array([[0.9, 0.8, 0.0], [0.85, 0.1, 0.0], [0.0, 0.0, 0.04]])
    # 0.9 takes row 0 / column 0; row 1's best free column is 1 (0.1); row 2 is below 0.05.
    assert greedy_assignment(score, 0.05) == {0: 0, 1: 1}
    assert greedy_assignment(np.zeros((0, 3)), 0.05) == {}


def test_greedy_assignment_matches_repeated_argmax_on_random_scores_with_ties() -> None:
    from tracker.matching import greedy_assignment

    def by_argmax(score: np.ndarray, min_score: float) -> dict[int, int]:
        s, out = score.copy(), {}
        for _ in range(min(s.shape)):
            r, c = np.unravel_index(int(np.argmax(s)), s.shape)
            if s[r, c] < min_score:
                break
            out[int(r)] = int(c)
            s[r, :], s[:, c] = -np.inf, -np.inf
        return out

    rng = np.random.default_rng(0)
    for _ in range(500):
        shape = (int(rng.integers(1, 9)), int(rng.integers(1, 12)))
        score = np.round(rng.random(shape), 1)  # coarse values: many ties
        assert greedy_assignment(score, 0.25) == by_argmax(score, 0.25)


def test_the_reported_box_is_the_envelope_of_its_last_edges() -> None:
    """Feet lost for a frame do not lift the reported bottom; the envelope follows the
    track's vertical motion and forgets edges older than its length."""
    ot = ObjectTracker(TrackerConfig(track_envelope_frames=3), 240)
    t = TrackMemory(1, (10.0, 20.0, 30.0, 100.0), (20.0, 80.0), velocity=(0.0, 2.0))
    assert ot._enveloped(t) == (10.0, 20.0, 30.0, 100.0)
    t.box = (10.0, 22.0, 30.0, 80.0)  # moved down by 2, the feet lost
    assert ot._enveloped(t) == (10.0, 22.0, 30.0, 102.0)
    t.box = (10.0, 24.0, 30.0, 104.0)  # the feet back
    assert ot._enveloped(t) == (10.0, 24.0, 30.0, 104.0)
    t.box = (10.0, 26.0, 30.0, 90.0)  # lost again: the last two frames' bottoms, moved on
    assert ot._enveloped(t) == (10.0, 26.0, 30.0, 106.0)
    t.box = (10.0, 28.0, 30.0, 92.0)
    t.box = (10.0, 30.0, 30.0, 94.0)  # (one frame skipped in the calls: not remembered)
    assert ot._enveloped(t)[3] == pytest.approx(108.0)  # 104 + 2 + 2, three frames back
    off = ObjectTracker(TrackerConfig(track_envelope_frames=1), 240)
    assert off._enveloped(t) == t.box


def test_the_reported_place_holds_through_jitter_and_follows_a_walk() -> None:
    """A bottom edge that steps back and forth by less than the hold leaves the reported
    place where it was (no crossing of a line there), the track's velocity carries it on,
    a larger step moves it part of the way; held off, the box is reported as it is."""
    cfg = TrackerConfig(track_place_hold=0.03, track_place_gain=0.5)
    ot = ObjectTracker(cfg, 240)
    t = TrackMemory(1, (10.0, 0.0, 50.0, 100.0), (40.0, 100.0), velocity=(0.0, 0.0))

    def report(box: tuple[float, float, float, float]) -> tuple[float, ...]:
        ot.frame += 1
        return ot._held(t, box)

    assert report((10.0, 0.0, 50.0, 100.0)) == (10.0, 0.0, 50.0, 100.0)
    for bottom in (102.0, 99.0, 101.5, 98.0):  # within 3 px (0.03 x 100) of 100
        assert report((10.0, bottom - 100.0, 50.0, bottom))[3] == 100.0
    t.velocity = (1.0, 2.0)  # walking right and down: the place goes on with it
    assert report((11.0, 2.0, 51.0, 102.0)) == (11.0, 2.0, 51.0, 102.0)
    # The bottom jumps 13 px: the place comes half the way to within 3 px of it.
    assert report((12.0, 17.0, 52.0, 117.0))[3] == pytest.approx(104.0 + 0.5 * (114.0 - 104.0))
    ot.frame += 1  # a frame unreported: the next report starts afresh
    assert report((10.0, 0.0, 50.0, 100.0)) == (10.0, 0.0, 50.0, 100.0)
    off = ObjectTracker(TrackerConfig(track_place_hold=0.0, track_place_gain=1.0), 240)
    off.frame = 1
    assert off._held(t, (10.0, 7.0, 50.0, 107.0)) == (10.0, 7.0, 50.0, 107.0)


def test_a_bottom_edge_that_jumps_while_the_top_stays_is_not_followed() -> None:
    """The legs out of the mask for a few frames: the reported bottom is the top plus the
    usual height, where the feet were going; a walk down moves both and is followed."""
    cfg = TrackerConfig(track_place_hold=0.0, track_place_gain=1.0, track_place_height_frames=5)
    ot = ObjectTracker(cfg, 240)
    t = TrackMemory(1, (10.0, 0.0, 50.0, 100.0), (40.0, 100.0), velocity=(0.0, 0.0))

    def report(box: tuple[float, float, float, float]) -> tuple[float, ...]:
        ot.frame += 1
        return ot._held(t, box)

    for _ in range(4):
        assert report((10.0, 0.0, 50.0, 100.0)) == (10.0, 0.0, 50.0, 100.0)
    assert report((10.0, 0.0, 50.0, 60.0))[3] == 100.0  # legs lost: 0 + median 100
    assert report((10.0, 0.0, 50.0, 60.0))[3] == 100.0
    assert report((10.0, 0.0, 50.0, 130.0))[3] == 100.0  # a shadow below taken in
    t.velocity = (0.0, 5.0)
    assert report((10.0, 5.0, 50.0, 105.0))[3] == 105.0  # walking down: both agree


def test_the_reported_box_is_centred_on_its_foreground() -> None:
    """A stride to the right widens the mask's box; the person stands at the mass of the
    foreground, not at the middle of its extent."""
    bg = np.full((240, 320), 100, np.uint8)
    fg = Foreground(work_width=320)
    for _ in range(30):
        fg.update(bg, None)
    img = bg.copy()
    img[60:140, 150:165] = 200  # the body: 15 x 80 pixels around column 157.5
    img[120:140, 165:185] = 200  # a leg striding right: 20 x 20 pixels around 175
    fg.update(img, None)
    box = (150.0, 60.0, 185.0, 140.0)
    assert fg.centre_column(box) == pytest.approx((1200 * 157.5 + 400 * 175) / 1600, abs=0.5)
    assert fg.centre_column((0.0, 0.0, 40.0, 40.0)) is None


def _observations(fg: Foreground) -> Observations:
    none = np.zeros(0, np.int32)
    return Observations(
        blobs=fg.blobs,
        mask_of=fg.mask_of,
        point_blob=none,
        point_track=none,
        flow=np.zeros((0, 2), np.float32),
        window_motion=np.zeros((0, 2), np.float32),
        moving=np.zeros(0, bool),
        reported=np.zeros(0, bool),
        carried=np.zeros(0, bool),
        camera=None,
        allow_new=True,
        frame_wh=(320, 240),
        alpha_px=1.0,
        nuisance=None,
        centre_column=fg.centre_column,
    )


@pytest.mark.parametrize("centre", [True, False])
def test_the_reported_width_is_smoothed_and_its_centre_follows_the_foreground(
    centre: bool,
) -> None:
    bg = np.full((240, 320), 100, np.uint8)
    fg = Foreground(work_width=320)
    for _ in range(30):
        fg.update(bg, None)
    img = bg.copy()
    img[60:140, 150:170] = 200
    fg.update(img, None)
    config = TrackerConfig(
        track_envelope_frames=1, track_centre_on_foreground=centre, track_width_smoothing=0.5
    )
    ot = ObjectTracker(config, 240)
    t = TrackMemory(1, (150.0, 60.0, 170.0, 140.0), (20.0, 80.0), seen=ot.frame)
    assert ot._shown(t, *ot._steadied(t), _observations(fg)) == (150.0, 60.0, 170.0, 140.0)
    # Twice as wide, all of it to the left of the foreground: half the change of width
    # (smoothing 0.5), centred on the foreground (column 160) or on the box (150).
    t.box = (130.0, 60.0, 170.0, 140.0)
    cx = 160.0 if centre else 150.0
    shown = ot._shown(t, *ot._steadied(t), _observations(fg))
    assert shown == pytest.approx((cx - 15, 60.0, cx + 15, 140.0))
    # Not measured this frame: the box's own centre.
    ot.frame += 1
    x1, _, x2, _ = ot._shown(t, *ot._steadied(t), _observations(fg))
    assert (x1 + x2) / 2 == pytest.approx(150.0) and x2 - x1 == pytest.approx(35.0)


@pytest.mark.parametrize(("person", "on"), [(True, True), (False, True), (True, False)])
def test_a_persons_tracked_box_is_centred_on_its_foreground(person: bool, on: bool) -> None:
    """The box a track follows, of a track the appearance check calls a person, stands at
    the mass of the foreground inside its detection; anything else's stays as measured."""
    bg = np.full((240, 320), 100, np.uint8)
    fg = Foreground(work_width=320)
    for _ in range(30):
        fg.update(bg, None)
    img = bg.copy()
    img[60:140, 150:165] = 200  # the body
    img[120:140, 165:185] = 200  # a leg striding right
    fg.update(img, None)
    ot = ObjectTracker(TrackerConfig(track_centre_people=on), 240)
    box = (150.0, 60.0, 185.0, 140.0)
    t = TrackMemory(1, box, (35.0, 80.0))
    t.looks, t.look_sum = 1, (0.0 if person else -5.0)  # one look: above or below the cut
    ot.tracks = [t]
    none = np.zeros(0, np.int32)
    fr = _Frame(
        _observations(fg), [], [], none, none.astype(np.intp), [box], [None], {}, {}, {}, none
    )
    ot._observe(0, box, fr)
    mass = fg.centre_column(box)
    assert mass is not None and mass < 165.0  # left of the box's middle (167.5)
    assert boxes.centre(t.box)[0] == pytest.approx(mass if person and on else 167.5)
    assert boxes.width(t.box) == pytest.approx(35.0)


@pytest.mark.parametrize("person", [True, False])
def test_a_person_and_its_points_are_held_for_person_estimation_frames(person: bool) -> None:
    ot = ObjectTracker(TrackerConfig(estimation_frames=10, person_estimation_frames=25), 240)
    t = TrackMemory(7, (100.0, 60.0, 120.0, 140.0), (20.0, 80.0))
    t.looks, t.look_sum = 1, (0.0 if person else -5.0)  # one look: above or below the cut
    ot.tracks = [t]
    tau = ot.point_tau(np.array([7, -1, 3], np.int32))
    assert np.broadcast_to(tau, 3).tolist() == [25 if person else 10, 10, 10]
    # Lost for longer than tau and still held by its estimator: only a person lives on.
    t.confirmed, t.lost, t.frames_left = True, 15, 5
    ot._forget()
    assert ot.tracks == ([t] if person else [])
    # Off (the default): one tau for every point.
    assert ObjectTracker(TrackerConfig(), 240).point_tau(np.array([7], np.int32)) == 10


def test_an_enveloped_box_stays_inside_the_frame() -> None:
    """A walker leaving through the bottom edge: the envelope moved on with it must not
    reach past the frame."""
    obj = SceneObject(1, (16, 40), ((0, 150.0, 60.0), (60, 150.0, 190.0)))  # down and out
    scene = Scene(width=320, height=200, frames=60, objects=(obj,))
    tr = Tracker(TrackerConfig(track_envelope_frames=8))
    seen = 0
    for i in range(len(scene)):
        for t in tr.step(scene.frame(i)).tracks:
            seen += 1
            assert 0 <= t.box[0] < t.box[2] <= 320 and 0 <= t.box[1] < t.box[3] <= 200, t.box
    assert seen > 10


def _ids_before_and_after_a_pillar(relink_frames: int) -> tuple[set[int], set[int]]:
    # One walker crosses the frame behind a pillar wider than the estimator bridges: about
    # 20 frames hidden, tau = 10.
    walker = SceneObject(1, (16, 40), ((20, -16.0, 80.0), (140, 304.0, 80.0)))
    pillar = (140.0, 20.0, 180.0, 180.0)
    scene = Scene(width=320, height=200, frames=140, objects=(walker,), occluders=(pillar,))
    tracker = Tracker(TrackerConfig(track_relink_frames=relink_frames))
    before: set[int] = set()
    after: set[int] = set()
    for i, frame in enumerate(scene):
        ids = {t.id for t in tracker.step(frame).tracks}
        if 50 <= i <= 60:
            before |= ids
        elif 110 <= i <= 120:
            after |= ids
    return before, after


def test_a_walker_out_from_behind_a_pillar_keeps_their_id() -> None:
    before, after = _ids_before_and_after_a_pillar(TrackerConfig().track_relink_frames)
    assert len(before) == 1 and after == before, (before, after)
    # Without relinking the same walker comes out as someone new: the test can fail.
    before, after = _ids_before_and_after_a_pillar(0)
    assert len(before) == 1 and len(after) == 1 and after != before, (before, after)


def _street_counts(merge_velocity_frames: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """The street's v50 line counted on the tracker's tracks and on the truth (in, out)."""
    scene = street_scene()
    tracker = Tracker(TrackerConfig(track_merge_velocity_frames=merge_velocity_frames))
    seen = {i: [(t.id, t.box) for t in tracker.step(f).tracks] for i, f in enumerate(scene)}
    truth = counting.tracks_of({i: [(g.id, g.box) for g in scene.ground_truth(i)] for i in seen})
    line = Line("v50", (0.5, 0.0), (0.5, 1.0))
    want = count_tracks(truth, counting.truth_line(line), scene.width, scene.height)
    got = count_tracks(counting.tracks_of(seen), line, scene.width, scene.height)
    return (got.into, got.out), (want.into, want.out)


def test_walkers_meeting_at_a_line_cross_it_with_their_own_velocity() -> None:
    # On the street two walkers meet at x = 0.5 going opposite ways. With a merged
    # track's velocity kept while the two move against each other (the default
    # track_merge_velocity_frames), each comes out of the merge on its own side with its
    # own id, and the line counts what the truth counts.
    got, want = _street_counts(TrackerConfig().track_merge_velocity_frames)
    assert got == want == (4, 2), (got, want)
    # Off, the merged track learns the other walker's motion and turns back with it.
    got, want = _street_counts(0)
    assert got != want, (got, want)


@pytest.mark.parametrize(("size", "above"), [((80.0, 40.0), False), ((20.0, 60.0), True)])
def test_a_lost_tracks_claim_reaches_up_and_down_by_its_height(
    size: tuple[float, float], above: bool
) -> None:
    """A lost track claims a detection near its prediction: across within 0.75 of its
    larger side, up and down of its height. A wide vehicle's claim does not reach the
    crown of the tree 40 px above it (it did, by 0.75 x its width); a person 60 px tall
    reaches as far as before."""
    bg = np.full((240, 320), 100, np.uint8)
    fg = Foreground(work_width=320)
    fg.update(bg, None)
    ot = ObjectTracker(TrackerConfig(), 240)
    w, h = size
    box = (150.0 - w / 2, 150.0 - h / 2, 150.0 + w / 2, 150.0 + h / 2)
    t = TrackMemory(1, box, size, confirmed=True, lost=1)
    ot.tracks = [t]
    crown = Detection((140.0, 100.0, 160.0, 120.0), (0,), 400.0)  # centre 40 px above
    none = np.zeros(0, np.int32)
    fr = _Frame(
        _observations(fg),
        [crown],
        [True],
        none,
        none.astype(np.intp),
        [box],
        [None],
        {},
        {},
        {},
        none,
    )
    ot._match(fr)
    assert fr.assigned == ({0: 0} if above else {})


def _slow_walker_hits(keys: tuple[tuple[int, float, float], ...], slow_frames: int) -> int:
    """Frames in which a walker following ``keys`` (in view, standing, from frame 0) has a
    box at IoU >= 0.5, with ``track_slow_frames`` set to ``slow_frames``."""
    walker = SceneObject(1, (16, 40), keys, walker=True)
    scene = Scene(width=384, height=288, frames=260, objects=(walker,), noise_sigma=2.0)
    tracker = Tracker(TrackerConfig(track_slow_frames=slow_frames))
    hits = 0
    for i, frame in enumerate(scene):
        found = tracker.step(frame).tracks
        hits += any(boxes.iou(t.box, walker.truth_box(i)) >= 0.5 for t in found)
    return hits


def test_a_slow_walker_is_found_by_the_slow_test() -> None:
    # 0.25 px a frame: 2.5 px in the 10-frame window, under alpha (4 px at 384 wide), so
    # no point of theirs is ever moving; the median flow of all of them carries the track
    # alpha in 16 frames, and the slow test (over 50 frames by default) finds them.
    slow = ((20, 100.0, 120.0), (260, 160.0, 120.0))
    assert _slow_walker_hits(slow, 0) == 0
    assert _slow_walker_hits(slow, TrackerConfig().track_slow_frames) > 120
