"""Result types returned by ``Tracker.step`` (and by every baseline).

All results are immutable: arrays are private read-only copies, never views of the
tracker's internal buffers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

try:  # pydantic reads a TypedDict's fields (the service's message contract) from this one
    from typing_extensions import TypedDict
except ImportError:  # the library alone: the type is for the type checker only
    from typing import TypedDict

import numpy as np
import numpy.typing as npt

Box = tuple[float, float, float, float]
"""``(x1, y1, x2, y2)`` in pixels of the frame given to ``step``."""

TrackState = Literal["moving", "estimated"]

FloatArray = npt.NDArray[np.float32]
IntArray = npt.NDArray[np.int32]
BoolArray = npt.NDArray[np.bool_]


def frozen_array(a: npt.ArrayLike, dtype: npt.DTypeLike) -> npt.NDArray[np.generic]:
    """A read-only private copy of ``a`` as ``dtype``."""
    out = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


class TrackRecord(TypedDict):
    """A :class:`Track` as JSON (:meth:`Track.as_dict`): the box ``[x1, y1, x2, y2]``
    rounded to 0.1 px."""

    id: int
    box: list[float]
    state: TrackState
    estimator_frames_left: int
    n_points: int
    age: int
    person: bool | None


@dataclass(frozen=True)
class Track:
    """One object: a box with a stable id.

    ``state`` is ``"moving"`` while at least one of its points passes the moving-window test
    this frame, ``"estimated"`` while the memorized estimator holds it;
    ``estimator_frames_left`` counts down from ``estimation_frames`` in that state.
    ``person`` is the appearance check's verdict (:mod:`tracker.appearance`): whether the
    box looks like a person so far; None where the check is off or has not looked yet.
    ``origin``, in the first frame a track is reported only (None in the others), is the
    box of the detection it was born from, some frames before, while the tracker was still
    confirming it: where the object was first seen (a line it crossed in between is
    counted, :func:`tracker.counting.seed`). None too where that box is not of a like
    size (height and width within ``track_relink_height``): a piece, a head or a torso,
    that grew into the box, or a blob that spread.
    """

    id: int
    box: Box
    state: TrackState
    estimator_frames_left: int
    n_points: int
    age: int
    person: bool | None = None
    origin: Box | None = None

    def as_dict(self) -> TrackRecord:
        """JSON-ready: the box rounded to 0.1 px (the service's messages and the command
        line's output both use this)."""
        return {
            "id": self.id,
            "box": [round(v, 1) for v in self.box],
            "state": self.state,
            "estimator_frames_left": self.estimator_frames_left,
            "n_points": self.n_points,
            "age": self.age,
            "person": self.person,
        }


@dataclass(frozen=True)
class PointSet:
    """Per-point state for the ``N`` live points.

    Attributes
    ----------
    xy : (N, 2) float32, pixels, ``(x, y)``
    moving : (N,) bool, the moving-window flag ``D`` of eq. (3)
    estimator : (N,) int32, ``E`` of eq. (4), frames left; the point is reported while > 0
    track_id : (N,) int32, the track the point belongs to, -1 if none
    ids : (N,) int32, the point's own id, stable while it is tracked
    """

    xy: FloatArray
    moving: BoolArray
    estimator: IntArray
    track_id: IntArray
    ids: IntArray

    @staticmethod
    def empty() -> PointSet:
        return PointSet(
            xy=frozen_array(np.zeros((0, 2)), np.float32),  # type: ignore[arg-type]
            moving=frozen_array(np.zeros(0), np.bool_),  # type: ignore[arg-type]
            estimator=frozen_array(np.zeros(0), np.int32),  # type: ignore[arg-type]
            track_id=frozen_array(np.zeros(0), np.int32),  # type: ignore[arg-type]
            ids=frozen_array(np.zeros(0), np.int32),  # type: ignore[arg-type]
        )

    def __len__(self) -> int:
        return int(self.xy.shape[0])


@dataclass(frozen=True)
class GlobalMotion:
    """The camera's motion from the previous frame to this one.

    ``matrix`` is the 2x3 similarity transform mapping previous-frame pixels to this frame's;
    ``dx, dy`` its translation and ``rotation_deg``, ``scale`` the rest. ``valid`` is False
    when too few points agreed on a fit (the identity is then used).
    """

    matrix: tuple[tuple[float, float, float], tuple[float, float, float]]
    dx: float
    dy: float
    rotation_deg: float
    scale: float
    inliers: int
    valid: bool

    @staticmethod
    def identity(valid: bool = False) -> GlobalMotion:
        return GlobalMotion(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), 0.0, 0.0, 0.0, 1.0, 0, valid)


FrameFlag = Literal["lighting_change", "flow_failure"]


@dataclass(frozen=True)
class FrameResult:
    """What one ``step`` returns.

    ``flags`` names whole-frame events for which detection was suspended this frame (see
    the change guard in :mod:`tracker.pipeline`).
    """

    frame_index: int
    width: int
    height: int
    tracks: tuple[Track, ...]
    points: PointSet
    global_motion: GlobalMotion = field(default_factory=GlobalMotion.identity)
    flags: tuple[FrameFlag, ...] = ()

    @property
    def boxes(self) -> list[Box]:
        return [t.box for t in self.tracks]

    @property
    def xyxy(self) -> npt.NDArray[np.float64]:
        """The tracks' boxes as one read-only ``(N, 4)`` array of ``x1, y1, x2, y2``, in
        the order of :attr:`tracks` (for callers that work in numpy)."""
        boxes = np.reshape([t.box for t in self.tracks], (len(self.tracks), 4))
        return frozen_array(boxes, np.float64)  # type: ignore[return-value]

    @property
    def track_ids(self) -> npt.NDArray[np.int64]:
        """The tracks' ids as one read-only ``(N,)`` array, in the order of :attr:`xyxy`."""
        return frozen_array([t.id for t in self.tracks], np.int64)  # type: ignore[return-value]
