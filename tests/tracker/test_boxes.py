"""Box geometry (tracker.boxes): known answers."""

from __future__ import annotations

import numpy as np
import pytest

from tracker import boxes


def test_measures() -> None:
    b = (10.0, 20.0, 30.0, 60.0)
    assert boxes.area(b) == 800.0 and boxes.width(b) == 20.0 and boxes.height(b) == 40.0
    assert boxes.centre(b) == (20.0, 40.0)
    assert boxes.area((5.0, 5.0, 4.0, 9.0)) == 0.0  # inverted: empty, not negative


def test_constructors_and_moves() -> None:
    assert boxes.sized((20.0, 40.0), (20.0, 40.0)) == (10.0, 20.0, 30.0, 60.0)
    assert boxes.standing(20.0, 60.0, (20.0, 40.0)) == (10.0, 20.0, 30.0, 60.0)
    assert boxes.shifted((0.0, 0.0, 2.0, 2.0), 1.0, -1.0) == (1.0, -1.0, 3.0, 1.0)
    assert boxes.scaled((1.0, 2.0, 3.0, 4.0), 2.0) == (2.0, 4.0, 6.0, 8.0)
    assert boxes.union((0.0, 0.0, 1.0, 1.0), (2.0, -1.0, 3.0, 0.5)) == (0.0, -1.0, 3.0, 1.0)
    m = [[1.0, 0.0, 5.0], [0.0, 1.0, -2.0]]
    assert boxes.warp_centre((0.0, 0.0, 4.0, 2.0), m) == (5.0, -2.0, 9.0, 0.0)
    assert boxes.warp_centre((0.0, 0.0, 4.0, 2.0), None) == (0.0, 0.0, 4.0, 2.0)


def test_overlaps() -> None:
    a, b = (0.0, 0.0, 10.0, 10.0), (5.0, 0.0, 15.0, 20.0)
    assert boxes.intersection_area(a, b) == 50.0
    assert boxes.cover(a, b) == 0.5 and boxes.cover(b, a) == 0.25
    assert boxes.x_overlap(a, b) == 0.5
    assert boxes.intersection_area(a, (20.0, 20.0, 30.0, 30.0)) == 0.0
    iou = boxes.iou_matrix(np.array([a, a]), np.array([b, a, (50.0, 50.0, 60.0, 60.0)]))
    np.testing.assert_allclose(iou, [[50 / 250, 1.0, 0.0]] * 2)
    np.testing.assert_allclose(
        boxes.cover_matrix(np.array([a, b]), np.array([b, a])), [[0.5, 1.0], [1.0, 0.25]]
    )
    inside = boxes.centres_inside(np.array([a]), np.array([[5.0, 5.0], [10.0, 10.0], [11.0, 5.0]]))
    assert inside.tolist() == [[True, True, False]]


def test_frame_edges() -> None:
    assert boxes.clip((-5.0, 10.0, 50.0, 300.0), (40, 200)) == (0.0, 10.0, 40.0, 200.0)
    assert boxes.touches_border((1.0, 50.0, 20.0, 80.0), (100, 100), 2.0)
    assert not boxes.touches_border((5.0, 50.0, 20.0, 80.0), (100, 100), 2.0)


def test_contain_and_clamp() -> None:
    big = (0.0, 0.0, 10.0, 10.0)
    assert boxes.contain(big, (8.0, 2.0, 12.0, 4.0)) == (2.0, 0.0, 12.0, 10.0)
    clamped = boxes.clamp_centre_into(big, (4.0, 4.0), (20.0, 20.0, 30.0, 30.0))
    assert clamped == pytest.approx((18.0, 18.0, 22.0, 22.0))
