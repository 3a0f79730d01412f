"""Moving-window detector, eqs. (1)-(3) of Choi, Kang & Kim (Sensors 2022, 22, 2878).

Each point keeps its last positions in a FIFO (eq. 1). Its displacement over the window is
the distance between the oldest and the newest position (eq. 2), not the summed path length,
so camera vibration (back and forth) does not accumulate; the point is moving iff that
distance is at least alpha (eq. 3). The FIFO of all points is one ``(N, n + 1, 2)`` ring
buffer: slot ``head`` holds the newest position and the oldest valid one is ``fill - 1``
slots behind it.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt


class MovingWindow:
    """Ring buffer of the last ``window_frames + 1`` positions of every point.

    The window of eq. (1) holds ``P[t-n] .. P[t-1]``; with the current position that makes
    ``n + 1`` slots, so ``L = dist(P[t-n], P[t])`` once the window is full. A younger point
    compares its first and current positions.
    """

    def __init__(self, window_frames: int) -> None:
        self.slots = window_frames + 1
        self.buf = np.zeros((0, self.slots, 2), np.float32)
        self.fill = np.zeros(0, np.int32)
        self.head = 0

    def __len__(self) -> int:
        return int(self.buf.shape[0])

    def keep(self, mask: npt.NDArray[np.bool_]) -> None:
        """Drop the points where ``mask`` (N,) is False."""
        self.buf = self.buf[mask]
        self.fill = self.fill[mask]

    def add(self, xy: npt.NDArray[np.float32]) -> None:
        """Append new points (M, 2) with a window holding only their current position."""
        m = int(xy.shape[0])
        block = np.zeros((m, self.slots, 2), np.float32)
        block[:, self.head] = xy
        self.buf = np.concatenate([self.buf, block])
        self.fill = np.concatenate([self.fill, np.ones(m, np.int32)])

    def push(self, xy: npt.NDArray[np.float32]) -> None:
        """Record the current positions (N, 2) of all points (FIFO push, oldest drops)."""
        self.head = (self.head + 1) % self.slots
        self.buf[:, self.head] = xy
        np.minimum(self.fill + 1, self.slots, out=self.fill)

    def restart(self) -> None:
        """Forget the history: each window then holds only the current position."""
        self.buf[:] = self.buf[:, self.head : self.head + 1]
        self.fill[:] = 1

    def transform(self, matrix: npt.NDArray[np.float64]) -> None:
        """Map every stored position through the 2x3 affine ``matrix`` (camera motion)."""
        if len(self):
            flat = cv2.transform(self.buf.reshape(-1, 1, 2), matrix)
            self.buf = flat.reshape(self.buf.shape)

    def motion(self) -> npt.NDArray[np.float32]:
        """(N, 2) float32, pixels: ``P[t] - P[t-n]`` (the newest minus the oldest position)
        for every point, the vector whose length eq. (2) takes."""
        n = len(self)
        if n == 0:
            return np.zeros((0, 2), np.float32)
        oldest = (self.head - (self.fill - 1)) % self.slots
        rows = np.arange(n)
        out: npt.NDArray[np.float32] = self.buf[rows, self.head] - self.buf[rows, oldest]
        return out

    def displacement(self) -> npt.NDArray[np.float32]:
        """(N,) float32, pixels: ``dist(oldest, newest)`` for every point (eq. 2)."""
        return displacement(self.motion())

    def detect(self, alpha_px: float) -> npt.NDArray[np.bool_]:
        """(N,) bool: eq. (3), ``D = L >= alpha``."""
        return moving(self.motion(), alpha_px)


def displacement(motion: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """(N,) float32: eq. (2), the length of each point's window motion (N, 2)."""
    out: npt.NDArray[np.float32] = np.sqrt((motion * motion).sum(axis=1)).astype(np.float32)
    return out


def moving(motion: npt.NDArray[np.float32], alpha_px: float) -> npt.NDArray[np.bool_]:
    """(N,) bool: eq. (3), ``D = L >= alpha`` for the window motions (N, 2)."""
    out: npt.NDArray[np.bool_] = displacement(motion) >= alpha_px
    return out
