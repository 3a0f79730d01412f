"""Drawing a FrameResult onto a frame (annotated videos, snapshots)."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from .types import FrameResult

MOVING_BGR = (0, 200, 0)
ESTIMATED_BGR = (0, 200, 255)


def draw_result(
    frame: npt.NDArray[np.uint8], result: FrameResult, points: bool = False
) -> npt.NDArray[np.uint8]:
    """A BGR copy of ``frame`` with boxes (green: moving, orange: estimated), ids and the
    estimator's frames left; optionally the points."""
    img = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR) if frame.ndim == 2 else frame.copy()
    if points:
        for (x, y), e in zip(result.points.xy, result.points.estimator, strict=True):
            color = MOVING_BGR if e > 0 else (200, 120, 0)
            cv2.circle(img, (int(x), int(y)), 2, color, -1)
    for t in result.tracks:
        color = MOVING_BGR if t.state == "moving" else ESTIMATED_BGR
        x1, y1, x2, y2 = (int(round(v)) for v in t.box)
        cv2.rectangle(img, (x1, y1), (x2, y2), color, 2)
        label = f"{t.id}" if t.state == "moving" else f"{t.id} ({t.estimator_frames_left})"
        cv2.putText(img, label, (x1, max(y1 - 4, 10)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, color, 1)
    for k, flag in enumerate(result.flags):
        cv2.putText(img, flag, (8, 18 + 16 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1)
    return img
