"""Frames or seconds? The moving window and the estimator at several frame rates.

    .venv/bin/python benchmarks/frame_rate.py        # ~4 min on 2 cores

The tracker's durations are in frames (``window_frames``, ``estimation_frames``, the track
timers), as in the paper, and a library given bare frames cannot know their rate. This
runs each real clip at its own rate and at lower ones (every 2nd, 3rd, 4th frame: MOT17-09
at 30, 15, 10 and 7.5 fps; PETS09 at 7 and 3.5 fps) and the synthetic street scene at 25
and 12.5 fps, with the window and tau swept around the defaults. If durations were right in
seconds, the best window in frames would shrink with the rate (10 frames at 30 fps is 2.5
frames at 7.5 fps); if frames are right, it stays. Each figure is the mean IoU-0.5 F of runs
started cold at three points of the clip (the spread between start frames is ~0.04 on
MOT17-09). Prints markdown tables. Clips are read from $FLOWSENTRY_DATA.
"""

from __future__ import annotations

import sys
import time

import cv2
import numpy as np
from flowsentry_eval.paths import data_dir
from flowsentry_eval.suite import _LOADED, Job, Variant, discover, load, run_jobs

from tracker import TrackerConfig

RATES = {"MOT17-09": (1, 2, 3, 4), "PETS09-S2L1": (1, 2), "synthetic street": (1, 2)}
SWEEP = {"window_frames": (5, 10, 20), "estimation_frames": (5, 10, 20)}
STARTS = (0.0, 0.2, 0.4)
DEFAULTS = TrackerConfig().to_dict()


def _params(param: str, value: object) -> tuple[tuple[str, object], ...]:
    return () if value == DEFAULTS[param] else ((param, value),)


def main() -> int:
    cv2.setNumThreads(1)
    t0 = time.perf_counter()
    clips = [c for c in discover(data_dir()) if c.name in RATES]
    if not clips:
        print(f"error: none of {sorted(RATES)} found under {data_dir()}", file=sys.stderr)
        return 2
    fps = {c.name: c.fps for c in clips}
    variants = tuple(
        Variant(f"{c.name} every {k}", c.name, step=k) for c in clips for k in RATES[c.name]
    )
    load(clips, variants)
    configs = list(dict.fromkeys(_params(p, v) for p, vs in SWEEP.items() for v in vs))
    jobs: list[Job] = [
        (v.label, "proposed", params, int(s * len(_LOADED.clips[v.label][0].frames)))
        for v in variants
        for params in configs
        for s in STARTS
    ]
    runs = run_jobs(jobs, 2, "frame rates")
    score: dict[tuple[str, tuple[tuple[str, object], ...]], list[float]] = {}
    for r in runs:
        key = (r["clip"], tuple(r["params"].items()))
        score.setdefault(key, []).append(r["scores"][0]["iou50"]["f1"])
    for param, values in SWEEP.items():
        print(f"\n**{param}** (IoU-0.5 F, mean of {len(STARTS)} starts; best in bold)\n")
        print("| clip | rate | " + " | ".join(str(v) for v in values) + " |")
        print("|---|---|" + "---|" * len(values))
        for v in variants:
            cells = [float(np.mean(score[(v.label, _params(param, x))])) for x in values]
            best = int(np.argmax(cells))
            shown = [f"**{c:.3f}**" if k == best else f"{c:.3f}" for k, c in enumerate(cells)]
            print(f"| {v.clip} | {fps[v.clip] / v.step:g} fps | " + " | ".join(shown) + " |")
    print(f"\n({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
