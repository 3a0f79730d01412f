"""A track's life in the object layer: its memory across frames and its phase.

The stages of :class:`tracker.objects.ObjectTracker` (match, observe, confirm, report,
forget) read and update one :class:`TrackMemory` per track; :data:`Phase` is the one list
of the states a track goes through, derived from its flags so that no stage can set a
state the flags contradict.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from .types import Box

Template = tuple[Box, npt.NDArray[np.uint8], npt.NDArray[np.uint8]]
"""The stay rule's memory of a track: its box when it stopped, the frame's and the
background's pixels in it then."""


Phase = Literal["tentative", "seen", "merged", "lost", "gone"]
"""Where a track is in its life (:attr:`TrackMemory.phase`): ``tentative`` until it is confirmed
(stage 6); then, each frame, ``seen`` (matched to a detection of its own), ``merged``
(inside another object's detection), ``lost`` (no detection: it follows its points or
its velocity, for ``track_max_lost_frames`` at most); ``gone`` once joined into another
track (dropped at the end of the frame)."""


@dataclass
class TrackMemory:
    """A track's memory across frames (the object layer's own; :class:`tracker.types.Track`
    is what is reported). The stages of :class:`tracker.objects.ObjectTracker` set its
    flags and counters; :attr:`phase` reads them as one state."""

    id: int
    box: Box
    size: tuple[float, float]
    frames_left: int = 0
    velocity: tuple[float, float] = (0.0, 0.0)
    age: int = 0
    lost: int = 0
    moving_frames: int = 0  # frames matched to a detection in which one of its points moved
    n_points: int = 0
    moving: bool = False
    confirmed: bool = False
    merged: bool = False
    merged_frames: int = 0  # consecutive frames inside another object's detection
    gone: bool = False  # joined into another track this frame (dropped by _forget)
    # Its points' median flow summed since it was born (camera motion removed; its box's
    # smoothed motion in frames it has no point at all), and the farthest that has carried
    # it, pixels: how far the object has travelled. A walker's or a car's points go on; a
    # swaying branch's go back and forth and cancel out.
    drift: tuple[float, float] = (0.0, 0.0)
    travel: float = 0.0
    # Its last boxes' top and bottom edges, each moved on by the track's velocity since
    # (for the reported box's vertical envelope, ``track_envelope_frames``).
    edges: list[tuple[float, float]] = field(default_factory=list)
    # The smoothed width its reported box was given the frame before (0: none yet;
    # ``track_width_smoothing``).
    shown_width: float = 0.0
    # The appearance check's scores of its box so far (sum, count) and the frame of the
    # next one (tracker/appearance.py).
    look_sum: float = 0.0
    looks: int = 0
    next_look: int = 0
    # The frame it was last measured on its own, and its box then (for relinking).
    seen: int = 0
    seen_box: Box = (0.0, 0.0, 0.0, 0.0)
    # The stay rule (``track_stay_ratio``, :meth:`ObjectTracker._stays`): its box when it
    # stopped, the frame's and the background's pixels in it then, and whether it stays.
    template: Template | None = None
    staying: bool = False
    # Whether it has been reported in the moving state (``track_hold_reported``).
    shown_moving: bool = False
    # The median flow of all its points and its box's centre in each of its last frames
    # seen on its own with no point moving (the slow test, ``track_slow_frames``), and
    # whether that test passed this frame.
    slow_flows: list[tuple[float, float, float, float]] = field(default_factory=list)
    slow: bool = False

    @property
    def phase(self) -> Phase:
        """Its :data:`Phase`, from the flags and counters the stages set."""
        if self.gone:
            return "gone"
        if not self.confirmed:
            return "tentative"
        if self.merged:
            return "merged"
        return "lost" if self.lost else "seen"

    def heading(self) -> tuple[float, float]:
        """Its mean velocity since it was born, pixels per frame."""
        return (self.drift[0] / max(self.age, 1), self.drift[1] / max(self.age, 1))
