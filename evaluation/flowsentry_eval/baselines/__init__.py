"""The paper's baselines behind the same ``step(gray) -> FrameResult`` interface as ``Tracker``.

* :class:`LKBaseline` - Shi-Tomasi + pyramidal LK, a point is moving when its frame-to-frame
  displacement exceeds a threshold; grouped and boxed exactly like ours (it is our pipeline
  with a one-frame window and no estimator), so the comparison isolates those two parts.
* :class:`FarnebackBaseline` - dense Farneback flow, magnitude threshold, connected components.
* :class:`HOGBaseline` - OpenCV's default HOG people detector.
* :class:`HaarBaseline` - OpenCV's full-body Haar cascade.
* :class:`MOG2Baseline` - MOG2 background subtraction + connected components.

Detectors without identities report every box with ``id = -1``.
"""

from .detectors import (
    FarnebackBaseline,
    HaarBaseline,
    HOGBaseline,
    LKBaseline,
    MOG2Baseline,
)

__all__ = ["FarnebackBaseline", "HOGBaseline", "HaarBaseline", "LKBaseline", "MOG2Baseline"]
