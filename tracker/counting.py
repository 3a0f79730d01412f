"""Counting lines: when a track's place crosses a segment, and in which direction.

The one home of the rule: the service counts with it (``service/zones.py``) and the
evaluation computes the truth from ground-truth tracks and scores the tracker's crossings
with it (``tracker.eval``), so the two cannot drift apart.

Coordinates are relative to the frame (0-1, x right, y down). A track's *place* is the
bottom centre of its box (where the feet are: the convention of Frigate, supervision and
DeepStream). A line goes from ``a`` to ``b``; ``inbound`` is the side ("left" or "right",
as seen standing at ``a`` looking at ``b`` in the picture) a track enters by crossing it.
A crossing counts once the place has been ``min_crossing`` frames on one side and then
``min_crossing`` frames on the other, and its path crossed the segment itself (not the
line's extension).

``band`` adds a dead band along the line: a place closer to the line than ``band`` times
the track's box height is on neither side (it neither extends nor breaks a run). A box's
bottom edge jitters by a few per cent of its height from frame to frame (a foot or a shadow
in or out of the foreground mask); where people walk *along* a line, the rule without a
band counts that jitter as crossings back and forth (on MOT17-09's y = 0.65 line, 35
counted against 17 true ones). The band is relative to the box, so it means the same on
any camera; the truth (exact ground-truth boxes) is computed with ``band = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

from .types import Box

Point = tuple[float, float]
Side = Literal["left", "right"]
Direction = Literal["in", "out"]

MIN_LINE_LENGTH = 1e-3  # relative to the frame
DEFAULT_BAND = 0.04  # of the box height (docs/tracker.md, "Counting lines": chosen on every clip)


@dataclass(frozen=True)
class Line:
    """A counting line (see the module docstring)."""

    name: str
    a: Point
    b: Point
    inbound: Side = "left"
    min_crossing: int = 2
    band: float = DEFAULT_BAND


def place(box: Box, width: int, height: int) -> Point:
    """A box's place: its bottom centre, relative to the frame (the bottom clipped to it)."""
    x1, _, x2, y2 = box
    return ((x1 + x2) / 2.0 / width, min(y2, height) / height)


def _cross(o: Point, a: Point, b: Point) -> float:
    """The cross product (a - o) x (b - o)."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _within(a: Point, b: Point, c: Point) -> bool:
    """Whether ``c``, on the line a-b, lies between a and b."""
    return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])


def segments_cross(p1: Point, p2: Point, q1: Point, q2: Point) -> bool:
    """Whether segments p1-p2 and q1-q2 share a point (touching counts)."""
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    ends = ((d1, q1, q2, p1), (d2, q1, q2, p2), (d3, p1, p2, q1), (d4, p1, p2, q2))
    return any(d == 0 and _within(a, b, c) for d, a, b, c in ends)


def line_problem(a: Point, b: Point) -> str | None:
    """Why ``a``-``b`` is not a usable line (None: it is)."""
    if any(not (0.0 <= v <= 1.0) for v in (*a, *b)):
        return "points are relative to the frame: every coordinate in [0, 1]"
    if math.dist(a, b) < MIN_LINE_LENGTH:
        return "the line has (almost) no length"
    return None


@dataclass
class LineState:
    """One track's state against one line."""

    side: Side | None = None  # confirmed side
    run_side: Side | None = None
    run: int = 0
    last_out: Point | None = None  # the last place outside the band
    last_on_side: Point | None = None  # the place on the confirmed side before the run


def step(
    state: LineState, line: Line, p: Point, box_height: float, width: int, height: int
) -> Direction | None:
    """Follow a track's side of ``line`` with its place ``p`` this frame (``box_height``:
    its box's height, pixels, for the band; the frame is ``width`` x ``height``); the
    direction of a crossing counted now."""
    ax, ay = line.a[0] * width, line.a[1] * height
    dx, dy = (line.b[0] - line.a[0]) * width, (line.b[1] - line.a[1]) * height
    dist = (dx * (p[1] * height - ay) - dy * (p[0] * width - ax)) / max(math.hypot(dx, dy), 1e-9)
    if abs(dist) < line.band * box_height:
        return None  # on the line: neither side
    s: Side = "left" if dist < 0 else "right"
    prev, state.last_out = state.last_out, p
    if s == state.run_side:
        state.run += 1
    else:
        if state.side is not None and s != state.side and state.run_side == state.side:
            state.last_on_side = prev
        state.run_side, state.run = s, 1
    if state.run < line.min_crossing:
        return None
    way: Direction | None = None
    if state.side is None:
        state.side = s
    elif s != state.side:
        start = state.last_on_side or p
        if segments_cross(start, p, line.a, line.b):
            way = "in" if s == line.inbound else "out"
        state.side = s
    return way


@dataclass
class Counts:
    """A line's crossings by direction."""

    into: int = 0
    out: int = 0
    events: list[tuple[int, int, Direction]] = field(default_factory=list)  # frame, id, way

    def as_dict(self) -> dict[str, int]:
        return {"in": self.into, "out": self.out}


def count_tracks(
    tracks: Mapping[int, Iterable[tuple[int, Box]]], line: Line, width: int, height: int
) -> Counts:
    """The crossings of ``line`` by tracks ``{id: [(frame, box), ...]}`` (frames in
    increasing order; a frame missing from a track's list is a frame it was not seen)."""
    out = Counts()
    for tid, seq in tracks.items():
        st = LineState()
        for frame, box in seq:
            way = step(st, line, place(box, width, height), box[3] - box[1], width, height)
            if way == "in":
                out.into += 1
            elif way == "out":
                out.out += 1
            if way is not None:
                out.events.append((frame, tid, way))
    return out
