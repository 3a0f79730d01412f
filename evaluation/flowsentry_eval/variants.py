"""Frame variants: resizing, the paper's four noises, camera jitter (all seeded).

Noise definitions (after the paper's Table 3, Choi, Kang & Kim 2022): blur = 3x3 box
filter; Poisson = each pixel drawn from a Poisson distribution with the pixel value as
mean; Gaussian = zero mean, variance 0.01 on intensities scaled to [0, 1]; salt & pepper =
density 0.05 (5 % of the pixels set to black or white, half each). Jitter = a random
integer translation of up to ``px`` pixels per frame (border replicated), which is what a
vibrating camera does to the image. Sway = a smooth sub-pixel translation, ``px`` sin(2 pi
i / 50) across and half of it at another period up and down, which is what a pole-mounted
camera in the wind does.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

NOISES = ("blur", "poisson", "gaussian", "saltpepper")

Image = npt.NDArray[np.uint8]


def resize(frame: Image, size: tuple[int, int]) -> Image:
    """Resize to ``size`` = (width, height) with INTER_AREA, as the protocol says."""
    if (frame.shape[1], frame.shape[0]) == size:
        return frame
    out: Image = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
    return out


def add_noise(frame: Image, kind: str, rng: np.random.Generator) -> Image:
    """``frame`` with one of :data:`NOISES` applied."""
    if kind == "blur":
        out: Image = cv2.blur(frame, (3, 3))
        return out
    if kind == "poisson":
        return np.clip(rng.poisson(frame.astype(np.float64)), 0, 255).astype(np.uint8)
    if kind == "gaussian":
        f = frame.astype(np.float64) / 255.0 + rng.normal(0.0, 0.1, frame.shape)
        return np.clip(np.round(f * 255.0), 0, 255).astype(np.uint8)
    if kind == "saltpepper":
        out = frame.copy()
        u = rng.random(frame.shape[:2])
        out[u < 0.025] = 0
        out[(u >= 0.025) & (u < 0.05)] = 255
        return out
    raise ValueError(f"noise: expected one of {NOISES}, got {kind!r}")


def jitter(frame: Image, px: float, rng: np.random.Generator) -> tuple[Image, tuple[int, int]]:
    """``frame`` translated by a random integer (dx, dy), |dx|, |dy| <= px; returns the
    shift too so that ground truth can follow it."""
    r = int(np.floor(px))
    dx, dy = (int(v) for v in rng.integers(-r, r + 1, size=2)) if r > 0 else (0, 0)
    m = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]])
    out: Image = cv2.warpAffine(
        frame, m, (frame.shape[1], frame.shape[0]), borderMode=cv2.BORDER_REPLICATE
    )
    return out, (dx, dy)


def sway(frame: Image, index: int, px: float) -> tuple[Image, tuple[float, float]]:
    """Frame ``index`` of a camera swaying by up to ``px`` pixels (bilinear, border
    replicated); returns the shift too so that ground truth can follow it."""
    dx = px * float(np.sin(2 * np.pi * index / 50.0))
    dy = 0.5 * px * float(np.sin(2 * np.pi * index / 37.0))
    m = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]])
    out: Image = cv2.warpAffine(
        frame, m, (frame.shape[1], frame.shape[0]), borderMode=cv2.BORDER_REPLICATE
    )
    return out, (dx, dy)
