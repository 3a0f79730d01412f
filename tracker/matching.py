"""The object layer's matching arithmetic: pure functions over arrays and boxes (best-first
assignment, points grouped by track or by detection, agreement of motions), used by the
stages of :class:`tracker.objects.ObjectTracker`."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from . import boxes
from .detections import Detection
from .types import Box


def greedy_assignment(score: npt.NDArray[np.float64], min_score: float) -> dict[int, int]:
    """One-to-one ``{row: column}`` pairs taken best score first, while >= ``min_score``.

    The library depends on numpy and OpenCV only (no scipy Hungarian); with the few tracks
    and detections of a frame, best-first matching is what most online trackers use.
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


def track_index(point_track: npt.NDArray[np.int32], ids: list[int]) -> npt.NDArray[np.intp]:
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


def group_medians(
    index: npt.NDArray[np.intp],
    sel: npt.NDArray[np.bool_],
    values: npt.NDArray[np.float32],
    n_groups: int,
) -> list[tuple[float, float] | None]:
    """Per group (``index`` into ``n_groups``, -1 none), the median (x and y apart) of the
    ``values`` (N, 2) of its points where ``sel``; None for a group with fewer than two:
    :func:`tracker.flow.column_median` of each group, all groups at once (one sort per
    axis of the points sorted by group)."""
    out: list[tuple[float, float] | None] = [None] * n_groups
    sel = (index >= 0) & sel
    g = index[sel]
    if g.size < 2:
        return out
    f = values[sel]
    counts = np.bincount(g, minlength=n_groups)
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


def others_reach(ti: int, box: Box, pred: list[Box]) -> bool:
    """Whether the prediction of a track other than ``ti`` overlaps ``box``."""
    return any(j != ti and boxes.intersection_area(p, box) > 0 for j, p in enumerate(pred))


def moved_together(
    ma: tuple[float, float] | None, mb: tuple[float, float] | None, alpha_px: float, share: float
) -> bool:
    """Whether two window displacements (pixels) agree: within ``share`` of the larger
    one, or within alpha (two still objects agree)."""
    if ma is None or mb is None:
        return False
    diff = math.hypot(ma[0] - mb[0], ma[1] - mb[1])
    return diff <= max(share * max(math.hypot(*ma), math.hypot(*mb)), alpha_px)


def within_factor(a: float, b: float, factor: float) -> bool:
    """Whether sizes ``a`` and ``b`` (heights, widths) are within ``factor`` of each other."""
    return a <= factor * b and b <= factor * a


def same_way(
    a: tuple[float, float], b: tuple[float, float], angle_deg: float, standstill: float
) -> bool:
    """Whether velocities ``a`` and ``b`` (pixels per frame) head the same way, within
    ``angle_deg``; either one moving less than ``standstill`` goes any way."""
    na, nb = math.hypot(*a), math.hypot(*b)
    if min(na, nb) < standstill:
        return True
    return (a[0] * b[0] + a[1] * b[1]) / (na * nb) >= math.cos(math.radians(angle_deg))


def point_detections(
    point_blob: npt.NDArray[np.int32], xy: npt.NDArray[np.float32], dets: list[Detection]
) -> npt.NDArray[np.int32]:
    """(N,) the detection each point belongs to (-1 none): the one made of its blob; where
    a blob was split into several, the first whose box holds the point (``xy``: (N, 2))."""
    n_blobs = max((max(d.blobs) for d in dets), default=-1) + 1
    owner = np.full(n_blobs + 1, -1, np.int32)  # blob + 1 -> detection, -2 shared
    for k, d in enumerate(dets):
        for b in d.blobs:
            owner[b + 1] = k if owner[b + 1] == -1 else -2
    out = owner[np.minimum(point_blob + 1, n_blobs)]
    out[point_blob < 0] = -1
    shared = np.flatnonzero(out == -2)
    if shared.size:
        split = [k for k, d in enumerate(dets) if d.split]
        inside = boxes.centres_inside(
            np.asarray([dets[k].box for k in split], np.float64), xy[shared]
        )
        for row, k in enumerate(split):
            inside[row] &= np.isin(point_blob[shared], dets[k].blobs)
        out[shared] = np.where(inside.any(axis=0), np.asarray(split)[np.argmax(inside, axis=0)], -1)
    return out
