"""Accuracy regression: stored figures, with a tolerance, on the synthetic scenes, on PETS09
and on MOT17-09.

The stored values are what the current defaults score (see docs/results.md); a change that
moves them by more than the tolerance must update them here, on purpose.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from flowsentry_eval.clip import prepare, scene_clip
from flowsentry_eval.runner import run

from tracker import Tracker
from tracker.synth import demo_scene, street_scene

TOL = 0.03
# MOT17-09 moves by up to +-0.04 when the run starts a frame later (docs/tracker.md): a wider
# tolerance there, still far below what a real regression costs.
TOL_MOT = 0.045
HIT_STREET, IOU_STREET = 0.855, 0.826
HIT_MOT, IOU_MOT = 0.728, 0.658


def test_demo_scene_accuracy() -> None:
    ev = run(Tracker(), scene_clip(demo_scene()), "proposed", with_ids=True).evaluation
    assert ev.hit.f1 == pytest.approx(0.980, abs=TOL)
    assert ev.iou50.f1 == pytest.approx(0.954, abs=TOL)


def test_pets09_small_accuracy(pets: tuple[Path, Path]) -> None:
    video, gt = pets
    clip = prepare(video, gt, size=(384, 288))
    assert sum(len(v) for v in clip.gt.values()) == 4650
    ev = run(Tracker(), clip, "proposed", with_ids=False).evaluation
    assert ev.hit.f1 == pytest.approx(0.927, abs=TOL)
    assert ev.iou50.f1 == pytest.approx(0.876, abs=TOL)


def test_street_scene_accuracy() -> None:
    ev = run(Tracker(), scene_clip(street_scene()), "proposed", with_ids=True).evaluation
    assert ev.hit.f1 == pytest.approx(HIT_STREET, abs=TOL)
    assert ev.iou50.f1 == pytest.approx(IOU_STREET, abs=TOL)


def test_mot17_09_accuracy(mot17_09: tuple[Path, Path, Path]) -> None:
    # Large, close people in groups at 30 fps; scored on the people at least a quarter
    # visible (gt_vis025.txt) and on all of them (gt.txt).
    video, gt_all, gt_vis = mot17_09
    clip = prepare(video, gt_vis)
    assert sum(len(v) for v in clip.gt.values()) == 3745
    ev = run(Tracker(), clip, "proposed", with_ids=False).evaluation
    assert ev.hit.f1 == pytest.approx(HIT_MOT, abs=TOL_MOT)
    assert ev.iou50.f1 == pytest.approx(IOU_MOT, abs=TOL_MOT)
