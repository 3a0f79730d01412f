"""Feature points: where new points are placed, away from the live ones.

The tracker places the strongest minimum-eigenvalue corners (Shi, J. & Tomasi, C. "Good
features to track", CVPR 1994; OpenCV ``goodFeaturesToTrack``), the generator the paper
keeps after comparing it with others (Choi et al. 2022, section 4.1). What places the
points is a :class:`PointGenerator`: ``Tracker(config, points=...)`` takes another one.
The paper's generator study (``python -m flowsentry_eval generators``, ``docs/results.md``)
brings its own: Harris corners, a regular grid and random points
(``evaluation/flowsentry_eval/generators.py``).

The paper regenerates points every N frames; points already tracked keep their identity,
so new ones are only placed where no live point is within the minimum distance.
"""

from __future__ import annotations

from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt

from .config import TrackerConfig

Points = npt.NDArray[np.float32]


class PointGenerator(Protocol):
    """Where new feature points go."""

    def capacity(self, cfg: TrackerConfig, width: int, height: int) -> int:
        """How many points a processed frame of ``width`` x ``height`` holds."""
        ...

    def generate(
        self,
        gray: npt.NDArray[np.uint8],
        mask: npt.NDArray[np.uint8] | None,
        count: int,
        min_distance_px: float,
        block_size: int,
        cfg: TrackerConfig,
        rng: np.random.Generator,
    ) -> Points:
        """At most ``count`` points on ``gray`` where ``mask`` is non-zero (None: anywhere),
        at least ``min_distance_px`` apart (pixels of ``gray``; (M, 2) float32). ``rng``
        is the tracker's own seeded draw, for a generator that draws at random."""
        ...


def good_features(
    gray: npt.NDArray[np.uint8],
    mask: npt.NDArray[np.uint8] | None,
    count: int,
    min_distance_px: float,
    block_size: int,
    quality: float,
    harris_k: float | None = None,
) -> Points:
    """OpenCV's ``goodFeaturesToTrack``: at most ``count`` of the strongest corners, by the
    minimum eigenvalue, or with ``harris_k`` by the Harris response (Harris, C. & Stephens,
    M. "A combined corner and edge detector", Alvey Vision Conference 1988)."""
    if count <= 0:
        return np.zeros((0, 2), np.float32)
    found = cv2.goodFeaturesToTrack(
        gray,
        maxCorners=count,
        qualityLevel=quality,
        minDistance=min_distance_px,
        mask=mask,
        blockSize=block_size,
        useHarrisDetector=harris_k is not None,
        k=0.04 if harris_k is None else harris_k,
    )
    if found is None:
        return np.zeros((0, 2), np.float32)
    return np.asarray(found, np.float32).reshape(-1, 2)


class ShiTomasi:
    """The tracker's generator: Shi-Tomasi corners, ``max_corners`` of them at most, of
    ``corner_quality``."""

    def capacity(self, cfg: TrackerConfig, width: int, height: int) -> int:
        return cfg.max_corners

    def generate(
        self,
        gray: npt.NDArray[np.uint8],
        mask: npt.NDArray[np.uint8] | None,
        count: int,
        min_distance_px: float,
        block_size: int,
        cfg: TrackerConfig,
        rng: np.random.Generator,
    ) -> Points:
        return good_features(gray, mask, count, min_distance_px, block_size, cfg.corner_quality)


SHI_TOMASI = ShiTomasi()


def seed_corners(
    gray: npt.NDArray[np.uint8],
    live_xy: Points,
    cfg: TrackerConfig,
    rng: np.random.Generator,
    points: PointGenerator = SHI_TOMASI,
) -> Points:
    """New points over the whole frame, away from the live points.

    Parameters
    ----------
    gray : (H, W) uint8 image.
    live_xy : (N, 2) float32, pixels, positions of the points already tracked.
    cfg : the tracker configuration (``max_corners``, ``corner_quality``,
        ``min_distance_px``, ``corner_block_size``).
    rng : the tracker's seeded draw (for a generator that draws at random).
    points : what places them.

    Returns
    -------
    (M, 2) float32, pixels; ``M <= points.capacity(cfg, W, H) - N`` (possibly 0).
    """
    budget = points.capacity(cfg, gray.shape[1], gray.shape[0]) - int(live_xy.shape[0])
    if budget <= 0:
        return np.zeros((0, 2), np.float32)
    mask = away_from(gray.shape, live_xy, cfg.min_distance_px)
    return points.generate(gray, mask, budget, cfg.min_distance_px, cfg.corner_block_size, cfg, rng)


def away_from(shape: tuple[int, ...], xy: Points, radius_px: float) -> npt.NDArray[np.uint8] | None:
    """A mask of ``shape`` that is 0 within ``radius_px`` of each of ``xy`` (None: no
    points, nothing masked)."""
    if not len(xy):
        return None
    mask = np.full(shape[:2], 255, np.uint8)
    radius = max(1, int(round(radius_px)))
    for x, y in np.round(xy).astype(np.int32).tolist():
        cv2.circle(mask, (x, y), radius, 0, -1)
    return mask
