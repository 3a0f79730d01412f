"""Baseline detectors (see the package docstring). Tuned values are the defaults; the
tuning runs are in ``docs/results.md``."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from tracker import Box, FrameResult, GlobalMotion, PointSet, Track, Tracker, TrackerConfig, as_gray


def _detections(index: int, w: int, h: int, boxes: list[Box]) -> FrameResult:
    tracks = tuple(
        Track(id=-1, box=b, state="moving", estimator_frames_left=0, n_points=0, age=0)
        for b in boxes
    )
    return FrameResult(index, w, h, tracks, PointSet.empty(), GlobalMotion.identity(), ())


def _components(
    mask: npt.NDArray[np.uint8], min_area_fraction: float, scale: float = 1.0
) -> list[Box]:
    """Bounding boxes of the connected components of ``mask`` larger than
    ``min_area_fraction`` of the image, scaled by ``scale``."""
    n, _labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    min_area = min_area_fraction * mask.shape[0] * mask.shape[1]
    out: list[Box] = []
    for i in range(1, n):
        x, y, bw, bh, area = (int(v) for v in stats[i])
        if area >= min_area:
            out.append((x * scale, y * scale, (x + bw) * scale, (y + bh) * scale))
    return out


class LKBaseline(Tracker):
    """Plain LK: moving iff the frame-to-frame displacement >= ``threshold_px``."""

    def __init__(self, threshold_px: float = 1.0, config: TrackerConfig | None = None) -> None:
        base = config or TrackerConfig()
        super().__init__(
            base.replace(window_frames=1, estimation_frames=0, distance_threshold_px=threshold_px)
        )


@dataclass
class FarnebackBaseline:
    """Dense Farneback flow; pixels with magnitude >= ``threshold_px`` per frame are moving.

    ``winsize`` is the averaging window the paper tuned (3-30)."""

    threshold_px: float = 1.0
    winsize: int = 15
    min_area_fraction: float = 0.0005

    def __post_init__(self) -> None:
        self._prev: npt.NDArray[np.uint8] | None = None
        self._index = -1

    def reset(self) -> None:
        self._prev = None
        self._index = -1

    def step(self, frame: npt.NDArray[np.uint8]) -> FrameResult:
        gray = as_gray(frame)
        self._index += 1
        h, w = gray.shape
        if self._prev is None or self._prev.shape != gray.shape:
            self._prev = gray
            return _detections(self._index, w, h, [])
        flow = cv2.calcOpticalFlowFarneback(
            self._prev, gray, None, 0.5, 3, self.winsize, 3, 5, 1.2, 0
        )
        self._prev = gray
        mag = np.sqrt((flow * flow).sum(axis=2))
        mask = (mag >= self.threshold_px).astype(np.uint8)
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        return _detections(self._index, w, h, _components(mask, self.min_area_fraction))


@dataclass
class MOG2Baseline:
    """Plain background subtraction: MOG2 (shadows removed), an optional opening, a closing
    with an elliptic kernel of ``close_fraction`` of the frame height, connected components
    of at least ``min_area_fraction`` of the frame. Sizes are fractions of the frame so that
    one setting serves every camera; the defaults were chosen on every clip at once
    (``docs/results.md``, baseline tuning)."""

    history: int = 500
    var_threshold: float = 16.0
    open_px: int = 0
    close_fraction: float = 0.01
    min_area_fraction: float = 0.002

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._mog = cv2.createBackgroundSubtractorMOG2(self.history, self.var_threshold, True)
        self._index = -1

    def step(self, frame: npt.NDArray[np.uint8]) -> FrameResult:
        gray = as_gray(frame)
        self._index += 1
        h, w = gray.shape
        fg = self._mog.apply(gray)
        mask = (fg == 255).astype(np.uint8)  # 127 = shadow
        if self.open_px > 1:
            kernel = np.ones((self.open_px, self.open_px), np.uint8)
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
        k = max(3, int(round(self.close_fraction * h)) | 1)
        ellipse = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, ellipse)
        boxes = _components(mask, self.min_area_fraction) if self._index > 0 else []
        return _detections(self._index, w, h, boxes)


class _ImageDetector:
    """Shared frame handling of the two pedestrian classifiers: validation, frame index,
    optional upscaling, and ``(x, y, w, h)`` rectangles back to boxes in frame pixels."""

    upscale: float = 1.0
    _index: int = -1

    def reset(self) -> None:
        self._index = -1

    def _rects(self, img: npt.NDArray[np.uint8]) -> npt.NDArray[np.int32]:
        raise NotImplementedError

    def step(self, frame: npt.NDArray[np.uint8]) -> FrameResult:
        gray = as_gray(frame)
        self._index += 1
        h, w = gray.shape
        img = gray
        if self.upscale != 1.0:
            img = cv2.resize(gray, None, fx=self.upscale, fy=self.upscale)
        k = 1.0 / self.upscale
        boxes = [
            (float(x * k), float(y * k), float((x + bw) * k), float((y + bh) * k))
            for x, y, bw, bh in np.asarray(self._rects(img)).reshape(-1, 4)
        ]
        return _detections(self._index, w, h, boxes)


@dataclass
class HOGBaseline(_ImageDetector):
    """OpenCV's HOG people detector (``HOGDescriptor.getDefaultPeopleDetector``, 64x128
    window); ``upscale`` > 1 lets it find people smaller than the window."""

    hit_threshold: float = 0.0
    win_stride: int = 8
    scale: float = 1.05
    upscale: float = 1.0

    def __post_init__(self) -> None:
        self._hog = cv2.HOGDescriptor()
        self._hog.setSVMDetector(cv2.HOGDescriptor.getDefaultPeopleDetector())
        self._index = -1

    def _rects(self, img: npt.NDArray[np.uint8]) -> npt.NDArray[np.int32]:
        rects, _weights = self._hog.detectMultiScale(
            img,
            hitThreshold=self.hit_threshold,
            winStride=(self.win_stride, self.win_stride),
            scale=self.scale,
        )
        return np.asarray(rects, np.int32)


@dataclass
class HaarBaseline(_ImageDetector):
    """OpenCV's full-body Haar cascade (``haarcascade_fullbody.xml``)."""

    scale_factor: float = 1.1
    min_neighbors: int = 3
    min_height_fraction: float = 0.07  # smallest person searched for, as a fraction of H
    upscale: float = 1.0

    def __post_init__(self) -> None:
        path = str(getattr(cv2, "data").haarcascades) + "haarcascade_fullbody.xml"  # noqa: B009
        self._cascade = cv2.CascadeClassifier(path)
        if self._cascade.empty():
            raise RuntimeError(f"cannot load the Haar cascade {path}")
        self._index = -1

    def _rects(self, img: npt.NDArray[np.uint8]) -> npt.NDArray[np.int32]:
        mh = max(28, int(self.min_height_fraction * img.shape[0]))
        rects = self._cascade.detectMultiScale(
            img,
            scaleFactor=self.scale_factor,
            minNeighbors=self.min_neighbors,
            minSize=(mh // 2, mh),
        )
        return np.asarray(rects, np.int32)
