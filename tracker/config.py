"""Tracker configuration: one frozen, validated dataclass.

Defaults are the values the paper reports where it gives them (Choi et al. 2022, section 4:
max corners 150-200, minimum corner distance 10 px, reset interval >= 60 frames, window of
10 frames). The distance threshold ``alpha`` and the estimation time ``tau`` are not printed
in the paper; ours, like the other main parameters, are the values the leave-one-clip-out
sweep selects on every clip (``python -m flowsentry_eval loco``, ``docs/results.md``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any


def _check(cond: bool, name: str, expected: str, value: object) -> None:
    if not cond:
        raise ValueError(f"TrackerConfig.{name}: expected {expected}, got {value!r}")


@dataclass(frozen=True)
class TrackerConfig:
    """All tunable parameters of :class:`tracker.Tracker`.

    Distances are in pixels of the processed frame (the frame passed to ``Tracker.step``,
    reduced as ``processing_width_px`` says); durations in frames.
    """

    # A frame is reduced (INTER_AREA) by the integer factor that brings its width closest
    # to this (768 -> 384, 1920 -> 384, 640 -> 320, 1280 -> 427) and processed at that size;
    # results are given in the frame's own pixels. So the pixel parameters below mean about
    # the same on any camera, and the cost stays that of a ~384 px frame.
    processing_width_px: int = 384

    # Feature points, regenerated every ``corner_reset_frames``: Shi-Tomasi corners (Shi &
    # Tomasi 1994; tracker/corners.py, where another generator can be given to the
    # tracker). The generator study (python -m flowsentry_eval generators, docs/results.md)
    # chose the generator and these values on every clip.
    max_corners: int = 150
    corner_quality: float = 0.01
    min_distance_px: float = 10.0
    corner_block_size: int = 7
    corner_reset_frames: int = 60
    # Refill early when fewer than this fraction of ``max_corners`` points are alive.
    refill_below_fraction: float = 0.5

    # Foreground (tracker/foreground.py): background subtraction on the frame reduced to
    # about ``foreground_width_px`` wide: finer than the processed frame where the input
    # has the pixels and the factors nest (640 -> 640 while the points work at 320; 768 ->
    # 384, 1920 -> 384 as they do: tracker.pipeline.foreground_factor; docs/tracker.md,
    # "Small people: the background model's resolution"), coarser where it is smaller than
    # the processed frame. A blob of at least ``min_object_area_fraction`` of
    # the frame can be an object on its own (smaller ones only join one; where the learned
    # person scale knows the row, it must also be a sizeable part of a person there:
    # tracker/objects.py). Corners are seeded
    # inside blobs with fewer than ``points_per_blob`` points every ``motion_seed_frames``
    # frames (0 = never), so that moving objects get points of their own.
    foreground_width_px: int = 512
    # The vertical closing that joins an upright person's pieces (head, torso, legs), its
    # height as a fraction of the working height (a 1-px-wide kernel: people side by side
    # stay apart).
    foreground_close_fraction: float = 0.035
    # A pixel darker than the background down to this fraction of it is a shadow, not
    # foreground (tracker/foreground.py; MOG2's tau). Higher values keep more dark clothes
    # and legs and more dark foliage: docs/tracker.md, "Shadows".
    foreground_shadow_ratio: float = 0.5
    # The frame's global gain against the background image (a flickering light, a camera's
    # automatic exposure) is measured every frame and divided out before the subtraction,
    # so that a light a few per cent brighter does not turn every bright pixel into
    # foreground (tracker/foreground.py; docs/tracker.md, "Global gain").
    foreground_gain_compensation: bool = True
    min_object_area_fraction: float = 6e-4
    # Nor can a detection more than this many times taller than it is wide, or wider than
    # it is tall, where this is set (it may still join one): ripples stacked by the
    # vertical closing come out as slivers a few pixels wide. 0 = any shape (the default:
    # 6 quiets rippling water but splits a large walker's legs from them before the person
    # scale is learnt; docs/tracker.md, "Nuisance motion", "Elongation").
    object_max_elongation: float = 0.0
    motion_seed_frames: int = 3
    points_per_blob: int = 10
    # The background model's finer settings (tracker/foreground.py). Its time scale
    # (MOG2's default history); its spread (N x |image - background| on average, N = 4)
    # bounded in [min, max] gray levels (8: MOG2's smallest threshold, 4 sigma with sigma
    # >= 2); a pixel foreground and still for ``foreground_absorb_fraction`` of min(2 x
    # frames seen, history) consecutive frames joins the background (MOG2 with its defaults
    # takes a tenth to a fifth of its history). More than ``foreground_flood_fraction`` of
    # the frame foreground is a flood (a lighting change); a camera motion under
    # ``foreground_still_px`` is none; an offset from the model beyond
    # ``foreground_max_drift_fraction`` of the width restarts it (a camera that pans);
    # blobs under ``foreground_min_blob_fraction`` of the frame are noise (the objects'
    # own floor is ``min_object_area_fraction``). The global gain is measured where the
    # background is at least ``foreground_gain_dark`` bright, its second median keeps the
    # ratios within ``foreground_gain_trim`` of the first, a gain within
    # ``foreground_gain_min`` of 1 is left alone (sensor noise), one outside [min ratio,
    # max ratio] is no gain (a scene that changed altogether: the flood guard's case).
    foreground_history_frames: int = 500
    foreground_spread_min: int = 8
    foreground_spread_max: int = 200
    foreground_absorb_fraction: float = 0.2
    foreground_flood_fraction: float = 0.4
    foreground_still_px: float = 0.3
    foreground_max_drift_fraction: float = 0.05
    foreground_min_blob_fraction: float = 1e-4
    foreground_gain_dark: int = 24
    foreground_gain_trim: float = 0.05
    foreground_gain_min: float = 0.01
    foreground_gain_min_ratio: float = 0.6
    foreground_gain_max_ratio: float = 1.6

    # Pyramidal Lucas-Kanade (Bouguet 2000).
    lk_win_size_px: int = 9
    lk_max_level: int = 2
    lk_max_iterations: int = 20
    lk_epsilon: float = 0.03
    # Forward-backward check, only on points that moved at least ``fb_min_motion_px``
    # this frame: static points cannot raise a false alarm, so they need no verification.
    forward_backward: bool = True
    fb_max_error_px: float = 1.0
    fb_min_motion_px: float = 0.5

    # Moving window detector, eqs. (1)-(3): alpha = distance_threshold_px, n = window_frames.
    # alpha is for a frame processing_width_px wide: on a narrower frame it shrinks in
    # proportion (2 px at 192 wide), as the motion of the same scene does.
    window_frames: int = 10
    distance_threshold_px: float = 4.0
    # Memorized estimator, eq. (4): tau = estimation_frames.
    estimation_frames: int = 10
    # tau for a track the appearance check calls a person (``Track.person``) and for its
    # points, and (``track_max_lost_frames`` 0) its longest life without a detection:
    # a person hidden behind another is held longer than a swaying branch. 0 =
    # estimation_frames (docs/tracker.md, "Chosen values and why": off by default).
    person_estimation_frames: int = 0

    # Camera-motion compensation: a robust similarity fit on all tracked points each frame.
    compensate_camera_motion: bool = True
    camera_ransac_threshold_px: float = 1.0
    # RANSAC's iterations, confidence and refinement (cv2.estimateAffinePartial2D); with
    # fewer points than ``camera_min_points`` (or fewer than half of them agreeing) the
    # camera is taken as still for the frame.
    camera_ransac_iterations: int = 200
    camera_ransac_confidence: float = 0.99
    camera_refine_iterations: int = 5
    camera_min_points: int = 8

    # Tracks (tracker/objects.py): a track without a blob is kept at most this many frames
    # (and while its estimator runs); 0 = its tau (estimation_frames, or
    # person_estimation_frames for a person).
    track_max_lost_frames: int = 0
    # A track is reported once it has been seen moving in this many frames, and once its
    # points have carried it this fraction of its smaller side from where it was born (their
    # median flow summed, camera motion removed; a track without any point: its box's
    # motion), no sooner than ``track_travel_frames`` after its birth (0: at once):
    # foliage, water or a flag sway in place and their flow cancels out within a period;
    # a car or a walker goes on. A track that looks like a person
    # (``appearance_check``) needs no travel. 0 = no such test (docs/tracker.md, "Nuisance
    # motion"). The travel asked is also at least ``track_min_travel_alphas`` times alpha
    # (the moving window's threshold at this frame size): a quarter of a sliver's side is
    # a pixel, which any ripple travels (0 = no floor; docs/tracker.md, "Nuisance motion",
    # "A floor in alphas").
    track_min_moving_frames: int = 3
    track_min_travel_fraction: float = 0.25
    track_min_travel_alphas: float = 0.5
    track_travel_frames: int = 0
    # A track seen on its own with no point moving is also moving when, over its last this
    # many such frames, the median flow of all its points has carried it alpha, each third
    # of them the same way, and its box has followed: a person far away or walking in
    # depth moves too slowly for any one point's window (0 = off; docs/tracker.md, "Slow
    # movers").
    track_slow_frames: int = 50
    # A confirmed track whose detection covers less than this fraction of its remembered
    # area is partly hidden: its box keeps its size, moved as little as needed to contain
    # what is seen; otherwise its size follows the detection's, smoothed by this factor
    # per frame (tracker/objects.py, ``ObjectTracker._observe``).
    track_partial_area: float = 0.4
    track_size_smoothing: float = 0.5
    # A reported box's top and bottom are the envelope of its last this many frames' edges,
    # moved on with the track (1 = this frame's box as it is): feet and heads in and out of
    # the foreground do not make the box jump (docs/tracker.md, "The box's envelope").
    track_envelope_frames: int = 4
    # A reported box's columns: centred on the foreground inside it in frames it was
    # measured (a stride or a swinging arm widens the mask to one side; the person stands
    # at its mass), and its width this weight on its smoothed width of the frame before
    # plus the rest on this frame's (0 = this frame's as it is; docs/tracker.md, "The
    # box's columns").
    track_centre_on_foreground: bool = True
    track_width_smoothing: float = 0.7
    # A reported box's place (its bottom centre, where a counting line reads it) moves on
    # with the track's velocity, then ``track_place_gain`` of the way to within
    # ``track_place_hold`` of the box's height (rows; of its width, columns) of the place
    # measured this frame (hold 0 and gain 1 = the measured place): a bottom edge that
    # steps back and forth by a few pixels does not cross a line back and forth, and one
    # that jumps for a frame moves the box half as far (docs/tracker.md, "The box's place").
    track_place_hold: float = 0.03
    track_place_gain: float = 0.5
    # The reported bottom edge, before that: of the bottom edge and the box's top plus the
    # median of its last this many heights, the one nearer where the place was going
    # (0 = the bottom edge): the box-level twin of the counting lines' second estimate
    # of the feet (docs/tracker.md, "The box's place").
    track_place_height_frames: int = 25
    # The tracked box too (the one matched, predicted and followed), of tracks the
    # appearance check calls a person (``Track.person``): centred on the foreground inside
    # it in frames it is measured (docs/tracker.md, "The box's columns").
    track_centre_people: bool = True
    # A track seen standing (stopped, still in the foreground) that the foreground then
    # lets go of stays while its box looks more like it did when it stopped than like the
    # background there: mean |now - then| < this x mean |now - background| (0 = off: the
    # estimator's tau alone; docs/tracker.md, "Staying").
    track_stay_ratio: float = 0.3
    # A track is seen standing (its countdown paused, its stay template taken) only while
    # its detection holds ``track_lost_min_points`` of the points that came with it (moved
    # while they belonged to a track); off: any point. A track that slid onto a ghost
    # holds none (docs/tracker.md, "Nuisance motion": over start frames).
    track_stand_carried: bool = True
    # The estimator holds a track that stopped only once it has been reported moving: a
    # swaying branch confirmed at the end of a swing is never announced as a held box out
    # of nowhere (docs/tracker.md, "Nuisance motion": over start frames); off: any
    # confirmed track that has moved for tau frames.
    track_hold_reported: bool = True
    # A track inside another object's detection while the two move against each other (two
    # people crossing) keeps the velocity it had when it went in, for up to this many
    # frames (0 = off: its velocity follows its box clamped into the shared detection;
    # docs/tracker.md, "Identity across gaps").
    track_merge_velocity_frames: int = 10
    # A track confirmed near where a lost track was (or a lost track's path leads, for up
    # to this many frames after it was dropped) takes over its id, unless the two were both
    # seen on their own at once: a person who comes out of a group or from behind an
    # obstacle keeps their id, and their held box does not linger where they were
    # (docs/tracker.md, "Identity across gaps"). 0 = never.
    track_relink_frames: int = 50
    # Nuisance map (tracker/nuisance.py): per cell of ``nuisance_cell_px``, the share of
    # moving points that turn back within their window, decaying over
    # ``nuisance_memory_frames`` and shrunk while a cell has seen fewer than
    # ``nuisance_prior_points``. A track that does not look like a person is confirmed only
    # once its points have also carried it ``nuisance_travel_fraction`` of its smaller side
    # times its cells' level relative to ``nuisance_full_level`` (at most 1): in cells
    # where things sway, a candidate must travel further (docs/tracker.md, "Nuisance
    # motion").
    nuisance_cell_px: int = 16
    nuisance_memory_frames: int = 750
    nuisance_prior_points: float = 20.0
    nuisance_travel_fraction: float = 0.0  # off: docs/tracker.md, "Nuisance motion"
    nuisance_full_level: float = 0.05

    # Appearance check (tracker/appearance.py): a candidate's box scored by OpenCV's HOG
    # people detector every 2 frames while it has not travelled far enough to be confirmed,
    # a confirmed track's every ``appearance_every_frames``; one whose mean score reaches
    # ``appearance_min_score`` looks like a person (``Track.person``) and is confirmed
    # without the travel ``track_min_travel_fraction`` asks of anything else. The cut -1 is
    # the one measured on unseen street cameras (issue #29: 59 % of true boxes kept, 96 % of
    # false ones rejected), not tuned here. Needs OpenCV 4's HOG (checked at the first frame).
    appearance_check: bool = True
    appearance_min_score: float = -1.0
    appearance_every_frames: int = 25

    # The object layer's finer rules (tracker/objects.py; docs/tracker.md, "Every camera").
    # Chosen by hand on the clips of their time; the sweep and the service can reach them.
    # Sizes are fractions of a box's or a person's size unless the name says otherwise.
    # Matching (stage 3): a track takes the detection that scores at least
    # ``track_match_min_score`` (IoU with its prediction, plus ``track_vote_weight`` x the
    # share of its points inside); a lost track claims ``track_near_score`` on a detection
    # whose centre is within ``track_near_fraction`` of the prediction's, measured across
    # in its larger side and up and down in its height (for a person, taller than wide, a
    # circle of that fraction of its height).
    track_match_min_score: float = 0.05
    track_vote_weight: float = 0.5
    track_near_score: float = 0.06
    track_near_fraction: float = 0.75
    # Merges and fragments (stage 4): a detection holding this share of a track's predicted
    # box, and this many times its area, is a merge of several; a detection covered this
    # much by a track's, with this share of its area, is a fragment of it.
    track_merge_cover: float = 0.5
    track_merge_growth: float = 1.4
    track_fragment_cover: float = 0.6
    track_fragment_area: float = 0.3
    # A fragment of an object at least as wide as tall must touch its detection grown by
    # this share of its width and height on each side (0, the default: anywhere in the
    # prediction; docs/tracker.md, "Nuisance motion": a setting for a road without trees).
    track_fragment_reach: float = 0.0
    # A confirmed track's detection this many times its remembered area while not alone:
    # another object joined it; the size then grows by ``track_growth_step`` a frame.
    track_grown_area: float = 1.8
    track_growth_step: float = 1.02
    # A track's velocity: this much of the previous one kept each frame.
    track_velocity_smoothing: float = 0.7
    # A detection covered this much by a track's box is not a new track.
    track_birth_cover: float = 0.5
    # Where the person scale knows the row, a detection is an object on its own only with
    # at least this share of a person's area there (smaller ones can only join one).
    track_person_area: float = 0.15
    # A candidate lost for more frames than this is dropped; a track without a detection is
    # moving, and reported at all, only while this many of its points are.
    track_tentative_max_lost: int = 2
    track_lost_min_points: int = 2
    # A box is plausible for a person where the scale knows its row while its height is
    # within these multiples of a person's there, its width at most this many people's.
    track_plausible_min_height: float = 0.4
    track_plausible_max_height: float = 1.6
    track_plausible_max_width: float = 4.0
    # A track inside another's detection for more frames than this is dropped (a piece of
    # it); one with less than this share of its size in the frame has left it.
    track_max_merged_frames: int = 20
    track_visible_fraction: float = 0.3
    # Duplicates joined: stacked (sharing this share of the narrower one's columns), one
    # upright object (this many times taller than wide), the same window displacement
    # (within this share of the larger one, or alpha); without the person scale, at most
    # ``track_duplicate_gap`` of the smaller height apart.
    track_duplicate_x_overlap: float = 0.6
    track_duplicate_aspect: float = 1.2
    track_duplicate_motion: float = 0.3
    track_duplicate_gap: float = 0.25
    # A box is a piece of a person (not a scale sample) when a blob of this share of its
    # own area lies within ``track_stacked_reach`` of its height above or below it,
    # sharing this share of its columns.
    track_stacked_piece: float = 0.1
    track_stacked_x_overlap: float = 0.3
    track_stacked_reach: float = 0.5
    # Relinking (``track_relink_frames``): the lost track within this share of its larger
    # side, its height within this factor, heading within this angle (unless one of them
    # moves less than ``track_relink_standstill_px`` a frame).
    track_relink_reach: float = 0.75
    track_relink_height: float = 1.5
    track_relink_angle_deg: float = 60.0
    track_relink_standstill_px: float = 0.2
    # The stay rule remembers a track's box once it moves less than this share of its
    # height a frame (it stopped, rather than went out of sight).
    track_stay_still_speed: float = 0.01
    # Person-scale samples (tracker/scale.py): an upright box (height / width at least
    # this), inside the frame by this share of its height, its height within this share of
    # the track's remembered one, every this many frames.
    scale_sample_aspect: float = 1.5
    scale_sample_margin: float = 0.02
    scale_sample_stable: float = 0.2
    scale_sample_every_frames: int = 2
    # The person scale's model (tracker/scale.py). Samples kept: the newest
    # ``scale_samples_per_track`` of each track, of the newest ``scale_max_tracks`` tracks
    # (a few long-lived tracks do not decide the line alone); used once it has
    # ``scale_min_samples`` from ``scale_min_tracks`` tracks (two ripples on water agree as
    # well as two people: docs/tracker.md, "The person scale at a cold start") and its
    # samples lie within ``scale_ready_spread`` of the line (median relative residual),
    # until they spread beyond ``scale_keep_spread``. Refit after ``scale_refit_every`` new
    # samples (``scale_refit_every_ready`` once ready). The line lies above
    # ``scale_upper_quantile`` of the samples (quantile regression: pieces of people lie
    # below it), the furthest ``scale_trim`` of them left out of its spread, aspect and
    # rows; below ``scale_min_row_span`` of the frame height spanned the height is the
    # median one, whatever the row; it speaks for its samples' rows and
    # ``scale_row_margin`` of the frame height beyond. A box holds one person while it is
    # no wider / taller than ``scale_one_width`` / ``scale_one_height`` of one.
    scale_samples_per_track: int = 8
    scale_max_tracks: int = 50
    scale_min_samples: int = 16
    scale_min_tracks: int = 3
    scale_ready_spread: float = 0.15
    scale_keep_spread: float = 0.2
    scale_refit_every: int = 10
    scale_refit_every_ready: int = 40
    scale_upper_quantile: float = 0.8
    scale_trim: float = 0.25
    scale_min_row_span: float = 0.1
    scale_row_margin: float = 0.1
    scale_one_width: float = 1.5
    scale_one_height: float = 1.35
    # Detections from blobs by the person scale (tracker/detections.py). Join: the reach
    # above a blob spans ``detection_join_reach_heights`` person heights, its columns
    # widened by ``detection_join_widen`` of a person's width each way; a blob joins when
    # ``detection_join_cover`` of it is inside. Split: a group at least
    # ``detection_split_width`` person widths wide is split into person-sized rectangles,
    # each taken while the foreground it adds is at least ``detection_split_min_person`` of
    # a person's area and ``detection_split_min_density`` of its own, tried at
    # ``detection_split_steps_per_width`` positions per person width.
    detection_join_reach_heights: float = 1.1
    detection_join_widen: float = 0.15
    detection_join_cover: float = 0.6
    detection_split_width: float = 2.0
    detection_split_min_person: float = 0.3
    detection_split_min_density: float = 0.45
    detection_split_steps_per_width: int = 6
    # The appearance check scores a candidate's box every this many frames.
    appearance_tentative_every_frames: int = 2

    # Whole-frame change guard.
    guard_lost_fraction: float = 0.5
    guard_brightness_step: float = 25.0
    guard_min_points: int = 20

    def __post_init__(self) -> None:
        ints = {
            "max_corners": (1, 10_000),
            "corner_block_size": (3, 31),
            "corner_reset_frames": (1, 1_000_000),
            "lk_win_size_px": (3, 101),
            "lk_max_level": (0, 8),
            "lk_max_iterations": (1, 1000),
            "window_frames": (1, 1000),
            "estimation_frames": (0, 100_000),
            "person_estimation_frames": (0, 100_000),
            "track_max_lost_frames": (0, 100_000),
            "guard_min_points": (1, 100_000),
            "foreground_width_px": (16, 100_000),
            "processing_width_px": (16, 100_000),
            "track_min_moving_frames": (1, 100_000),
            "track_slow_frames": (0, 100_000),
            "track_travel_frames": (0, 100_000),
            "motion_seed_frames": (0, 100_000),
            "points_per_blob": (1, 1000),
            "track_envelope_frames": (1, 1000),
            "track_place_height_frames": (0, 1000),
            "track_relink_frames": (0, 100_000),
            "track_merge_velocity_frames": (0, 100_000),
            "nuisance_cell_px": (2, 10_000),
            "nuisance_memory_frames": (1, 10_000_000),
            "appearance_every_frames": (1, 100_000),
            "track_tentative_max_lost": (0, 100_000),
            "track_lost_min_points": (1, 100_000),
            "track_max_merged_frames": (0, 100_000),
            "scale_sample_every_frames": (1, 100_000),
            "appearance_tentative_every_frames": (1, 100_000),
            "scale_samples_per_track": (1, 100_000),
            "scale_max_tracks": (1, 100_000),
            "scale_min_samples": (1, 100_000),
            "scale_min_tracks": (1, 100_000),
            "scale_refit_every": (1, 100_000),
            "scale_refit_every_ready": (1, 100_000),
            "detection_split_steps_per_width": (1, 1000),
            "foreground_history_frames": (1, 10_000_000),
            "camera_ransac_iterations": (1, 100_000),
            "camera_refine_iterations": (0, 1000),
            "camera_min_points": (3, 100_000),
            "foreground_spread_min": (1, 127),
            "foreground_spread_max": (1, 255),
            "foreground_gain_dark": (0, 255),
        }
        for name, (ilo, ihi) in ints.items():
            v = getattr(self, name)
            _check(
                isinstance(v, int) and not isinstance(v, bool) and ilo <= v <= ihi,
                name,
                f"an int in [{ilo}, {ihi}]",
                v,
            )
        _check(self.lk_win_size_px % 2 == 1, "lk_win_size_px", "an odd int", self.lk_win_size_px)
        floats = {
            "corner_quality": (1e-6, 1.0, False),
            "min_distance_px": (0.0, 10_000.0, True),
            "refill_below_fraction": (0.0, 1.0, True),
            "lk_epsilon": (1e-9, 10.0, False),
            "fb_max_error_px": (1e-6, 10_000.0, False),
            "fb_min_motion_px": (0.0, 10_000.0, True),
            "distance_threshold_px": (0.0, 10_000.0, True),
            "camera_ransac_threshold_px": (1e-6, 10_000.0, False),
            "guard_lost_fraction": (0.0, 1.0, False),
            "min_object_area_fraction": (0.0, 1.0, True),
            "object_max_elongation": (0.0, 1000.0, True),
            "foreground_close_fraction": (0.0, 1.0, True),
            "foreground_shadow_ratio": (0.0, 1.0, True),
            "guard_brightness_step": (0.0, 255.0, False),
            "track_min_travel_fraction": (0.0, 100.0, True),
            "track_min_travel_alphas": (0.0, 100.0, True),
            "track_partial_area": (0.0, 1.0, True),
            "track_size_smoothing": (0.0, 1.0, True),
            "track_width_smoothing": (0.0, 1.0, True),
            "track_place_hold": (0.0, 1.0, True),
            "track_place_gain": (0.0, 1.0, False),
            "track_stay_ratio": (0.0, 1.0, True),
            "nuisance_prior_points": (0.0, 1e9, True),
            "nuisance_travel_fraction": (0.0, 100.0, True),
            "nuisance_full_level": (0.0, 1.0, False),
            "appearance_min_score": (-100.0, 100.0, True),
            "track_match_min_score": (0.0, 10.0, True),
            "track_vote_weight": (0.0, 10.0, True),
            "track_near_score": (0.0, 10.0, True),
            "track_near_fraction": (0.0, 100.0, True),
            "track_merge_cover": (0.0, 1.0, True),
            "track_merge_growth": (0.0, 100.0, True),
            "track_fragment_cover": (0.0, 1.0, True),
            "track_fragment_area": (0.0, 100.0, True),
            "track_fragment_reach": (0.0, 100.0, True),
            "track_grown_area": (0.0, 100.0, False),
            "track_growth_step": (0.0, 10.0, False),
            "track_velocity_smoothing": (0.0, 1.0, True),
            "track_birth_cover": (0.0, 1.0, True),
            "track_person_area": (0.0, 100.0, True),
            "track_plausible_min_height": (0.0, 100.0, True),
            "track_plausible_max_height": (0.0, 100.0, False),
            "track_plausible_max_width": (0.0, 100.0, False),
            "track_visible_fraction": (0.0, 1.0, True),
            "track_duplicate_x_overlap": (0.0, 1.0, True),
            "track_duplicate_aspect": (0.0, 100.0, True),
            "track_duplicate_motion": (0.0, 100.0, True),
            "track_duplicate_gap": (0.0, 100.0, True),
            "track_stacked_piece": (0.0, 100.0, True),
            "track_stacked_x_overlap": (0.0, 1.0, True),
            "track_stacked_reach": (0.0, 100.0, True),
            "track_relink_reach": (0.0, 100.0, True),
            "track_relink_height": (1.0, 100.0, True),
            "track_relink_angle_deg": (0.0, 180.0, True),
            "track_relink_standstill_px": (0.0, 10_000.0, True),
            "track_stay_still_speed": (0.0, 10.0, True),
            "scale_sample_aspect": (0.0, 100.0, True),
            "scale_sample_margin": (0.0, 1.0, True),
            "scale_sample_stable": (0.0, 100.0, True),
            "scale_ready_spread": (0.0, 100.0, True),
            "scale_keep_spread": (0.0, 100.0, True),
            "scale_upper_quantile": (0.0, 1.0, True),
            "scale_trim": (0.0, 0.99, True),
            "scale_min_row_span": (0.0, 1.0, True),
            "scale_row_margin": (0.0, 10.0, True),
            "scale_one_width": (0.0, 100.0, False),
            "scale_one_height": (0.0, 100.0, False),
            "detection_join_reach_heights": (0.0, 100.0, True),
            "detection_join_widen": (0.0, 100.0, True),
            "detection_join_cover": (0.0, 1.0, True),
            "detection_split_width": (0.0, 100.0, False),
            "detection_split_min_person": (0.0, 100.0, True),
            "detection_split_min_density": (0.0, 1.0, True),
            "foreground_absorb_fraction": (0.0, 10.0, True),
            "camera_ransac_confidence": (0.0, 1.0, False),
            "foreground_flood_fraction": (0.0, 1.0, False),
            "foreground_still_px": (0.0, 10_000.0, True),
            "foreground_max_drift_fraction": (0.0, 1.0, True),
            "foreground_min_blob_fraction": (0.0, 1.0, True),
            "foreground_gain_trim": (0.0, 10.0, True),
            "foreground_gain_min": (0.0, 10.0, True),
            "foreground_gain_min_ratio": (0.0, 100.0, False),
            "foreground_gain_max_ratio": (0.0, 100.0, False),
        }
        # Weights of the value before: their top is open (at 1 a new value never gets in).
        open_top = {"track_size_smoothing", "track_width_smoothing", "track_velocity_smoothing"}
        for name, (lo, hi, lo_incl) in floats.items():
            v = getattr(self, name)
            hi_incl = name not in open_top
            ok = (
                isinstance(v, int | float)
                and not isinstance(v, bool)
                and math.isfinite(v)
                and (lo <= v if lo_incl else lo < v)
                and (v <= hi if hi_incl else v < hi)
            )
            span = f"{'[' if lo_incl else '('}{lo}, {hi}{']' if hi_incl else ')'}"
            _check(ok, name, f"a finite number in {span}", v)
        for small, big in (
            ("foreground_spread_min", "foreground_spread_max"),
            ("foreground_gain_min_ratio", "foreground_gain_max_ratio"),
            ("track_plausible_min_height", "track_plausible_max_height"),
            ("scale_ready_spread", "scale_keep_spread"),
        ):
            v_small, v_big = getattr(self, small), getattr(self, big)
            _check(not v_small > v_big, small, f"at most {big} ({v_big})", v_small)
        bools = (
            "forward_backward",
            "compensate_camera_motion",
            "appearance_check",
            "foreground_gain_compensation",
            "track_centre_on_foreground",
            "track_centre_people",
            "track_stand_carried",
            "track_hold_reported",
        )
        for name in bools:
            _check(isinstance(getattr(self, name), bool), name, "a bool", getattr(self, name))

    def replace(self, **changes: Any) -> TrackerConfig:
        """Return a validated copy with ``changes`` applied (unknown names raise TypeError)."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise TypeError(f"TrackerConfig has no field(s) {unknown}; known: {sorted(known)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)
