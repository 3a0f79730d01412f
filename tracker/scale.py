"""What an upright object looks like in this camera, learned from the scene itself.

On a camera that sees a ground plane, the image height of a person grows linearly with the
row of their feet: for a pinhole camera with a small tilt, a person of height ``H`` at
distance ``Z`` is ``f H / Z`` pixels tall and stands ``f c / Z`` pixels below the horizon
(``c`` the camera's height), so ``h = (H / c) (y_bottom - y_horizon)``. Across the people of
one scene ``H`` varies by ~10 %, so one line ``h(y) = slope * y + intercept`` describes
them all (on PETS09's ground truth, 90 % of the boxes lie within 7 % of the fitted line; on
MOT17-09's within 19 %), and the width is a fraction of the height (``docs/tracker.md``).

The object layer feeds the model with the boxes of confident, isolated tracks
(:mod:`tracker.objects` decides which); the fit is robust (the line 80 % of the samples
lie below, so pieces of people do not pull it down) and is only used once enough samples
from enough tracks agree, so that a scene without people, or one the line does not
describe, keeps the model unused (:attr:`PersonScale.ready`).
"""

from __future__ import annotations

from collections import deque

import numpy as np
import numpy.typing as npt

from . import boxes
from .config import TrackerConfig
from .types import Box


class PersonScale:
    """Online model of an upright person's image size as a function of the bottom row.

    Parameters
    ----------
    frame_height : rows of the frame the boxes are in, pixels.
    config : the tracker's settings; the model reads the ``scale_*`` ones (their defaults
        where None).
    """

    def __init__(self, frame_height: int, config: TrackerConfig | None = None) -> None:
        self.cfg = config or TrackerConfig()
        self.frame_height = frame_height
        # track id -> its newest (bottom, height, width) samples; insertion order = age.
        self._samples: dict[int, deque[tuple[float, float, float]]] = {}
        self._since_fit = 0
        self.slope = 0.0
        self.intercept = 0.0
        self.aspect = 0.0  # width / height
        self.spread = 1.0  # median relative residual of the kept samples
        self.min_height = 0.0
        self.rows = (0.0, 0.0)  # bottom rows it speaks for
        self.ready = False

    def __len__(self) -> int:
        return sum(len(v) for v in self._samples.values())

    def add(self, track_id: int, bottom: float, height: float, width: float) -> None:
        """One observation of a whole, upright object: its box's bottom row, height and
        width, pixels."""
        if height <= 0 or width <= 0:
            return
        if track_id not in self._samples:
            if len(self._samples) >= self.cfg.scale_max_tracks:
                del self._samples[next(iter(self._samples))]
            self._samples[track_id] = deque(maxlen=self.cfg.scale_samples_per_track)
        self._samples[track_id].append((bottom, height, width))
        self._since_fit += 1
        c = self.cfg
        if self._since_fit >= (c.scale_refit_every_ready if self.ready else c.scale_refit_every):
            self.fit()

    def fit(self) -> None:
        """Refit the line to the samples (quantile regression, ``scale_upper_quantile``)."""
        c = self.cfg
        self._since_fit = 0
        s = np.array([v for d in self._samples.values() for v in d], np.float64).reshape(-1, 3)
        if len(s) < c.scale_min_samples or len(self._samples) < c.scale_min_tracks:
            self.ready = False
            return
        y, h, w = s[:, 0], s[:, 1], s[:, 2]
        slope, intercept = _upper_line(
            y, h, c.scale_min_row_span * self.frame_height, c.scale_upper_quantile
        )
        resid = np.abs(h / np.maximum(slope * y + intercept, 1e-6) - 1.0)
        keep = resid <= np.quantile(resid, 1.0 - c.scale_trim)
        self.slope, self.intercept = slope, intercept
        self.spread = float(np.median(resid[keep]))
        self.aspect = float(np.median(w[keep] / h[keep]))
        self.min_height = float(h[keep].min())
        lo, hi = np.quantile(y[keep], (0.05, 0.95))
        margin = c.scale_row_margin * self.frame_height
        self.rows = (float(lo) - margin, float(hi) + margin)
        self.ready = self.spread <= (c.scale_keep_spread if self.ready else c.scale_ready_spread)

    def knows(self, bottom: float) -> bool:
        """Whether the model is ready and speaks for the row ``bottom``."""
        return self.ready and self.rows[0] <= bottom <= self.rows[1]

    def knows_all(self, bottoms: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """:meth:`knows` of every row in ``bottoms``."""
        out: npt.NDArray[np.bool_] = (bottoms >= self.rows[0]) & (bottoms <= self.rows[1])
        return out & self.ready

    def height_at(self, bottom: float) -> float:
        """Expected height, pixels, of a person whose box ends at row ``bottom``; never
        less than half the smallest height seen (above the horizon the line reaches 0)."""
        return max(self.slope * bottom + self.intercept, 0.5 * self.min_height)

    def heights_at(self, bottoms: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """:meth:`height_at` of every row in ``bottoms``."""
        out: npt.NDArray[np.float64] = np.maximum(
            self.slope * bottoms + self.intercept, 0.5 * self.min_height
        )
        return out

    def size_at(self, bottom: float) -> tuple[float, float]:
        """Expected ``(width, height)``, pixels, of a person whose box ends at ``bottom``."""
        h = self.height_at(bottom)
        return self.aspect * h, h

    def holds_one(self, box: Box) -> bool:
        """Whether ``box`` is no larger than one person standing on its bottom row (False
        where the model does not know that row)."""
        if not self.knows(box[3]):
            return False
        pw, ph = self.size_at(box[3])
        c = self.cfg
        return (
            boxes.width(box) <= c.scale_one_width * pw
            and boxes.height(box) <= c.scale_one_height * ph
        )


def _upper_line(
    y: npt.NDArray[np.float64], h: npt.NDArray[np.float64], min_span: float, upper: float
) -> tuple[float, float]:
    """The line below which ``upper`` of the samples lie (quantile regression, the pinball
    loss minimised over a grid of slopes, the intercept exact for each): pieces of people
    lie below the line of whole ones and do not pull it down."""
    if y.max() - y.min() < min_span:
        return 0.0, float(np.quantile(h, upper))
    top = float(np.quantile(h, 0.95)) / max(float(y.max() - y.min()), 1e-6)
    slopes = np.linspace(0.0, 2.0 * top, 81)
    r = h[None, :] - slopes[:, None] * y[None, :]  # (slopes, samples)
    intercepts = np.quantile(r, upper, axis=1)
    e = r - intercepts[:, None]
    loss = np.where(e > 0, upper * e, (upper - 1.0) * e).sum(axis=1)
    k = int(np.argmin(loss))
    return float(slopes[k]), float(intercepts[k])
