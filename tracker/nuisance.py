"""Where the picture moves without anything travelling: a per-cell nuisance map, learned
online.

The moving window (eqs. 1-3 of Choi, Kang & Kim 2022) rejects vibration shorter than the
window; a branch that sways more slowly has a net displacement of up to twice its amplitude
over the window and passes it. What gives it away is that it turns back: a point's window
motion points against the one it had when it last moved (``Tracker._turned``), which a
walker's points do not do. The map
keeps, per cell of the processed frame, an exponentially decaying count of the moving
points seen there and of those that turned back; its *level* is the share that turned back
(shrunk towards 0 while a cell has seen few points). The object layer asks a new track in
such cells to travel further before it is confirmed (``TrackerConfig.
nuisance_travel_fraction``): a person passing behind the tree still travels and is found,
the tree never gets far from where it started. Cells where nothing sways cost nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from .types import Box


class NuisanceMap:
    """Per-cell share of moving points that turn back (see the module docstring).

    Parameters
    ----------
    frame_wh : processed frame size, pixels.
    cell_px : cell side, processed pixels.
    memory_frames : time constant of the counts' decay, frames.
    prior : moving points a cell must have seen before its share counts fully.
    """

    def __init__(
        self, frame_wh: tuple[int, int], cell_px: int, memory_frames: int, prior: float
    ) -> None:
        w, h = frame_wh
        self.cell_px = cell_px
        self.shape = (max(1, -(-h // cell_px)), max(1, -(-w // cell_px)))
        self.decay = 1.0 - 1.0 / max(memory_frames, 1)
        self.prior = prior
        self.moving = np.zeros(self.shape, np.float32)
        self.turned = np.zeros(self.shape, np.float32)

    def _cells(self, xy: npt.NDArray[np.float32]) -> npt.NDArray[np.intp]:
        r = np.clip((xy[:, 1] // self.cell_px).astype(np.intp), 0, self.shape[0] - 1)
        c = np.clip((xy[:, 0] // self.cell_px).astype(np.intp), 0, self.shape[1] - 1)
        out: npt.NDArray[np.intp] = r * self.shape[1] + c
        return out

    def update(
        self,
        xy: npt.NDArray[np.float32],
        moving: npt.NDArray[np.bool_],
        turned: npt.NDArray[np.bool_],
    ) -> None:
        """Add one frame: the points' positions (N, 2), which are moving and which of them
        turned back (N,) bool."""
        self.moving *= self.decay
        self.turned *= self.decay
        if not moving.any():
            return
        cells = self._cells(xy[moving])
        size = self.shape[0] * self.shape[1]
        self.moving += np.bincount(cells, minlength=size).reshape(self.shape)
        back = turned[moving]
        self.turned += np.bincount(cells[back], minlength=size).reshape(self.shape)

    def picture(self, factor: int, width: int, height: int) -> NuisancePicture:
        """A read-only copy, for a frame ``factor`` times the processed one
        (``width`` x ``height``)."""
        levels, seen, turned = self.levels(), self.moving.copy(), self.turned.copy()
        for a in (levels, seen, turned):
            a.setflags(write=False)
        return NuisancePicture(levels, seen, turned, float(self.cell_px * factor), width, height)

    def levels(self) -> npt.NDArray[np.float32]:
        """(rows, cols) float32 in [0, 1], a new array: the share of moving points that
        turned back."""
        out: npt.NDArray[np.float32] = self.turned / (self.moving + self.prior)
        return out

    def level(self, box: Box) -> float:
        """The highest level among the cells under ``box`` (processed pixels)."""
        c = self.cell_px
        r1 = int(np.clip(box[1] // c, 0, self.shape[0] - 1))
        r2 = int(np.clip(box[3] // c, r1, self.shape[0] - 1))
        c1 = int(np.clip(box[0] // c, 0, self.shape[1] - 1))
        c2 = int(np.clip(box[2] // c, c1, self.shape[1] - 1))
        return float(self.levels()[r1 : r2 + 1, c1 : c2 + 1].max())


@dataclass(frozen=True)
class NuisancePicture:
    """A tracker's nuisance map as a result (:meth:`tracker.Tracker.nuisance`).

    Attributes
    ----------
    levels : (rows, cols) float32, read-only: per cell the share of moving points that
        turned back (0-1).
    seen, turned : (rows, cols) float32, read-only: per cell the (decaying) counts of the
        moving points behind it and of those that turned back.
    cell_px : a cell's side in the input frame's pixels.
    width, height : the input frame's size, pixels (0 before the first frame).
    """

    levels: npt.NDArray[np.float32]
    seen: npt.NDArray[np.float32]
    turned: npt.NDArray[np.float32]
    cell_px: float
    width: int
    height: int

    @staticmethod
    def empty() -> NuisancePicture:
        z = np.zeros((0, 0), np.float32)
        z.setflags(write=False)
        return NuisancePicture(z, z, z, 0.0, 0, 0)

    def hot(self, level: float, min_turned: float) -> npt.NDArray[np.bool_]:
        """(rows, cols) bool: the cells at ``level`` or more where ``min_turned`` points or
        more turned back (a person turning round once turns a few; a tree keeps turning)."""
        out: npt.NDArray[np.bool_] = (self.levels >= level) & (self.turned >= min_turned)
        return out

    def suggested_masks(
        self,
        level: float,
        min_turned: float,
        min_cells: int = 3,
        max_masks: int = 5,
        max_points: int = 40,
    ) -> list[list[tuple[float, float]]]:
        """Polygons (relative to the frame, x and y in 0-1) around the connected groups of
        at least ``min_cells`` hot cells (:meth:`hot`), largest first: what a user would
        otherwise draw by hand as a mask over a swaying tree (a lone hot cell is more often
        a point drifting at the frame's edge). Each is the convex hull of its cells (gaps of
        one cell closed), simplified to at most ``max_points`` corners."""
        hot = self.hot(level, min_turned).astype(np.uint8)
        if not hot.any():
            return []
        # Neighbouring groups one cell apart are parts of the same tree (padded: a closing
        # would otherwise grow what lies a cell from the edge into the edge).
        padded = cv2.copyMakeBorder(hot, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
        hot = cv2.morphologyEx(padded, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))[1:-1, 1:-1]
        n, labels, stats, _ = cv2.connectedComponentsWithStats(hot, connectivity=8)
        groups = sorted(range(1, n), key=lambda k: -int(stats[k, cv2.CC_STAT_AREA]))
        groups = [k for k in groups if stats[k, cv2.CC_STAT_AREA] >= min_cells][:max_masks]
        out = []
        sx, sy = self.cell_px / max(self.width, 1), self.cell_px / max(self.height, 1)
        corners = np.array([(0, 0), (1, 0), (0, 1), (1, 1)], np.float32)
        for k in groups:
            rows, cols = np.nonzero(labels == k)
            cells = np.stack([cols, rows], axis=1).astype(np.float32)
            hull = cv2.convexHull((cells[:, None, :] + corners[None]).reshape(-1, 1, 2))
            eps = 0.25  # cells
            poly = cv2.approxPolyDP(hull, eps, True)
            while len(poly) > max_points:
                eps *= 1.5
                poly = cv2.approxPolyDP(hull, eps, True)
            if len(poly) < 3:
                continue
            out.append(
                [
                    (float(min(max(x * sx, 0.0), 1.0)), float(min(max(y * sy, 0.0), 1.0)))
                    for x, y in poly.reshape(-1, 2).tolist()
                ]
            )
        return out
