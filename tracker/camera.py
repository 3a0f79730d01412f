"""Global (camera) motion from the tracked points.

A similarity transform (rotation, uniform scale, translation) is fitted robustly with RANSAC
(``cv2.estimateAffinePartial2D``) to every point's previous and current position. Moving
objects are the outliers of that fit as long as the background holds most points, which is
what a corner detector gives on a surveillance scene.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import numpy.typing as npt

from .config import TrackerConfig
from .types import GlobalMotion


def estimate_camera_motion(
    prev_xy: npt.NDArray[np.float32],
    cur_xy: npt.NDArray[np.float32],
    config: TrackerConfig,
) -> tuple[npt.NDArray[np.float64], GlobalMotion]:
    """Fit the camera motion mapping ``prev_xy`` (N, 2) to ``cur_xy`` (N, 2), pixels
    (RANSAC as the ``camera_*`` settings say).

    Returns the 2x3 float64 matrix and its :class:`GlobalMotion` summary. With fewer than
    ``camera_min_points`` points, or when fewer than half of them agree, the identity is
    returned with ``valid=False``.
    """
    ident = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    n = int(prev_xy.shape[0])
    least = config.camera_min_points
    if n < least:
        return ident, GlobalMotion.identity(valid=False)
    m, inl = cv2.estimateAffinePartial2D(
        prev_xy,
        cur_xy,
        method=cv2.RANSAC,
        ransacReprojThreshold=config.camera_ransac_threshold_px,
        maxIters=config.camera_ransac_iterations,
        confidence=config.camera_ransac_confidence,
        refineIters=config.camera_refine_iterations,
    )
    inliers = int(inl.sum()) if inl is not None else 0
    if m is None or inliers < max(least, n // 2) or not np.isfinite(m).all():
        return ident, GlobalMotion.identity(valid=False)
    m = np.asarray(m, np.float64)
    scale = math.hypot(m[0, 0], m[1, 0])
    rot = math.degrees(math.atan2(m[1, 0], m[0, 0]))
    summary = GlobalMotion(
        matrix=(
            (float(m[0, 0]), float(m[0, 1]), float(m[0, 2])),
            (float(m[1, 0]), float(m[1, 1]), float(m[1, 2])),
        ),
        dx=float(m[0, 2]),
        dy=float(m[1, 2]),
        rotation_deg=rot,
        scale=scale,
        inliers=inliers,
        valid=True,
    )
    return m, summary
