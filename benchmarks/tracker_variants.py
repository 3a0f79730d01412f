"""Accuracy of the tracker beyond the paper's tables: other frame sizes of PETS09, a few
alternative settings, and the synthetic demo scene's variants (the figures of
docs/tracker.md).

    .venv/bin/python benchmarks/tracker_variants.py        # ~3 min

PETS09 is read from $FLOWSENTRY_DATA (default ../shared/data). Prints markdown tables.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from typing import Any

from flowsentry_eval.clip import prepare, scene_clip
from flowsentry_eval.datasets import load_video
from flowsentry_eval.paths import pets_paths
from flowsentry_eval.runner import run

from tracker import Tracker, TrackerConfig
from tracker.synth import Scene, demo_scene

PETS_RUNS: list[tuple[str, tuple[int, int], dict[str, Any], float, str | None]] = [
    ("192x144", (192, 144), {}, 0.0, None),
    (
        "192x144, distance_threshold_px 8 (4 px here: the unscaled default)",
        (192, 144),
        {"distance_threshold_px": 8.0},
        0.0,
        None,
    ),
    ("320x240", (320, 240), {}, 0.0, None),
    ("384x288", (384, 288), {}, 0.0, None),
    ("640x480", (640, 480), {}, 0.0, None),
    ("1024x768", (1024, 768), {}, 0.0, None),
    ("384x288, lk_win_size_px 15", (384, 288), {"lk_win_size_px": 15}, 0.0, None),
    ("768x576", (768, 576), {}, 0.0, None),
    ("768x576, processed at full size", (768, 576), {"processing_width_px": 768}, 0.0, None),
    ("384x288, motion_seed_frames 2", (384, 288), {"motion_seed_frames": 2}, 0.0, None),
    ("384x288, foreground_width_px 192", (384, 288), {"foreground_width_px": 192}, 0.0, None),
    ("384x288, track_min_moving_frames 6", (384, 288), {"track_min_moving_frames": 6}, 0.0, None),
    ("384x288, 2 px jitter", (384, 288), {}, 2.0, None),
    (
        "384x288, 2 px jitter, no forward-backward check",
        (384, 288),
        {"forward_backward": False},
        2.0,
        None,
    ),
    ("384x288, Gaussian noise", (384, 288), {}, 0.0, "gaussian"),
    (
        "384x288, Gaussian noise, no forward-backward check",
        (384, 288),
        {"forward_backward": False},
        0.0,
        "gaussian",
    ),
]


def synthetic_runs() -> list[tuple[str, Scene]]:
    base = demo_scene()
    return [
        ("320x240", base),
        ("640x480", demo_scene(640, 480)),
        ("160x120", demo_scene(160, 120)),
        ("2 px jitter", dataclasses.replace(base, jitter_px=2.0)),
        ("sensor noise sigma 8", dataclasses.replace(base, noise_sigma=8.0)),
        (
            "+40 lighting step at frame 100",
            dataclasses.replace(base, lighting_steps=((100, 40.0),)),
        ),
    ]


def main() -> int:
    video, gt = pets_paths()
    if not video.exists() or not gt.exists():
        print(f"error: PETS09 not found (expected {video} and {gt})", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    raw = load_video(video)
    print("PETS09-S2L1 (795 frames, 4,650 gt boxes)\n")
    print("| run | hit F (P / R) | IoU-0.5 F |\n|---|---|---|")
    for k, (name, size, params, jitter, noise) in enumerate(PETS_RUNS, 1):
        clip = prepare(video, gt, size=size, noise=noise, jitter_px=jitter, raw_frames=raw)
        ev = run(Tracker(TrackerConfig().replace(**params)), clip, "proposed", False).evaluation
        h = ev.hit
        print(f"| {name} | {h.f1:.3f} ({h.precision:.2f} / {h.recall:.2f}) | {ev.iou50.f1:.3f} |")
        print(f"  {k}/{len(PETS_RUNS)}, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    print("\nSynthetic demo scene (tracker.synth.demo_scene)\n")
    print("| variant | hit F | IoU-0.5 F |\n|---|---|---|")
    for name, scene in synthetic_runs():
        e = run(Tracker(), scene_clip(scene), "proposed", False).evaluation
        print(f"| {name} | {e.hit.f1:.3f} | {e.iou50.f1:.3f} |")
    print(f"\n({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
