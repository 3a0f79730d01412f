"""One clip, prepared: frames decoded into memory, resized/degraded, ground truth aligned."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from tracker import Box, Scene

from .datasets import GroundTruth, GtBox, load_video, read_ground_truth, scale_ground_truth
from .variants import add_noise, jitter, resize


@dataclass
class Clip:
    """Frames (gray uint8, in memory) and ground truth ``{frame: [(id, box), ...]}``."""

    name: str
    frames: list[npt.NDArray[np.uint8]]
    gt: dict[int, list[tuple[int, Box]]]
    gt_raw: GroundTruth

    @property
    def size(self) -> tuple[int, int]:
        return self.frames[0].shape[1], self.frames[0].shape[0]


def prepare(
    video: str | Path,
    gt_path: str | Path,
    *,
    gt_format: str | None = None,
    size: tuple[int, int] | None = None,
    noise: str | None = None,
    jitter_px: float = 0.0,
    seed: int = 0,
    max_frames: int | None = None,
    moving_only: bool = False,
    raw_frames: list[npt.NDArray[np.uint8]] | None = None,
) -> Clip:
    """Load and transform a clip; ``raw_frames`` (BGR or gray) skips decoding."""
    import cv2

    frames_in = raw_frames if raw_frames is not None else load_video(video, max_frames)
    gray0 = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) if f.ndim == 3 else f for f in frames_in]
    w0, h0 = gray0[0].shape[1], gray0[0].shape[0]
    gt = read_ground_truth(gt_path, gt_format)
    if moving_only:
        gt = {f: [g for g in v if g.movement != "inactive"] for f, v in gt.items()}
    if size is not None:
        gray0 = [resize(f, size) for f in gray0]
        gt = scale_ground_truth(gt, size[0] / w0, size[1] / h0)
    rng = np.random.default_rng(seed)
    frames: list[npt.NDArray[np.uint8]] = []
    shifted: GroundTruth = {}
    for i, f in enumerate(gray0):
        if jitter_px > 0:
            f, (dx, dy) = jitter(f, jitter_px, rng)
            shifted[i] = [
                type(g)(
                    g.track_id,
                    (g.box[0] + dx, g.box[1] + dy, g.box[2] + dx, g.box[3] + dy),
                    g.movement,
                    g.ignore,
                )
                for g in gt.get(i, [])
            ]
        if noise:
            f = add_noise(f, noise, rng)
        frames.append(f)
    if jitter_px > 0:
        gt = shifted
    pairs = {f: [(g.track_id, g.box) for g in v] for f, v in gt.items() if f < len(frames)}
    name = Path(video).stem
    return Clip(name, frames, pairs, gt)


def scene_clip(scene: Scene, name: str = "synthetic") -> Clip:
    """A synthetic scene (:mod:`tracker.synth`) as a clip: every frame rendered, its exact
    ground truth as the clip's."""
    frames = list(scene)
    gt = {i: [GtBox(g.id, g.box) for g in scene.ground_truth(i)] for i in range(len(frames))}
    pairs = {i: [(g.track_id, g.box) for g in v] for i, v in gt.items()}
    return Clip(name, frames, pairs, gt)
