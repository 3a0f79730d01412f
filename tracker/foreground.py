"""Foreground blobs: where the moving objects are, and how big.

Sparse corners say *that* something moves and where; on a person there are often only one
or two of them, so they cannot say how big it is. A background model can: this module runs
OpenCV's adaptive Gaussian-mixture background subtractor (MOG2: Zivkovic, "Improved adaptive
Gaussian mixture model for background subtraction", ICPR 2004; Zivkovic & van der Heijden,
Pattern Recognition Letters 27, 2006) on the frame reduced to about ``work_width`` pixels
(INTER_AREA, which also averages sensor noise away), drops the pixels it labels as shadow, and
returns the connected components of what is left.

A vertical closing then joins the pieces an upright person often falls into (head, torso
and legs contrast differently with the background); measured on PETS09 it lifts the
IoU-0.5 F of the bare blobs from 0.62 to 0.74.

Camera shake: each reduced frame is shifted back into the background model's coordinates
before it is compared (whole working pixels, chosen around the camera motion fitted on the
tracked points by how well the frame then matches the background image), and the mask is
shifted forward again, so a vibrating camera does not paint edges into the mask. When the
offset grows beyond ``max_drift_fraction`` of the width (a camera that pans), the model
restarts from the current frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from .types import Box

_MOG2_HISTORY = 500
_MOG2_VAR_THRESHOLD = 16.0
# OpenCV's five Gaussians per pixel. Three cost two thirds of the time (1.4 vs 2.2 ms at
# 384x288) for the same PETS09 accuracy, but under the Gaussian noise of Table 3 hit F fell
# from 0.91 to 0.76 (four: 0.90): kept at five.
_MOG2_MIXTURES = 5
_SHADOW = 127
_CLOSE_HEIGHT_FRACTION = 5 / 288
_STILL_PX = 0.3
_FLOOD_FRACTION = 0.4
# The background image is the alignment reference once the model has seen this many
# frames; it is fetched again every so many frames (it costs more than a frame update).
_BACKGROUND_AFTER = 10
_BACKGROUND_EVERY = 16


@dataclass(frozen=True)
class Blob:
    """A connected foreground region: ``box`` in frame pixels, ``area`` in frame pixels."""

    box: Box
    area: float


class Foreground:
    """Background subtraction at reduced resolution, camera-compensated.

    Parameters
    ----------
    work_width : width the frame is reduced to (an integer factor >= 1 of the frame), pixels.
    min_area_fraction : smallest blob kept, as a fraction of the frame area.
    max_drift_fraction : offset between the frame and the background model, as a fraction of
        the width, above which the model restarts.
    """

    def __init__(
        self,
        work_width: int = 384,
        min_area_fraction: float = 1e-4,
        max_drift_fraction: float = 0.05,
    ) -> None:
        self.work_width = work_width
        self.min_area_fraction = min_area_fraction
        self.max_drift_fraction = max_drift_fraction
        self.reset()

    def reset(self) -> None:
        self._mog = cv2.createBackgroundSubtractorMOG2(
            _MOG2_HISTORY, _MOG2_VAR_THRESHOLD, detectShadows=True
        )
        self._mog.setNMixtures(_MOG2_MIXTURES)
        self._frames = 0
        self.flooded = False  # most of the last frame was foreground (a lighting change)
        self._rate = -1.0  # MOG2's own schedule: 1 / min(frames, history)
        # Where the current frame sits relative to the background model, whole working
        # pixels (current = background shifted by it), and the last aligned frame.
        self._offset = (0, 0)
        self._ref: npt.NDArray[np.uint8] | None = None
        self._bg_ref: npt.NDArray[np.uint8] | None = None
        self._bg_ref_at = 0
        self.factor = 1
        # Connected-component labels of the mask (working resolution) and, per label, its
        # index in :attr:`blobs` plus one (0: background or a blob too small to keep).
        self.labels: npt.NDArray[np.int32] = np.zeros((0, 0), np.int32)
        self._remap = np.zeros(1, np.int32)
        self.blobs: list[Blob] = []

    def relight(self, gray: npt.NDArray[np.uint8]) -> None:
        """A sudden lighting change: restart the model from its own background image,
        brightened or darkened by the median change (a global offset), so that objects in
        view stay foreground instead of being learnt into the new background."""
        if self._frames < _BACKGROUND_AFTER:
            self.reset()
            return
        small, _ = self._reduce(gray)
        bg = self._mog.getBackgroundImage()
        if bg is None or bg.shape != small.shape:
            self.reset()
            return
        aligned = self._shift(small, self._offset, inverse=True)
        delta = float(np.median(aligned.astype(np.int16) - bg.astype(np.int16)))
        corrected = np.clip(bg.astype(np.float32) + delta, 0, 255).astype(np.uint8)
        offset = self._offset
        self.reset()
        self._offset = offset
        self._mog.apply(corrected, learningRate=1.0)
        self._frames = 1
        # MOG2 would learn the next frames fast, as after any start (rate 1/n): the objects
        # in view would fade into the background. It has one already.
        self._rate = 1.0 / _MOG2_HISTORY

    def _reduce(self, gray: npt.NDArray[np.uint8]) -> tuple[npt.NDArray[np.uint8], int]:
        """The frame at working resolution, and the integer reduction factor."""
        h, w = gray.shape
        f = max(1, int(round(w / self.work_width)))
        if f == 1:
            return gray, 1
        small: npt.NDArray[np.uint8] = cv2.resize(
            gray, (w // f, h // f), interpolation=cv2.INTER_AREA
        )
        return small, f

    @staticmethod
    def _shift(
        img: npt.NDArray[np.uint8], offset: tuple[int, int], inverse: bool
    ) -> npt.NDArray[np.uint8]:
        """``img`` moved from the current frame into the background's coordinates
        (``inverse``) or back, by a whole-pixel ``offset`` (current = background + offset)."""
        if offset == (0, 0):
            return img
        m = np.array([[1.0, 0.0, float(offset[0])], [0.0, 1.0, float(offset[1])]])
        flags = cv2.INTER_NEAREST | (cv2.WARP_INVERSE_MAP if inverse else 0)
        border = cv2.BORDER_REPLICATE if inverse else cv2.BORDER_CONSTANT
        out: npt.NDArray[np.uint8] = cv2.warpAffine(
            img, m, (img.shape[1], img.shape[0]), flags=flags, borderMode=border
        )
        return out

    @property
    def ready(self) -> bool:
        """False until the model has seen a frame before the current one."""
        return self._frames > 1

    def update(self, gray: npt.NDArray[np.uint8], camera: npt.NDArray[np.float64] | None) -> None:
        """Add a frame; ``camera`` is the previous->current 2x3 motion (None: identity)."""
        small, f = self._reduce(gray)
        self._align(small, camera, f)  # may restart the model
        self.factor = f
        aligned = self._shift(small, self._offset, inverse=True)
        self._ref = aligned[::2, ::2]
        fg = self._mog.apply(aligned, learningRate=self._rate)
        self._frames += 1
        mask = (fg > _SHADOW).astype(np.uint8)
        self.flooded = self.ready and cv2.countNonZero(mask) > _FLOOD_FRACTION * mask.size
        # An upright person's head, torso and legs contrast differently with the background
        # and often come out as separate pieces one above the other: a vertical closing
        # joins them (1 px wide, so people side by side stay apart).
        k = max(3, int(round(small.shape[0] * _CLOSE_HEIGHT_FRACTION)) | 1)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((k, 1), np.uint8))
        mask = self._shift(mask, self._offset, inverse=False)
        self.blobs = []
        if self._frames <= 1:
            self.labels = np.zeros(small.shape, np.int32)
            return
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        min_area = self.min_area_fraction * small.shape[0] * small.shape[1]
        keep = np.flatnonzero(stats[1:, 4] >= min_area) + 1
        self._remap = np.zeros(n, np.int32)
        self._remap[keep] = np.arange(1, keep.size + 1, dtype=np.int32)
        self.labels = labels
        for x, y, bw, bh, area in (stats[keep] * np.array([f, f, f, f, f * f])).tolist():
            self.blobs.append(Blob((float(x), float(y), float(x + bw), float(y + bh)), float(area)))

    def _align(
        self, small: npt.NDArray[np.uint8], camera: npt.NDArray[np.float64] | None, f: int
    ) -> None:
        """Update :attr:`_offset` for the current frame.

        The translation at the frame centre of the camera motion fitted on the points
        predicts the offset (scale and rotation are ignored: they wobble on a still camera).
        That fit is noisy by about a tenth of a pixel, and accumulated it would drift; so
        the offset is chosen among the whole-pixel candidates around the prediction (wider
        when there is none) by how well the frame then matches the background image (the
        previous aligned frame while the model is young). Whole pixels, because a sub-pixel
        warp resamples the frame, which the model would see as change everywhere.
        """
        h, w = small.shape
        if camera is not None:
            c = np.array([w * f / 2.0, h * f / 2.0])
            shift = (camera[:, :2] @ c + camera[:, 2] - c) / f
            if np.hypot(*shift) < _STILL_PX and self._offset == (0, 0):
                return
            px = self._offset[0] + int(round(shift[0]))
            py = self._offset[1] + int(round(shift[1]))
            r = 1
        elif self._offset == (0, 0):
            return
        else:
            (px, py), r = self._offset, 2
        ref = self._reference()
        if ref is None:
            return
        cand = {(px + dx, py + dy) for dx in range(-r, r + 1) for dy in range(-r, r + 1)}
        cand.add(self._offset)
        reach = max(max(abs(x), abs(y)) for x, y in cand)
        if reach > self.max_drift_fraction * w:
            self.reset()
            return
        m = 2 * (reach // 2 + 1)
        ref = ref[m // 2 : (h - m) // 2, m // 2 : (w - m) // 2]
        best, best_cost = self._offset, np.inf
        for ox, oy in sorted(cand):
            cur = small[m + oy : h - m + oy : 2, m + ox : w - m + ox : 2]
            hh, ww = min(cur.shape[0], ref.shape[0]), min(cur.shape[1], ref.shape[1])
            cost = float(cv2.norm(cur[:hh, :ww], ref[:hh, :ww], cv2.NORM_L1)) / (hh * ww)
            if cost < best_cost:
                best, best_cost = (ox, oy), cost
        self._offset = best

    def _reference(self) -> npt.NDArray[np.uint8] | None:
        """The image the frame is aligned to, at half the working resolution."""
        if self._frames >= _BACKGROUND_AFTER:
            if self._bg_ref is None or self._frames - self._bg_ref_at >= _BACKGROUND_EVERY:
                self._bg_ref = np.ascontiguousarray(self._mog.getBackgroundImage()[::2, ::2])
                self._bg_ref_at = self._frames
            return self._bg_ref
        return self._ref

    def blob_of(self, xy: npt.NDArray[np.float32]) -> npt.NDArray[np.int32]:
        """(N,) int32: index into :attr:`blobs` of the blob under each point (N, 2), -1 none."""
        if not self.blobs or xy.shape[0] == 0:
            return np.full(xy.shape[0], -1, np.int32)
        h, w = self.labels.shape
        c = np.clip((xy[:, 0] / self.factor).astype(np.int32), 0, w - 1)
        r = np.clip((xy[:, 1] / self.factor).astype(np.int32), 0, h - 1)
        out: npt.NDArray[np.int32] = self._remap[self.labels[r, c]] - 1
        return out
