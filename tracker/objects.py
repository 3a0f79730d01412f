"""Objects: foreground blobs confirmed by moving points, tracked with stable ids.

The paper draws a detection box around the reported points (PAPER.md, step 5) but does not
say how points become one box per object, nor how a box keeps an identity. Here the
foreground blobs (:mod:`tracker.foreground`) give each object its extent, and the points give
what a background model cannot: whether the blob really moves (the moving-window test, which
rejects flicker, ghosts and vibration), where an object goes while it is merged with another
or hidden (its points' flow), and how long to keep it after it stopped (the estimator).

Per frame:

1. **Predict.** Each track's box moves with the camera and with the median flow of its own
   reported points (its smoothed velocity when it has fewer than two).
2. **Match.** Tracks and blobs are matched one-to-one (best score first), scoring the IoU of the
   predicted box with the blob plus the share of the track's points that lie in the blob
   (not while it is merged with another object, whose points LK may have taken over); a
   lost track may also take a blob near its predicted position (an object coming back from
   behind an obstacle). Blobs too small to be an object can only be fragments of one.
3. **Merges.** A matched blob that is much larger than its track and covers most of another
   track's predicted box holds several objects; each keeps its remembered size and follows
   its points, inside the blob.
4. **Fragments.** A small unmatched blob lying mostly inside a matched track's predicted box
   is part of that object (a person cut in two by a lamp post) and joins its box.
5. **Occlusion and growth.** A matched blob much smaller than the track's remembered size is
   the part of the object still in view: the box keeps the remembered size, placed at the
   prediction and moved as little as needed to contain the blob. A blob suddenly much larger
   holds another object (or a shadow) as well: the box keeps its size inside it.
6. **Estimator.** A track's ``frames_left`` is eq. (4) at track level: tau while one of its
   points is moving, counted down otherwise. A track is reported while it moves or
   ``frames_left > 0``, and only once it has been seen moving in ``min_moving_frames``
   frames (a blob whose points never move, such as a ghost left by the background model, is
   not an object).
7. **Births.** A blob large enough and not already inside a confirmed object starts a
   tentative track.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .foreground import Blob
from .types import Box, Track

_MATCH_MIN_SCORE = 0.05
_NEAR_SCORE = 0.06  # a lost track's weak claim on a blob near its prediction
_NEAR_FRACTION = 0.75  # "near": centre within this fraction of the track's larger side
_VOTE_WEIGHT = 0.5
_MERGE_COVER = 0.5
_MERGE_GROWTH = 1.4
_FRAGMENT_COVER = 0.6
_FRAGMENT_AREA = 0.3
_OCCLUDED_AREA = 0.4
_GROWN_AREA = 1.8
_GROWTH_STEP = 1.02  # a real growth is followed, slowly
_BIRTH_COVER = 0.5
_VELOCITY_SMOOTHING = 0.7
_SIZE_SMOOTHING = 0.5
_TENTATIVE_MAX_LOST = 2
_MAX_MERGED_FRAMES = 20
_VISIBLE_FRACTION = 0.3


@dataclass
class _Track:
    id: int
    box: Box
    size: tuple[float, float]
    frames_left: int = 0
    velocity: tuple[float, float] = (0.0, 0.0)
    age: int = 0
    lost: int = 0
    moving_frames: int = 0  # frames matched to a blob in which one of its points moved
    n_points: int = 0
    moving: bool = False
    confirmed: bool = False
    merged: bool = False
    merged_frames: int = 0  # consecutive frames inside another object's blob


def boxes_iou(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(len(a), len(b)) IoU of two (K, 4) arrays of ``(x1, y1, x2, y2)`` boxes."""
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    inter = np.maximum(iw, 0.0) * np.maximum(ih, 0.0)  # (np.clip costs ~10x more)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    out: npt.NDArray[np.float64] = np.where(union > 0, inter / np.maximum(union, 1e-12), 0.0)
    return out


def greedy_assignment(score: npt.NDArray[np.float64], min_score: float) -> dict[int, int]:
    """One-to-one ``{row: column}`` pairs taken best score first, while >= ``min_score``.

    The library depends on numpy and OpenCV only (no scipy Hungarian); with the few tracks
    and blobs of a frame, best-first matching is what most online trackers use.
    """
    out: dict[int, int] = {}
    if score.size == 0:
        return out
    cols = score.shape[1]
    flat = score.ravel().tolist()
    taken: set[int] = set()
    # Every pair once, best first (ties in row-major order, as argmax would take them).
    for i in np.argsort(-score, axis=None, kind="stable").tolist():
        if flat[i] < min_score:
            break
        r, c = divmod(i, cols)
        if r in out or c in taken:
            continue
        out[r] = c
        taken.add(c)
    return out


def cover(a: Box, b: Box) -> float:
    """Fraction of box ``a``'s area that lies inside box ``b``."""
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    area = (a[2] - a[0]) * (a[3] - a[1])
    if iw <= 0 or ih <= 0 or area <= 0:
        return 0.0
    return float(iw * ih / area)


def _area(b: Box) -> float:
    return max(b[2] - b[0], 0.0) * max(b[3] - b[1], 0.0)


def _centre(b: Box) -> tuple[float, float]:
    return ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0)


def _sized(c: tuple[float, float], size: tuple[float, float]) -> Box:
    return (c[0] - size[0] / 2, c[1] - size[1] / 2, c[0] + size[0] / 2, c[1] + size[1] / 2)


def _union(a: Box, b: Box) -> Box:
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


def _warp_box(b: Box, m: list[list[float]] | None) -> Box:
    """``b`` with its centre moved by the 2x3 matrix ``m`` (nested lists: indexing a
    numpy matrix element by element costs more than the arithmetic)."""
    if m is None:
        return b
    cx, cy = _centre(b)
    nx = m[0][0] * cx + m[0][1] * cy + m[0][2]
    ny = m[1][0] * cx + m[1][1] * cy + m[1][2]
    return _sized((nx, ny), (b[2] - b[0], b[3] - b[1]))


def _kept_inside(pred: Box, size: tuple[float, float], blob: Box) -> Box:
    """A box of the remembered ``size`` at the predicted centre, the centre clamped into
    ``blob`` (an object sharing its blob with another one, or with its shadow)."""
    c = _centre(pred)
    c = (min(max(c[0], blob[0]), blob[2]), min(max(c[1], blob[1]), blob[3]))
    return _sized(c, size)


def _contain(box: Box, inner: Box) -> Box:
    """``box`` moved as little as possible so that it contains ``inner`` (per axis, when it
    is large enough to)."""
    dx = max(inner[2] - box[2], 0.0) + min(inner[0] - box[0], 0.0)
    dy = max(inner[3] - box[3], 0.0) + min(inner[1] - box[1], 0.0)
    return (box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy)


def _clip(b: Box, wh: tuple[int, int]) -> Box:
    w, h = wh
    return (
        float(min(max(b[0], 0.0), w)),
        float(min(max(b[1], 0.0), h)),
        float(min(max(b[2], 0.0), w)),
        float(min(max(b[3], 0.0), h)),
    )


def _track_index(point_track: npt.NDArray[np.int32], ids: list[int]) -> npt.NDArray[np.intp]:
    """(N,) index into the tracks (whose ids are ``ids``) of each point's track, -1 none."""
    out = np.full(point_track.shape[0], -1, np.intp)
    if not ids:
        return out
    order = np.argsort(ids, kind="stable")
    sorted_ids = np.asarray(ids)[order]
    pos = np.minimum(np.searchsorted(sorted_ids, point_track), len(ids) - 1)
    found = sorted_ids[pos] == point_track
    out[found] = order[pos[found]]
    return out


def _median_flows(
    index: npt.NDArray[np.intp],
    reported: npt.NDArray[np.bool_],
    flow: npt.NDArray[np.float32],
    n_tracks: int,
) -> list[tuple[float, float] | None]:
    """Per track, the median flow (x and y apart) of its reported points, None for a track
    with fewer than two: :func:`tracker.flow.column_median` of each group, all groups at
    once (one sort per axis of the points sorted by track)."""
    out: list[tuple[float, float] | None] = [None] * n_tracks
    sel = (index >= 0) & reported
    g = index[sel]
    if g.size < 2:
        return out
    f = flow[sel]
    counts = np.bincount(g, minlength=n_tracks)
    starts = np.cumsum(counts) - counts
    two = np.flatnonzero(counts >= 2)
    lo = starts[two] + (counts[two] - 1) // 2
    hi = starts[two] + counts[two] // 2
    med = []
    for axis in (0, 1):
        v = f[np.lexsort((f[:, axis], g)), axis]
        med.append(((v[lo] + v[hi]) / 2).tolist())
    for ti, mx, my in zip(two.tolist(), med[0], med[1], strict=True):
        out[ti] = (mx, my)
    return out


class ObjectTracker:
    """Track memory across frames: ids, boxes, the track-level estimator.

    Parameters
    ----------
    tau : estimation time, frames (eq. 4 at track level).
    min_moving_frames : frames a track must have been seen moving before it is reported.
    max_lost : frames a confirmed track survives without a blob.
    min_area_fraction : smallest blob that can be an object on its own, as a fraction of the
        frame area.
    """

    def __init__(
        self, tau: int, min_moving_frames: int, max_lost: int, min_area_fraction: float
    ) -> None:
        self.tau = tau
        self.min_moving_frames = min_moving_frames
        self.max_lost = max_lost
        self.min_area_fraction = min_area_fraction
        self.tracks: list[_Track] = []
        self.next_id = 1

    def reset(self) -> None:
        self.tracks = []
        self.next_id = 1

    def update(
        self,
        blobs: list[Blob],
        point_blob: npt.NDArray[np.int32],
        point_track: npt.NDArray[np.int32],
        point_flow: npt.NDArray[np.float32],
        moving: npt.NDArray[np.bool_],
        reported: npt.NDArray[np.bool_],
        camera: npt.NDArray[np.float64] | None,
        allow_new: bool,
        frame_wh: tuple[int, int],
    ) -> tuple[npt.NDArray[np.int32], tuple[Track, ...]]:
        """Advance every track by one frame.

        Parameters
        ----------
        blobs : this frame's foreground blobs.
        point_blob : (N,) index into ``blobs`` of the blob under each point (-1 none).
        point_track : (N,) each point's track id in the previous frame (-1 none).
        point_flow : (N, 2) each point's motion this frame relative to the camera, pixels.
        moving, reported : (N,) the moving-window and estimator states of the points.
        camera : the 2x3 camera motion of this frame (None: unknown or none).
        allow_new : False while the change guard is up (no track is born).
        frame_wh : frame size, pixels.

        Returns
        -------
        The track id of each point this frame (-1 none), and the reported tracks.
        """
        tracks = self.tracks
        nt, nb = len(tracks), len(blobs)
        min_area = self.min_area_fraction * frame_wh[0] * frame_wh[1]
        is_big = [b.area >= min_area for b in blobs]
        big = np.array(is_big, bool)

        # 1. Predict.
        cam = None if camera is None else camera.tolist()
        index = _track_index(point_track, [t.id for t in tracks])  # (N,) into tracks, -1
        flows = _median_flows(index, reported, point_flow, nt)
        pred: list[Box] = []
        for t, flow in zip(tracks, flows, strict=True):
            dx, dy = flow if flow is not None else t.velocity
            wb = _warp_box(t.box, cam)
            pred.append((wb[0] + dx, wb[1] + dy, wb[2] + dx, wb[3] + dy))

        # 2. Match.
        assigned: dict[int, int] = {}
        if nt and nb:
            score = boxes_iou(np.asarray(pred, np.float64), np.asarray([b.box for b in blobs]))
            # Votes: the share of a track's points in each blob. While merged, an object's
            # points may be hidden by the other one and LK drags them along with it: they
            # do not vote on where it is.
            n_own = np.bincount(index[index >= 0], minlength=nt)
            voting = np.array([not t.merged for t in tracks], bool) & (n_own > 0)
            sel = (index >= 0) & (point_blob >= 0)
            sel[sel] = voting[index[sel]]
            votes = np.bincount(index[sel] * nb + point_blob[sel], minlength=nt * nb)
            rows = np.flatnonzero(voting)
            score[rows] += _VOTE_WEIGHT * votes.reshape(nt, nb)[rows] / n_own[rows, None]
            for ti, t in enumerate(tracks):
                if t.lost and t.confirmed:
                    cx, cy = _centre(pred[ti])
                    reach = _NEAR_FRACTION * max(t.size)
                    for bi, b in enumerate(blobs):
                        if score[ti, bi] < _NEAR_SCORE and is_big[bi]:
                            bx, by = _centre(b.box)
                            if np.hypot(bx - cx, by - cy) <= reach:
                                score[ti, bi] = _NEAR_SCORE
            score[:, ~big] = 0.0
            assigned = greedy_assignment(score, _MATCH_MIN_SCORE)
        owner_of_blob = {b: t for t, b in assigned.items()}

        # 3. Merges.
        merged_into: dict[int, int] = {}
        for ti, t in enumerate(tracks):
            if ti in assigned or not t.confirmed:
                continue
            best, best_cover = -1, _MERGE_COVER
            for bi, tj in owner_of_blob.items():
                o = tracks[tj]
                if _area(blobs[bi].box) < _MERGE_GROWTH * o.size[0] * o.size[1]:
                    continue  # no larger than the object matched to it: no room for another
                cv = cover(pred[ti], blobs[bi].box)
                if cv > best_cover:
                    best, best_cover = bi, cv
            if best >= 0:
                merged_into[ti] = best
        merged_blobs = set(merged_into.values())

        # 4. Fragments.
        extra: dict[int, list[int]] = {}
        taken = set(owner_of_blob)
        for bi, b in enumerate(blobs):
            if bi in taken:
                continue
            best, best_cover = -1, _FRAGMENT_COVER
            for ti, bj in assigned.items():
                if is_big[bi] and b.area >= _FRAGMENT_AREA * blobs[bj].area:
                    continue  # an object of its own
                cv = cover(b.box, pred[ti])
                if cv > best_cover:
                    best, best_cover = ti, cv
            if best >= 0:
                extra.setdefault(best, []).append(bi)
                taken.add(bi)

        # 5-6. Update.
        out_track = np.full(len(point_track), -1, np.int32)
        for ti, t in enumerate(tracks):
            t.age += 1
            bi = assigned.get(ti, -1)
            t.merged = t.confirmed and (bi in merged_blobs or ti in merged_into)
            # Frames spent inside another object's blob without a blob of its own: a track
            # never seen apart again for long is most likely a piece of it (dropped below).
            t.merged_frames = t.merged_frames + 1 if ti in merged_into else 0
            if bi >= 0 and not t.merged:
                box = blobs[bi].box
                members = point_blob == bi
                for bj in extra.get(ti, []):
                    box = _union(box, blobs[bj].box)
                    members |= point_blob == bj
                self._observe(t, box, pred[ti], flows[ti])
                t.lost = 0
            elif t.merged:
                blob = blobs[bi if bi >= 0 else merged_into[ti]].box
                self._follow(t, _kept_inside(pred[ti], t.size, blob), flows[ti])
                members = (index == ti) & (point_blob >= 0)
                t.lost = 0
            else:
                self._follow(t, pred[ti], flows[ti])
                members = (index == ti) & reported
                t.lost += 1
            t.box = _clip(t.box, frame_wh)
            n_moving = int(np.count_nonzero(members & moving))
            t.moving = n_moving >= (1 if t.lost == 0 else 2)
            t.n_points = int(np.count_nonzero(members))
            out_track[members & (out_track < 0)] = t.id
            t.moving_frames += int(t.moving and t.lost == 0)
            if t.moving:
                t.frames_left = self.tau
            else:
                t.frames_left = max(t.frames_left - 1, 0)
            if not t.confirmed and t.moving_frames >= self.min_moving_frames:
                t.confirmed = True
                t.frames_left = self.tau

        # 7. Births.
        observed = [t.box for t in tracks if t.confirmed and t.lost == 0]
        for bi, b in enumerate(blobs):
            if bi in taken or not allow_new or not is_big[bi]:
                continue
            if any(cover(b.box, o) >= _BIRTH_COVER for o in observed):
                continue  # a piece of an object already tracked
            w, h = b.box[2] - b.box[0], b.box[3] - b.box[1]
            t = _Track(self.next_id, b.box, (w, h))
            self.next_id += 1
            members = point_blob == bi
            t.moving = bool((members & moving).any())
            t.moving_frames = int(t.moving)
            t.n_points = int(np.count_nonzero(members))
            out_track[members & (out_track < 0)] = t.id
            tracks.append(t)

        # Forget.
        keep: list[_Track] = []
        for t in tracks:
            if not t.confirmed and t.lost > _TENTATIVE_MAX_LOST:
                continue
            if t.confirmed and t.lost > 0 and (t.frames_left == 0 or t.lost > self.max_lost):
                continue
            if _area(t.box) < _VISIBLE_FRACTION * t.size[0] * t.size[1]:
                continue  # it left the frame
            if t.merged_frames > _MAX_MERGED_FRAMES:
                continue
            keep.append(t)
        self.tracks = keep
        reported_tracks = tuple(
            Track(
                id=t.id,
                box=t.box,
                state="moving" if t.moving else "estimated",
                estimator_frames_left=t.frames_left,
                n_points=t.n_points,
                age=t.age,
            )
            for t in sorted(self.tracks, key=lambda t: t.id)
            if t.confirmed and (t.moving or t.frames_left > 0)
        )
        return out_track, reported_tracks

    def _observe(self, t: _Track, box: Box, pred: Box, flow: tuple[float, float] | None) -> None:
        """A measured box: the position from it, the size smoothed, unless it is much smaller
        than the remembered size (partly hidden: the box keeps its size, placed at the
        prediction and moved to contain what is seen)."""
        remembered = t.size[0] * t.size[1]
        if t.confirmed and _area(box) < _OCCLUDED_AREA * remembered:
            box = _contain(_sized(_centre(pred), t.size), box)
        elif t.confirmed and _area(box) > _GROWN_AREA * remembered:
            # Suddenly much larger: another object joined the blob (or its shadow did).
            box = _kept_inside(pred, t.size, box)
            t.size = (t.size[0] * _GROWTH_STEP, t.size[1] * _GROWTH_STEP)
        else:
            w, h = box[2] - box[0], box[3] - box[1]
            a = _SIZE_SMOOTHING
            t.size = (a * t.size[0] + (1 - a) * w, a * t.size[1] + (1 - a) * h)
        self._follow(t, box, flow)

    def _follow(self, t: _Track, box: Box, flow: tuple[float, float] | None) -> None:
        """Move the track to ``box``; its velocity from its points' flow when it has one,
        else from the change of its box centre."""
        if flow is None:
            c0, c1 = _centre(t.box), _centre(box)
            flow = (c1[0] - c0[0], c1[1] - c0[1])
        v = _VELOCITY_SMOOTHING
        t.velocity = (
            v * t.velocity[0] + (1 - v) * flow[0],
            v * t.velocity[1] + (1 - v) * flow[1],
        )
        t.box = box
