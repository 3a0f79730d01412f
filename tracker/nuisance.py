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

    def levels(self) -> npt.NDArray[np.float32]:
        """(rows, cols) float32 in [0, 1]: the share of moving points that turned back."""
        out: npt.NDArray[np.float32] = self.turned / (self.moving + self.prior)
        return out

    def level(self, box: Box) -> float:
        """The highest level among the cells under ``box`` (processed pixels)."""
        c = self.cell_px
        r1 = int(np.clip(box[1] // c, 0, self.shape[0] - 1))
        r2 = int(np.clip(box[3] // c, r1, self.shape[0] - 1))
        c1 = int(np.clip(box[0] // c, 0, self.shape[1] - 1))
        c2 = int(np.clip(box[2] // c, c1, self.shape[1] - 1))
        region = self.turned[r1 : r2 + 1, c1 : c2 + 1] / (
            self.moving[r1 : r2 + 1, c1 : c2 + 1] + self.prior
        )
        return float(region.max())
