"""Shi-Tomasi corner seeding with a mask around live points.

Shi, J. & Tomasi, C. "Good features to track", CVPR 1994; OpenCV ``goodFeaturesToTrack``.
The paper (section 3.1) regenerates corners every N frames; points already tracked keep
their identity, so new corners are only taken where no live point is within
``min_distance_px``.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from .config import TrackerConfig


def seed_corners(
    gray: npt.NDArray[np.uint8],
    live_xy: npt.NDArray[np.float32],
    cfg: TrackerConfig,
) -> npt.NDArray[np.float32]:
    """New corners away from the live points.

    Parameters
    ----------
    gray : (H, W) uint8 image.
    live_xy : (N, 2) float32, pixels, positions of the points already tracked.
    cfg : the tracker configuration (``max_corners``, ``corner_quality``,
        ``min_distance_px``, ``corner_block_size``).

    Returns
    -------
    (M, 2) float32, pixels; ``M <= cfg.max_corners - N`` (possibly 0).
    """
    budget = cfg.max_corners - int(live_xy.shape[0])
    if budget <= 0:
        return np.zeros((0, 2), np.float32)
    mask: npt.NDArray[np.uint8] | None = None
    if live_xy.shape[0]:
        mask = np.full(gray.shape, 255, np.uint8)
        radius = max(1, int(round(cfg.min_distance_px)))
        for x, y in np.round(live_xy).astype(np.int32):
            cv2.circle(mask, (int(x), int(y)), radius, 0, -1)
    found = cv2.goodFeaturesToTrack(
        gray,
        maxCorners=budget,
        qualityLevel=cfg.corner_quality,
        minDistance=cfg.min_distance_px,
        mask=mask,
        blockSize=cfg.corner_block_size,
    )
    if found is None:
        return np.zeros((0, 2), np.float32)
    return np.asarray(found, np.float32).reshape(-1, 2)
