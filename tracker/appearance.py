"""Does a box look like a person? OpenCV's HOG people detector scored on the crop.

Motion says where something moves and how big it is; it cannot say what it is. A swaying
branch and a walker both move; a branch does not look like a person. The check scores a
box with the linear SVM of Dalal & Triggs ("Histograms of Oriented Gradients for Human
Detection", CVPR 2005) that OpenCV ships trained on INRIA people
(``cv2.HOGDescriptor.getDefaultPeopleDetector``): the box is padded to the detector's
1:2 window with the margin its training windows had (a 96-px person in a 128-px window),
resized to 64x128 and scored once (``w . x + b``: above 0 is the detector's own cut). No
sliding window, no pyramid: one descriptor per box, a fraction of a millisecond.

The object layer (:mod:`tracker.objects`) scores a candidate every 2 frames once it has
been seen moving long enough to be confirmed but has not travelled far enough yet, and a
confirmed track about once a second (``appearance_every_frames``); the mean of its scores
decides whether it looks like a person (``appearance_min_score``, ``Track.person``). A
candidate that looks like one is confirmed without having to travel
(``track_min_travel_fraction``): a person who turns or walks in depth counts at once;
anything else must travel first (a car does, a branch does not). The check needs OpenCV
4's HOG (issue #29 found it in OpenCV 4 only; the project pins OpenCV < 5);
:func:`available` says whether this OpenCV has it.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from . import boxes
from .types import Box

# The detector's window (pixels) and the share of its height a person fills in it: the
# box's larger side is scaled to that share of the window's height, centred.
_WINDOW = (64, 128)
_PERSON_SHARE = 96 / 128
_MIN_SIDE_PX = 4.0  # smaller boxes are not scored (the floor score)
FLOOR_SCORE = -10.0
"""The score of a box too small to be scored."""


def available() -> bool:
    """Whether this OpenCV has the HOG people detector (OpenCV 4's objdetect)."""
    return hasattr(cv2, "HOGDescriptor") and hasattr(cv2.HOGDescriptor, "getDefaultPeopleDetector")


class PersonScorer:
    """The HOG people detector's score of one box in a gray frame (higher: more a person).

    Raises RuntimeError where this OpenCV has no HOG detector (:func:`available`).
    """

    def __init__(self) -> None:
        if not available():
            raise RuntimeError(
                f"the appearance check needs OpenCV's HOG people detector, which OpenCV "
                f"{cv2.__version__} does not have (OpenCV 4.x has it); set "
                f"appearance_check=False"
            )
        self._hog = cv2.HOGDescriptor()
        detector = np.asarray(cv2.HOGDescriptor.getDefaultPeopleDetector(), np.float32).ravel()
        self._weights = detector[:-1]
        self._bias = float(detector[-1])

    def score(self, gray: npt.NDArray[np.uint8], box: Box) -> float:
        """The SVM score of ``box`` (pixels of ``gray``) in the detector's window."""
        w, h = boxes.width(box), boxes.height(box)
        if w < _MIN_SIDE_PX or h < _MIN_SIDE_PX:
            return FLOOR_SCORE
        win_h = max(h, w) / _PERSON_SHARE
        s = _WINDOW[1] / win_h
        cx, cy = boxes.centre(box)
        # The window centred on the box, mapped onto 64x128 (pixel centres: +0.5).
        m = np.array(
            [
                [s, 0.0, _WINDOW[0] / 2 - s * (cx - 0.5) - 0.5],
                [0.0, s, _WINDOW[1] / 2 - s * (cy - 0.5) - 0.5],
            ],
            np.float32,
        )
        crop = cv2.warpAffine(gray, m, _WINDOW, borderMode=cv2.BORDER_REPLICATE)
        features = np.asarray(self._hog.compute(crop), np.float32).ravel()
        return float(features @ self._weights) + self._bias
