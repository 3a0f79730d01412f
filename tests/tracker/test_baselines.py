from __future__ import annotations

import pytest
from flowsentry_eval.baselines import (
    FarnebackBaseline,
    HaarBaseline,
    HOGBaseline,
    LKBaseline,
    MOG2Baseline,
)

from tracker.synth import demo_scene
from tracker.types import FrameResult


@pytest.mark.parametrize(
    "make", [LKBaseline, FarnebackBaseline, HOGBaseline, HaarBaseline, MOG2Baseline]
)
def test_baselines_share_the_step_interface(make: type) -> None:
    scene = demo_scene(frames=30)
    m = make()
    results = [m.step(scene.frame(i)) for i in range(30)]
    assert all(isinstance(r, FrameResult) for r in results)
    assert [r.frame_index for r in results] == list(range(30))
    for r in results:
        for t in r.tracks:
            x1, y1, x2, y2 = t.box
            assert x2 > x1 and y2 > y1
    m.reset()
    assert m.step(scene.frame(0)).frame_index == 0


def test_motion_baselines_find_the_walkers() -> None:
    scene = demo_scene()  # walkers at about 1.3 px/frame
    for m in (LKBaseline(), FarnebackBaseline(), MOG2Baseline()):
        n = sum(len(m.step(scene.frame(i)).tracks) for i in range(60))
        assert n > 0, type(m).__name__
