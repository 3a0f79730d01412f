"""A cheap change mask: camera-compensated frame difference on a reduced image.

Sparse corners sit where the texture is, which on a person is often one or two points, so
neither the corners' spread nor their number says how big the object is. This mask does:
the absolute difference between the current frame and the frame ``lag`` frames back,
at about ``target_width`` pixels wide (a few hundred microseconds even at 768x576), after
warping the older frame by the camera motion. Its connected components (blobs) serve two
purposes in the pipeline: new corners are seeded inside them (so moving objects get points
of their own), and a track's box grows to the blobs its moving points fall in.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from .types import Box


@dataclass(frozen=True)
class Blob:
    """A connected region of change; ``box`` in full-frame pixels, ``area`` in reduced pixels."""

    box: Box
    area: int


class ChangeMask:
    """Frame-difference blobs at reduced resolution.

    Parameters
    ----------
    lag : frames between the two images differenced.
    target_width : width of the reduced image, pixels (the factor is an integer >= 1).
    min_threshold : lowest gray-level difference counted as change; the actual threshold
        adapts to the sensor noise (a multiple of the median absolute difference).
    """

    def __init__(self, lag: int = 2, target_width: int = 192, min_threshold: float = 12.0) -> None:
        self.lag = lag
        self.target_width = target_width
        self.min_threshold = min_threshold
        self._history: deque[npt.NDArray[np.uint8]] = deque(maxlen=lag)
        self._motions: deque[npt.NDArray[np.float64]] = deque(maxlen=lag)
        self.factor = 1
        self.labels: npt.NDArray[np.int32] = np.zeros((0, 0), np.int32)
        self.blobs: list[Blob] = []

    def reset(self) -> None:
        self._history.clear()
        self._motions.clear()
        self.labels = np.zeros((0, 0), np.int32)
        self.blobs = []

    def update(self, gray: npt.NDArray[np.uint8], camera: npt.NDArray[np.float64] | None) -> None:
        """Add a frame; ``camera`` is the previous->current 2x3 motion (None: identity)."""
        h, w = gray.shape
        self.factor = max(1, int(round(w / self.target_width)))
        f = self.factor
        small = cv2.resize(gray, (w // f, h // f), interpolation=cv2.INTER_AREA)
        m = np.eye(3)[:2] if camera is None else camera
        self._motions.append(m)
        self.blobs = []
        self.labels = np.zeros(small.shape, np.int32)
        if len(self._history) == self.lag:
            old = self._history[0]
            # Compose the motions since `old` (the oldest stored motion took old -> old+1).
            total = np.eye(3)
            for mm in list(self._motions)[1:]:
                total = np.vstack([mm, [0, 0, 1]]) @ total
            if not np.allclose(total[:2], np.eye(3)[:2], atol=1e-3):
                s = np.diag([1.0 / f, 1.0 / f, 1.0])
                t_small = s @ total @ np.linalg.inv(s)
                old = cv2.warpAffine(
                    old,
                    t_small[:2],
                    (small.shape[1], small.shape[0]),
                    borderMode=cv2.BORDER_REPLICATE,
                )
            diff = cv2.absdiff(small, old)
            noise = float(np.median(diff[::2, ::2]))
            thr = max(self.min_threshold, 4.0 * noise)
            mask = (diff > thr).astype(np.uint8)
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
            n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
            self.labels = labels.astype(np.int32)
            for i in range(1, n):
                x, y, bw, bh, area = (int(v) for v in stats[i])
                self.blobs.append(
                    Blob(
                        (float(x * f), float(y * f), float((x + bw) * f), float((y + bh) * f)), area
                    )
                )
        self._history.append(small)

    def blob_of(self, xy: npt.NDArray[np.float32]) -> npt.NDArray[np.int32]:
        """(N,) int32: index into :attr:`blobs` of the blob under each point (N, 2), -1 none."""
        if not self.blobs or xy.shape[0] == 0:
            return np.full(xy.shape[0], -1, np.int32)
        h, w = self.labels.shape
        c = np.clip((xy[:, 0] / self.factor).astype(np.int32), 0, w - 1)
        r = np.clip((xy[:, 1] / self.factor).astype(np.int32), 0, h - 1)
        out: npt.NDArray[np.int32] = (self.labels[r, c] - 1).astype(np.int32)
        return out
