"""Nuisance measures (evaluation/flowsentry_eval/nuisance.py): known answers on tiny label
masks, and the CDnet reader on the real clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from flowsentry_eval import nuisance

from tracker import nuisance_scene


def _labels(frames: int) -> list[nuisance.Labels]:
    out = []
    for _ in range(frames):
        lab = np.zeros((60, 80), np.uint8)
        lab[10:30, 10:20] = nuisance.MOVING  # one object
        lab[:, 70:] = nuisance.OUTSIDE  # outside the region of interest
        out.append(lab)
    return out


def test_false_tracks_false_boxes_and_regions_found() -> None:
    obj, tree, beyond = (10.0, 10.0, 20.0, 30.0), (40.0, 5.0, 60.0, 25.0), (71.0, 0.0, 80.0, 20.0)
    pred = {
        f: [(1, obj), (2, tree if f < 8 else obj), (3, beyond)] for f in range(10)
    }  # track 2: on nothing in 8 of its 10 frames
    s = nuisance.score(_labels(10), pred, range(10))
    assert s["tracks"] == 2 and s["false_tracks"] == 1  # track 3 is outside the ROI
    assert s["false_boxes_per_100"] == pytest.approx(80.0)
    assert s["regions"] == 10 and s["found"] == 1.0
    assert s["found_once"] == pytest.approx(0.8)  # two boxes on it in frames 8 and 9
    boxes_only = nuisance.score(_labels(10), pred, range(10), with_ids=False)
    assert boxes_only["tracks"] is None and boxes_only["false_boxes_per_100"] == 80.0
    assert nuisance.score(_labels(3), {}, range(3))["found"] == 0.0  # nothing reported


def test_a_scene_without_walkers_has_no_truth() -> None:
    labels = nuisance.scene_labels(nuisance_scene("flag", seconds=1.0))
    assert len(labels) == 25 and not any(lab.any() for lab in labels)
    walkers = nuisance.scene_labels(nuisance_scene("flag", walkers=True, seconds=1.0))
    assert (walkers[0] == nuisance.MOVING).any()  # walker 1 is in view from the start


def test_the_cdnet_reader_takes_frames_truth_and_roi(cdnet_highway: Path) -> None:
    frames, labels = nuisance.read_cdnet(cdnet_highway)
    assert len(frames) == len(labels) == 301 and frames[0].shape == labels[0].shape == (240, 320)
    assert {0, nuisance.MOVING} <= set(np.unique(labels[0]).tolist())
    with pytest.raises(ValueError, match="no input"):
        nuisance.read_cdnet(cdnet_highway / "groundtruth")
