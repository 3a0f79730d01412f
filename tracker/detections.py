"""Object detections from foreground blobs: fragments joined, groups split, by the scene's
learned person scale (:mod:`tracker.scale`).

A connected component of the foreground is not an object: an upright person often falls
into pieces (head, torso and legs contrast differently with the background), and people
walking side by side, or one behind the other, are one component. Once the scene's person
scale is known (height as a function of the bottom row, width as a fraction of it), the
blobs are regrouped:

1. **Join.** Blobs that lie within one person's reach above a lower blob (the rows a person
   standing on that blob's bottom would cover, over the blob's columns) are pieces of what
   stands there.
2. **Split.** A group that is wider or taller than one person is explained by person-sized
   rectangles chosen greedily, each where it covers the most foreground not yet explained
   (a matching pursuit on the mask; the classic way to count people in a blob given their
   size, as in Fleuret et al.'s occupancy maps, without the grid), while what it adds is
   dense enough to be a person; each detection is then the tight box of the foreground inside
   its rectangle.

Before the scale is known every blob is one detection, as it is for blobs that touch the
bottom of the frame (their feet may be outside it, so their size says nothing about how
many people they hold).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from . import boxes
from .foreground import Blob
from .scale import PersonScale
from .types import Box

MaskOf = Callable[[list[int], Box], tuple[npt.NDArray[np.uint8], tuple[float, float], float]]
"""``(blob indices, box) -> (mask, origin, factor)``: the 0/1 mask of those blobs inside
``box`` at the foreground's resolution, the frame position of its top-left pixel and the
frame pixels per mask pixel (:meth:`tracker.foreground.Foreground.mask_of`)."""


@dataclass(frozen=True)
class Detection:
    """One object candidate: its ``box`` (frame pixels), the blobs it is made of (indices
    into the frame's blobs) and their foreground ``area`` (frame pixels)."""

    box: Box
    blobs: tuple[int, ...]
    area: float
    split: bool = False  # one of several detections made from the same blobs


def detect(
    blobs: list[Blob],
    scale: PersonScale,
    mask_of: MaskOf,
    frame_wh: tuple[int, int],
) -> list[Detection]:
    """The frame's detections (see the module docstring)."""
    if not scale.ready:
        return [Detection(b.box, (k,), b.area) for k, b in enumerate(blobs)]
    out: list[Detection] = []
    for members in _join(blobs, scale):
        box = blobs[members[0]].box
        for k in members[1:]:
            box = boxes.union(box, blobs[k].box)
        area = float(sum(blobs[k].area for k in members))
        parts = _split(mask_of(members, box), scale) if _wide(box, scale, frame_wh[1]) else []
        if len(parts) > 1:
            out += [Detection(p, tuple(members), a, True) for p, a in parts]
        else:
            out.append(Detection(box, tuple(members), area))
    return out


def _wide(box: Box, scale: PersonScale, frame_height: int) -> bool:
    """Whether the scale says ``box`` is wide enough to hold several people (never for a box
    on the bottom edge of the frame: feet outside it, its size says nothing)."""
    if box[3] >= frame_height - boxes.EDGE_PX or not scale.knows(box[3]):
        return False
    return boxes.width(box) >= scale.cfg.detection_split_width * scale.size_at(box[3])[0]


def _join(blobs: list[Blob], scale: PersonScale) -> list[list[int]]:
    """Blob indices grouped: each group is a blob and the blobs within a person's reach
    above it, lowest blobs first."""
    n = len(blobs)
    b = np.array([blob.box for blob in blobs], np.float64).reshape(n, 4)
    order = np.argsort(-b[:, 3], kind="stable").tolist()
    # reach[k]: the rows a person standing on blob k's bottom covers, over its columns.
    known = scale.knows_all(b[:, 3])
    ph = scale.heights_at(b[:, 3])
    pw = scale.aspect * ph
    c = scale.cfg
    reach = np.stack(
        [
            b[:, 0] - c.detection_join_widen * pw,
            b[:, 3] - c.detection_join_reach_heights * ph,
            b[:, 2] + c.detection_join_widen * pw,
            b[:, 3],
        ],
        axis=1,
    )
    # inside[j][k]: whether blob j lies within blob k's reach.
    inside = (boxes.cover_matrix(b, reach) >= c.detection_join_cover).tolist()
    free = [True] * n
    known_k = known.tolist()
    groups: list[list[int]] = []
    for k in order:
        if not free[k]:
            continue
        free[k] = False
        members = [k]
        if known_k[k]:
            for j in order:
                if free[j] and inside[j][k]:
                    members.append(j)
                    free[j] = False
        groups.append(members)
    return groups


def _split(
    view: tuple[npt.NDArray[np.uint8], tuple[float, float], float], scale: PersonScale
) -> list[tuple[Box, float]]:
    """Person-sized rectangles explaining the mask greedily; each as the tight box of the
    mask inside it (frame pixels) and the foreground area it explains (frame pixels)."""
    mask, (ox, oy), f = view
    h, w = mask.shape
    if h < 2 or w < 2:
        return []
    # Candidate rectangles (mask pixels): bottoms on every few rows, centres on every few
    # columns, each of the person size at its bottom.
    pw_bottom, _ = scale.size_at(oy + h * f)
    cfg = scale.cfg
    step = max(1, int(round(pw_bottom / f / cfg.detection_split_steps_per_width)))
    bottoms = np.arange(h, 0, -step, dtype=np.float64)
    sizes = np.array([scale.size_at(oy + b * f) for b in bottoms]) / f  # (K, 2) w, h
    xs = np.arange(0, w + 1, step, dtype=np.float64)
    x1 = np.clip(np.round(xs[None, :] - sizes[:, :1] / 2), 0, w).astype(np.intp)
    x2 = np.clip(np.round(xs[None, :] + sizes[:, :1] / 2), 0, w).astype(np.intp)
    y2 = np.broadcast_to(bottoms[:, None], x1.shape).astype(np.intp)
    y1 = np.clip(np.round(bottoms[:, None] - sizes[:, 1:]), 0, h).astype(np.intp)
    y1 = np.broadcast_to(y1, x1.shape)
    rect_area = np.maximum((x2 - x1) * (y2 - y1), 1)
    person_area = np.broadcast_to((sizes[:, 0] * sizes[:, 1])[:, None], x1.shape)
    left = mask.copy()
    parts: list[tuple[Box, float]] = []
    for _ in range(int(np.ceil(w * f / max(pw_bottom, 1e-6))) + 2):
        ii = cv2.integral(left)
        count = ii[y2, x2] - ii[y1, x2] - ii[y2, x1] + ii[y1, x1]
        ok = (count >= cfg.detection_split_min_person * person_area) & (
            count >= cfg.detection_split_min_density * rect_area
        )
        if not ok.any():
            break
        r, c = np.unravel_index(int(np.argmax(np.where(ok, count, -1))), count.shape)
        a, b, cc, d = int(x1[r, c]), int(y1[r, c]), int(x2[r, c]), int(y2[r, c])
        inside = mask[b:d, a:cc]
        ys, xs_in = np.nonzero(inside)
        box = (
            ox + (a + xs_in.min()) * f,
            oy + (b + ys.min()) * f,
            ox + (a + xs_in.max() + 1) * f,
            oy + (b + ys.max() + 1) * f,
        )
        parts.append((box, float(count[r, c]) * f * f))
        left[b:d, a:cc] = 0
    return parts
