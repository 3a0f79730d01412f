"""Nuisance motion for the synthetic scenes: what moves in a picture without being an object.

Every outdoor camera sees some of these, and each is a classic source of false alarms for
motion detectors (Frigate, motionEye and ZoneMinder users report trees, rain, insects under
IR and clouds as theirs): foliage swaying in the wind, rippling water, rain and snow, a flag,
flickering light, the switch of a camera to infrared at dusk, a car's headlights sweeping
the scene, a cloud's shadow, an insect close to the lens. Each layer is drawn in place onto
a frame as a pure function of the frame index, so a scene stays deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import cv2
import numpy as np
import numpy.typing as npt

from .types import Box

NuisanceKind = Literal[
    "branches",
    "water",
    "rain",
    "snow",
    "flag",
    "flicker",
    "ir_switch",
    "headlight",
    "cloud",
    "insect",
]
NUISANCE_KINDS: tuple[str, ...] = get_args(NuisanceKind)
# Drawn before the objects (part of the background: an object passes in front of them);
# the rest is drawn over everything (a tree in the foreground, weather, light, the lens).
_BEHIND = ("water", "flag")


@dataclass(frozen=True)
class Nuisance:
    """One layer of nuisance motion.

    Attributes
    ----------
    kind : what it is (:data:`NUISANCE_KINDS`).
    region : ``(x1, y1, x2, y2)``, pixels: where it is (the crown of a tree, the water, the
        flag; the frame for weather and light).
    amplitude_px : how far it moves (branches, water, flag: the sway; the insect's size).
    freq_hz : how fast (sway, ripple, flicker).
    start, frames : the frames it is there (light sweeps, clouds, insects, the IR switch;
        frames 0 = to the end).
    fps : the scene's frame rate, for ``freq_hz``.
    seed : its randomness.
    """

    kind: NuisanceKind
    region: Box
    amplitude_px: float = 6.0
    freq_hz: float = 0.5
    start: int = 0
    frames: int = 0
    fps: float = 25.0
    seed: int = 0
    _cache: dict[str, npt.NDArray[np.float32]] = field(
        default_factory=dict, compare=False, repr=False
    )

    def __post_init__(self) -> None:
        if self.kind not in NUISANCE_KINDS:
            raise ValueError(f"Nuisance.kind: expected one of {NUISANCE_KINDS}, got {self.kind!r}")

    @property
    def behind(self) -> bool:
        """Whether objects pass in front of it."""
        return self.kind in _BEHIND

    def active(self, index: int) -> bool:
        return index >= self.start and (self.frames == 0 or index < self.start + self.frames)

    def draw(self, img: npt.NDArray[np.uint8], index: int, scene_frames: int) -> None:
        """Draw the layer onto ``img`` (H, W) uint8, frame ``index``, in place."""
        if not self.active(index):
            return
        t = index / self.fps
        x1, y1, x2, y2 = (int(round(v)) for v in self.region)
        x1, y1 = max(x1, 0), max(y1, 0)
        x2, y2 = min(x2, img.shape[1]), min(y2, img.shape[0])
        if x2 - x1 < 2 or y2 - y1 < 2:
            return
        roi = img[y1:y2, x1:x2]
        getattr(self, "_" + self.kind)(roi, index, t)

    # -- the kinds -------------------------------------------------------------------------

    def _noise(self, name: str, h: int, w: int, sigma: float) -> npt.NDArray[np.float32]:
        """Smooth noise in [0, 1], (h, w), cached."""
        key = f"{name}{h}x{w}"
        if key not in self._cache:
            rng = np.random.default_rng((self.seed, len(name), h, w))
            n = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), sigma)
            n = (n - n.min()) / max(float(n.max() - n.min()), 1e-6)
            self._cache[key] = n.astype(np.float32)
        return self._cache[key]

    def _grid(self, h: int, w: int) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        xs, ys = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
        return xs, ys

    def _branches(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """A crown of leaves in front of the scene: dark textured clusters with gaps, each
        part swaying with its own phase (the wind reaches branches at different times)."""
        h, w = roi.shape
        leaves = self._noise("leaves", h, w, 2.5)
        alpha = np.clip((leaves - 0.45) * 6.0, 0.0, 1.0)  # clusters with holes
        tex = 40.0 + 70.0 * self._noise("bark", h, w, 0.8)
        phase = 2 * np.pi * self._noise("phase", h, w, max(h, w) / 6)
        xs, ys = self._grid(h, w)
        wt = 2 * np.pi * self.freq_hz * t
        a = self.amplitude_px * (0.6 + 0.4 * ys / max(h - 1, 1))  # tips sway more
        mx = (xs - a * np.sin(wt + phase)).astype(np.float32)
        my = (ys - 0.35 * a * np.sin(0.7 * wt + 2 * phase)).astype(np.float32)
        al = cv2.remap(alpha.astype(np.float32), mx, my, cv2.INTER_LINEAR)
        tx = cv2.remap(tex.astype(np.float32), mx, my, cv2.INTER_LINEAR)
        roi[:] = np.clip(al * tx + (1 - al) * roi, 0, 255).astype(np.uint8)

    def _water(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """Ripples: the surface's texture displaced by travelling waves, with glints."""
        h, w = roi.shape
        base = 90.0 + 40.0 * self._noise("water", h, w, 1.5)
        xs, ys = self._grid(h, w)
        wt = 2 * np.pi * self.freq_hz * t
        a = self.amplitude_px
        mx = (xs + a * np.sin(ys / 3.0 - wt)).astype(np.float32)
        my = (ys + 0.5 * a * np.sin(xs / 7.0 + 1.3 * wt)).astype(np.float32)
        out = cv2.remap(base.astype(np.float32), mx, my, cv2.INTER_LINEAR, cv2.BORDER_REFLECT)
        glint = np.sin(xs / 5.0 + ys / 2.0 - 2.1 * wt) > 0.93
        out = np.where(glint, out + 70.0, out)
        roi[:] = np.clip(out, 0, 255).astype(np.uint8)

    def _rain(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """Streaks, new every frame, slanted, brighter than the scene."""
        h, w = roi.shape
        rng = np.random.default_rng((self.seed, index, 1))
        n = int(w * h / 900)
        x = rng.integers(0, w, n)
        y = rng.integers(0, h, n)
        length = rng.integers(6, 16, n)
        layer = np.zeros_like(roi)
        for xi, yi, li in zip(x.tolist(), y.tolist(), length.tolist(), strict=True):
            cv2.line(layer, (xi, yi), (xi + li // 4, yi + li), 60, 1)
        cv2.add(roi, layer, dst=roi)

    def _snow(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """Flakes falling slowly and drifting."""
        h, w = roi.shape
        rng = np.random.default_rng((self.seed, 2))
        n = int(w * h / 500)
        x0, y0 = rng.random(n) * w, rng.random(n) * h
        speed, phase = 20 + 40 * rng.random(n), 2 * np.pi * rng.random(n)
        x = (x0 + 6 * np.sin(0.8 * t + phase)) % w
        y = (y0 + speed * t) % h
        for xi, yi in zip(x.astype(int).tolist(), y.astype(int).tolist(), strict=True):
            cv2.circle(roi, (xi, yi), 1, 235, -1)

    def _flag(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """A cloth fixed at its left edge, a wave running along it."""
        h, w = roi.shape
        cloth = 60.0 + 140.0 * (self._noise("stripes", h, w, 1.0) > 0.5)
        xs, ys = self._grid(h, w)
        wt = 2 * np.pi * self.freq_hz * t
        dy = self.amplitude_px * (xs / max(w - 1, 1)) * np.sin(xs / 6.0 - wt)
        out = cv2.remap(
            cloth.astype(np.float32), xs, (ys - dy).astype(np.float32), cv2.INTER_LINEAR
        )
        shade = 1.0 + 0.25 * np.cos(xs / 6.0 - wt)
        roi[:] = np.clip(out * shade, 0, 255).astype(np.uint8)

    def _flicker(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """Light that pulses (a failing tube, mains flicker beating with the frame rate)."""
        rng = np.random.default_rng((self.seed, index, 3))
        gain = 1.0 + 0.08 * np.sin(2 * np.pi * self.freq_hz * t) + 0.03 * rng.standard_normal()
        roi[:] = np.clip(roi.astype(np.float32) * gain, 0, 255).astype(np.uint8)

    def _ir_switch(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """From ``start`` on, the infrared picture: flatter and brighter, at once."""
        roi[:] = np.clip(0.55 * roi.astype(np.float32) + 85.0, 0, 255).astype(np.uint8)

    def _sweep(self, index: int) -> float:
        """0 -> 1 over the layer's frames."""
        n = self.frames or 1
        return min(max((index - self.start) / n, 0.0), 1.0)

    def _headlight(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """A bright cone that sweeps across the scene."""
        h, w = roi.shape
        xs, ys = self._grid(h, w)
        cx, cy = -0.2 * w + 1.4 * w * self._sweep(index), 0.7 * h
        r2 = ((xs - cx) / (0.25 * w)) ** 2 + ((ys - cy) / (0.35 * h)) ** 2
        roi[:] = np.clip(roi + 110.0 * np.exp(-r2), 0, 255).astype(np.uint8)

    def _cloud(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """A soft shadow drifting across the scene."""
        h, w = roi.shape
        xs, ys = self._grid(h, w)
        cx, cy = -0.5 * w + 2.0 * w * self._sweep(index), 0.5 * h
        r2 = ((xs - cx) / (0.5 * w)) ** 2 + ((ys - cy) / (0.6 * h)) ** 2
        roi[:] = np.clip(roi * (1.0 - 0.35 * np.exp(-r2)), 0, 255).astype(np.uint8)

    def _insect(self, roi: npt.NDArray[np.uint8], index: int, t: float) -> None:
        """Something close to the lens: large, blurred, fast and erratic."""
        h, w = roi.shape
        rng = np.random.default_rng((self.seed, 4))
        f = np.arange(1, 6)
        ax, ay = rng.standard_normal(5) / f, rng.standard_normal(5) / f
        px, py = 2 * np.pi * rng.random(5), 2 * np.pi * rng.random(5)
        cx = w * (0.5 + 0.18 * float(np.sum(ax * np.sin(f * 3.1 * t + px))))
        cy = h * (0.5 + 0.18 * float(np.sum(ay * np.sin(f * 2.7 * t + py))))
        xs, ys = self._grid(h, w)
        r = max(self.amplitude_px, 2.0)
        blob = np.exp(-(((xs - cx) ** 2 + (ys - cy) ** 2) / (r * r)))
        roi[:] = np.clip(roi * (1.0 - 0.6 * blob) + 20.0 * blob, 0, 255).astype(np.uint8)
