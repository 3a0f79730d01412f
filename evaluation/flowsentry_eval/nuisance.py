"""Nuisance motion as a measure: what must not be reported, and what still must be
(PAPER.md, "How we measure", Nuisance motion).

Per-pixel truth in the CDnet 2014 layout (Wang et al., CVPR Workshops 2014): labels 255
moving object, 170 its boundary, 50 shadow, 85 outside the region of interest, 0 static.
A reported box is false in a frame when under 5 % of it is truth-moving (255 or 170); a
box mostly outside the region of interest is not counted; a track is a false alarm when it
is false in most of its frames. So that reporting nothing cannot win, the truth regions
(connected label-255 pixels of at least 50 px) found by a box at IoU >= 0.5 are counted
beside it. The synthetic nuisance scenes get the same truth drawn from their exact boxes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from tracker import Box, Scene, boxes

MOVING, BOUNDARY, OUTSIDE = 255, 170, 85
FALSE_BELOW = 0.05  # of a box truth-moving
MIN_REGION_PX = 50
FOUND_IOU = 0.5

Labels = npt.NDArray[np.uint8]


def read_cdnet(folder: Path) -> tuple[list[npt.NDArray[np.uint8]], list[Labels]]:
    """A CDnet-layout clip: ``input/inNNNNNN.jpg`` (gray) and ``groundtruth/gtNNNNNN.png``
    in number order, ``ROI.bmp`` (where present) applied as label 85 outside it."""
    inputs = sorted((folder / "input").glob("in*.jpg"))
    if not inputs:
        raise ValueError(f"{folder}: no input/in*.jpg frames")
    frames: list[npt.NDArray[np.uint8]] = []
    labels: list[Labels] = []
    roi = cv2.imread(str(folder / "ROI.bmp"), cv2.IMREAD_GRAYSCALE)
    for p in inputs:
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        g = cv2.imread(str(folder / "groundtruth" / f"gt{p.stem[2:]}.png"), cv2.IMREAD_GRAYSCALE)
        if img is None or g is None:
            raise ValueError(f"{folder}: cannot read {p.name} or its ground truth")
        if roi is not None and roi.shape == g.shape:
            g = np.where(roi > 0, g, OUTSIDE).astype(np.uint8)
        frames.append(img)
        labels.append(g)
    return frames, labels


def scene_labels(scene: Scene) -> list[Labels]:
    """A synthetic scene's truth in the CDnet labels: each object's visible box moving."""
    out = []
    for i in range(len(scene)):
        lab = np.zeros((scene.height, scene.width), np.uint8)
        for g in scene.ground_truth(i):
            x1, y1, x2, y2 = (int(round(v)) for v in g.box)
            lab[y1:y2, x1:x2] = MOVING
        for oc in scene.occluders:
            x1, y1, x2, y2 = (int(round(v)) for v in oc)
            lab[max(y1, 0) : max(y2, 0), max(x1, 0) : max(x2, 0)] = 0
        out.append(lab)
    return out


def _regions(lab: Labels) -> list[Box]:
    n, _, st, _ = cv2.connectedComponentsWithStats((lab == MOVING).astype(np.uint8))
    return [
        (float(x), float(y), float(x + w), float(y + h))
        for x, y, w, h, a in st[1:].tolist()
        if a >= MIN_REGION_PX
    ]


def box_is_false(lab: Labels, b: Box) -> bool | None:
    """Whether box ``b`` is a false one on the frame labelled ``lab``: under
    ``FALSE_BELOW`` of it over truth-moving pixels (None: empty in the frame, or mostly
    outside the region of interest, and not scored)."""
    x1, y1 = max(int(b[0]), 0), max(int(b[1]), 0)
    x2, y2 = min(int(np.ceil(b[2])), lab.shape[1]), min(int(np.ceil(b[3])), lab.shape[0])
    crop = lab[y1:y2, x1:x2]
    if x2 <= x1 or y2 <= y1 or (crop == OUTSIDE).mean() > 0.5:
        return None
    return bool(((crop == MOVING) | (crop == BOUNDARY)).mean() < FALSE_BELOW)


def score(
    labels: Sequence[Labels],
    pred: Mapping[int, Sequence[tuple[int, Box]]],
    frames: Sequence[int],
    with_ids: bool = True,
) -> dict[str, Any]:
    """False tracks, false boxes per 100 frames, truth regions found (and by exactly one
    box), for ``pred`` ``{frame: [(track id, box), ...]}`` over ``frames``; without
    ``with_ids`` (a detector such as MOG2: boxes, no tracks) ``tracks`` and ``false_tracks``
    are None."""
    life: dict[int, list[int]] = {}  # id -> [frames, false frames]
    false_boxes = regions = found = found_once = 0
    for f in frames:
        lab = labels[f]
        seen = []
        for tid, b in pred.get(f, ()):
            false = box_is_false(lab, b)
            if false is None:
                continue
            if with_ids:
                n = life.setdefault(tid, [0, 0])
                n[0] += 1
                n[1] += int(false)
            false_boxes += int(false)
            seen.append(b)
        truth = _regions(lab)
        regions += len(truth)
        if truth and seen:
            iou = boxes.iou_matrix(np.asarray(truth, np.float64), np.asarray(seen, np.float64))
            hits = (iou >= FOUND_IOU).sum(axis=1)
            found += int((hits >= 1).sum())
            found_once += int((hits == 1).sum())
    return {
        "frames": len(frames),
        "tracks": len(life) if with_ids else None,
        "false_tracks": sum(1 for n, bad in life.values() if 2 * bad > n) if with_ids else None,
        "false_boxes_per_100": 100.0 * false_boxes / max(len(frames), 1),
        "regions": regions,
        "found": found / regions if regions else None,
        "found_once": found_once / regions if regions else None,
    }
