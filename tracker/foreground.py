"""Foreground blobs: where the moving objects are, and how big.

Sparse corners say *that* something moves and where; on a person there are often only one
or two of them, so they cannot say how big it is. A background model can. This module keeps
one on the frame reduced to about ``work_width`` pixels (INTER_AREA, which also averages
sensor noise away) and returns the connected components of the foreground.

The model (:class:`SigmaDelta`) is the sigma-delta background estimator of Manzanera &
Richefeu ("A new motion detection algorithm based on Sigma-Delta background estimation",
Pattern Recognition Letters 28, 2007): per pixel, a background value and a spread that move
by one gray level per frame towards the image (the spread towards N times the absolute
difference), all in 8-bit integers, so it costs about a seventh of OpenCV's MOG2 at
384x288 (0.20 vs 1.46 ms, ``docs/tracker.md``). On top of it, the behaviour a Gaussian
mixture gives for free: the background follows only pixels that match it (a passing person
leaves no trail), a pixel that stays foreground and still, without a break, long enough
joins the background (a parked object, a lighting drift), and the background it covered is
remembered so that it comes back at once when the object leaves. Pixels darker than the
background but not below half of it are dropped (MOG2's shadow rule for one channel), and
so are isolated pixels (impulse noise).

A vertical closing then joins the pieces an upright person often falls into (head, torso
and legs contrast differently with the background); measured on PETS09 with MOG2's masks
and a kernel of 1.7 % of the height, it lifted the IoU-0.5 F of the bare blobs from 0.62 to
0.74 (``docs/tracker.md``).

Camera shake: each reduced frame is shifted back into the background model's coordinates
before it is compared (whole working pixels, chosen around the camera motion fitted on the
tracked points by how well the frame then matches the background image), and the mask is
shifted forward again, so a vibrating camera does not paint edges into the mask. When the
offset grows beyond ``max_drift_fraction`` of the width (a camera that pans), the model
restarts from the current frame.

Global gain (``gain_compensation``): a light that flickers or a camera's automatic exposure
scales every pixel by a few per cent at once, which on a bright or textured scene turns
most of the frame into foreground, in pieces too small and scattered for the flood guard.
Each aligned frame's gain against the background image is measured on a sparse grid of
pixels (the median of their ratios, then the median again of those within a few per cent
of it, so that objects in view do not pull it) and divided out before the comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from .config import TrackerConfig
from .types import Box

# The settings of the model are ``foreground_*`` in TrackerConfig; these are how it is
# computed. The background image is the alignment reference once the model has seen this
# many frames; it is fetched again every so many frames (it costs more than a frame update).
_BACKGROUND_AFTER = 10
_BACKGROUND_EVERY = 16
# Spread = N x |image - background| on average (Manzanera & Richefeu use N = 2 to 4; a
# power of two: the product is N / 2 doublings).
_SPREAD_N = 4
# How long the background an absorbed object covered is remembered, frames (the 8-bit
# countdown starts at 255).
_COVERED_FRAMES = 255
_ISOLATED = np.array([[1], [0], [1]], np.uint8)  # a pixel's vertical neighbours
# Global gain: measured on every this many working pixels each way (its cost).
_GAIN_GRID = 8


def _cells(
    box: Box, f: float, origin: tuple[int, int], shape: tuple[int, ...]
) -> tuple[int, int, int, int]:
    """The columns and rows ``(c1, r1, c2, r2)`` (end exclusive) of an image of ``shape``
    whose top-left pixel is working pixel ``origin`` that cover ``box`` (frame pixels, ``f``
    of them per working pixel), clamped into the image."""
    h, w = shape[:2]
    ox, oy = origin
    c1 = min(max(int(box[0] // f) - ox, 0), w)
    r1 = min(max(int(box[1] // f) - oy, 0), h)
    c2 = min(max(int(-(-box[2] // f)) - ox, c1), w)
    r2 = min(max(int(-(-box[3] // f)) - oy, r1), h)
    return c1, r1, c2, r2


def _close_vertically(
    mask: npt.NDArray[np.uint8], rect: tuple[int, int, int, int], k: int
) -> tuple[npt.NDArray[np.uint8], tuple[int, int]]:
    """The closing of ``mask`` by a k x 1 (vertical) kernel, computed on the part of it
    that can hold foreground: ``rect`` (x, y, w, h), the bounding rectangle of its nonzero
    pixels. Returns that part and its top-left corner; the closing is zero elsewhere.

    The crop is extended by k // 2 rows each way (what the dilation reaches), the extra
    rows dropped again unless they reach the image border: a closing is zero outside the
    rectangle except where it runs into the top or bottom border (erosion treats the
    outside as foreground), and inside it needs only the rows the kernel reaches.
    """
    x, y, w, h = rect
    r = k // 2
    top, bottom = max(y - r, 0), min(y + h + r, mask.shape[0])
    closed: npt.NDArray[np.uint8] = cv2.morphologyEx(
        mask[top:bottom, x : x + w], cv2.MORPH_CLOSE, np.ones((k, 1), np.uint8)
    )
    first = top if top == 0 else y
    last = bottom if bottom == mask.shape[0] else y + h
    return closed[first - top : last - top], (x, first)


class SigmaDelta:
    """Sigma-delta background model of 8-bit frames (see the module docstring).

    Parameters
    ----------
    first : the first frame; it is the initial background.
    mature : start as if ``history`` frames had been seen (slow absorption from the start;
        used when the background is known, after a lighting change).
    """

    def __init__(
        self,
        first: npt.NDArray[np.uint8],
        mature: bool = False,
        shadow_ratio: float = 0.5,
        config: TrackerConfig | None = None,
    ) -> None:
        c = config or TrackerConfig()
        self.history = c.foreground_history_frames
        self.absorb_fraction = c.foreground_absorb_fraction
        self.mean = first.copy()
        # Shadow rule: a pixel darker than the background but not below this fraction of
        # it is not foreground. With k = round(256 x ratio), the pixel is below the fraction
        # when 256 x image < k x background, i.e. image < ceil(k x background / 256): a
        # lookup table of that bound per background value (exact, and as cheap as the
        # 8-bit add it replaced for 0.5).
        k = int(round(shadow_ratio * 256))
        self._shadow_lut = np.array([-(-k * v // 256) for v in range(256)], np.uint8)
        self.spread = np.full(first.shape, 2 * c.foreground_spread_min, np.uint8)
        self._count = np.zeros(first.shape, np.uint8)  # consecutive frames fg and still
        self._covered = first.copy()  # the background an absorbed object hid
        self._covered_left = np.zeros(first.shape, np.uint8)  # frames it is remembered
        self._absorbed_at = -_COVERED_FRAMES  # frame of the last absorption
        self._prev = first.copy()
        self.frames = self.history if mature else 1
        # Constant images and scratch buffers: every operation below writes into one of
        # them (dst=), because allocating a fresh frame-sized array per operation made
        # the update twice as slow (``benchmarks/tracker_stages.py``).
        self._one = np.ones(first.shape, np.uint8)
        self._lo = np.full(first.shape, c.foreground_spread_min, np.uint8)
        self._hi = np.full(first.shape, c.foreground_spread_max, np.uint8)
        self._up = np.empty(first.shape, np.uint8)
        self._t = tuple(np.empty(first.shape, np.uint8) for _ in range(4))

    def apply(self, img: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
        """Add a frame of the model's size; returns its foreground mask (0 / 255, a new
        array)."""
        self.frames += 1
        m, v, one, up = self.mean, self.spread, self._one, self._up
        a, b, c, d = self._t
        fg: npt.NDArray[np.uint8] = np.empty(img.shape, np.uint8)
        cv2.compare(cv2.absdiff(img, m, dst=a), v, cv2.CMP_GT, dst=fg)
        bg1 = cv2.subtract(one, fg, dst=b)  # 1 where the image matches the background
        cv2.compare(img, m, cv2.CMP_GT, dst=up)
        # The background steps by one towards the image where it matches (selective
        # update): m <- max(min(img, m + bg1), m - bg1), which leaves m alone elsewhere.
        cv2.min(img, cv2.add(m, bg1, dst=a), dst=a)
        cv2.max(a, cv2.subtract(m, bg1, dst=c), dst=m)
        # The spread steps by one towards N x |image - background|, bounded:
        # v <- max(min(target, v + 1), v - 1) with the target clamped into the bounds, so
        # v (which starts inside them) never leaves them.
        target = cv2.absdiff(img, m, dst=a)
        for _ in range(_SPREAD_N.bit_length() - 1):
            cv2.add(target, target, dst=target)
        cv2.min(cv2.max(target, self._lo, dst=target), self._hi, dst=target)
        cv2.min(target, cv2.add(v, one, dst=c), dst=c)
        cv2.max(c, cv2.subtract(v, one, dst=d), dst=v)
        # Foreground that is still (unchanged since the last frame) counts towards absorption;
        # a change restarts the count, so a person walking slowly, whose uniform clothing
        # looks still from one frame to the next most of the time, is not absorbed piece by
        # piece on a fast camera (MOT17-09 at 30 fps: IoU-0.5 F 0.511 -> 0.542).
        still = cv2.compare(cv2.absdiff(img, self._prev, dst=b), v, cv2.CMP_LE, dst=b)
        np.copyto(self._prev, img)
        fg_still = cv2.bitwise_and(fg, still, dst=c)
        cv2.add(self._count, cv2.bitwise_and(fg_still, one, dst=d), dst=self._count)
        cv2.bitwise_and(self._count, fg_still, dst=self._count)
        if self.frames - self._absorbed_at <= _COVERED_FRAMES:
            # The remembered background is back (the object left): restore it at once.
            cv2.subtract(self._covered_left, one, dst=self._covered_left)
            seen = cv2.compare(cv2.absdiff(img, self._covered, dst=d), v, cv2.CMP_LE, dst=d)
            back = cv2.bitwise_and(fg_still, seen, dst=c)
            left = cv2.compare(self._covered_left, 0, cv2.CMP_GT, dst=d)
            cv2.bitwise_and(back, left, dst=back)
            if cv2.countNonZero(back):
                cv2.copyTo(self._covered, back, m)
                not_back = cv2.bitwise_not(back, dst=d)
                cv2.bitwise_and(self._covered_left, not_back, dst=self._covered_left)
                cv2.bitwise_and(self._count, not_back, dst=self._count)
                cv2.bitwise_and(fg, not_back, dst=fg)
        limit = max(2, round(self.absorb_fraction * min(2 * self.frames, self.history)))
        done = cv2.compare(self._count, limit, cv2.CMP_GE, dst=c)
        if cv2.countNonZero(done):
            cv2.copyTo(m, done, self._covered)
            cv2.bitwise_or(self._covered_left, done, dst=self._covered_left)  # 255 frames
            self._absorbed_at = self.frames
            cv2.copyTo(img, done, m)
            cv2.bitwise_and(self._count, cv2.bitwise_not(done, dst=d), dst=self._count)
        # Shadow rule: darker than the background but not below shadow_ratio of it is not an
        # object (0.5: MOG2's default tau).
        bound = cv2.LUT(m, self._shadow_lut, dst=d)
        dark = cv2.compare(img, bound, cv2.CMP_LT, dst=d)
        cv2.bitwise_and(fg, cv2.bitwise_or(up, dark, dst=d), dst=fg)
        # Isolated pixels (impulse noise) are dropped: a pixel needs a vertical neighbour.
        cv2.bitwise_and(fg, cv2.dilate(fg, _ISOLATED, dst=d), dst=fg)
        return fg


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
    finer : the frames given are this many times finer than the frame the tracker
        processes, whose pixels the blobs, masks and camera motion are in (the tracker
        sets it at its first frame, :func:`tracker.pipeline.foreground_factor`); they are
        then used as given.
    close_fraction : height of the vertical closing, as a fraction of the working height.
    shadow_ratio : a pixel darker than the background down to this fraction of it is a
        shadow, not foreground (:class:`SigmaDelta`; 1: no shadow rule, every darker pixel
        stays foreground; 0: every darker pixel is a shadow).
    gain_compensation : divide the frame's global gain against the background out before
        the comparison (the module docstring).
    config : the rest of the model's settings, ``foreground_*`` (their defaults where None).
    """

    def __init__(
        self,
        work_width: int = 384,
        close_fraction: float = 0.035,
        shadow_ratio: float = 0.5,
        gain_compensation: bool = True,
        config: TrackerConfig | None = None,
    ) -> None:
        self.cfg = config or TrackerConfig()
        self.work_width = work_width
        self.shadow_ratio = shadow_ratio
        self.gain_compensation = gain_compensation
        self.close_fraction = close_fraction
        self.finer = 1
        self.reset()

    def reset(self) -> None:
        self._model: SigmaDelta | None = None
        self._frames = 0
        self.flooded = False  # most of the last frame was foreground (a lighting change)
        # Where the current frame sits relative to the background model, whole working
        # pixels (current = background shifted by it), and the last aligned frame.
        self._offset = (0, 0)
        self._ref: npt.NDArray[np.uint8] | None = None
        self._last: npt.NDArray[np.uint8] | None = None  # the last frame, aligned
        self._bg_ref: npt.NDArray[np.uint8] | None = None
        self._bg_ref_at = 0
        self.factor: float = 1.0  # processed pixels per working pixel
        # Connected-component labels (16- or 32-bit) of the part of the mask that holds
        # foreground, whose top-left corner in working pixels is ``_origin``, and per label
        # its index in :attr:`blobs` plus one (0: background or a blob too small to keep).
        self.labels: npt.NDArray[np.integer[Any]] = np.zeros((0, 0), np.int32)
        self._origin = (0, 0)
        self._remap = np.zeros(1, np.int32)
        self._kept = np.zeros(1, np.uint8)  # per label: 1 where it is a kept blob's
        self.blobs: list[Blob] = []

    def relight(self, gray: npt.NDArray[np.uint8]) -> None:
        """A sudden lighting change: restart the model from its own background image,
        brightened or darkened by the median change (a global offset), so that objects in
        view stay foreground instead of being learnt into the new background."""
        if self._frames < _BACKGROUND_AFTER:
            self.reset()
            return
        small, _ = self._reduce(gray)
        if self._model is None or self._model.mean.shape != small.shape:
            self.reset()
            return
        bg = self._model.mean
        aligned = self._shift(small, self._offset, inverse=True)
        delta = float(np.median(aligned.astype(np.int16) - bg.astype(np.int16)))
        corrected = np.clip(bg.astype(np.float32) + delta, 0, 255).astype(np.uint8)
        offset = self._offset
        self.reset()
        self._offset = offset
        # A mature model: a young one absorbs still pixels fast, as after any start, and
        # the objects in view would fade into the background. It has one already.
        self._model = SigmaDelta(
            corrected, mature=True, shadow_ratio=self.shadow_ratio, config=self.cfg
        )
        self._frames = 1

    def _reduce(self, gray: npt.NDArray[np.uint8]) -> tuple[npt.NDArray[np.uint8], int]:
        """The frame at working resolution, and the integer reduction factor."""
        h, w = gray.shape
        f = max(1, int(round(w / self.work_width))) if self.finer == 1 else 1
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

    def _ungained(
        self, img: npt.NDArray[np.uint8], background: npt.NDArray[np.uint8]
    ) -> npt.NDArray[np.uint8]:
        """``img`` with its global gain against ``background`` divided out (the module
        docstring); ``img`` itself where there is none to speak of."""
        if not self.gain_compensation:
            return img
        g = _GAIN_GRID
        ref = background[g // 2 :: g, g // 2 :: g].astype(np.float32)
        now = img[g // 2 :: g, g // 2 :: g].astype(np.float32)
        c = self.cfg
        lit = ref >= c.foreground_gain_dark
        if np.count_nonzero(lit) < 16:
            return img
        ratio = now[lit] / ref[lit]
        gain = float(np.median(ratio))
        near = ratio[np.abs(ratio - gain) <= c.foreground_gain_trim * gain]
        if len(near):
            gain = float(np.median(near))
        if abs(gain - 1.0) < c.foreground_gain_min or not (
            c.foreground_gain_min_ratio <= gain <= c.foreground_gain_max_ratio
        ):
            return img
        out: npt.NDArray[np.uint8] = cv2.convertScaleAbs(img, alpha=1.0 / gain)
        return out

    @property
    def ready(self) -> bool:
        """False until the model has seen a frame before the current one."""
        return self._frames > 1

    def update(self, gray: npt.NDArray[np.uint8], camera: npt.NDArray[np.float64] | None) -> None:
        """Add a frame; ``camera`` is the previous->current 2x3 motion (None: identity)."""
        small, reduced = self._reduce(gray)
        f = reduced / self.finer
        self._align(small, camera, f)  # may restart the model
        self.factor = f
        aligned = self._shift(small, self._offset, inverse=True)
        self._ref = aligned[::2, ::2]
        if self._model is None:
            self._last = aligned
            self._model = SigmaDelta(aligned, shadow_ratio=self.shadow_ratio, config=self.cfg)
            mask = np.zeros(aligned.shape, np.uint8)
        else:
            # Under the background's light: also the frame the stay rule's patches come from.
            self._last = self._ungained(aligned, self._model.mean)
            mask = self._model.apply(self._last)
        self._frames += 1
        self.flooded = (
            self.ready and cv2.countNonZero(mask) > self.cfg.foreground_flood_fraction * mask.size
        )
        # An upright person's head, torso and legs contrast differently with the background
        # and often come out as separate pieces one above the other: a vertical closing
        # joins them (1 px wide, so people side by side stay apart).
        k = max(3, int(round(small.shape[0] * self.close_fraction)) | 1)
        self.blobs = []
        x0, y0, cw, ch = cv2.boundingRect(mask)
        if self._frames <= 1 or cw == 0 or ch == 0:
            self.labels, self._origin = np.zeros((1, 1), np.int32), (0, 0)
            return
        crop, (x0, y0) = _close_vertically(mask, (x0, y0, cw, ch), k)
        # Back into the current frame's coordinates (the mask is the background model's),
        # the part shifted out of the frame dropped.
        h, w = small.shape
        x0, y0 = x0 + self._offset[0], y0 + self._offset[1]
        cut_x, cut_y = max(-x0, 0), max(-y0, 0)
        crop = crop[cut_y : max(h - y0, 0), cut_x : max(w - x0, 0)]
        x0, y0 = x0 + cut_x, y0 + cut_y
        bx, by, cw, ch = cv2.boundingRect(crop) if crop.size else (0, 0, 0, 0)
        if cw == 0 or ch == 0:
            self.labels, self._origin = np.zeros((1, 1), np.int32), (0, 0)
            return
        crop, x0, y0 = crop[by : by + ch, bx : bx + cw], x0 + bx, y0 + by
        # Components of the part of the mask that holds foreground only (people cover a
        # fraction of the frame; the labelling costs per pixel), 16-bit labels where they
        # cannot overflow (2-3x faster than 32-bit at 384x288).
        # Even origin: the labelling scans 2x2 blocks, and aligned blocks number the
        # components in the same order as on the whole mask.
        if x0 % 2 or y0 % 2:
            padded = np.zeros((ch + y0 % 2, cw + x0 % 2), np.uint8)
            padded[y0 % 2 :, x0 % 2 :] = crop
            crop, x0, y0 = padded, x0 - x0 % 2, y0 - y0 % 2
        self._origin = (x0, y0)
        ltype = cv2.CV_16U if crop.size < 4 * 65535 else cv2.CV_32S
        n, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
            crop, 8, ltype, cv2.CCL_DEFAULT
        )
        min_area = self.cfg.foreground_min_blob_fraction * small.shape[0] * small.shape[1]
        keep = np.flatnonzero(stats[1:, 4] >= min_area) + 1
        self._remap = np.zeros(n, np.int32)
        self._remap[keep] = np.arange(1, keep.size + 1, dtype=np.int32)
        self._kept = (self._remap > 0).astype(np.uint8)
        self.labels = labels
        scale = np.array([f, f, f, f, f * f])
        for x, y, bw, bh, area in (stats[keep] * scale).tolist():
            x, y = x + x0 * f, y + y0 * f
            self.blobs.append(Blob((float(x), float(y), float(x + bw), float(y + bh)), float(area)))

    def _align(
        self, small: npt.NDArray[np.uint8], camera: npt.NDArray[np.float64] | None, f: float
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
            if np.hypot(*shift) < self.cfg.foreground_still_px and self._offset == (0, 0):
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
        if reach > self.cfg.foreground_max_drift_fraction * w:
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
                assert self._model is not None
                self._bg_ref = np.ascontiguousarray(self._model.mean[::2, ::2])
                self._bg_ref_at = self._frames
            return self._bg_ref
        return self._ref

    def mask_of(
        self, indices: list[int], box: Box
    ) -> tuple[npt.NDArray[np.uint8], tuple[float, float], float]:
        """The 0/1 mask of the blobs ``indices`` (into :attr:`blobs`) inside ``box`` (frame
        pixels), at working resolution; the frame position of its top-left pixel; and the
        frame pixels per mask pixel."""
        f, (ox, oy) = self.factor, self._origin
        c1, r1, c2, r2 = _cells(box, f, self._origin, self.labels.shape)
        blob = self._remap[self.labels[r1:r2, c1:c2]]
        wanted = np.zeros(len(self.blobs) + 1, np.uint8)
        wanted[np.asarray(indices, np.intp) + 1] = 1
        mask: npt.NDArray[np.uint8] = wanted[blob]
        return mask, (float((c1 + ox) * f), float((r1 + oy) * f)), f

    def centre_column(self, box: Box) -> float | None:
        """The column, frame pixels, at the mean of the frame's blobs' pixels inside
        ``box`` (frame pixels); None where there are none."""
        f, ox = self.factor, self._origin[0]
        c1, r1, c2, r2 = _cells(box, f, self._origin, self.labels.shape)
        if c2 <= c1 or r2 <= r1:
            return None
        kept = self._kept[self.labels[r1:r2, c1:c2]]
        total = cv2.countNonZero(kept)
        if total <= 0:
            return None
        cols = kept.sum(axis=0, dtype=np.intp)
        return float((c1 + ox) * f) + f * float(np.dot(np.arange(c2 - c1) + 0.5, cols)) / total

    def patches(self, box: Box) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]] | None:
        """The last frame's and the background model's pixels inside ``box`` (frame
        pixels), at working resolution, both in the background's coordinates (None: no
        model yet, or the box is outside it)."""
        if self._model is None or self._last is None:
            return None
        c1, r1, c2, r2 = _cells(box, self.factor, self._offset, self._last.shape)
        if c2 <= c1 or r2 <= r1:
            return None
        return self._last[r1:r2, c1:c2], self._model.mean[r1:r2, c1:c2]

    def blob_of(self, xy: npt.NDArray[np.float32]) -> npt.NDArray[np.int32]:
        """(N,) int32: index into :attr:`blobs` of the blob under each point (N, 2), -1 none."""
        if not self.blobs or xy.shape[0] == 0:
            return np.full(xy.shape[0], -1, np.int32)
        h, w = self.labels.shape
        cr = (xy if self.factor == 1 else xy / self.factor).astype(np.int32)
        c = cr[:, 0] - self._origin[0]
        r = cr[:, 1] - self._origin[1]
        inside = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        out = np.full(xy.shape[0], -1, np.int32)
        out[inside] = self._remap[self.labels[r[inside], c[inside]]] - 1
        return out
