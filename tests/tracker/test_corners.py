"""The feature generators (tracker/corners.py): each places points where it says, keeps the
minimum distance to the live points and to each other, and drives a working tracker."""

from __future__ import annotations

import numpy as np
import pytest

from tracker import CORNER_GENERATORS, Tracker, TrackerConfig, boxes, demo_scene
from tracker.corners import capacity, seed_corners


def _texture(h: int = 120, w: int = 160) -> np.ndarray:
    """Blocks of random grey levels: corners everywhere."""
    rng = np.random.default_rng(3)
    small = rng.integers(0, 255, (h // 8, w // 8), dtype=np.uint8)
    return np.kron(small, np.ones((8, 8), np.uint8))


def _min_pairwise(xy: np.ndarray) -> float:
    d = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    d[np.diag_indices(len(xy))] = np.inf
    return float(d.min())


@pytest.mark.parametrize("generator", CORNER_GENERATORS)
def test_points_lie_in_the_frame_and_keep_their_distances(generator: str) -> None:
    gray = _texture()
    cfg = TrackerConfig(corner_generator=generator, max_corners=60, min_distance_px=10.0)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    live = np.array([[40.0, 40.0], [100.0, 80.0]], np.float32)
    xy = seed_corners(gray, live, cfg, rng)
    assert len(xy) > 10
    assert len(xy) <= capacity(cfg, 160, 120) - len(live)
    assert (xy[:, 0] >= 0).all() and (xy[:, 0] <= 159).all()
    assert (xy[:, 1] >= 0).all() and (xy[:, 1] <= 119).all()
    # Away from the live points (the mask radius is the minimum distance, rounded).
    assert np.linalg.norm(xy[:, None] - live[None], axis=2).min() >= 9.0
    if generator != "random":  # random points keep only one per grid cell
        assert _min_pairwise(xy) >= 10.0 - 1e-3


def test_the_grid_fills_every_cell_and_ignores_max_corners() -> None:
    cfg = TrackerConfig(corner_generator="grid", max_corners=5, min_distance_px=10.0)
    assert capacity(cfg, 160, 120) == 16 * 12
    xy = seed_corners(_texture(), np.zeros((0, 2), np.float32), cfg, np.random.default_rng(0))
    assert len(xy) == 16 * 12
    assert sorted(set(xy[:, 0].tolist()))[:3] == [4.5, 14.5, 24.5]
    # Shi-Tomasi is held to max_corners.
    st = TrackerConfig(max_corners=5)
    assert capacity(st, 160, 120) == 5
    assert (
        len(seed_corners(_texture(), np.zeros((0, 2), np.float32), st, np.random.default_rng(0)))
        == 5
    )


def test_random_points_are_seeded_and_differ_from_the_corners() -> None:
    cfg = TrackerConfig(corner_generator="random", max_corners=40)
    none = np.zeros((0, 2), np.float32)
    a = seed_corners(_texture(), none, cfg, np.random.default_rng(1))
    b = seed_corners(_texture(), none, cfg, np.random.default_rng(1))
    c = seed_corners(_texture(), none, cfg, np.random.default_rng(2))
    assert len(a) == 40
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # On a flat frame the corner detectors find nothing; random and grid points still come.
    flat = np.full((120, 160), 128, np.uint8)
    assert len(seed_corners(flat, none, TrackerConfig(), np.random.default_rng(0))) == 0
    assert len(seed_corners(flat, none, cfg, np.random.default_rng(0))) == 40


def test_harris_and_shi_tomasi_rank_corners_differently() -> None:
    none = np.zeros((0, 2), np.float32)
    st = seed_corners(_texture(), none, TrackerConfig(max_corners=30), np.random.default_rng(0))
    ha = seed_corners(
        _texture(),
        none,
        TrackerConfig(corner_generator="harris", max_corners=30),
        np.random.default_rng(0),
    )
    assert len(st) == len(ha) == 30
    assert not np.array_equal(np.sort(st, axis=0), np.sort(ha, axis=0))


@pytest.mark.parametrize("generator", CORNER_GENERATORS)
def test_every_generator_tracks_the_demo_walkers(generator: str) -> None:
    """The demo scene's walkers are each covered by a reported box at some frame, whatever
    places the points (seeding inside moving regions included)."""
    scene = demo_scene()
    tracker = Tracker(TrackerConfig(corner_generator=generator))  # type: ignore[arg-type]
    found: set[int] = set()
    for i, frame in enumerate(scene):
        tracks = tracker.step(frame).tracks
        gt = scene.ground_truth(i)
        if tracks and gt:
            iou = boxes.iou_matrix(
                np.array([g.box for g in gt], float), np.array([t.box for t in tracks], float)
            )
            found |= {g.id for g, row in zip(gt, iou, strict=True) if row.max() >= 0.5}
    assert found == {g.id for i in range(len(scene)) for g in scene.ground_truth(i)}
