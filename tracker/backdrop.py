"""A street's background for the synthetic scenes: flat surfaces, edges and some texture.

White noise (every pixel a corner of the same strength) is no street: on the four real
backgrounds in the data folder (PETS09, MOT17-09, CDnet ``fall`` and ``highway``, each the
median of its frames at the 384 px processing width) 19-63 % of the pixels have a gradient
under 5 gray levels a pixel, the picture's standard deviation is 51-58 and its corners at
OpenCV's quality 0.01 number 13-47 per 10,000 pixels; blurred white noise has 5-7 % flat
pixels, a deviation of 28 and 56-60 corners (``docs/tracker.md``, "The synthetic truth").
:func:`street_backdrop` draws what a street camera sees instead: a ground plane in
perspective (paving or asphalt, lines that run to the vanishing point and across, a patch of
grass), facades with windows above it, and poles, signs, benches and parked cars standing
on the ground at the size the camera's ground plane gives them, each surface with a
texture of its own, from flat to foliage-fine.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

# A camera's ground plane: a person whose feet are on row r is slope * (r - horizon) tall.
Ground = tuple[float, float]


def _noise(rng: np.random.Generator, h: int, w: int, scale_px: float) -> npt.NDArray[np.float32]:
    """Smooth noise of unit deviation with features about ``scale_px`` across."""
    gh, gw = max(int(h / scale_px), 1) + 2, max(int(w / scale_px), 1) + 2
    grid = rng.standard_normal((gh, gw)).astype(np.float32)
    out = cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC)
    return np.asarray((out - out.mean()) / (out.std() + 1e-6), np.float32)


def _texture(
    rng: np.random.Generator, h: int, w: int, amplitude: float, fine_px: float
) -> npt.NDArray[np.float32]:
    """Texture with structure at several scales (each octave twice as coarse and 1.25 times
    stronger than the one below it, as natural surfaces have), finest at ``fine_px``;
    ``amplitude`` is its overall deviation in gray levels."""
    out = np.zeros((h, w), np.float32)
    scale, weight = fine_px, 1.0
    for _ in range(4):
        out += weight * _noise(rng, h, w, scale)
        scale, weight = scale * 2.0, weight * 1.25
    return np.asarray(amplitude * out / (out.std() + 1e-6), np.float32)


def _fill(
    img: npt.NDArray[np.float32],
    mask: npt.NDArray[np.uint8],
    level: float,
    texture: npt.NDArray[np.float32],
) -> None:
    sel = mask > 0
    img[sel] = level + texture[sel]


# Things standing on the ground: (height, width) in person heights at their feet.
THINGS = {"pole": (2.5, 0.08), "sign": (1.6, 0.4), "bench": (0.5, 1.2), "car": (0.8, 2.3)}


def street_backdrop(height: int, width: int, ground: Ground, seed: int) -> npt.NDArray[np.uint8]:
    """A (height, width) uint8 street background for a camera whose ground plane is
    ``ground`` (slope, horizon row), drawn from ``seed``."""
    p = _Painter(np.random.default_rng((seed, 7)), height, width, ground)
    p.surface()
    p.lines()
    p.patches()
    p.busy_patch()
    base = p.facades()
    p.things(base)
    img = cv2.GaussianBlur(p.img, (0, 0), 0.8 * max(p.px, 1.0))
    return np.asarray(np.clip(img, 0, 255), np.uint8)


class _Painter:
    """The backdrop being drawn, layer by layer (in this order: each draws from ``rng``)."""

    def __init__(self, rng: np.random.Generator, height: int, width: int, ground: Ground):
        self.rng, self.H, self.W = rng, height, width
        self.slope, self.horizon = ground
        self.px = width / 384.0  # a processing-width pixel in this frame's pixels
        self.img = np.full((height, width), float(rng.uniform(60, 200)), np.float32)

    def person_at(self, row: float) -> float:
        return max(self.slope * (row - self.horizon), 4.0 * self.px)

    def texture(self, amplitude: float, fine: float) -> npt.NDArray[np.float32]:
        return _texture(self.rng, self.H, self.W, amplitude, fine * self.px)

    def surface(self) -> None:
        """The ground: one surface with a gentle shading across it."""
        rng, H, W = self.rng, self.H, self.W
        rows = np.arange(H, dtype=np.float32)[:, None] / H
        cols = np.arange(W, dtype=np.float32)[None, :] / W
        self.img += float(rng.uniform(-50, 50)) * rows + float(rng.uniform(-30, 30)) * cols
        amplitude = float(rng.choice([6.0, 10.0, 16.0, 24.0]))
        self.img += self.texture(amplitude, float(rng.uniform(1, 2)))

    def lines(self) -> None:
        """Kerbs and lane marks towards the vanishing point, joints across the ground
        spaced by the person height of their row."""
        rng, H, W, px = self.rng, self.H, self.W, self.px
        vx = float(rng.uniform(0.2, 0.8)) * W
        for _ in range(int(rng.integers(0, 10))):
            x_bottom = float(rng.uniform(-0.5, 1.5)) * W
            tone = float(rng.choice([-1, 1])) * float(rng.uniform(10, 45))
            thick = max(int(round(float(rng.uniform(1, 3)) * px)), 1)
            mask = np.zeros((H, W), np.uint8)
            cv2.line(mask, (int(vx), int(max(self.horizon, -H))), (int(x_bottom), H), 255, thick)
            self.img[mask > 0] += tone
        row = max(self.horizon + 6.0 * px / max(self.slope, 1e-3), 0.0)
        spacing = float(rng.uniform(0.3, 1.2))
        tone = float(rng.choice([-1, 1])) * float(rng.uniform(4, 20))
        if rng.random() < 0.5:
            while row < H:
                row += spacing * self.person_at(row)
                self.img[int(row) : int(row) + max(int(px), 1)] += tone

    def patches(self) -> None:
        """Patches of another surface (grass, another paving), foliage-fine or flat."""
        rng, H, W = self.rng, self.H, self.W
        for _ in range(int(rng.integers(1, 4))):
            mask = np.zeros((H, W), np.uint8)
            cx, cy = float(rng.uniform(0, W)), float(rng.uniform(0.3, 1.0)) * H
            xs = cx + float(rng.uniform(0.15, 0.5)) * W * np.cos(np.linspace(0, 2 * np.pi, 7))
            ys = cy + float(rng.uniform(0.1, 0.3)) * H * np.sin(np.linspace(0, 2 * np.pi, 7))
            poly = np.stack([xs, ys], 1) + rng.uniform(-0.05, 0.05, (7, 2)) * (W, H)
            cv2.fillPoly(mask, [poly.astype(np.int32)], 255)
            amplitude = float(rng.choice([4.0, 10.0, 24.0, 36.0]))
            _fill(self.img, mask, float(rng.uniform(20, 220)), self.texture(amplitude, 1.0))

    def busy_patch(self) -> None:
        """A shop's window display, bicycles, a hedge's leaves: many small things."""
        rng, H, W = self.rng, self.H, self.W
        if rng.random() >= 0.8:
            return
        bx, by = float(rng.uniform(0, 0.8)) * W, float(rng.uniform(0.0, 0.8)) * H
        bw, bh = float(rng.uniform(0.1, 0.4)) * W, float(rng.uniform(0.1, 0.3)) * H
        for _ in range(int(rng.integers(20, 120))):
            x1, y1 = bx + float(rng.uniform(0, bw)), by + float(rng.uniform(0, bh))
            sw, sh = (float(rng.uniform(0.005, 0.05)) * W for _ in range(2))
            self.img[int(y1) : int(y1 + sh), int(x1) : int(x1 + sw)] = float(rng.uniform(10, 245))

    def facades(self) -> float:
        """Facades along the top, with or without windows; returns their base row (0: none)."""
        rng, H, W = self.rng, self.H, self.W
        base = float(rng.uniform(0.0, 0.5)) * H if rng.random() < 0.7 else 0.0
        x = 0.0
        while base > 0 and x < W:
            bw = float(rng.uniform(0.15, 0.6)) * W
            mask = np.zeros((H, W), np.uint8)
            top = float(rng.uniform(-0.2, 0.6)) * base
            cv2.rectangle(mask, (int(x), int(top)), (int(x + bw), int(base)), 255, -1)
            level = float(rng.uniform(30, 230))
            _fill(self.img, mask, level, self.texture(float(rng.uniform(2, 10)), 1.5))
            if rng.random() < 0.7:
                step = float(rng.uniform(0.04, 0.12)) * W
                size = float(rng.uniform(0.35, 0.7)) * step
                tone = float(rng.choice([-1, 1])) * float(rng.uniform(20, 70))
                for wy in np.arange(top + 0.3 * step, base - step, step):
                    for wx in np.arange(x + 0.3 * step, x + bw - step, step):
                        self.img[int(wy) : int(wy + size), int(wx) : int(wx + size)] = level + tone
            x += bw
        return base

    def things(self, base: float) -> None:
        """Poles, signs, benches, parked cars standing on the ground below ``base``, at
        the size the ground plane gives them where they stand."""
        rng, H, W = self.rng, self.H, self.W
        for _ in range(int(rng.integers(3, 14))):
            feet = float(rng.uniform(max(base, self.horizon + 1.0, 0.15 * H), H))
            ph = self.person_at(feet)
            tall, wide = THINGS[str(rng.choice(list(THINGS)))]
            cx = float(rng.uniform(0, W))
            x1, x2 = cx - 0.5 * wide * ph, cx + 0.5 * wide * ph
            mask = np.zeros((H, W), np.uint8)
            cv2.rectangle(mask, (int(x1), int(feet - tall * ph)), (int(x2), int(feet)), 255, -1)
            level = float(rng.uniform(30, 220))
            _fill(self.img, mask, level, self.texture(float(rng.uniform(1, 8)), 1.5))
