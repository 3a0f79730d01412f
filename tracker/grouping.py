"""Reported points -> objects -> boxes -> tracks with stable ids.

The paper draws detection boxes around reported points but does not say how points become
one box per object, nor how a box keeps an identity (PAPER.md, step 5). Ours:

* **Grouping.** Two reported points belong to the same object when they are within
  ``link`` pixels of each other and their window velocities differ by less than ``vel``
  pixels per frame (close and moving coherently); objects are the connected components of
  that graph (single linkage).
* **Boxes.** The bounding box of a group's points, grown by a margin proportional to its
  size (sparse corners rarely sit on an object's outline), with an optional minimum
  height/width ratio.
* **Identity.** Points keep their ids while LK tracks them, so a group inherits the track
  most of its points belonged to in the previous frame. A group with no such majority is
  matched by IoU to a track lost within ``max_lost`` frames (an object coming back from
  behind an obstacle), else it starts a new track.
* **Estimator at track level.** A track's ``frames_left`` is eq. (4) applied to the track:
  reset to tau while any of its points is moving, counted down otherwise; a track whose
  points were all lost keeps its last box while ``frames_left > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .types import Box, Track


def group_points(
    xy: npt.NDArray[np.float32],
    velocity: npt.NDArray[np.float32],
    link_px: float,
    velocity_px: float,
) -> npt.NDArray[np.int32]:
    """Connected components of the "close and coherent" graph.

    Parameters
    ----------
    xy : (M, 2) float32, pixels.
    velocity : (M, 2) float32, pixels/frame.
    link_px : maximum distance between two linked points, pixels.
    velocity_px : maximum velocity difference between two linked points, pixels/frame.

    Returns
    -------
    (M,) int32 labels ``0..K-1``, in order of first appearance.
    """
    m = int(xy.shape[0])
    if m == 0:
        return np.zeros(0, np.int32)
    d2 = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    v2 = ((velocity[:, None, :] - velocity[None, :, :]) ** 2).sum(-1)
    adj = (d2 <= link_px * link_px) & (v2 <= velocity_px * velocity_px)
    labels = np.arange(m)
    # Min-label propagation: converges in at most the graph's diameter iterations.
    while True:
        new = np.where(adj, labels[None, :], m).min(axis=1)
        new = np.minimum(new, labels)
        new = new[new]  # pointer jumping speeds up long chains
        if np.array_equal(new, labels):
            break
        labels = new
    _, out = np.unique(labels, return_inverse=True)
    return out.astype(np.int32)


def points_box(
    xy: npt.NDArray[np.float32],
    margin_fraction: float,
    min_size_px: float,
    min_aspect: float,
    frame_wh: tuple[int, int],
) -> Box:
    """Box around ``xy`` (K, 2), grown by ``margin_fraction`` of its larger side on each side,
    at least ``min_size_px`` wide and high, at least ``min_aspect`` times higher than wide
    (0 = no constraint), clipped to the frame."""
    x1, y1 = xy.min(axis=0)
    x2, y2 = xy.max(axis=0)
    cx, cy = (x1 + x2) / 2.0, (y1 + y2) / 2.0
    w, h = float(x2 - x1), float(y2 - y1)
    pad = margin_fraction * max(w, h)
    w = max(w + 2 * pad, min_size_px)
    h = max(h + 2 * pad, min_size_px)
    if min_aspect > 0 and h < min_aspect * w:
        h = min_aspect * w
    return _clip((cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2), frame_wh)


def _clip(b: Box, frame_wh: tuple[int, int]) -> Box:
    fw, fh = frame_wh
    return (
        float(min(max(b[0], 0.0), fw)),
        float(min(max(b[1], 0.0), fh)),
        float(min(max(b[2], 0.0), fw)),
        float(min(max(b[3], 0.0), fh)),
    )


def iou(a: Box, b: Box) -> float:
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0


@dataclass
class Group:
    """One object found in this frame.

    ``box`` is the box from the points alone (with margin); ``observed`` the box seen in
    the change mask when the group has a blob of its own (None otherwise); ``centroid`` the
    mean of its points, pixels; ``members`` indices of its points.
    """

    box: Box
    observed: Box | None
    centroid: tuple[float, float]
    members: npt.NDArray[np.int64]
    moving: bool
    n_points: int


@dataclass
class _TrackMemory:
    id: int
    box: Box
    frames_left: int
    age: int = 0
    lost: int = 0
    n_points: int = 0
    moving: bool = False
    size: tuple[float, float] = (0.0, 0.0)
    offset: tuple[float, float] = (0.0, 0.0)  # box centre - points centroid
    hits: int = 0  # frames in which the track was seen moving
    velocity: tuple[float, float] = (0.0, 0.0)  # of the points' centroid, pixels/frame
    centroid: tuple[float, float] | None = None


class TrackSet:
    """Track memory across frames (ids, boxes, the track-level estimator)."""

    def __init__(
        self, tau: int, max_lost: int, match_iou: float, size_smoothing: float, min_hits: int
    ) -> None:
        self.tau = tau
        self.min_hits = min_hits
        self.max_lost = max_lost
        self.match_iou = match_iou
        self.size_smoothing = size_smoothing
        self.tracks: dict[int, _TrackMemory] = {}
        self.next_id = 1

    def reset(self) -> None:
        self.tracks.clear()
        self.next_id = 1

    def update(
        self,
        groups: list[Group],
        point_prev_track: npt.NDArray[np.int32],
        allow_new: bool,
        camera: npt.NDArray[np.float64] | None,
    ) -> tuple[list[int], tuple[Track, ...]]:
        """Associate this frame's groups with the tracks.

        Parameters
        ----------
        groups : this frame's objects.
        point_prev_track : (N,) int32, each point's track id in the previous frame (-1 none).
        allow_new : False while the change guard is up (no new tracks are born).
        camera : the 2x3 camera motion of this frame, applied to boxes of lost tracks.

        Returns
        -------
        The track id given to each group (-1: none), and the reported tracks.
        """
        for t in self.tracks.values():
            if t.lost:
                # Coast: an object behind an obstacle keeps walking (damped constant velocity).
                if camera is not None:
                    t.box = _warp_box(t.box, camera)
                vx, vy = t.velocity
                t.box = (t.box[0] + vx, t.box[1] + vy, t.box[2] + vx, t.box[3] + vy)
                t.velocity = (vx * _COAST_DAMPING, vy * _COAST_DAMPING)
        assigned: list[int] = [-1] * len(groups)
        # 1. Majority vote of the points' previous tracks; bigger groups claim first.
        order = sorted(range(len(groups)), key=lambda i: -groups[i].n_points)
        taken: set[int] = set()
        for gi in order:
            prev = point_prev_track[groups[gi].members]
            prev = prev[prev >= 0]
            prev = prev[~np.isin(prev, list(taken))] if taken else prev
            if prev.size:
                ids, counts = np.unique(prev, return_counts=True)
                tid = int(ids[np.argmax(counts)])
                if tid in self.tracks:
                    assigned[gi] = tid
                    taken.add(tid)
        # 2. Re-identify lost tracks by overlap.
        for gi in order:
            if assigned[gi] >= 0:
                continue
            best, best_iou = -1, self.match_iou
            for t in self.tracks.values():
                if t.id in taken:
                    continue
                gb = groups[gi].observed or groups[gi].box
                ov = iou(gb, t.box)
                if (
                    ov <= best_iou
                    and t.lost
                    and _centre_distance(gb, t.box)
                    <= 0.75 * max(t.box[2] - t.box[0], t.box[3] - t.box[1])
                ):
                    ov = best_iou + 1e-6  # near the predicted position: a weak match
                if ov > best_iou:
                    best, best_iou = t.id, ov
            if best >= 0:
                assigned[gi] = best
                taken.add(best)
        # 3. New tracks.
        for gi in order:
            if assigned[gi] < 0 and allow_new and groups[gi].moving:
                tid = self.next_id
                self.next_id += 1
                self.tracks[tid] = _TrackMemory(tid, groups[gi].box, self.tau)
                assigned[gi] = tid
                taken.add(tid)
        # 4. Update matched tracks, age and count down the others.
        matched = {tid: gi for gi, tid in enumerate(assigned) if tid >= 0}
        for tid in list(self.tracks):
            t = self.tracks[tid]
            t.age += 1
            if tid in matched:
                g = groups[matched[tid]]
                if t.centroid is not None and not t.lost:
                    a = self.size_smoothing
                    vx = g.centroid[0] - t.centroid[0]
                    vy = g.centroid[1] - t.centroid[1]
                    t.velocity = (
                        a * t.velocity[0] + (1 - a) * vx,
                        a * t.velocity[1] + (1 - a) * vy,
                    )
                t.centroid = g.centroid
                t.box = self._place(t, g)
                t.lost = 0
                t.n_points = g.n_points
                t.moving = g.moving
                t.hits += int(g.moving)
                t.frames_left = self.tau if g.moving else max(t.frames_left - 1, 0)
            else:
                t.lost += 1
                t.n_points = 0
                t.moving = False
                t.frames_left = max(t.frames_left - 1, 0)
                if t.lost > self.max_lost and t.frames_left == 0:
                    del self.tracks[tid]
        # 5. A track confirmed this frame may be an object that reappeared away from where
        #    its old track was last seen (it walked behind an obstacle while the old track's
        #    points stayed on the obstacle's edge): it takes over the longest-seen idle track
        #    near it.
        renamed: dict[int, int] = {}
        for tid in list(self.tracks):
            t = self.tracks[tid]
            if t.hits != self.min_hits or not t.moving or t.age > 4 * self.min_hits:
                continue
            best_id, best_hits = -1, -1
            for o in self.tracks.values():
                if o.id == tid or o.moving or o.hits < self.min_hits or o.id in renamed.values():
                    continue
                side = max(o.box[2] - o.box[0], o.box[3] - o.box[1])
                d = _centre_distance(o.box, t.box)
                if d <= 2.0 * side and o.hits > best_hits:
                    best_id, best_hits = o.id, o.hits
            if best_id >= 0:
                # the old track's own group (its stranded points) no longer has a track
                assigned = [-1 if a == best_id else a for a in assigned]
                old = self.tracks.pop(best_id)
                del self.tracks[tid]
                t.id = best_id
                t.age = old.age
                t.hits += old.hits
                self.tracks[best_id] = t
                renamed[tid] = best_id
        if renamed:
            assigned = [renamed.get(a, a) for a in assigned]
        reported = tuple(
            Track(
                id=t.id,
                box=t.box,
                state="moving" if t.moving else "estimated",
                estimator_frames_left=t.frames_left,
                n_points=t.n_points,
                age=t.age,
            )
            for t in sorted(self.tracks.values(), key=lambda t: t.id)
            if (t.moving or t.frames_left > 0) and t.hits >= self.min_hits
        )
        return assigned, reported

    def _place(self, t: _TrackMemory, g: Group) -> Box:
        """The track's box this frame: its remembered size and offset from the points'
        centroid, updated (exponentially smoothed) from the change mask when the group has
        a blob of its own; sparse points alone only say where the object is, not its size."""
        a = self.size_smoothing
        obs = g.observed
        if obs is None and t.size[0] <= 0:
            obs = g.box
        if obs is not None:
            w, h = obs[2] - obs[0], obs[3] - obs[1]
            ox = (obs[0] + obs[2]) / 2 - g.centroid[0]
            oy = (obs[1] + obs[3]) / 2 - g.centroid[1]
            if t.size[0] > 0:
                w, h = a * t.size[0] + (1 - a) * w, a * t.size[1] + (1 - a) * h
                ox, oy = a * t.offset[0] + (1 - a) * ox, a * t.offset[1] + (1 - a) * oy
            t.size, t.offset = (w, h), (ox, oy)
        w, h = t.size
        cx, cy = g.centroid[0] + t.offset[0], g.centroid[1] + t.offset[1]
        return (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)


_COAST_DAMPING = 0.95


def _centre_distance(a: Box, b: Box) -> float:
    return float(np.hypot((a[0] + a[2] - b[0] - b[2]) / 2, (a[1] + a[3] - b[1] - b[3]) / 2))


def _warp_box(b: Box, m: npt.NDArray[np.float64]) -> Box:
    cx, cy = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
    nx = m[0, 0] * cx + m[0, 1] * cy + m[0, 2]
    ny = m[1, 0] * cx + m[1, 1] * cy + m[1, 2]
    hw, hh = (b[2] - b[0]) / 2, (b[3] - b[1]) / 2
    return (float(nx - hw), float(ny - hh), float(nx + hw), float(ny + hh))
