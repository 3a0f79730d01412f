"""Where the tracker's feature points go (tracker/corners.py): Shi-Tomasi corners, away from
the live points and from each other, at most ``max_corners``; another generator given to
the tracker places them instead."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from tracker import PointGenerator, Tracker, TrackerConfig
from tracker.corners import SHI_TOMASI, seed_corners


def texture(h: int = 120, w: int = 160) -> np.ndarray:
    """Blocks of random grey levels: corners everywhere."""
    rng = np.random.default_rng(3)
    small = rng.integers(0, 255, (h // 8, w // 8), dtype=np.uint8)
    return np.kron(small, np.ones((8, 8), np.uint8))


def min_pairwise(xy: np.ndarray) -> float:
    d = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    d[np.diag_indices(len(xy))] = np.inf
    return float(d.min())


def test_corners_lie_in_the_frame_and_keep_their_distances() -> None:
    cfg = TrackerConfig(max_corners=60, min_distance_px=10.0)
    live = np.array([[40.0, 40.0], [100.0, 80.0]], np.float32)
    xy = seed_corners(texture(), live, cfg, np.random.default_rng(0))
    assert 10 < len(xy) <= 60 - len(live)
    assert (xy[:, 0] >= 0).all() and (xy[:, 0] <= 159).all()
    assert (xy[:, 1] >= 0).all() and (xy[:, 1] <= 119).all()
    # Away from the live points (the mask radius is the minimum distance, rounded).
    assert np.linalg.norm(xy[:, None] - live[None], axis=2).min() >= 9.0
    assert min_pairwise(xy) >= 10.0 - 1e-3


def test_corners_are_held_to_max_corners_and_none_come_from_a_flat_frame() -> None:
    none = np.zeros((0, 2), np.float32)
    cfg = TrackerConfig(max_corners=5)
    assert SHI_TOMASI.capacity(cfg, 160, 120) == 5
    assert len(seed_corners(texture(), none, cfg, np.random.default_rng(0))) == 5
    flat = np.full((120, 160), 128, np.uint8)
    assert len(seed_corners(flat, none, TrackerConfig(), np.random.default_rng(0))) == 0


class Diagonal:
    """Points on the frame's diagonal, every 10 px, as many as asked."""

    def __init__(self) -> None:
        self.calls = 0

    def capacity(self, cfg: TrackerConfig, width: int, height: int) -> int:
        return 7

    def generate(
        self,
        gray: npt.NDArray[np.uint8],
        mask: npt.NDArray[np.uint8] | None,
        count: int,
        min_distance_px: float,
        block_size: int,
        cfg: TrackerConfig,
        rng: np.random.Generator,
    ) -> npt.NDArray[np.float32]:
        self.calls += 1
        n = min(count, min(gray.shape) // 10)
        return np.array([[10.0 * k, 10.0 * k] for k in range(n)], np.float32).reshape(-1, 2)


def test_the_tracker_places_its_points_with_the_generator_it_is_given() -> None:
    points = Diagonal()
    g: PointGenerator = points  # it is one
    tracker = Tracker(TrackerConfig(), points=g)
    result = tracker.step(texture())
    assert points.calls >= 1
    xy = result.points.xy
    assert 0 < len(xy) <= 7
    np.testing.assert_array_equal(xy[:, 0], xy[:, 1])  # on the diagonal, nowhere else
    assert Tracker().points is SHI_TOMASI


def test_a_tracker_given_something_else_as_its_points_says_so() -> None:
    with pytest.raises(TypeError, match="points: expected a PointGenerator"):
        Tracker(TrackerConfig(), points="harris")  # type: ignore[arg-type]
