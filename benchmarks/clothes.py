"""How bright people are against their background: real clips against the random scenes.

    .venv/bin/python benchmarks/clothes.py

For every real clip of the suite with boxes (from $FLOWSENTRY_DATA) and for the 40 random
scenes, the pixels of the middle half of each truth box's width (people at least 20 px
tall), split into the torso (0.15-0.55 of the box's height) and the legs (0.56-1.0), in
every 5th frame of a clip and every 15th of a scene; each pixel against the background
under it: a clip's is the median of 60 frames spread over it, a scene's the same frame
drawn without its walkers and their shadows (the same noise and compression). Columns:

* **dark**: the share of pixels darker than 32 gray levels;
* **< 0.5**: darker than half the background (foreground under the shadow rule);
* **0.5-0.95**: the shadow rule's band (darker, not below half): what it takes away;
* **0.95-1.05**: as bright as the background;
* **> 1.05**: brighter.

The scenes' rows are over all their pixels together (each scene weighted by its people's
pixels).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import numpy.typing as npt
from flowsentry_eval.paths import data_dir
from flowsentry_eval.suite import _LOADED, RANDOM_SEEDS, discover, load

from tracker.synth import random_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.backgrounds import median_background  # noqa: E402

Gray = npt.NDArray[np.uint8]
Box = tuple[float, float, float, float]
PARTS = {"torso": (0.15, 0.55), "legs": (0.56, 1.0)}
RATIO_EDGES = (0.0, 0.5, 0.95, 1.05, np.inf)


class Tally:
    """Counts of a part's pixels: dark, and by their ratio to the background."""

    def __init__(self) -> None:
        self.dark = 0
        self.ratios = np.zeros(len(RATIO_EDGES) - 1, np.int64)

    def add(self, pixels: npt.NDArray[np.float32], background: npt.NDArray[np.float32]) -> None:
        self.dark += int((pixels < 32).sum())
        ratio = (pixels + 1.0) / (background + 1.0)
        self.ratios += np.histogram(ratio, RATIO_EDGES)[0]

    def cells(self) -> list[str]:
        n = max(int(self.ratios.sum()), 1)
        return [f"{self.dark / n:.2f}"] + [f"{v / n:.2f}" for v in self.ratios]


def tally(
    frames: Iterable[tuple[Gray, Gray, list[Box]]], tallies: dict[str, Tally]
) -> dict[str, Tally]:
    """Add every (frame, background, people's boxes) to ``tallies`` (one per part)."""
    for frame, background, people in frames:
        f, b = frame.astype(np.float32), background.astype(np.float32)
        H, W = f.shape
        for x1, y1, x2, y2 in people:
            w, h = x2 - x1, y2 - y1
            c1, c2 = int(max(x1 + 0.25 * w, 0)), int(min(x2 - 0.25 * w, W))
            if h < 20 or c2 <= c1:
                continue
            for part, (top, bottom) in PARTS.items():
                r1, r2 = int(max(y1 + top * h, 0)), int(min(y1 + bottom * h, H))
                if r2 > r1:
                    tallies[part].add(f[r1:r2, c1:c2].ravel(), b[r1:r2, c1:c2].ravel())
    return tallies


def real_frames(name: str) -> Iterable[tuple[Gray, Gray, list[Box]]]:
    clip = _LOADED.clips[name][0]
    bg = median_background(clip.frames)
    for i in range(0, len(clip.frames), 5):
        yield clip.frames[i], bg, [b for _, b in clip.gt.get(i, [])]


def scene_frames(seed: int) -> Iterable[tuple[Gray, Gray, list[Box]]]:
    scene = random_scene(seed)
    empty = dataclasses.replace(scene, objects=(), shadow=None)
    for i in range(0, scene.frames, 15):
        yield scene.frame(i), empty.frame(i), [g.box for g in scene.ground_truth(i)]


def rows(label: str, tallies: dict[str, Tally]) -> list[str]:
    return [f"| {label} | {part} | " + " | ".join(t.cells()) + " |" for part, t in tallies.items()]


def new_tallies() -> dict[str, Tally]:
    return {part: Tally() for part in PARTS}


def main() -> int:
    t0 = time.perf_counter()
    clips = [c for c in discover(data_dir(), "basic") if c.scene is None and c.cdnet is None]
    load(clips, variants=())
    print("| people | part | dark | < 0.5 | 0.5-0.95 | 0.95-1.05 | > 1.05 |")
    print("|---|---|---|---|---|---|---|")
    for c in clips:
        if any(_LOADED.clips[c.name][0].gt.values()):
            print("\n".join(rows(c.name, tally(real_frames(c.name), new_tallies()))))
    scenes: dict[str, Tally] = new_tallies()
    for seed in range(RANDOM_SEEDS):
        tally(scene_frames(seed), scenes)
    print("\n".join(rows(f"{RANDOM_SEEDS} random scenes", scenes)))
    print(f"\n({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
