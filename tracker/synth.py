"""Deterministic synthetic scenes with exact ground truth.

Textured objects move along piecewise-linear paths over a textured background; they can
stop, pass behind an occluder and come back. Options add camera jitter, sensor noise and
lighting steps. These scenes are the project's own test footage and the service's demo
stream: every frame is a pure function of the scene and the frame index.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from . import boxes
from .types import Box


@dataclass(frozen=True)
class SceneObject:
    """An object of ``size`` (w, h) pixels whose top-left corner follows ``path``:
    ``((frame, x, y), ...)`` with increasing frames, linear in between; before the first
    and after the last key it stays put (it exists for the whole scene).

    ``walker`` draws it as an upright figure instead of a textured block: a dark head, a
    bright torso and two legs that swing as it walks, each part with its own texture and
    the legs close to the background's brightness, so that a background model sees it in
    pieces, as it sees real people (its box is the figure's whole extent)."""

    id: int
    size: tuple[int, int]
    path: tuple[tuple[int, float, float], ...]
    walker: bool = False

    def position(self, frame: int) -> tuple[float, float]:
        keys = self.path
        if frame <= keys[0][0]:
            return keys[0][1], keys[0][2]
        for (f0, x0, y0), (f1, x1, y1) in zip(keys, keys[1:], strict=False):
            if f0 <= frame <= f1:
                a = (frame - f0) / (f1 - f0) if f1 > f0 else 1.0
                return x0 + a * (x1 - x0), y0 + a * (y1 - y0)
        return keys[-1][1], keys[-1][2]

    def box(self, frame: int) -> Box:
        x, y = self.position(frame)
        return (x, y, x + self.size[0], y + self.size[1])

    def walked(self, frame: int) -> float:
        """Distance travelled along the path up to ``frame``, pixels."""
        out = 0.0
        for (f0, x0, y0), (f1, x1, y1) in zip(self.path, self.path[1:], strict=False):
            if frame <= f0:
                break
            a = min(1.0, (frame - f0) / (f1 - f0)) if f1 > f0 else 1.0
            out += a * float(np.hypot(x1 - x0, y1 - y0))
        return out


@dataclass(frozen=True)
class GtObject:
    """Ground truth for one object in one frame; ``visible`` is the unoccluded fraction."""

    id: int
    box: Box
    visible: float
    moving: bool


@dataclass(frozen=True)
class Scene:
    """A synthetic scene. ``occluders`` are opaque boxes drawn over the objects;
    ``lighting_steps`` are ``(frame, delta)`` brightness offsets applied from that frame."""

    width: int = 320
    height: int = 240
    frames: int = 200
    seed: int = 0
    objects: tuple[SceneObject, ...] = ()
    occluders: tuple[Box, ...] = ()
    jitter_px: float = 0.0
    noise_sigma: float = 0.0
    lighting_steps: tuple[tuple[int, float], ...] = ()
    # Textures by everything they are made from, so that a copy made with
    # ``dataclasses.replace`` (which shares this dict) never gets one of the wrong size.
    _cache: dict[tuple[str, int, int, int, float], npt.NDArray[np.uint8]] = field(
        default_factory=dict, compare=False, repr=False
    )

    def __len__(self) -> int:
        return self.frames

    def _texture(
        self, key: str, h: int, w: int, seed: int, contrast: float
    ) -> npt.NDArray[np.uint8]:
        ck = (key, h, w, seed, contrast)
        if ck not in self._cache:
            rng = np.random.default_rng(seed)
            t = rng.random((h, w)).astype(np.float32)
            t = cv2.GaussianBlur(t, (0, 0), 1.2)
            t = (t - t.mean()) / (t.std() + 1e-6)
            self._cache[ck] = np.clip(128 + contrast * t, 0, 255).astype(np.uint8)
        return self._cache[ck]

    def background(self) -> npt.NDArray[np.uint8]:
        pad = int(np.ceil(self.jitter_px)) + 1
        return self._texture("bg", self.height + 2 * pad, self.width + 2 * pad, self.seed, 30.0)

    def ground_truth(self, index: int) -> list[GtObject]:
        """The objects in view in frame ``index``, boxes clipped to the frame."""
        out = []
        for o in self.objects:
            b = boxes.clip(o.box(index), (self.width, self.height))
            area = boxes.area(b)
            if area <= 0:
                continue
            hidden = sum(boxes.intersection_area(b, oc) for oc in self.occluders)
            p0, p1 = o.position(max(index - 1, 0)), o.position(index)
            out.append(GtObject(o.id, b, max(0.0, 1.0 - hidden / area), p0 != p1))
        return out

    def frame(self, index: int) -> npt.NDArray[np.uint8]:
        """The (height, width) uint8 frame ``index``."""
        if not 0 <= index < self.frames:
            raise IndexError(f"frame index: expected 0..{self.frames - 1}, got {index}")
        rng = np.random.default_rng((self.seed, index))
        pad = int(np.ceil(self.jitter_px)) + 1
        bg = self.background()
        dx = dy = 0
        if self.jitter_px > 0:
            r = int(np.floor(self.jitter_px))
            dx, dy = (int(v) for v in rng.integers(-r, r + 1, size=2))
        img = bg[pad + dy : pad + dy + self.height, pad + dx : pad + dx + self.width].copy()
        for o in self.objects:
            x, y = o.position(index)
            w, h = o.size
            tex = self._texture(f"obj{o.id}", h, w, self.seed * 1000 + o.id, 60.0)
            mask = None
            if o.walker:
                tex, mask = self._figure(o, index, tex)
            self._paste(img, tex, x + dx, y + dy, mask)
        for oc in self.occluders:
            x1, y1, x2, y2 = (int(round(v)) for v in oc)
            img[max(y1 + dy, 0) : max(y2 + dy, 0), max(x1 + dx, 0) : max(x2 + dx, 0)] = 90
        level = sum(d for f, d in self.lighting_steps if index >= f)
        if level or self.noise_sigma > 0:
            f32 = img.astype(np.float32) + level
            if self.noise_sigma > 0:
                f32 += rng.normal(0.0, self.noise_sigma, img.shape).astype(np.float32)
            img = np.clip(f32, 0, 255).astype(np.uint8)
        return img

    def _figure(
        self, o: SceneObject, index: int, tex: npt.NDArray[np.uint8]
    ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
        """A walker's sprite and its mask (0 / 255) at frame ``index``: head, torso and two
        legs whose swing follows the distance walked (a stride of one body height)."""
        w, h = o.size
        swing = 0.2 * w * float(np.sin(2 * np.pi * o.walked(index) / h))
        sprite = np.zeros((h, w), np.uint8)
        mask = np.zeros((h, w), np.uint8)
        # Each part: its (x1, y1, x2, y2) in sprite pixels, and its brightness offset.
        leg = 0.11 * w
        parts = (
            ((0.5 * w - 0.17 * w, 0.0, 0.5 * w + 0.17 * w, 0.15 * h), -55.0),
            ((0.12 * w, 0.16 * h, 0.88 * w, 0.55 * h), 45.0),
            ((0.5 * w + swing - leg, 0.56 * h, 0.5 * w + swing + leg, float(h)), -20.0),
            ((0.5 * w - swing - leg, 0.56 * h, 0.5 * w - swing + leg, float(h)), -20.0),
        )
        for (x1, y1, x2, y2), offset in parts:
            r1, r2 = int(round(y1)), int(round(y2))
            c1, c2 = max(int(round(x1)), 0), min(int(round(x2)), w)
            part = np.clip(tex[r1:r2, c1:c2].astype(np.float32) * 0.5 + 64 + offset, 0, 255)
            sprite[r1:r2, c1:c2] = part.astype(np.uint8)
            mask[r1:r2, c1:c2] = 255
        return sprite, mask

    @staticmethod
    def _paste(
        img: npt.NDArray[np.uint8],
        tex: npt.NDArray[np.uint8],
        x: float,
        y: float,
        mask: npt.NDArray[np.uint8] | None = None,
    ) -> None:
        """Paste ``tex`` (where ``mask``, 0-255, is set; everywhere if None) at sub-pixel
        (x, y) (bilinear), clipped to the image."""
        h, w = tex.shape
        m = np.array([[1.0, 0.0, x], [0.0, 1.0, y]])
        H, W = img.shape
        warped = cv2.warpAffine(tex, m, (W, H), flags=cv2.INTER_LINEAR, borderValue=0)
        if mask is None:
            mask = np.full((h, w), 255, np.uint8)
        mask = cv2.warpAffine(mask, m, (W, H), flags=cv2.INTER_LINEAR)
        a = mask.astype(np.float32) / 255.0
        img[:] = np.clip(a * warped + (1 - a) * img, 0, 255).astype(np.uint8)

    def __iter__(self) -> Iterator[npt.NDArray[np.uint8]]:
        for i in range(self.frames):
            yield self.frame(i)

    def write_video(self, path: str | Path, fps: float = 25.0) -> None:
        """Write every frame to an MPEG-4 (``mp4v``) file: frame ``i`` of the file is
        ``self.frame(i)``. Raises OSError if the file cannot be written."""
        writer = cv2.VideoWriter(
            str(path), cv2.VideoWriter.fourcc(*"mp4v"), fps, (self.width, self.height)
        )
        if not writer.isOpened():
            raise OSError(f"cannot write a video to {path}")
        try:
            for img in self:
                writer.write(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
        finally:
            writer.release()


def demo_scene(width: int = 320, height: int = 240, frames: int = 300, seed: int = 0) -> Scene:
    """The demo: two walkers, one stops for a while, one passes behind a pillar; loops
    cleanly (every object is back at its start at the last frame)."""
    sx, sy = width / 320.0, height / 240.0
    ow, oh = int(round(18 * sx)), int(round(46 * sy))
    n = frames - 1
    a = SceneObject(
        1,
        (ow, oh),
        (
            (0, 20 * sx, 150 * sy),
            (int(n * 0.3), 140 * sx, 150 * sy),
            (int(n * 0.5), 140 * sx, 150 * sy),  # stands still
            (int(n * 0.8), 280 * sx, 150 * sy),
            (n, 20 * sx, 150 * sy),
        ),
    )
    b = SceneObject(
        2,
        (ow, oh),
        ((0, 290 * sx, 40 * sy), (int(n * 0.5), 20 * sx, 40 * sy), (n, 290 * sx, 40 * sy)),
    )
    pillar = (150 * sx, 20 * sy, 170 * sx, 110 * sy)
    return Scene(width, height, frames, seed, (a, b), (pillar,))


def street_scene(width: int = 640, height: int = 480, frames: int = 240, seed: int = 0) -> Scene:
    """Walkers in perspective (``SceneObject.walker``): a person is ``0.55 * (bottom - 0.15 H)``
    pixels tall at its bottom row; one is in view and walking from the first frame, two walk
    side by side, one stops for a while, one is far and small."""

    def walker(oid: int, bottom: float, keys: tuple[tuple[int, float], ...]) -> SceneObject:
        h = 0.55 * (bottom - 0.15 * height)
        w = 0.4 * h
        path = tuple((f, x, bottom - h) for f, x in keys)
        return SceneObject(oid, (int(round(w)), int(round(h))), path, walker=True)

    W, H, n = width, height, frames - 1
    objects = (
        walker(1, 0.92 * H, ((0, 0.15 * W), (n, 0.75 * W))),  # near, in view at the start
        walker(2, 0.62 * H, ((int(0.1 * n), 1.02 * W), (n, 0.1 * W))),  # enters on the right
        walker(3, 0.8 * H, ((int(0.3 * n), -0.4 * W), (n, 0.55 * W))),  # a pair, side by
        walker(4, 0.8 * H, ((int(0.3 * n), -0.4 * W + 0.15 * H), (n, 0.55 * W + 0.15 * H))),
        walker(  # stops for a while
            5,
            0.7 * H,
            ((0, 0.9 * W), (int(0.3 * n), 0.65 * W), (int(0.6 * n), 0.65 * W), (n, 0.4 * W)),
        ),
        walker(6, 0.45 * H, ((0, 0.3 * W), (n, 0.6 * W))),  # far and small
    )
    return Scene(width, height, frames, seed, objects)
