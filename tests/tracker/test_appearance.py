"""The appearance check (tracker/appearance.py): on real footage the HOG score of the
ground-truth people is above that of the background around them, and the object layer
uses it as its docstring says (a track that looks like a person needs no travel)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from flowsentry_eval.datasets import iter_video, read_ground_truth

from tracker import Tracker, TrackerConfig, appearance, boxes


def _auc(pos: list[float], neg: list[float]) -> float:
    """The probability that a random positive scores above a random negative."""
    p, n = np.asarray(pos)[:, None], np.asarray(neg)[None, :]
    return float((p > n).mean() + 0.5 * (p == n).mean())


def test_people_score_above_the_background_on_pets(pets: tuple[Path, Path]) -> None:
    video, gt_path = pets
    gt = read_ground_truth(gt_path)
    scorer = appearance.PersonScorer()
    rng = np.random.default_rng(0)
    pos: list[float] = []
    neg: list[float] = []
    for i, frame in enumerate(iter_video(video)):
        if i >= 200:
            break
        if i % 10:
            continue
        # At the tracker's working size (768 -> 384), as the object layer scores them.
        gray = cv2.resize(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), (384, 288), cv2.INTER_AREA)
        people = [boxes.scaled(g.box, 0.5) for g in gt.get(i, []) if not g.ignore]
        for b in people:
            if boxes.height(b) < 20:
                continue
            pos.append(scorer.score(gray, b))
            # The same box somewhere it holds nobody.
            for _ in range(3):
                dx, dy = rng.uniform(-150, 150), rng.uniform(-80, 80)
                other = boxes.shifted(b, dx, dy)
                if all(boxes.cover(other, p) < 0.1 for p in people):
                    neg.append(scorer.score(gray, other))
    assert len(pos) > 50 and len(neg) > 50
    assert _auc(pos, neg) > 0.85
    assert np.median(pos) > 0.0 > np.median(neg)


def test_a_box_too_small_gets_the_floor_score() -> None:
    gray = np.zeros((100, 100), np.uint8)
    assert appearance.PersonScorer().score(gray, (10, 10, 12, 40)) == appearance.FLOOR_SCORE


def test_without_hog_the_check_says_what_to_do(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(appearance, "available", lambda: False)
    with pytest.raises(RuntimeError, match="appearance_check=False"):
        appearance.PersonScorer()


def test_the_verdict_is_reported_only_with_the_check_on(pets: tuple[Path, Path]) -> None:
    video, _ = pets
    frames = [f for _, f in zip(range(120), iter_video(video), strict=False)]
    for on in (False, True):
        tracker = Tracker(TrackerConfig(appearance_check=on))
        seen = [t.person for f in frames for t in tracker.step(f).tracks]
        assert seen, "PETS09 has people walking from the first frames"
        if on:
            assert all(p is not None for p in seen[-20:])
            assert np.mean([p for p in seen if p is not None]) > 0.5
        else:
            assert all(p is None for p in seen)
