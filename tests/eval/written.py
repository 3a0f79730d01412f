"""Synthetic scenes written to disk as the evaluation reads real footage: a video file and a
MOTChallenge ground-truth file."""

from __future__ import annotations

from pathlib import Path

import cv2

from tracker.synth import Scene


def write_mot_clip(scene: Scene, video: Path, gt: Path) -> None:
    """``scene`` as an MJPG video and its exact ground truth as a MOT ``gt.txt`` (1-based
    frames, left/top/width/height, conf 1)."""
    w = cv2.VideoWriter(
        str(video), cv2.VideoWriter.fourcc(*"MJPG"), 25, (scene.width, scene.height)
    )
    lines = []
    for i in range(len(scene)):
        w.write(cv2.cvtColor(scene.frame(i), cv2.COLOR_GRAY2BGR))
        for g in scene.ground_truth(i):
            x1, y1, x2, y2 = g.box
            lines.append(f"{i + 1},{g.id},{x1},{y1},{x2 - x1},{y2 - y1},1,-1,-1,-1")
    w.release()
    gt.write_text("\n".join(lines) + "\n")
