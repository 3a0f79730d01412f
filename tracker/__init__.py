"""flowsentry's tracker: sparse optical flow with a moving window and a memorized estimator.

The method of Choi, Kang & Kim, "Moving Object Tracking Based on Sparse Optical Flow with
Moving Window and Target Estimator", Sensors 2022, 22, 2878 (doi:10.3390/s22082878), plus
objects with stable ids (foreground blobs from a camera-aligned background model, confirmed
by the moving points), camera-motion compensation and a whole-frame change guard. Pure:
stdlib, numpy and OpenCV only. ``demo_scene``, ``street_scene``, ``nuisance_scene`` and
``random_scene`` render synthetic scenes with their ground truth (the service's demo stream
plays the first); ``boxes`` is the box geometry (IoU, containment, centres) the evaluation
and the baselines build on; ``counting`` the counting lines' rule (the service's and the
evaluation's); ``appearance`` the optional check of whether a box looks like a person;
``corners`` where feature points go (``PointGenerator``: another generator can be given to
the tracker).
"""

from . import appearance, boxes, corners, counting
from .config import TrackerConfig
from .corners import PointGenerator
from .draw import draw_result
from .nuisance import NuisancePicture
from .nuisance_fx import NUISANCE_KINDS, Nuisance
from .pipeline import Tracker, as_gray, foreground_factor, processing_factor, reduced_size
from .synth import Scene, demo_scene, nuisance_scene, random_scene, street_scene
from .types import (
    Box,
    FrameFlag,
    FrameResult,
    GlobalMotion,
    PointSet,
    Track,
    TrackRecord,
    TrackState,
)

__all__ = [
    "NUISANCE_KINDS",
    "Nuisance",
    "NuisancePicture",
    "PointGenerator",
    "appearance",
    "boxes",
    "corners",
    "counting",
    "Box",
    "FrameFlag",
    "FrameResult",
    "GlobalMotion",
    "PointSet",
    "Scene",
    "Track",
    "TrackRecord",
    "TrackState",
    "Tracker",
    "TrackerConfig",
    "as_gray",
    "demo_scene",
    "draw_result",
    "foreground_factor",
    "nuisance_scene",
    "processing_factor",
    "random_scene",
    "reduced_size",
    "street_scene",
]
__version__ = "0.1.0"
