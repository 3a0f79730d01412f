"""Where a frame's time goes: ms per frame of each stage of ``Tracker.step`` on PETS09.

    .venv/bin/python benchmarks/tracker_stages.py [--size 384x288] [--frames 300] [--runs 3]
        [--set name=value ...]

Each stage is timed by wrapping the function that implements it (single-threaded OpenCV,
frames decoded and resized beforehand); "other" is the rest of ``step`` (bookkeeping between
the stages; the appearance check's HOG scores and the reported boxes' placing on their
foreground are timed apart from the object layer that calls them, the scores with their
number per frame). The bare-LK reference of the speed table (one
``calcOpticalFlowPyrLK`` per frame on 200 Shi-Tomasi points, 15x15, 2 levels) is timed
before each run; the run with the median ratio is printed (``--set``: a changed
``TrackerConfig``, e.g. ``foreground_width_px=384``). Then the background models
alone on the same frames: OpenCV's MOG2 (history 500, 5 mixtures, shadows detected: what
the tracker used before) against the sigma-delta model that replaced it, at the size the
foreground works at (``tracker.reduced_size``). PETS09 is read
from $FLOWSENTRY_DATA (default ../shared/data).
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from flowsentry_eval.__main__ import parse_size  # noqa: E402
from flowsentry_eval.clip import prepare  # noqa: E402
from flowsentry_eval.paths import pets_paths  # noqa: E402
from flowsentry_eval.runner import (
    bare_lk_ms,  # noqa: E402
    setting,  # noqa: E402
)

import tracker.pipeline as pipeline  # noqa: E402
from tracker import Tracker, TrackerConfig, appearance, reduced_size  # noqa: E402
from tracker.foreground import Foreground, SigmaDelta  # noqa: E402
from tracker.objects import ObjectTracker  # noqa: E402
from tracker.window import MovingWindow  # noqa: E402

OBJECTS = "objects (matching, tracks)"
_LOOKS = "appearance check (HOG scores; inside the objects)"
_COLUMNS = "reported boxes placed on their foreground (inside the objects)"
STAGES = [
    (pipeline, "track_points", "LK flow + forward-backward check"),
    (pipeline, "estimate_camera_motion", "camera motion fit"),
    (MovingWindow, "transform", "moving window"),
    (MovingWindow, "push", "moving window"),
    (MovingWindow, "motion", "moving window"),
    (pipeline, "window_moving", "moving window"),
    (pipeline, "update_estimator", "estimator"),
    (Foreground, "update", "background model + blobs"),
    (Foreground, "blob_of", "blob lookup of the points"),
    (ObjectTracker, "update", OBJECTS),
    (pipeline.Tracker, "_seed_in_blobs", "corners seeded in blobs"),
    (pipeline.Tracker, "_seed", "corner reset"),
    (appearance.PersonScorer, "score", _LOOKS),
    (ObjectTracker, "_shown", _COLUMNS),
]


def _timed(acc: dict[str, float], label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[label] += time.perf_counter() - t0
            CALLS[label] += 1

    return wrapper


CALLS: collections.Counter[str] = collections.Counter()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--size", type=parse_size, default=(384, 288), help="WxH the frames are resized to"
    )
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--set", type=setting, action="append", default=[], dest="changes")
    args = ap.parse_args()
    config = TrackerConfig(**dict(args.changes))
    w, h = args.size
    video, gt = pets_paths()
    if not video.exists() or not gt.exists():
        print(f"error: PETS09 not found (expected {video} and {gt})", file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    frames = prepare(video, gt, size=(w, h), max_frames=max(args.frames, 2)).frames
    acc: dict[str, float] = collections.defaultdict(float)
    looks = []
    for owner, name, label in STAGES:
        setattr(owner, name, _timed(acc, label, getattr(owner, name)))
    runs = []
    for _ in range(max(args.runs, 1)):
        bare = bare_lk_ms(frames)
        acc.clear()
        CALLS.clear()
        tracker = Tracker(config)
        t0 = time.perf_counter()
        for f in frames:
            tracker.step(f)
        total = (time.perf_counter() - t0) * 1000 / len(frames)
        acc[OBJECTS] -= acc[_LOOKS] + acc[_COLUMNS]  # timed apart
        looks.append(CALLS[_LOOKS] / len(frames))
        runs.append(
            (total / bare, bare, total, {k: v * 1000 / len(frames) for k, v in acc.items()})
        )
    ratios = [r[0] for r in runs]
    ratio, bare, total, stages = sorted(runs, key=lambda r: r[0])[len(runs) // 2]
    changed = ", ".join(f"{k}={v}" for k, v in args.changes) or "defaults"
    print(
        f"{w}x{h}, {changed}, {len(frames)} frames, {len(runs)} runs; ratios to bare LK: "
        f"{', '.join(f'{r:.2f}' for r in ratios)} (median {statistics.median(ratios):.2f})"
    )
    print(f"\nmedian run: step {total:.2f} ms/frame, bare LK {bare:.2f} ms/frame")
    print(f"appearance check: {statistics.median(looks):.2f} HOG scores per frame\n")
    print("| stage | ms/frame | share |\n|---|---|---|")
    for label, ms in sorted(stages.items(), key=lambda kv: -kv[1]):
        print(f"| {label} | {ms:.3f} | {ms / total:.0%} |")
    other = total - sum(stages.values())
    print(f"| other | {other:.3f} | {other / total:.0%} |")

    print("\n| background model alone | ms/frame (median of runs) |\n|---|---|")
    size = reduced_size(w, h, config)
    small = [cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in frames]
    for name, make in (
        ("OpenCV MOG2 (500, 5 mixtures, shadows)", _mog2),
        ("sigma-delta (tracker.foreground.SigmaDelta)", lambda f: SigmaDelta(f).apply),
    ):
        times = []
        for _ in range(max(args.runs, 1)):
            apply = make(small[0])
            t0 = time.perf_counter()
            for f in small[1:]:
                apply(f)
            times.append((time.perf_counter() - t0) * 1000 / (len(small) - 1))
        print(
            f"| {name}, {small[0].shape[1]}x{small[0].shape[0]} | {statistics.median(times):.3f} |"
        )
    return 0


def _mog2(first: Any) -> Callable[[Any], Any]:
    mog = cv2.createBackgroundSubtractorMOG2(500, 16.0, detectShadows=True)
    mog.setNMixtures(5)
    mog.apply(first)
    return mog.apply


if __name__ == "__main__":
    raise SystemExit(main())
