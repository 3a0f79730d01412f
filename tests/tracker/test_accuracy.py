"""Accuracy regression: stored figures, with a tolerance, on a synthetic scene and on PETS09.

The stored values are what the current defaults score (see docs/results.md); a change that
moves them by more than the tolerance must update them here, on purpose.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tracker import Tracker
from tracker.eval.clip import prepare, scene_clip
from tracker.eval.runner import run
from tracker.synth import demo_scene

TOL = 0.03


def test_demo_scene_accuracy() -> None:
    ev = run(Tracker(), scene_clip(demo_scene()), "proposed", with_ids=True).evaluation
    assert ev.hit.f1 == pytest.approx(0.940, abs=TOL)
    assert ev.iou50.f1 == pytest.approx(0.908, abs=TOL)


def test_pets09_small_accuracy(pets: tuple[Path, Path]) -> None:
    video, gt = pets
    clip = prepare(video, gt, size=(384, 288))
    assert sum(len(v) for v in clip.gt.values()) == 4650
    ev = run(Tracker(), clip, "proposed", with_ids=False).evaluation
    assert ev.hit.f1 == pytest.approx(0.918, abs=TOL)
    assert ev.iou50.f1 == pytest.approx(0.830, abs=TOL)
