"""Box geometry, defined once: every module that measures, moves or compares boxes imports it.

A box is ``(x1, y1, x2, y2)`` in pixels (:data:`tracker.types.Box`), ``x2 >= x1``,
``y2 >= y1``; an upright object stands on the bottom centre of its box.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from .types import Box

EDGE_PX = 1.0
"""A box side this close to the frame's edge (pixels) is cut by it: what lies beyond is
not seen, so the box says nothing of the object's size that way."""


def area(b: Box) -> float:
    return max(b[2] - b[0], 0.0) * max(b[3] - b[1], 0.0)


def width(b: Box) -> float:
    return b[2] - b[0]


def height(b: Box) -> float:
    return b[3] - b[1]


def centre(b: Box) -> tuple[float, float]:
    return ((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0)


def sized(c: tuple[float, float], size: tuple[float, float]) -> Box:
    """The box of ``size`` (w, h) centred on ``c``."""
    return (c[0] - size[0] / 2, c[1] - size[1] / 2, c[0] + size[0] / 2, c[1] + size[1] / 2)


def standing(x: float, bottom: float, size: tuple[float, float]) -> Box:
    """The box of ``size`` (w, h) whose bottom centre is ``(x, bottom)``."""
    return (x - size[0] / 2, bottom - size[1], x + size[0] / 2, bottom)


def shifted(b: Box, dx: float, dy: float) -> Box:
    return (b[0] + dx, b[1] + dy, b[2] + dx, b[3] + dy)


def scaled(b: Box, f: float) -> Box:
    """``b`` with every coordinate multiplied by ``f`` (a change of pixel size)."""
    return (b[0] * f, b[1] * f, b[2] * f, b[3] * f)


def union(a: Box, b: Box) -> Box:
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


def intersection_area(a: Box, b: Box) -> float:
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    return iw * ih if iw > 0 and ih > 0 else 0.0


def iou(a: Box, b: Box) -> float:
    """Intersection over union of two boxes (0 where both are empty)."""
    inter = intersection_area(a, b)
    union_ab = area(a) + area(b) - inter
    return inter / union_ab if union_ab > 0 else 0.0


def cover(a: Box, b: Box) -> float:
    """Fraction of box ``a``'s area that lies inside box ``b``."""
    s = area(a)
    return intersection_area(a, b) / s if s > 0 else 0.0


def x_overlap(a: Box, b: Box) -> float:
    """Width shared by the two boxes' columns, as a fraction of the narrower one."""
    shared = min(a[2], b[2]) - max(a[0], b[0])
    narrower = min(width(a), width(b))
    return max(shared, 0.0) / narrower if narrower > 0 else 0.0


def warp_centre(b: Box, m: list[list[float]] | None) -> Box:
    """``b`` with its centre moved by the 2x3 affine matrix ``m`` (nested lists: indexing
    a numpy matrix element by element costs more than the arithmetic); its size is kept."""
    if m is None:
        return b
    cx, cy = centre(b)
    nx = m[0][0] * cx + m[0][1] * cy + m[0][2]
    ny = m[1][0] * cx + m[1][1] * cy + m[1][2]
    return sized((nx, ny), (width(b), height(b)))


def clamp_centre_into(b: Box, size: tuple[float, float], region: Box) -> Box:
    """A box of ``size`` at ``b``'s centre, the centre clamped into ``region``."""
    c = centre(b)
    c = (min(max(c[0], region[0]), region[2]), min(max(c[1], region[1]), region[3]))
    return sized(c, size)


def contain(box: Box, inner: Box) -> Box:
    """``box`` moved as little as possible so that it contains ``inner`` (per axis, when it
    is large enough to)."""
    dx = max(inner[2] - box[2], 0.0) + min(inner[0] - box[0], 0.0)
    dy = max(inner[3] - box[3], 0.0) + min(inner[1] - box[1], 0.0)
    return shifted(box, dx, dy)


def clip(b: Box, wh: tuple[int, int]) -> Box:
    """``b`` clipped to a frame of ``wh`` = (w, h) pixels."""
    w, h = wh
    return (
        float(min(max(b[0], 0.0), w)),
        float(min(max(b[1], 0.0), h)),
        float(min(max(b[2], 0.0), w)),
        float(min(max(b[3], 0.0), h)),
    )


def cut_rows(b: Box, wh: tuple[int, int]) -> bool:
    """Whether the top or the bottom edge of a ``wh`` frame cuts ``b`` (:data:`EDGE_PX`)."""
    return b[1] <= EDGE_PX or b[3] >= wh[1] - EDGE_PX


def cut_columns(b: Box, wh: tuple[int, int]) -> bool:
    """Whether a side edge of a ``wh`` frame cuts ``b`` (:data:`EDGE_PX`)."""
    return b[0] <= EDGE_PX or b[2] >= wh[0] - EDGE_PX


def touches_border(b: Box, wh: tuple[int, int], margin: float) -> bool:
    """True when ``b`` comes within ``margin`` pixels of an edge of the frame."""
    return b[0] <= margin or b[1] <= margin or b[2] >= wh[0] - margin or b[3] >= wh[1] - margin


def iou_matrix(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(len(a), len(b)) IoU of two (K, 4) arrays of ``(x1, y1, x2, y2)`` boxes."""
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    inter = np.maximum(iw, 0.0) * np.maximum(ih, 0.0)  # (np.clip costs ~10x more)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union_ab = area_a[:, None] + area_b[None, :] - inter
    out: npt.NDArray[np.float64] = np.where(union_ab > 0, inter / np.maximum(union_ab, 1e-12), 0.0)
    return out


def cover_matrix(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """(len(a), len(b)) :func:`cover` of every pair: the fraction of each box of ``a``
    inside each box of ``b``."""
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    area_a = np.maximum((a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]), 1e-12)
    out: npt.NDArray[np.float64] = np.maximum(iw, 0.0) * np.maximum(ih, 0.0) / area_a[:, None]
    return out


def centres_inside(
    boxes: npt.NDArray[np.float64], points: npt.NDArray[np.floating[Any]]
) -> npt.NDArray[np.bool_]:
    """(len(boxes), len(points)) True where the point ``(x, y)`` lies inside the box
    (edges included)."""
    x, y = points[None, :, 0], points[None, :, 1]
    out: npt.NDArray[np.bool_] = (
        (x >= boxes[:, None, 0])
        & (x <= boxes[:, None, 2])
        & (y >= boxes[:, None, 1])
        & (y <= boxes[:, None, 3])
    )
    return out
