"""Deterministic synthetic scenes with exact ground truth.

Textured objects move along piecewise-linear paths over a background (blurred white noise,
or a street: :mod:`tracker.backdrop`); they can stop, pass behind an occluder and come
back. Options add camera jitter, sensor noise and lighting steps. These scenes are the
project's own test footage and the service's demo stream: every frame is a pure function
of the scene and the frame index.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from . import boxes
from .backdrop import Ground, street_backdrop
from .nuisance_fx import NUISANCE_KINDS, Nuisance, NuisanceKind
from .types import Box

# A walker's torso, its widest part, spans this much of its sprite's width (head and legs
# lie inside it): the figure's extent, which its ground-truth box is.
FIGURE_X = (0.12, 0.88)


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
    # On a ground plane: ``(slope, horizon)``, the path's keys are then ``(frame, x of the
    # centre, bottom row)`` and the object is ``slope * (bottom - horizon)`` pixels tall
    # (``size`` gives its width to height ratio), so it grows as it walks towards the camera.
    ground: Ground | None = None
    # A walker's head, torso and legs brightness offsets (clothes that match the
    # background in places: an offset near 0).
    tones: tuple[float, float, float] = (-55.0, 45.0, -20.0)

    def _key(self, frame: int) -> tuple[float, float]:
        keys = self.path
        if frame <= keys[0][0]:
            return keys[0][1], keys[0][2]
        for (f0, x0, y0), (f1, x1, y1) in zip(keys, keys[1:], strict=False):
            if f0 <= frame <= f1:
                a = (frame - f0) / (f1 - f0) if f1 > f0 else 1.0
                return x0 + a * (x1 - x0), y0 + a * (y1 - y0)
        return keys[-1][1], keys[-1][2]

    def position(self, frame: int) -> tuple[float, float]:
        """The top-left corner at ``frame``."""
        if self.ground is None:
            return self._key(frame)
        b = self.box(frame)
        return b[0], b[1]

    def extent(self, frame: int) -> tuple[float, float]:
        """``(w, h)`` at ``frame``, pixels."""
        if self.ground is None:
            return float(self.size[0]), float(self.size[1])
        _, bottom = self._key(frame)
        h = max(self.ground[0] * (bottom - self.ground[1]), 2.0)
        return h * self.size[0] / self.size[1], h

    def box(self, frame: int) -> Box:
        x, y = self._key(frame)
        w, h = self.extent(frame)
        if self.ground is not None:
            return (x - w / 2, y - h, x + w / 2, y)
        return (x, y, x + w, y + h)

    def truth_box(self, frame: int) -> Box:
        """What an annotator would draw at ``frame``: the box of what is drawn. A block fills
        its box; a walker's figure is narrower than its sprite (its torso, the widest part,
        spans ``FIGURE_X`` of the width; head and legs lie inside it)."""
        x1, y1, x2, y2 = self.box(frame)
        if not self.walker:
            return (x1, y1, x2, y2)
        w = x2 - x1
        return (x1 + FIGURE_X[0] * w, y1, x1 + FIGURE_X[1] * w, y2)

    def walked(self, frame: int) -> float:
        """Distance travelled along the path up to ``frame``, pixels (of its keys)."""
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
    # Nuisance motion drawn over the picture (:mod:`tracker.nuisance_fx`), in order.
    nuisance: tuple[Nuisance, ...] = ()
    # JPEG quality each frame is encoded with and decoded again (0: none).
    jpeg_quality: int = 0
    # Cast shadows of the walkers standing on the ground plane: ``(dx, dy, factor)``, the
    # shadow's far end offset from the feet by (dx, dy) times the walker's height, the
    # ground under it darkened by ``factor`` (sunlight; None: overcast).
    shadow: tuple[float, float, float] | None = None
    # The ground plane (slope, horizon) of a street drawn behind everything
    # (:func:`tracker.backdrop.street_backdrop`); None: blurred white noise.
    backdrop: Ground | None = None
    # Textures by everything they are made from, so that a copy made with
    # ``dataclasses.replace`` (which shares this dict) never gets one of the wrong size.
    _cache: dict[tuple[object, ...], npt.NDArray[np.uint8]] = field(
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
        h, w = self.height + 2 * pad, self.width + 2 * pad
        if self.backdrop is None:
            return self._texture("bg", h, w, self.seed, 30.0)
        slope, horizon = self.backdrop
        key = ("street", h, w, self.seed, slope, horizon)
        if key not in self._cache:
            self._cache[key] = street_backdrop(h, w, (slope, horizon + pad), self.seed)
        return self._cache[key]

    def ground_truth(self, index: int) -> list[GtObject]:
        """The objects in view in frame ``index``, their drawn extent
        (:meth:`SceneObject.truth_box`) moved with the camera's shake and clipped to the
        frame."""
        out = []
        dx, dy = self._shake(np.random.default_rng((self.seed, index)))
        for o in self.objects:
            b = boxes.clip(boxes.shifted(o.truth_box(index), dx, dy), (self.width, self.height))
            area = boxes.area(b)
            if area <= 0:
                continue
            hidden = sum(
                boxes.intersection_area(b, boxes.shifted(oc, dx, dy)) for oc in self.occluders
            )
            p0, p1 = o.box(max(index - 1, 0)), o.box(index)
            out.append(GtObject(o.id, b, max(0.0, 1.0 - hidden / area), p0 != p1))
        return out

    def _shake(self, rng: np.random.Generator) -> tuple[int, int]:
        """The camera's shake in a frame (``jitter_px``), whole pixels, the first draw of
        the frame's generator: the whole picture (background, objects, occluders, shadows)
        and the truth move by it, as when a camera shakes."""
        if self.jitter_px <= 0:
            return 0, 0
        r = int(np.floor(self.jitter_px))
        dx, dy = (int(v) for v in rng.integers(-r, r + 1, size=2))
        return dx, dy

    def frame(self, index: int) -> npt.NDArray[np.uint8]:
        """The (height, width) uint8 frame ``index``."""
        if not 0 <= index < self.frames:
            raise IndexError(f"frame index: expected 0..{self.frames - 1}, got {index}")
        rng = np.random.default_rng((self.seed, index))
        pad = int(np.ceil(self.jitter_px)) + 1
        bg = self.background()
        dx, dy = self._shake(rng)
        img = bg[pad - dy : pad - dy + self.height, pad - dx : pad - dx + self.width].copy()
        for layer in self.nuisance:
            if layer.behind:
                layer.draw(img, index, self.frames)
        if self.shadow is not None:
            self._shadows(img, index, dx, dy)
        for o in self.objects:
            x, y = o.position(index)
            w, h = o.size
            tex = self._texture(f"obj{o.id}", h, w, self.seed * 1000 + o.id, 60.0)
            mask = None
            if o.walker:
                tex, mask = self._figure(o, index, tex)
            elif o.ground is not None:
                ew, eh = (max(int(round(v)), 1) for v in o.extent(index))
                tex = cv2.resize(tex, (ew, eh), interpolation=cv2.INTER_AREA)
            self._paste(img, tex, x + dx, y + dy, mask)
        for oc in self.occluders:
            x1, y1, x2, y2 = (int(round(v)) for v in oc)
            img[max(y1 + dy, 0) : max(y2 + dy, 0), max(x1 + dx, 0) : max(x2 + dx, 0)] = 90
        for layer in self.nuisance:
            if not layer.behind:
                layer.draw(img, index, self.frames)
        level = sum(d for f, d in self.lighting_steps if index >= f)
        if level or self.noise_sigma > 0:
            f32 = img.astype(np.float32) + level
            if self.noise_sigma > 0:
                f32 += rng.normal(0.0, self.noise_sigma, img.shape).astype(np.float32)
            img = np.clip(f32, 0, 255).astype(np.uint8)
        if self.jpeg_quality:
            _, buf = cv2.imencode(".jpg", img, (cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality))
            img = np.asarray(cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE), np.uint8)
        return img

    def _shadows(self, img: npt.NDArray[np.uint8], index: int, dx: int, dy: int) -> None:
        """Darken the ground where each ground-plane walker casts its shadow."""
        assert self.shadow is not None
        sx, sy, factor = self.shadow
        mask = np.zeros(img.shape, np.uint8)
        for o in self.objects:
            if o.ground is None:
                continue
            x1, _, x2, b = o.box(index)
            h = b - o.box(index)[1]
            # A band from the feet along (sx, sy): as wide as the body across it.
            w, cx = x2 - x1, (x1 + x2) / 2
            length = float(np.hypot(sx, sy)) or 1.0
            nx, ny = -sy / length * 0.4 * w, sx / length * 0.4 * w
            ex, ey = cx + sx * h, b + sy * h
            corners = (
                (cx + nx, b + ny),
                (ex + 0.7 * nx, ey + 0.7 * ny),
                (ex - 0.7 * nx, ey - 0.7 * ny),
                (cx - nx, b - ny),
            )
            pts = np.array([(px + dx, py + dy) for px, py in corners], np.int32)
            cv2.fillConvexPoly(mask, pts, 255)
        if cv2.countNonZero(mask):
            dark = np.clip(img.astype(np.float32) * factor, 0, 255).astype(np.uint8)
            cv2.copyTo(dark, mask, img)

    def _figure(
        self, o: SceneObject, index: int, tex: npt.NDArray[np.uint8]
    ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
        """A walker's sprite and its mask (0 / 255) at frame ``index``: head, torso and two
        legs whose swing follows the distance walked (a stride of one body height).

        The figure is drawn at its extent (on a ground plane, smaller than ``size`` away
        from the camera) with its clothes' texture cut from ``tex``, not shrunk: real
        clothes keep structure at every distance, and a texture resized to a far walker's
        extent is averaged flat (a walker drawn larger than ``size`` has it stretched)."""
        w, h = (max(int(round(v)), 1) for v in o.extent(index))
        if h > tex.shape[0] or w > tex.shape[1]:
            grown = (max(w, tex.shape[1]), max(h, tex.shape[0]))
            tex = cv2.resize(tex, grown, interpolation=cv2.INTER_LINEAR)
        tex = tex[:h, :w]
        swing = 0.2 * w * float(np.sin(2 * np.pi * o.walked(index) / o.size[1]))
        sprite = np.zeros((h, w), np.uint8)
        mask = np.zeros((h, w), np.uint8)
        # Each part: its (x1, y1, x2, y2) in sprite pixels, and its brightness offset.
        leg = 0.11 * w
        head, torso, legs = o.tones
        parts = (
            ((0.5 * w - 0.17 * w, 0.0, 0.5 * w + 0.17 * w, 0.15 * h), head),
            ((FIGURE_X[0] * w, 0.16 * h, FIGURE_X[1] * w, 0.55 * h), torso),
            ((0.5 * w + swing - leg, 0.56 * h, 0.5 * w + swing + leg, float(h)), legs),
            ((0.5 * w - swing - leg, 0.56 * h, 0.5 * w - swing + leg, float(h)), legs),
        )
        for (x1, y1, x2, y2), offset in parts:
            r1, r2 = int(round(y1)), int(round(y2))
            c1, c2 = max(int(round(x1)), 0), min(int(round(x2)), w)
            part = tex[r1:r2, c1:c2].astype(np.float32) - 128.0
            part = np.clip(part * 0.5 + MID_GRAY + offset, 0, 255)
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
        H, W = img.shape
        # Only the pixels the texture can reach (the same values as a warp of the whole
        # frame: the same sub-pixel offset, relative to a whole-pixel origin).
        x0, y0 = max(int(np.floor(x)) - 1, 0), max(int(np.floor(y)) - 1, 0)
        x1, y1 = min(int(np.ceil(x + w)) + 1, W), min(int(np.ceil(y + h)) + 1, H)
        if x1 <= x0 or y1 <= y0:
            return
        m = np.array([[1.0, 0.0, x - x0], [0.0, 1.0, y - y0]])
        size = (x1 - x0, y1 - y0)
        warped = cv2.warpAffine(tex, m, size, flags=cv2.INTER_LINEAR, borderValue=0)
        if mask is None:
            mask = np.full((h, w), 255, np.uint8)
        mask = cv2.warpAffine(mask, m, size, flags=cv2.INTER_LINEAR)
        a = mask.astype(np.float32) / 255.0
        roi = img[y0:y1, x0:x1]
        roi[:] = np.clip(a * warped + (1 - a) * roi, 0, 255).astype(np.uint8)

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


def _walker(
    oid: int,
    keys: tuple[tuple[int, float, float], ...],
    ground: Ground,
    aspect: float = 0.4,
    tones: tuple[float, float, float] = (-55.0, 45.0, -20.0),
) -> SceneObject:
    """A walker on the ground plane ``ground`` (slope, horizon) whose feet follow ``keys``
    (frame, x, bottom row); its sprite is drawn at its largest size on the path."""
    h = max(max(ground[0] * (b - ground[1]) for _, _, b in keys), 8.0)
    size = (max(int(round(aspect * h)), 3), int(round(h)))
    return SceneObject(oid, size, keys, walker=True, ground=ground, tones=tones)


def nuisance_scene(
    kind: str,
    walkers: bool = False,
    width: int = 320,
    height: int = 240,
    seconds: float = 60.0,
    fps: float = 25.0,
    seed: int = 0,
    amplitude_px: float | None = None,
    freq_hz: float | None = None,
) -> Scene:
    """A static camera on a scene with one kind of nuisance motion (:data:`NUISANCE_KINDS`),
    ``seconds`` long; without ``walkers`` nothing in it is an object (every track is a false
    alarm), with them six people cross it one after the other (one in view from the first
    frame, one passing behind the nuisance where it is in front, one stopping for 3 s).
    Branches sway by ``amplitude_px`` at ``freq_hz`` (default: drawn from the seed in
    2-15 px and 0.2-2 Hz)."""
    if kind not in NUISANCE_KINDS:
        raise ValueError(f"kind: expected one of {NUISANCE_KINDS}, got {kind!r}")
    rng = np.random.default_rng((seed, NUISANCE_KINDS.index(kind)))
    W, H, n = width, height, int(round(seconds * fps))
    amp = float(rng.uniform(2, 15)) if amplitude_px is None else amplitude_px
    freq = float(rng.uniform(0.2, 2.0)) if freq_hz is None else freq_hz
    whole: Box = (0.0, 0.0, float(W), float(H))
    layers: list[Nuisance] = []

    def layer(
        k: NuisanceKind,
        region: Box,
        amp: float = 6.0,
        freq: float = 0.5,
        at: float = 0.0,
        frames: int = 0,
    ) -> None:
        layers.append(Nuisance(k, region, amp, freq, int(at * n), frames, fps, seed))

    if kind == "branches":
        layer("branches", (0.3 * W, 0, 0.75 * W, 0.62 * H), amp, freq)
    elif kind == "water":
        layer("water", (0, 0.6 * H, 0.5 * W, H), 3.0, 0.8)
    elif kind == "flag":
        layer("flag", (0.68 * W, 0.08 * H, 0.92 * W, 0.3 * H), 5.0, 1.0)
    elif kind == "rain":
        layer("rain", whole)
    elif kind == "snow":
        layer("snow", whole)
    elif kind == "flicker":
        layer("flicker", whole, freq=3.0)
    elif kind == "ir_switch":
        layer("ir_switch", whole, at=0.4)
    elif kind == "headlight":
        for k in range(3):
            layer("headlight", whole, at=0.2 + 0.3 * k, frames=int(2 * fps))
    elif kind == "cloud":
        layer("cloud", whole, at=0.1, frames=int(0.6 * n))
    elif kind == "insect":
        layer("insect", whole, 0.1 * H, at=0.3, frames=int(10 * fps))
    objects: tuple[SceneObject, ...] = ()
    if walkers:
        ground = (0.55, 0.15 * H)
        rows = (0.62 * H, 0.9 * H, 0.75 * H, 0.68 * H, 0.95 * H, 0.8 * H)
        objs = []
        gap = n // 7
        for k, row in enumerate(rows):
            h = ground[0] * (row - ground[1])
            t0, t1 = k * gap, k * gap + int(6 * fps * (1 + 0.2 * (k % 3)))
            left = k % 2 == 0
            x0, x1 = (-0.6 * h, W + 0.6 * h) if left else (W + 0.6 * h, -0.6 * h)
            if k == 0:
                x0 = 0.3 * W  # in view from the first frame
            keys: tuple[tuple[int, float, float], ...] = ((t0, x0, row), (t1, x1, row))
            if k == 3:  # stops for 3 s half way
                mid, half = (x0 + x1) / 2, (t0 + t1) // 2
                keys = (
                    (t0, x0, row),
                    (half, mid, row),
                    (half + int(3 * fps), mid, row),
                    (t1 + int(3 * fps), x1, row),
                )
            objs.append(_walker(k + 1, keys, ground))
        objects = tuple(objs)
    return Scene(W, H, n, seed, objects, nuisance=tuple(layers))


# The gray levels of people's clothes, as (share, low, high) bands of a mixture: on the
# two real clips with boxes (PETS09 and MOT17-09, the middle half of each truth box's
# width) 18-60 % of a torso's pixels and 32 % of the legs' are darker than 32 gray levels
# and the rest spread over the whole range (``benchmarks/clothes.py``; docs/tracker.md,
# "The synthetic truth", "Clothes as dark as people's").
CLOTHES = {
    "head": ((0.6, 20.0, 70.0), (0.4, 70.0, 150.0)),
    "torso": ((0.5, 5.0, 40.0), (0.3, 40.0, 160.0), (0.2, 160.0, 230.0)),
    "legs": ((0.45, 5.0, 45.0), (0.4, 45.0, 170.0), (0.15, 170.0, 220.0)),
}
# A walker's part is drawn at its level plus the texture, 128 + offset (``SceneObject.tones``).
MID_GRAY = 128.0


def clothes_tones(rng: np.random.Generator) -> tuple[float, float, float]:
    """A walker's (head, torso, legs) brightness offsets drawn from :data:`CLOTHES`."""

    def level(bands: tuple[tuple[float, float, float], ...]) -> float:
        _, low, high = bands[int(rng.choice(len(bands), p=[b[0] for b in bands]))]
        return float(rng.uniform(low, high)) - MID_GRAY

    head, torso, legs = (level(CLOTHES[k]) for k in ("head", "torso", "legs"))
    return head, torso, legs


def random_scene(seed: int, frames: int = 300, fps: float = 25.0) -> Scene:
    """A seeded street scene drawn at random, for choosing defaults on many cameras: frame
    size, camera height and tilt (a person's height grows with the row of their feet, from
    a few tens of pixels near the horizon to most of the frame at the bottom), three to eight
    walkers dressed dark, middle or light (:func:`clothes_tones`), whose clothes may match
    the background, walking across or in depth, at every edge, some in view from the first
    frame, some stopping, some in groups that walk together and split, crossing behind each
    other; a pillar, sunlight (cast shadows), sensor noise, a camera that shakes a little,
    JPEG compression and a nuisance layer, each by chance; behind them a street on the same
    ground plane (:mod:`tracker.backdrop`; ``dataclasses.replace(scene, backdrop=None)``
    gives the white-noise background these scenes had before 2026-12-25)."""
    rng = np.random.default_rng((seed, 29))
    W, H = ((320, 240), (384, 288), (640, 480), (768, 576))[int(rng.integers(4))]
    horizon = float(rng.uniform(-0.3, 0.3)) * H
    slope = float(rng.uniform(0.2, 0.8)) * H / (H - horizon)
    ground = (slope, horizon)
    row_min = max(horizon + 24.0 / slope, 0.3 * H)

    def height_at(row: float) -> float:
        return slope * (row - horizon)

    objects: list[SceneObject] = []

    clothes = np.random.default_rng((seed, 31))

    def tones() -> tuple[float, float, float]:
        return clothes_tones(clothes)

    def across(
        row: float, t0: int, speed: float, from_left: bool, in_view: bool
    ) -> list[tuple[int, float, float]]:
        h = height_at(row)
        x0 = (
            float(rng.uniform(0.1, 0.9)) * W
            if in_view
            else (-0.5 * h if from_left else W + 0.5 * h)
        )
        x1 = W + 0.6 * h if from_left else -0.6 * h
        drift = float(rng.uniform(-0.08, 0.08)) * H
        t1 = t0 + max(int(abs(x1 - x0) / max(speed * h / fps, 0.2)), 2)
        return [(t0, x0, row), (t1, x1, min(max(row + drift, row_min), H))]

    for _ in range(int(rng.integers(3, 9))):
        if len(objects) >= 8:
            break
        mode = str(rng.choice(["across", "across", "depth", "group", "stop"]))
        row = float(rng.uniform(row_min, 0.97 * H))
        speed = float(rng.uniform(0.45, 0.9))  # body heights per second
        in_view = bool(rng.random() < 0.25)
        t0 = 0 if in_view else int(rng.integers(0, int(0.6 * frames)))
        from_left = bool(rng.random() < 0.5)
        if mode == "depth":
            towards = bool(rng.random() < 0.5)
            r0, r1 = (row_min, H + 0.3 * height_at(H)) if towards else (H * 1.0, row_min)
            x = float(rng.uniform(0.15, 0.85)) * W
            dist = abs(r1 - r0)
            t1 = t0 + max(int(dist / max(0.5 * speed * height_at((r0 + r1) / 2) / fps, 0.2)), 2)
            keys = [(t0, x, r0), (t1, x + float(rng.uniform(-0.2, 0.2)) * W, r1)]
        else:
            keys = across(row, t0, speed, from_left, in_view)
        if mode == "stop":
            (ta, xa, ra), (tb, xb, rb) = keys
            a = float(rng.uniform(0.3, 0.7))
            tm, pause = ta + int(a * (tb - ta)), int(rng.uniform(1, 3) * fps)
            xm, rm = xa + a * (xb - xa), ra + a * (rb - ra)
            keys = [(ta, xa, ra), (tm, xm, rm), (tm + pause, xm, rm), (tb + pause, xb, rb)]
        objects.append(
            _walker(len(objects) + 1, tuple(keys), ground, float(rng.uniform(0.33, 0.45)), tones())
        )
        if mode == "group":
            (ta, xa, ra), (tb, xb, rb) = keys
            for k in range(int(rng.integers(1, 3))):
                if len(objects) >= 8:
                    break
                h = height_at(ra)
                off = (0.45 + 0.1 * k) * h * float(rng.choice([-1, 1])) * (k + 1)
                dr = float(rng.uniform(-0.05, 0.05)) * h
                split = ta + int(float(rng.uniform(0.4, 0.8)) * (tb - ta))
                a = (split - ta) / max(tb - ta, 1)
                xs, rs = xa + off + a * (xb - xa), ra + dr + a * (rb - ra)
                turn = float(rng.uniform(0.1, 0.3)) * H * float(rng.choice([-1, 1]))
                end_r = min(max(rs + turn, row_min), 0.99 * H)
                gkeys = ((ta, xa + off, ra + dr), (split, xs, rs), (tb, xb + off, end_r))
                objects.append(
                    _walker(
                        len(objects) + 1, gkeys, ground, float(rng.uniform(0.33, 0.45)), tones()
                    )
                )
    shadow = None
    if rng.random() < 0.5:  # sunlight: the walkers cast shadows on the ground
        shadow = (
            float(rng.uniform(-0.8, 0.8)),
            float(rng.uniform(0.05, 0.3)),
            float(rng.uniform(0.55, 0.8)),
        )
    occluders: tuple[Box, ...] = ()
    if rng.random() < 0.4:
        x = float(rng.uniform(0.2, 0.8)) * W
        occluders = ((x, float(rng.uniform(0.1, 0.4)) * H, x + 0.05 * W, 0.9 * H),)
    layers: tuple[Nuisance, ...] = ()
    if rng.random() < 0.3:
        kind: NuisanceKind = rng.choice(["branches", "flicker", "rain", "cloud"]).item()
        region: Box = (0.0, 0.0, float(W), float(H))
        if kind == "branches":
            x = float(rng.uniform(0.0, 0.6)) * W
            region = (x, 0.0, x + 0.35 * W, 0.45 * H)
        layers = (
            Nuisance(
                kind,
                region,
                float(rng.uniform(2, 12)),
                float(rng.uniform(0.2, 2)),
                frames=0 if kind != "cloud" else frames,
                fps=fps,
                seed=seed,
            ),
        )
    return Scene(
        W,
        H,
        frames,
        seed,
        tuple(objects),
        occluders,
        jitter_px=float(rng.choice([0.0, 0.0, 0.0, rng.uniform(0.5, 2.0)])),
        noise_sigma=float(rng.uniform(0, 4)),
        jpeg_quality=int(rng.choice([0, 40, 60, 85])),
        nuisance=layers,
        shadow=shadow,
        backdrop=ground,
    )
