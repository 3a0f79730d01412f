"""What every frame source gives the worker: a :class:`Frame`, the :class:`Source`
protocol and :class:`SourceError` (the sources themselves: :mod:`service.sources`, and
:mod:`service.av_source` for PyAV)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class Frame:
    """One decoded frame: ``index`` counts frames from the source (for a file, its position
    in the file), ``t`` is the capture time (epoch seconds), ``image`` is what the tracker
    is given: (H, W) or (H, W, 3) uint8 (BGR) at the frame's size, or, when ``full_size``
    is set, the luma already reduced to the processing size of a ``full_size`` frame.
    ``picture`` is the decoded frame itself where the decoder keeps one (PyAV), converted
    to colour only on demand (:meth:`bgr`)."""

    index: int
    t: float
    image: npt.NDArray[np.uint8]
    full_size: tuple[int, int] | None = None
    picture: Any = None

    def bgr(self, max_side_px: int | None = None) -> npt.NDArray[np.uint8]:
        """The frame in colour, (H, W, 3) uint8 BGR (a gray source gives gray in three
        channels): at its full size, or reduced so that no side exceeds ``max_side_px``
        (converted at that size: a reduced copy costs a fraction of a full one)."""
        if self.picture is not None:
            w, h = int(self.picture.width), int(self.picture.height)
            f = 1.0 if max_side_px is None else min(1.0, max_side_px / max(w, h))
            if f < 1.0:
                small = self.picture.reformat(
                    round(w * f), round(h * f), "bgr24", interpolation="AREA"
                )
                return np.asarray(small.to_ndarray(), np.uint8)
            return np.asarray(self.picture.to_ndarray(format="bgr24"), np.uint8)
        image = self.image
        h, w = image.shape[:2]
        f = 1.0 if max_side_px is None else min(1.0, max_side_px / max(w, h))
        if f < 1.0:
            image = cv2.resize(image, (round(w * f), round(h * f)), interpolation=cv2.INTER_AREA)
        if image.ndim == 2:
            return np.asarray(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR), np.uint8)
        return np.asarray(image, np.uint8)


class SourceError(Exception):
    """Opening or reading failed. ``fatal`` errors (file missing, not a video) are not
    retried; the others (network, device busy) are, with backoff."""

    def __init__(self, message: str, fatal: bool = False) -> None:
        super().__init__(message)
        self.fatal = fatal


class Source(Protocol):
    pace_fps: float | None
    decoder: str  # what decodes, for the stream's counters

    def open(self) -> None: ...

    def read(self) -> Frame | None:
        """The next frame; ``None`` at the end of a finite source; SourceError on failure."""
        ...

    def close(self) -> None: ...
