"""flowsentry's tracker: sparse optical flow with a moving window and a memorized estimator.

The method of Choi, Kang & Kim, "Moving Object Tracking Based on Sparse Optical Flow with
Moving Window and Target Estimator", Sensors 2022, 22, 2878 (doi:10.3390/s22082878), plus
objects with stable ids (foreground blobs from a camera-aligned background model, confirmed
by the moving points), camera-motion compensation and a whole-frame change guard. Pure:
stdlib, numpy and OpenCV only. ``demo_scene`` renders the synthetic scene with its ground
truth that the service's demo stream plays.
"""

from .config import TrackerConfig
from .draw import draw_result
from .pipeline import Tracker
from .synth import Scene, demo_scene
from .types import Box, FrameResult, GlobalMotion, PointSet, Track

__all__ = [
    "Box",
    "FrameResult",
    "GlobalMotion",
    "PointSet",
    "Scene",
    "Track",
    "Tracker",
    "TrackerConfig",
    "demo_scene",
    "draw_result",
]
__version__ = "0.1.0"
