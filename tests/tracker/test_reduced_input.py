"""A frame already reduced to the processing size (by a video decoder) and its full size give
the results of the full frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tracker import Tracker, TrackerConfig, demo_scene, reduced_size


def test_a_reduced_frame_with_its_full_size_tracks_as_the_full_frame() -> None:
    scene = demo_scene(width=768, height=576, frames=120)
    cfg = TrackerConfig()
    size = reduced_size(768, 576, cfg)
    assert size == (384, 288)
    full, reduced = Tracker(cfg), Tracker(cfg)
    n_tracks = 0
    for frame in scene:
        a = full.step(frame)
        small = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
        b = reduced.step(small, full_size=(768, 576))
        assert (b.width, b.height) == (768, 576)
        assert [(t.id, t.box, t.state) for t in a.tracks] == [
            (t.id, t.box, t.state) for t in b.tracks
        ]
        np.testing.assert_array_equal(a.points.xy, b.points.xy)
        n_tracks += len(a.tracks)
    assert n_tracks > 50  # the walkers were tracked, so the comparison compared something


def test_a_reduced_frame_of_the_wrong_size_is_refused() -> None:
    t = Tracker()
    with pytest.raises(ValueError, match="processed at 384x216"):
        t.step(np.zeros((200, 300), np.uint8), full_size=(1920, 1080))
    t.step(np.zeros((216, 384), np.uint8), full_size=(1920, 1080))
    with pytest.raises(ValueError, match="expected size 1920x1080"):
        t.step(np.zeros((240, 426), np.uint8), full_size=(1280, 720))
