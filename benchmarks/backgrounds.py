"""How the random scenes' backgrounds compare with real ones, as the tracker sees them.

    .venv/bin/python benchmarks/backgrounds.py

For every real clip of the suite (from $FLOWSENTRY_DATA) its background (the median of 60
frames spread over the clip) and for the 40 random scenes theirs (drawn without walkers),
each at the tracker's processing width (an integer reduction to about 384 px, INTER_AREA),
with the street backdrop the scenes have (`tracker.backdrop`) and with the blurred white
noise they had before it:

* **flat**: the share of pixels whose gradient (Sobel, per pixel) is under 5 gray levels;
* **deviation**: the standard deviation of the whole picture;
* **corners**: OpenCV's Shi-Tomasi corners at the tracker's quality (0.01), 10 px apart,
  block 7, per 10,000 pixels;
* **on people**: of the tracker's 150 corners in a frame with people (20 frames of each
  clip, 4 of each scene), the share on people's boxes over the share of the frame those
  boxes cover (1: people get the corners their area would; the median over frames).

The scenes' rows give the median over the 40 scenes and the range of the middle 80 %.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time

import cv2
import numpy as np
import numpy.typing as npt
from flowsentry_eval.paths import data_dir
from flowsentry_eval.suite import _LOADED, RANDOM_SEEDS, discover, load

from tracker.synth import Scene, random_scene

Gray = npt.NDArray[np.uint8]


def reduced(img: Gray) -> tuple[Gray, int]:
    f = max(1, round(img.shape[1] / 384))
    if f == 1:
        return img, 1
    size = (img.shape[1] // f, img.shape[0] // f)
    return np.asarray(cv2.resize(img, size, interpolation=cv2.INTER_AREA), np.uint8), f


def median_background(frames: list[Gray]) -> Gray:
    """A clip's background: the per-pixel median of 60 frames spread over it."""
    picks = np.linspace(0, len(frames) - 1, 60).astype(int)
    return np.asarray(np.median(np.stack([frames[i] for i in picks]), axis=0), np.uint8)


def background_stats(bg: Gray) -> tuple[float, float, float]:
    """(flat share, deviation, corners per 10,000 pixels) of a background."""
    g, _ = reduced(bg)
    g32 = g.astype(np.float32)
    mag = np.hypot(cv2.Sobel(g32, cv2.CV_32F, 1, 0) / 8, cv2.Sobel(g32, cv2.CV_32F, 0, 1) / 8)
    corners = cv2.goodFeaturesToTrack(g, 100_000, 0.01, 10, blockSize=7)
    n = 0 if corners is None else len(corners)
    return float((mag < 5).mean()), float(g32.std()), n / (g.size / 1e4)


def on_people(frame: Gray, people: list[tuple[float, float, float, float]]) -> float | None:
    """Share of the frame's 150 corners on people over the share of the frame they cover."""
    g, f = reduced(frame)
    mask = np.zeros(g.shape, np.uint8)
    for x1, y1, x2, y2 in people:
        mask[max(int(y1 / f), 0) : int(y2 / f), max(int(x1 / f), 0) : int(x2 / f)] = 1
    corners = cv2.goodFeaturesToTrack(g, 150, 0.01, 10, blockSize=7)
    if corners is None or not mask.any():
        return None
    xy = corners.reshape(-1, 2).astype(int)
    return float(mask[xy[:, 1], xy[:, 0]].mean() / mask.mean())


def real_rows() -> list[tuple[str, tuple[float, float, float], float | None]]:
    # Each CDnet clip once: its H.264 copy is the same picture.
    clips = [
        c
        for c in discover(data_dir(), "basic")
        if c.scene is None and not (c.cdnet is not None and c.video is not None)
    ]
    load(clips, variants=())
    rows = []
    for c in clips:
        clip = _LOADED.clips[c.name][0]
        bg = median_background(clip.frames)
        with_people = [f for f in sorted(clip.gt) if clip.gt[f]]
        ratios = [
            on_people(clip.frames[f], [b for _, b in clip.gt[f]])
            for f in with_people[:: max(len(with_people) // 20, 1)][:20]
        ]
        kept = [r for r in ratios if r is not None]
        rows.append((c.name, background_stats(bg), statistics.median(kept) if kept else None))
    return rows


def scene_row(label: str, scenes: list[Scene]) -> str:
    stats = np.array([background_stats(s.background()) for s in scenes])
    ratios = [
        r
        for s in scenes
        for i in range(60, s.frames, 60)
        if (r := on_people(s.frame(i), [g.box for g in s.ground_truth(i)])) is not None
    ]
    cells = [
        f"{np.median(stats[:, k]):{fmt}} ({np.quantile(stats[:, k], 0.1):{fmt}}-"
        f"{np.quantile(stats[:, k], 0.9):{fmt}})"
        for k, fmt in ((0, ".2f"), (1, ".0f"), (2, ".0f"))
    ]
    return f"| {label} | " + " | ".join(cells) + f" | {statistics.median(ratios):.2f} |"


def main() -> int:
    t0 = time.perf_counter()
    print("| background | flat | deviation | corners per 10,000 px | on people |")
    print("|---|---|---|---|---|")
    for name, (flat, dev, corners), ratio in real_rows():
        people = "—" if ratio is None else f"{ratio:.2f}"
        print(f"| {name} | {flat:.2f} | {dev:.0f} | {corners:.0f} | {people} |")
    scenes = [random_scene(s) for s in range(RANDOM_SEEDS)]
    print(scene_row(f"{len(scenes)} random scenes, street backdrop", scenes))
    noise = [dataclasses.replace(s, backdrop=None) for s in scenes]
    print(scene_row(f"{len(scenes)} random scenes, white noise (before)", noise))
    print(f"\n({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
