"""A track's life in the object layer: its memory across frames, its phase, and the
track-level tests that read only its own record.

The stages of :class:`tracker.objects.ObjectTracker` (match, observe, confirm, report,
forget) read and update one :class:`TrackMemory` per track; :data:`Phase` is the one list
of the states a track goes through, derived from its flags so that no stage can set a
state the flags contradict. The slow test (``track_slow_frames``) and the stay rule
(``track_stay_ratio``) are its methods: each needs nothing but the track's record and
this frame's pixels.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from . import boxes
from .types import Box

Patches = Callable[[Box], tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]] | None]
"""A box's pixels in the current frame and in the background model."""
Template = tuple[Box, npt.NDArray[np.uint8], npt.NDArray[np.uint8]]
"""The stay rule's memory of a track: its box when it stopped, the frame's and the
background's pixels in it then."""


Phase = Literal["tentative", "seen", "merged", "lost", "gone"]
"""Where a track is in its life (:attr:`TrackMemory.phase`): ``tentative`` until it is
confirmed (stage 6); then, each frame, ``seen`` (matched to a detection of its own),
``merged`` (inside another object's detection), ``lost`` (no detection: it follows its
points or its velocity, for ``track_max_lost_frames`` at most); ``gone`` once joined into
another track (dropped at the end of the frame)."""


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
    # The box of the detection it was born from (reported as ``Track.origin``).
    origin: Box | None = None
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
    # Its reported box's place (bottom centre, pixels) and the frame it was reported in
    # (``track_place_hold``; None: not reported yet).
    place: tuple[float, float] | None = None
    place_frame: int = 0
    # Its last boxes' heights as measured (``track_place_height_frames``).
    heights: list[float] = field(default_factory=list)
    # The appearance check's scores of its box so far (sum, count) and the frame of the
    # next one (tracker/appearance.py).
    look_sum: float = 0.0
    looks: int = 0
    next_look: int = 0
    # The frame it was last measured on its own, and its box then (for relinking).
    seen: int = 0
    seen_box: Box = (0.0, 0.0, 0.0, 0.0)
    # The stay rule (``track_stay_ratio``, :meth:`stays`): its box when it stopped, the
    # frame's and the background's pixels in it then, and whether it stays.
    template: Template | None = None
    staying: bool = False
    # Whether it has been reported, and in the moving state (``track_hold_reported``).
    shown: bool = False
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

    def slow_test(self, flow: tuple[float, float] | None, alpha_px: float, frames: int) -> bool:
        """The slow test (``track_slow_frames``, here ``frames``; 0: off): whether, over its
        last frames seen on its own with no point moving, the median flow of all its points
        has carried it alpha, each third of those frames a quarter of alpha the same way (a
        sway turns back, a person who stops slows down), and its box has gone half of alpha
        that way too (points sliding along an edge of something that stands do not move its
        box). A walker far away or walking in depth goes on more slowly than any of its
        points' windows can tell. ``flow`` is this frame's (None: not seen on its own, or a
        point of it moving; the record starts again)."""
        if frames <= 0:
            return False
        if flow is None:
            self.slow_flows.clear()
            return False
        self.slow_flows.append((*flow, *boxes.centre(self.box)))
        del self.slow_flows[:-frames]
        if len(self.slow_flows) < frames:
            return False
        rec = np.asarray(self.slow_flows, np.float64)
        total = rec[:, :2].sum(axis=0)
        norm = float(np.hypot(*total))
        if norm < alpha_px:
            return False
        unit = total / norm
        thirds = [float(part.sum(axis=0) @ unit) for part in np.array_split(rec[:, :2], 3)]
        went = float((rec[-1, 2:] - rec[0, 2:]) @ unit)
        return min(thirds) >= alpha_px / 4 and went >= alpha_px / 2

    def template_now(self, patches: Patches | None, stay_ratio: float) -> Template | None:
        """Its box now, with copies of the frame's and the background's pixels in it
        (None: the stay rule is off, ``stay_ratio`` 0, or nothing there)."""
        if stay_ratio <= 0 or patches is None:
            return None
        p = patches(self.box)
        return None if p is None else (self.box, p[0].copy(), p[1].copy())

    def stays(self, patches: Patches | None, stay_ratio: float) -> bool:
        """The stay rule: whether the box it stopped in looks more like it did then than
        like the background there, by ``stay_ratio`` (``track_stay_ratio``: a person
        standing still is still there; where they left, the background is back). If so,
        it is held in that box."""
        if self.template is None or patches is None:
            return False
        box, then, backdrop = self.template
        p = patches(box)
        if p is None:
            return False
        # The same box: the same pixels, give or take the edge of the frame.
        h, w = min(p[0].shape[0], then.shape[0]), min(p[0].shape[1], then.shape[1])
        now = p[0][:h, :w].astype(np.int16)
        d_then = float(np.abs(now - then[:h, :w]).mean())
        d_background = float(np.abs(now - backdrop[:h, :w]).mean())
        if d_then >= stay_ratio * d_background:
            return False
        self.box = box
        return True
