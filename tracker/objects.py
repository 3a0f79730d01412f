"""Objects: detections confirmed by moving points, tracked with stable ids.

The paper draws a detection box around the reported points (its step 5) but does not
say how points become one box per object, nor how a box keeps an identity. Here the
foreground gives each object its extent (blobs, regrouped into detections by the scene's
person scale: :mod:`tracker.detections`), and the points give what a background model
cannot: whether the detection really moves (the moving-window test, which rejects flicker,
ghosts and vibration), where an object goes while it is merged with another or hidden (its
points' flow), which pieces move together, and how long to keep it after it stopped (the
estimator).

Per frame, :meth:`ObjectTracker.update` runs these stages in order:

1. **Predict.** Each track's box moves with the camera and with the median flow of its own
   reported points (its smoothed velocity when it has fewer than two).
2. **Match.** Tracks and detections are matched one-to-one (best score first), scoring the
   IoU of the predicted box with the detection plus the share of the track's points that lie
   in it (not while it is merged with another object, whose points LK may have taken over);
   a lost track may also take a detection near its predicted position (an object coming
   back from behind an obstacle). Detections too small to be an object can only be
   fragments of one.
3. **Merges.** A matched detection that is much larger than its track and covers most of
   another track's predicted box holds several objects; each keeps its remembered size and
   follows its points, inside the detection.
4. **Fragments.** A small unmatched detection lying mostly inside a matched track's
   predicted box is part of that object (a person cut in two by a lamp post) and joins it.
5. **Observe.** A matched track takes its detection's box, its size smoothed; a detection
   much smaller than the remembered size is the part still in view (the box keeps its size,
   moved as little as needed to contain it; not when the detection is one person and the
   remembered size more than one: the track held a group); one much larger is followed
   when it is one object (where the person scale knows the row, it fits one person;
   elsewhere no other track is near it), otherwise the box keeps its size inside it.
6. **Estimator.** A track's ``frames_left`` is eq. (4) at track level: tau while one of its
   points is moving (``person_estimation_frames`` once it looks like a person, where set),
   counted down otherwise, but not while a track that has moved for tau frames is still
   seen standing in its own detection with points that came with it (a person who stopped
   stays reported while the foreground shows them; a ghost's points never moved with an
   object: ``track_stand_carried``), nor, after that, while its box still looks more like
   it did when it was seen standing than like the background there (the stay rule,
   ``track_stay_ratio``: the background model lets a standing person go within seconds;
   the track stays in that box until the person walks on or the background is back). A
   track seen on its own with no point moving counts as moving where the median flow of
   all its points has carried it alpha, steadily one way, over its last
   ``track_slow_frames`` such frames (the slow test: a person far away or walking in
   depth moves too slowly for any one point's window). A
   track is confirmed once it has been seen moving in ``min_moving_frames`` frames (a
   detection whose points never move, such as a ghost, is not an object) and its points
   have carried it a fraction of its size from where it was born (a swaying branch's flow
   cancels out), or, sooner, once its box looks like a person (:mod:`tracker.appearance`;
   scored again about once a second for the verdict).
7. **Duplicates.** Two tracks stacked into one upright object whose points moved together
   over the window (legs and torso of one walker differ in instantaneous flow, not in
   displacement over the window) become one: the older id keeps the union.
8. **Births.** A detection large enough and not already inside a confirmed object starts a
   tentative track.
9. **Scale.** Confirmed, moving, isolated tracks inside the frame teach the person scale
   (:class:`tracker.scale.PersonScale`) what an upright object looks like at their row.
10. **Report.** A confirmed track is reported while it moves or ``frames_left > 0`` (held
    only once it has moved for tau frames and been reported moving); without a detection,
    only while the estimator holds at least two of its points or the stay rule keeps it;
    and only with a box plausible for a person at its row. The box reported is steadier
    than the one tracked: its rows the envelope of its last few frames' edges, its columns
    centred on the foreground inside it, its width smoothed.

A track's memory and its phase are :mod:`tracker.lifecycle`'s; the tests of a box's shape
and size against the person scale (stages 2, 5, 7 and 10) are :mod:`tracker.plausibility`'s.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from . import boxes
from .appearance import PersonScorer
from .config import TrackerConfig
from .detections import Detection, MaskOf, detect
from .foreground import Blob
from .lifecycle import Patches, TrackMemory
from .matching import (
    greedy_assignment,
    group_medians,
    moved_together,
    others_reach,
    point_detections,
    same_way,
    track_index,
    within_factor,
)
from .nuisance import NuisanceMap
from .plausibility import Plausibility
from .scale import PersonScale
from .types import Box, Track


@dataclass(frozen=True)
class Observations:
    """What the object layer is given for one frame.

    Attributes
    ----------
    blobs : the frame's foreground blobs.
    mask_of : their masks, for :func:`tracker.detections.detect`.
    point_blob : (N,) int32, index into ``blobs`` of the blob under each point (-1 none).
    point_track : (N,) int32, each point's track id in the previous frame (-1 none).
    flow : (N, 2) float32, each point's motion this frame relative to the camera, pixels.
    window_motion : (N, 2) float32, each point's displacement over its moving window,
        pixels (camera motion removed).
    moving, reported : (N,) bool, the moving-window and estimator states of the points.
    carried : (N,) bool, the points that have moved while they belonged to a track.
    camera : the 2x3 camera motion of this frame (None: unknown or none).
    allow_new : False while the change guard is up (no track is born).
    frame_wh : frame size, pixels.
    alpha_px : the moving-window threshold for this frame size, pixels.
    nuisance : where points sway rather than travel (None: nowhere known).
    gray : the frame itself (for the appearance check; None: not scored).
    patches : a box's pixels in the frame and in the background model (for the stay rule;
        None: not used), :meth:`tracker.foreground.Foreground.patches`.
    centre_column : the column at the mean of the blobs' pixels inside a box, None where
        there are none (:meth:`tracker.foreground.Foreground.centre_column`; to place the
        reported boxes and people's tracked boxes; None: not placed).
    """

    blobs: list[Blob]
    mask_of: MaskOf
    point_blob: npt.NDArray[np.int32]
    point_track: npt.NDArray[np.int32]
    flow: npt.NDArray[np.float32]
    window_motion: npt.NDArray[np.float32]
    moving: npt.NDArray[np.bool_]
    reported: npt.NDArray[np.bool_]
    carried: npt.NDArray[np.bool_]
    camera: npt.NDArray[np.float64] | None
    allow_new: bool
    frame_wh: tuple[int, int]
    alpha_px: float
    nuisance: NuisanceMap | None = None
    gray: npt.NDArray[np.uint8] | None = None
    patches: Patches | None = None
    centre_column: Callable[[Box], float | None] | None = None


@dataclass
class _Frame:
    """One frame's working state, shared by the stages of :meth:`ObjectTracker.update`."""

    obs: Observations
    dets: list[Detection]
    # Detections that can be an object on their own: large enough, and no more elongated
    # than one seen whole (``object_max_elongation``); the others may only join one.
    big: list[bool]
    point_det: npt.NDArray[np.int32]  # (N,) detection under each point, -1 none
    index: npt.NDArray[np.intp]  # (N,) index into the tracks of each point's track, -1
    pred: list[Box]
    flows: list[tuple[float, float] | None]
    assigned: dict[int, int]  # track index -> detection index
    merged_into: dict[int, int]  # unmatched track index -> the detection it is inside
    extra: dict[int, list[int]]  # track index -> fragment detections joining it
    out_track: npt.NDArray[np.int32]  # (N,) track id of each point this frame
    # The median flow of all of each track's points (the slow test, ``track_slow_frames``).
    all_flows: list[tuple[float, float] | None] = field(default_factory=list)


def _mass_column(box: Box, obs: Observations) -> float | None:
    """The mean column of the foreground inside ``box`` (None: none there, or not asked)."""
    return obs.centre_column(box) if obs.centre_column is not None else None


def _toward(p: float, measured: float, reach: float, gain: float) -> float:
    """``p`` moved ``gain`` of the way to within ``reach`` of ``measured``."""
    if p < measured - reach:
        return p + gain * (measured - reach - p)
    if p > measured + reach:
        return p + gain * (measured + reach - p)
    return p


def _centred(box: Box, obs: Observations) -> Box:
    """``box`` moved sideways to stand at the mean column of the foreground inside it (as
    it is where there is none)."""
    cx = _mass_column(box, obs)
    if cx is None:
        return box
    d = cx - boxes.centre(box)[0]
    return (box[0] + d, box[1], box[2] + d, box[3])


class ObjectTracker:
    """Track memory across frames: ids, boxes, the track-level estimator, the person scale.

    Parameters
    ----------
    config : the tracker's settings; the object layer reads ``estimation_frames`` (tau,
        eq. 4 at track level), ``track_min_moving_frames`` (frames a track must have been
        seen moving before it is reported), ``person_estimation_frames`` (tau of a track
        that looks like a person, and of its points), ``track_max_lost_frames`` (frames a
        confirmed track survives without a detection; 0 = its tau), ``min_object_area_fraction``
        (smallest detection that can be an object on its own), ``object_max_elongation``
        (the thinnest), ``track_min_travel_fraction``, ``track_min_travel_alphas`` and the
        ``nuisance_*`` settings (how far a track's points must have carried it from where
        it was born before it is confirmed, no sooner than ``track_travel_frames`` after
        its birth: something that sways in place never gets far for long), the
        ``appearance_*`` settings (a track that looks like a person needs no travel),
        ``track_relink_frames`` (:meth:`_relink`), ``track_partial_area`` and
        ``track_size_smoothing`` (:meth:`_observe`), ``track_stay_ratio``
        (:meth:`TrackMemory.stays`), ``track_merge_velocity_frames``
        (:meth:`_crossing_merges`: a crossing track keeps its velocity),
        ``track_place_hold`` and ``track_place_gain`` (:meth:`_held`).
    frame_height : rows of the frames, pixels (for the person scale).
    """

    def __init__(self, config: TrackerConfig, frame_height: int) -> None:
        self.cfg = config  # the finer rules are read from it where they apply
        self.tau = config.estimation_frames
        self.min_moving_frames = config.track_min_moving_frames
        self.person_tau = config.person_estimation_frames or config.estimation_frames
        self.min_area_fraction = config.min_object_area_fraction
        self.min_travel_fraction = config.track_min_travel_fraction
        self.travel_frames = config.track_travel_frames
        self.min_travel_alphas = config.track_min_travel_alphas
        self.nuisance_travel_fraction = config.nuisance_travel_fraction
        self.nuisance_full_level = config.nuisance_full_level
        self.partial_area = config.track_partial_area
        self.size_smoothing = config.track_size_smoothing
        self.envelope = config.track_envelope_frames
        self.stay_ratio = config.track_stay_ratio
        self.merge_velocity_frames = config.track_merge_velocity_frames
        self.relink_frames = config.track_relink_frames
        # Confirmed tracks dropped while lost, with the frame they were dropped in: a new
        # track on their path may take over their id (``_relink``).
        self.ended: list[tuple[int, TrackMemory]] = []
        self.scorer = PersonScorer() if config.appearance_check else None
        self.min_look = config.appearance_min_score
        self.look_every = config.appearance_every_frames
        self.scale = PersonScale(frame_height, config)
        self.shapes = Plausibility(config, self.scale)
        self.tracks: list[TrackMemory] = []
        # Candidates dropped unconfirmed though seen moving long enough: what the travel
        # and appearance rules held back (a swaying branch, a flag).
        self.suppressed = 0
        self.next_id = 1
        self.frame = 0

    def update(
        self, obs: Observations, xy: npt.NDArray[np.float32]
    ) -> tuple[npt.NDArray[np.int32], tuple[Track, ...]]:
        """Advance every track by one frame; ``xy`` (N, 2) are the points' positions.

        Returns the track id of each point this frame (-1 none), and the reported tracks.
        """
        self.frame += 1
        fr = self._prepare(obs, xy)
        self._predict(fr)
        self._match(fr)
        self._find_merges(fr)
        self._find_fragments(fr)
        self._observe_all(fr)
        self._join_duplicates(fr)
        self._births(fr)
        self._look_again(fr)
        self._learn_scale(fr)
        self._forget()
        # Every track's box steadied every frame (it remembers its edges and width); only
        # the reported ones are placed on their foreground.
        steady = {t.id: self._steadied(t) for t in self.tracks}
        shown = [
            t for t in sorted(self.tracks, key=lambda t: t.id) if self._reportable(t, obs.frame_wh)
        ]
        reported = tuple(self._report(t, self._placed(t, *steady[t.id], obs)) for t in shown)
        for t in shown:
            t.shown_moving = t.shown_moving or t.moving
            t.shown = True
        return fr.out_track, reported

    def _report(self, t: TrackMemory, box: Box) -> Track:
        """What is reported of ``t`` with ``box``; its origin in the first frame it is
        reported, where that box is of a like size (height and width within
        ``track_relink_height``), not a piece it was born from (a head, a torso, a leg) that
        grew into the object, nor a blob that spread (a light sweeping the ground)."""
        f, o = self.cfg.track_relink_height, t.origin
        like = (
            not t.shown
            and o is not None
            and within_factor(boxes.height(o), boxes.height(box), f)
            and within_factor(boxes.width(o), boxes.width(box), f)
        )
        return Track(
            id=t.id,
            box=box,
            state="moving" if t.moving else "estimated",
            estimator_frames_left=t.frames_left,
            n_points=t.n_points,
            age=t.age,
            person=self._verdict(t),
            origin=o if like else None,
        )

    # -- stages ------------------------------------------------------------------------

    def _prepare(self, obs: Observations, xy: npt.NDArray[np.float32]) -> _Frame:
        dets = detect(obs.blobs, self.scale, obs.mask_of, obs.frame_wh)
        min_area = self.min_area_fraction * obs.frame_wh[0] * obs.frame_wh[1]
        n = len(obs.point_track)
        return _Frame(
            obs=obs,
            dets=dets,
            big=[
                d.area >= min_area and self.shapes.person_sized(d) and self.shapes.compact(d.box)
                for d in dets
            ],
            point_det=point_detections(obs.point_blob, xy, dets),
            index=track_index(obs.point_track, [t.id for t in self.tracks]),
            pred=[],
            flows=[],
            assigned={},
            merged_into={},
            extra={},
            out_track=np.full(n, -1, np.int32),
        )

    def _predict(self, fr: _Frame) -> None:
        cam = None if fr.obs.camera is None else fr.obs.camera.tolist()
        nt = len(self.tracks)
        fr.flows = group_medians(fr.index, fr.obs.reported, fr.obs.flow, nt)
        fr.all_flows = (
            group_medians(fr.index, np.ones(len(fr.index), bool), fr.obs.flow, nt)
            if self.cfg.track_slow_frames
            else [None] * nt
        )
        for t, flow, slow_flow in zip(self.tracks, fr.flows, fr.all_flows, strict=True):
            dx, dy = flow if flow is not None else (0.0, 0.0) if t.staying else t.velocity
            fr.pred.append(boxes.shifted(boxes.warp_centre(t.box, cam), dx, dy))
            if flow is None and t.slow and slow_flow is not None:
                # A slow mover's points pass no window test: all of them carry it.
                t.drift = (t.drift[0] + slow_flow[0], t.drift[1] + slow_flow[1])
                t.travel = max(t.travel, math.hypot(*t.drift))
            elif flow is not None or t.n_points == 0:
                # Without points of its own (a plain surface LK cannot follow), the box's
                # own smoothed motion; with points that do not move, nothing.
                t.drift = (t.drift[0] + dx, t.drift[1] + dy)
                t.travel = max(t.travel, math.hypot(*t.drift))

    def _match(self, fr: _Frame) -> None:
        tracks, dets = self.tracks, fr.dets
        nt, nd = len(tracks), len(dets)
        if not nt or not nd:
            return
        score = boxes.iou_matrix(np.asarray(fr.pred, np.float64), np.asarray([d.box for d in dets]))
        # Votes: the share of a track's points in each detection. While merged, an object's
        # points may be hidden by the other one and LK drags them along with it: they do
        # not vote on where it is.
        index, pdet = fr.index, fr.point_det
        n_own = np.bincount(index[index >= 0], minlength=nt)
        voting = np.array([not t.merged for t in tracks], bool) & (n_own > 0)
        sel = (index >= 0) & (pdet >= 0)
        sel[sel] = voting[index[sel]]
        votes = np.bincount(index[sel] * nd + pdet[sel], minlength=nt * nd)
        rows = np.flatnonzero(voting)
        score[rows] += self.cfg.track_vote_weight * votes.reshape(nt, nd)[rows] / n_own[rows, None]
        # A lost track's weak claim on a detection near its prediction: across, within a
        # fraction of its larger side; up and down, of its height (an object moves on the
        # ground: a wide vehicle's claim does not reach into the tree above it).
        centres = np.array([boxes.centre(d.box) for d in dets])
        for ti, t in enumerate(tracks):
            if t.lost and t.confirmed:
                c = boxes.centre(fr.pred[ti])
                near = np.hypot(
                    (centres[:, 0] - c[0]) / max(t.size), (centres[:, 1] - c[1]) / t.size[1]
                )
                near = near <= self.cfg.track_near_fraction
                score[ti] = np.where(
                    near & (score[ti] < self.cfg.track_near_score),
                    self.cfg.track_near_score,
                    score[ti],
                )
        score[:, ~np.array(fr.big, bool)] = 0.0
        fr.assigned = greedy_assignment(score, self.cfg.track_match_min_score)

    def _find_merges(self, fr: _Frame) -> None:
        """Unmatched confirmed tracks inside a matched detection large enough to hold them
        too."""
        owner = {d: t for t, d in fr.assigned.items()}
        for ti, t in enumerate(self.tracks):
            if ti in fr.assigned or not t.confirmed:
                continue
            best, best_cover = -1, self.cfg.track_merge_cover
            for di, tj in owner.items():
                o = self.tracks[tj]
                if (
                    boxes.area(fr.dets[di].box)
                    < self.cfg.track_merge_growth * o.size[0] * o.size[1]
                ):
                    continue  # no larger than the object matched to it: no room for another
                cv = boxes.cover(fr.pred[ti], fr.dets[di].box)
                if cv > best_cover:
                    best, best_cover = di, cv
            if best >= 0:
                fr.merged_into[ti] = best

    def _find_fragments(self, fr: _Frame) -> None:
        """Small unmatched detections lying mostly inside a matched track's prediction."""
        taken = set(fr.assigned.values())
        for di, d in enumerate(fr.dets):
            if di in taken:
                continue
            best, best_cover = -1, self.cfg.track_fragment_cover
            for ti, dj in fr.assigned.items():
                if fr.big[di] and d.area >= self.cfg.track_fragment_area * fr.dets[dj].area:
                    continue  # an object of its own
                cv = boxes.cover(d.box, fr.pred[ti])
                if cv > best_cover and self._reaches(d.box, fr.dets[dj].box):
                    best, best_cover = ti, cv
            if best >= 0:
                fr.extra.setdefault(best, []).append(di)

    def _reaches(self, piece: Box, own: Box) -> bool:
        """Whether ``piece`` may be a fragment of the object whose detection is ``own``:
        always for an upright one (a person's pieces lie a gap apart) and where
        ``track_fragment_reach`` is 0; for one at least as wide as tall, only where it
        touches ``own`` grown by that share of its width and height on each side (a
        car's box no longer takes in foliage or the next car within its prediction)."""
        r = self.cfg.track_fragment_reach
        if r <= 0 or boxes.width(own) < boxes.height(own):
            return True
        gx, gy = r * boxes.width(own), r * boxes.height(own)
        grown = (own[0] - gx, own[1] - gy, own[2] + gx, own[3] + gy)
        return boxes.intersection_area(piece, grown) > 0

    def _crossing_merges(self, fr: _Frame) -> set[int]:
        """The tracks inside another object's detection that move against that object:
        their velocities before this frame point apart (two people crossing; people who
        walk together move alike, and the shared detection's motion is theirs too)."""
        if self.merge_velocity_frames <= 0:
            return set()
        owner = {d: t for t, d in fr.assigned.items()}
        out = set()
        for ti, di in fr.merged_into.items():
            u, v = self.tracks[owner[di]].velocity, self.tracks[ti].velocity
            if u[0] * v[0] + u[1] * v[1] < 0:
                out.add(ti)
        return out

    def _observe_all(self, fr: _Frame) -> None:
        """Stages 5-6: every track moved to what was seen of it, its estimator stepped."""
        merged_dets = set(fr.merged_into.values())
        nd = len(fr.dets)
        # Which points count for each track: a seen track's are those in its detection
        # (and fragments), a merged or lost one's its own points still in some detection /
        # still reported. by_det[d]: the track owning detection d (-1: none; slot nd: -1
        # for points in no detection); by_own[k]: whether track k counts its own points.
        by_det = np.full(nd + 1, -1, np.intp)
        by_own = np.zeros(len(self.tracks) + 1, np.int8)  # 0 no, 1 if in a det, 2 if reported
        crossing = self._crossing_merges(fr)
        for ti, t in enumerate(self.tracks):
            t.age += 1
            di = fr.assigned.get(ti, -1)
            t.merged = t.confirmed and (di in merged_dets or ti in fr.merged_into)
            # Frames spent inside another object's detection without one of its own: a
            # track never seen apart again for long is most likely a piece of it.
            t.merged_frames = t.merged_frames + 1 if ti in fr.merged_into else 0
            if di >= 0 and not t.merged:
                box = fr.dets[di].box
                by_det[di] = ti
                for dj in fr.extra.get(ti, []):
                    box = boxes.union(box, fr.dets[dj].box)
                    by_det[dj] = ti
                self._observe(ti, box, fr)
                t.lost = 0
            elif t.merged:
                region = fr.dets[di if di >= 0 else fr.merged_into[ti]].box
                inside = boxes.clamp_centre_into(fr.pred[ti], t.size, region)
                v = t.velocity
                self._follow(t, inside, fr.flows[ti])
                if ti in crossing and t.merged_frames <= self.merge_velocity_frames:
                    t.velocity = v  # its own, not the other object's
                by_own[ti] = 1
                t.lost = 0
            else:
                self._follow(t, fr.pred[ti], fr.flows[ti])
                by_own[ti] = 2
                t.lost += 1
            t.box = boxes.clip(t.box, fr.obs.frame_wh)
        n_points, n_moving, n_carried = self._count_members(fr, by_det, by_own)
        for ti, t in enumerate(self.tracks):
            t.n_points = n_points[ti]
            alone_still = t.lost == 0 and not t.merged and n_moving[ti] == 0
            t.slow = t.slow_test(
                fr.all_flows[ti] if alone_still else None,
                fr.obs.alpha_px,
                self.cfg.track_slow_frames,
            )
            t.moving = t.slow or n_moving[ti] >= (
                1 if t.lost == 0 else self.cfg.track_lost_min_points
            )
            t.moving_frames += int(t.moving and t.lost == 0)
            if t.moving:
                t.frames_left = self._tau(t)
                t.template, t.staying = None, False
            else:
                seen = (
                    t.lost == 0
                    and not t.merged
                    and t.moving_frames >= self.tau
                    and self._stands_with_its_points(t, n_carried[ti])
                )
                still = math.hypot(*t.velocity) <= self.cfg.track_stay_still_speed * boxes.height(
                    t.box
                )
                if t.template is None and seen and still and t.confirmed:
                    t.template = t.template_now(fr.obs.patches, self.stay_ratio)
                # The countdown runs once the track is no longer seen standing: a person who
                # stopped stays reported while the foreground still shows them, and then
                # while their box still looks like them (the stay rule).
                t.staying = t.lost > 0 and not t.merged and t.stays(fr.obs.patches, self.stay_ratio)
                if not (seen or t.staying):
                    t.frames_left = max(t.frames_left - 1, 0)
            if not t.confirmed and t.moving_frames >= self.min_moving_frames:
                # Travel counts once the track is ``travel_frames`` old: a sway carries its
                # points as far as a walker in half its period, then back.
                need = self._travel_needed(t, fr.obs.nuisance)
                need_px = max(need * min(t.size), self.min_travel_alphas * fr.obs.alpha_px)
                far = need <= 0 or (t.age >= self.travel_frames and t.travel >= need_px)
                if far or (t.lost == 0 and self._looks_like_person(t, fr.obs.gray)):
                    t.confirmed = True
                    t.frames_left = self._tau(t)
                    self._relink(ti, fr)

    def _stands_with_its_points(self, t: TrackMemory, carried: int) -> bool:
        """Whether the detection ``t`` is seen standing in holds points that came with it
        (``carried`` of them: ``track_stand_carried``): a person who stopped brought theirs;
        a track that slid onto a ghost (the road where a car of the first frames' background
        drove off) holds the ghost's, which never moved with any object."""
        if not self.cfg.track_stand_carried:
            return t.n_points > 0
        return carried >= self.cfg.track_lost_min_points

    def _steadied(self, t: TrackMemory) -> tuple[Box, float]:
        """``t``'s box with its rows the envelope (:meth:`_enveloped`), and the width to
        report it with, smoothed from frame to frame (``track_width_smoothing``). Called
        once a frame for every track: it remembers this frame's edges and width."""
        box = self._enveloped(t)
        a = self.cfg.track_width_smoothing if t.shown_width > 0 else 0.0
        t.shown_width = a * t.shown_width + (1 - a) * boxes.width(box)
        return box, t.shown_width

    def _shown(self, t: TrackMemory, box: Box, width: float, obs: Observations) -> Box:
        """The reported box: ``box``'s rows, ``width`` wide, centred where ``box`` is or,
        where ``t`` was measured this frame, at the mean column of the foreground inside
        ``box`` (``track_centre_on_foreground``)."""
        _, y1, _, y2 = box
        placed = self.cfg.track_centre_on_foreground and t.seen == self.frame and obs.blobs
        cx = _mass_column(box, obs) if placed else None
        if cx is None:
            cx = boxes.centre(box)[0]
        return (cx - width / 2, y1, cx + width / 2, y2)

    def _placed(self, t: TrackMemory, box: Box, width: float, obs: Observations) -> Box:
        """The box reported of ``t`` this frame: :meth:`_shown`, then :meth:`_held`, in
        the frame."""
        shown = boxes.clip(self._shown(t, box, width, obs), obs.frame_wh)
        return boxes.clip(self._held(t, shown), obs.frame_wh)

    def _held(self, t: TrackMemory, box: Box) -> Box:
        """``box`` moved so that its place (bottom centre) is the one reported the frame
        before, moved on with ``t``'s velocity, brought ``track_place_gain`` of the way to
        within ``track_place_hold`` of ``box``'s own (of its height in rows, of its width in
        columns; the first report, and one after a frame unreported, is ``box`` as it is).
        Its bottom first: of the bottom edge and a second estimate of the feet, its top
        plus the median of its last ``track_place_height_frames`` heights, the one nearer
        where the place was going (a bottom that jumps while the top stays, the legs out
        of the mask or a shadow taken in, is not followed). Remembers the place."""
        x1, y1, x2, y2 = box
        cx, bottom = (x1 + x2) / 2.0, y2
        hold, gain = self.cfg.track_place_hold, self.cfg.track_place_gain
        n = self.cfg.track_place_height_frames
        going = None  # where the place was going: last frame's, moved on
        if t.place is not None and t.place_frame == self.frame - 1:
            going = (t.place[0] + t.velocity[0], t.place[1] + t.velocity[1])
        if n > 0:
            t.heights = [*t.heights, y2 - y1][-n:]
            if going is not None:
                usual = y1 + statistics.median(t.heights)
                if abs(usual - going[1]) < abs(bottom - going[1]):
                    bottom = y2 = usual
        if going is not None and (hold > 0 or gain < 1):
            px = _toward(going[0], cx, hold * (x2 - x1), gain)
            py = _toward(going[1], bottom, hold * (y2 - y1), gain)
        else:
            px, py = cx, bottom
        t.place, t.place_frame = (px, py), self.frame
        return (x1 + px - cx, y1 + py - bottom, x2 + px - cx, py)

    def _enveloped(self, t: TrackMemory) -> Box:
        """The box with its columns as they are, its rows the envelope of the
        last ``envelope`` frames' top and bottom edges, each moved on with the track since
        (a head or feet in and out of the foreground from frame to frame do not make the
        box jump). Called once a frame for every track: it remembers this frame's edges."""
        if self.envelope <= 1:
            return t.box
        vy = t.velocity[1]
        t.edges = [(top + vy, bottom + vy) for top, bottom in t.edges]
        x1, y1, x2, y2 = t.box
        box = (x1, min([y1] + [top for top, _ in t.edges]), x2, max([y2] + [b for _, b in t.edges]))
        t.edges = [*t.edges, (y1, y2)][-(self.envelope - 1) :]
        return box

    def _looks_like_person(self, t: TrackMemory, gray: npt.NDArray[np.uint8] | None) -> bool:
        """The appearance check of a track seen in ``gray`` that has not travelled far
        enough to be confirmed: its box scored when its turn has come (every few frames),
        and whether the mean of its scores so far says person."""
        if self.scorer is None or gray is None:
            return False
        if self.frame >= t.next_look:
            self._score(t, gray, self.cfg.appearance_tentative_every_frames)
        return bool(self._verdict(t))

    def _look_again(self, fr: _Frame) -> None:
        """The appearance check of confirmed tracks seen on their own, every
        ``look_every`` frames (for :meth:`_verdict`; a merged box holds others too)."""
        gray = fr.obs.gray
        if self.scorer is None or gray is None:
            return
        for t in self.tracks:
            if t.phase == "seen" and self.frame >= t.next_look:
                self._score(t, gray, self.look_every)

    def _tau(self, t: TrackMemory) -> int:
        """Track ``t``'s tau: ``person_estimation_frames`` once it looks like a person."""
        return self.person_tau if self._verdict(t) else self.tau

    def point_tau(self, track_of: npt.NDArray[np.int32]) -> int | npt.NDArray[np.int32]:
        """Each point's tau (eq. 4) from the track it was in (``track_of``, -1 none): a
        person's points are held as long as the person."""
        if self.person_tau == self.tau:
            return self.tau
        people = [t.id for t in self.tracks if self._verdict(t)]
        if not people:
            return self.tau
        held = np.isin(track_of, np.array(people, np.int32))
        return np.where(held, np.int32(self.person_tau), np.int32(self.tau)).astype(np.int32)

    def _verdict(self, t: TrackMemory) -> bool | None:
        """Whether ``t`` looks like a person so far (None: not looked at)."""
        if self.scorer is None or not t.looks:
            return None
        return t.look_sum >= self.min_look * t.looks

    def _score(self, t: TrackMemory, gray: npt.NDArray[np.uint8], every: int) -> None:
        assert self.scorer is not None
        t.look_sum += self.scorer.score(gray, t.box)
        t.looks += 1
        t.next_look = self.frame + every

    def _relink(self, ti: int, fr: _Frame) -> None:
        """Track ``ti``, just confirmed, takes over the id of the nearest lost, merged or
        recently dropped track within reach (of where it is, or of where its heading since
        birth has carried it since it was last measured), of a like height, heading the same
        way, and not measured on its own since ``ti`` was born (two objects seen at once
        are two). The other track is dropped, and its points not in ``ti``'s detection are
        nobody's."""
        if self.relink_frames <= 0:
            return
        t = self.tracks[ti]
        c, h = boxes.centre(t.box), boxes.height(t.box)
        born, heading = self.frame - t.age, t.heading()  # age: frames since its birth
        found: tuple[float, TrackMemory] | None = None
        alive = [o for o in self.tracks if o.phase in ("lost", "merged")]
        for o in alive + [o for _, o in self.ended]:
            if o is t or o.gone or o.seen >= born:
                continue
            if not within_factor(h, o.size[1], self.cfg.track_relink_height):
                continue
            vx, vy = o.heading()
            if not same_way(
                (vx, vy),
                heading,
                self.cfg.track_relink_angle_deg,
                self.cfg.track_relink_standstill_px,
            ):
                continue
            gap = self.frame - o.seen
            d = min(
                math.dist(c, boxes.centre(w))
                for w in (o.box, boxes.shifted(o.seen_box, vx * gap, vy * gap))
            )
            if d <= self.cfg.track_relink_reach * max(o.size) and (found is None or d < found[0]):
                found = (d, o)
        if found is None:
            return
        o = found[1]
        mine = fr.point_det == fr.assigned.get(ti, -2)
        fr.out_track[(fr.out_track == o.id) & ~mine] = -1
        fr.out_track[fr.out_track == t.id] = o.id
        t.id = o.id
        o.gone = True
        self.ended = [(f, e) for f, e in self.ended if e is not o]

    def _travel_needed(self, t: TrackMemory, nuisance: NuisanceMap | None) -> float:
        """How far (a fraction of its smaller side) ``t`` must travel to be confirmed."""
        need = self.min_travel_fraction
        if nuisance is not None and self.nuisance_travel_fraction > 0:
            level = min(nuisance.level(t.box) / self.nuisance_full_level, 1.0)
            need += self.nuisance_travel_fraction * level
        return need

    def _count_members(
        self, fr: _Frame, by_det: npt.NDArray[np.intp], by_own: npt.NDArray[np.int8]
    ) -> tuple[list[int], list[int], list[int]]:
        """Points, moving points and carried points of each track (a point may count for
        two: the track whose detection it is in, and its own merged or lost track); each
        point's track id this frame is the first of the two in track order."""
        nt = len(self.tracks)
        pdet, index = fr.point_det, fr.index
        via_det = by_det[pdet]  # pdet == -1 picks slot nd: -1
        own = by_own[index]  # index == -1 picks the last slot: 0
        counts_own = ((own == 1) & (pdet >= 0)) | ((own == 2) & fr.obs.reported)
        via_own = np.where(counts_own, index, -1)
        moving = fr.obs.moving
        carried = fr.obs.carried
        n_points = np.zeros(nt, np.intp)
        n_moving = np.zeros(nt, np.intp)
        n_carried = np.zeros(nt, np.intp)
        for claim in (via_det, via_own):
            ok = claim >= 0
            n_points += np.bincount(claim[ok], minlength=nt)
            n_moving += np.bincount(claim[ok & moving], minlength=nt)
            n_carried += np.bincount(claim[ok & carried], minlength=nt)
        first = np.minimum(np.where(via_det >= 0, via_det, nt), np.where(via_own >= 0, via_own, nt))
        ids = np.array([t.id for t in self.tracks] + [-1], np.int32)
        fr.out_track[:] = ids[first]
        return n_points.tolist(), n_moving.tolist(), n_carried.tolist()

    def _join_duplicates(self, fr: _Frame) -> None:
        """Stage 7: stacked tracks whose points moved together over the window become one
        (merged ones too: pieces of one person in one detection look like two objects
        sharing it)."""
        seen = [ti for ti, t in enumerate(self.tracks) if t.confirmed and t.lost == 0]
        box = [self.tracks[k].box for k in seen]
        pairs = [
            (a, seen[j])
            for i, a in enumerate(seen)
            for j in range(i + 1, len(seen))
            if box[i][0] < box[j][2]
            and box[j][0] < box[i][2]  # sharing columns at all
            and self.shapes.stacked_as_one(box[i], box[j])
        ]
        if not pairs:
            return
        motion = group_medians(fr.index, fr.obs.reported, fr.obs.window_motion, len(self.tracks))
        for a, b in pairs:
            ta, tb = self.tracks[a], self.tracks[b]
            if (
                ta.gone
                or tb.gone
                or not moved_together(
                    motion[a], motion[b], fr.obs.alpha_px, self.cfg.track_duplicate_motion
                )
            ):
                continue
            keep, drop = (ta, tb) if ta.id < tb.id else (tb, ta)
            keep.box = boxes.union(keep.box, drop.box)
            keep.size = (boxes.width(keep.box), boxes.height(keep.box))
            keep.n_points += drop.n_points
            fr.out_track[fr.out_track == drop.id] = keep.id
            drop.gone = True

    def _births(self, fr: _Frame) -> None:
        taken = set(fr.assigned.values()) | {d for v in fr.extra.values() for d in v}
        observed = [t.box for t in self.tracks if t.phase in ("seen", "merged")]
        moving = fr.obs.moving
        for di, d in enumerate(fr.dets):
            if di in taken or not fr.obs.allow_new or not fr.big[di]:
                continue
            if any(boxes.cover(d.box, o) >= self.cfg.track_birth_cover for o in observed):
                continue  # a piece of an object already tracked
            t = TrackMemory(self.next_id, d.box, (boxes.width(d.box), boxes.height(d.box)))
            t.seen = self.frame
            t.seen_box = t.origin = d.box
            self.next_id += 1
            members = (fr.point_det == di) & (fr.out_track < 0)
            t.moving = bool((members & moving).any())
            t.moving_frames = int(t.moving)
            t.n_points = int(np.count_nonzero(members))
            fr.out_track[members] = t.id
            self.tracks.append(t)

    def _learn_scale(self, fr: _Frame) -> None:
        """Stage 9: samples of the person scale from confident, isolated tracks."""
        if self.frame % self.cfg.scale_sample_every_frames:
            return
        for ti, t in enumerate(self.tracks[: len(fr.pred)]):
            if t.phase != "seen" or not t.moving:
                continue
            if ti not in fr.assigned:
                continue
            b = t.box
            w, h = boxes.width(b), boxes.height(b)
            if (
                h < self.cfg.scale_sample_aspect * w
                or abs(h - t.size[1]) > self.cfg.scale_sample_stable * t.size[1]
            ):
                continue
            if boxes.touches_border(b, fr.obs.frame_wh, self.cfg.scale_sample_margin * h):
                continue
            if fr.dets[fr.assigned[ti]].split:
                continue  # its size came from the scale: learning it back would feed a bias
            if others_reach(ti, b, fr.pred):
                continue
            if self._stacked(ti, b, fr):
                continue
            self.scale.add(t.id, b[3], h, w)

    def _reportable(self, t: TrackMemory, wh: tuple[int, int]) -> bool:
        """Stage 10: a confirmed track is reported while it moves; while it does not, the
        estimator holds it (``frames_left > 0``) once it has been seen moving in at least
        tau frames (a track that barely moved is more often a fragment, a reflection or a
        ghost than a person who stopped) and, with ``track_hold_reported``, once it has been
        reported moving (a branch confirmed at the end of a swing is not). Without a
        detection it needs points the estimator holds; and its box must be plausible for a
        person at its row."""
        if not t.confirmed:
            return False
        held = t.frames_left > 0 and t.moving_frames >= self.tau
        held = held and (t.shown_moving or not self.cfg.track_hold_reported)
        if not (t.moving or held):
            return False
        if t.lost and t.n_points < self.cfg.track_lost_min_points and not t.staying:
            return False
        return self.shapes.plausible(t.box, wh)

    def _stacked(self, ti: int, b: Box, fr: _Frame) -> bool:
        """Whether a sizeable blob not part of track ``ti`` lies just above or below its box
        ``b`` in its columns: then the box is likely a piece of a person (legs under a torso),
        not a whole one."""
        own = set(fr.dets[fr.assigned[ti]].blobs)
        for dj in fr.extra.get(ti, []):
            own.update(fr.dets[dj].blobs)
        piece = self.cfg.track_stacked_piece * sum(fr.obs.blobs[k].area for k in own)
        reach = self.cfg.track_stacked_reach * boxes.height(b)
        for k, o in enumerate(fr.obs.blobs):
            if max(o.box[1] - b[3], b[1] - o.box[3]) > reach or o.area < piece or k in own:
                continue
            if boxes.x_overlap(o.box, b) >= self.cfg.track_stacked_x_overlap:
                return True
        return False

    def _forget(self) -> None:
        keep: list[TrackMemory] = []
        for t in self.tracks:
            if t.gone:
                continue
            if not t.confirmed and t.lost > self.cfg.track_tentative_max_lost:
                self.suppressed += int(t.moving_frames >= self.min_moving_frames)
                continue
            lost_long = t.lost > (self.cfg.track_max_lost_frames or self._tau(t)) and not t.staying
            if t.confirmed and t.lost > 0 and (t.frames_left == 0 or lost_long):
                self.ended.append((self.frame, t))
                continue
            if boxes.area(t.box) < self.cfg.track_visible_fraction * t.size[0] * t.size[1]:
                continue  # it left the frame
            if t.merged_frames > self.cfg.track_max_merged_frames:
                continue
            keep.append(t)
        self.tracks = keep
        self.ended = [(f, t) for f, t in self.ended if self.frame - f < self.relink_frames]

    # -- one track -----------------------------------------------------------------------

    def _observe(self, ti: int, box: Box, fr: _Frame) -> None:
        """A measured box: the position from it, the size smoothed, unless it is much smaller
        than the remembered size (partly hidden: the box keeps its size, placed at the
        prediction and moved to contain what is seen; but not when the box is one person
        and the remembered size is more than one: the track held a group) or much larger
        while not alone (the box keeps its size inside it). A person's box (by the
        appearance check) is then centred on its foreground (``track_centre_people``)."""
        t, pred = self.tracks[ti], fr.pred[ti]
        t.seen = self.frame
        remembered = t.size[0] * t.size[1]
        kept = boxes.sized(boxes.centre(pred), t.size)
        held_group = self.scale.holds_one(box) and not self.scale.holds_one(kept)
        if t.confirmed and boxes.area(box) < self.partial_area * remembered and not held_group:
            box = boxes.contain(kept, box)
        elif (
            t.confirmed
            and boxes.area(box) > self.cfg.track_grown_area * remembered
            and not self.shapes.alone(ti, box, fr.pred)
        ):
            # Suddenly much larger: another object joined the detection (or its shadow did).
            box = boxes.clamp_centre_into(pred, t.size, box)
            t.size = (
                t.size[0] * self.cfg.track_growth_step,
                t.size[1] * self.cfg.track_growth_step,
            )
        else:
            w, h = boxes.width(box), boxes.height(box)
            a = self.size_smoothing
            t.size = (a * t.size[0] + (1 - a) * w, a * t.size[1] + (1 - a) * h)
        if self.cfg.track_centre_people and self._verdict(t):
            box = _centred(box, fr.obs)
        self._follow(t, box, fr.flows[ti])
        t.seen_box = t.box

    def _follow(self, t: TrackMemory, box: Box, flow: tuple[float, float] | None) -> None:
        """Move the track to ``box``; its velocity from its points' flow when it has one,
        else from the change of its box centre."""
        if flow is None:
            c0, c1 = boxes.centre(t.box), boxes.centre(box)
            flow = (c1[0] - c0[0], c1[1] - c0[1])
        v = self.cfg.track_velocity_smoothing
        t.velocity = (
            v * t.velocity[0] + (1 - v) * flow[0],
            v * t.velocity[1] + (1 - v) * flow[1],
        )
        t.box = box
