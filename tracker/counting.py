"""Counting lines: when a track's place crosses a segment, and in which direction.

The one home of the rule: the service counts with it (``service/zones.py``) and the
evaluation computes the truth from ground-truth tracks and scores the tracker's crossings
with it (``flowsentry_eval``), so the two cannot drift apart.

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

``height_frames`` asks a second estimate of the feet to agree: the box's top plus the median
of the track's last ``height_frames`` box heights. A crossing counts only once both places,
the bottom edge and the top plus the usual height, have been confirmed on the new side. A
box whose bottom jumps while its top stays (the legs out of the mask for a few frames, a
shadow or a second person below it taken in) moves the first and not the second, and a
person who walks across moves both; where people walk towards or away from the camera
across a horizontal line such jumps were most of the crossings counted (docs/tracker.md,
"Counting lines"). A vertical line is the same either way (the two places share their x).
0 turns the second estimate off (the truth is counted so).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

from .types import Box

Point = tuple[float, float]
Side = Literal["left", "right"]
Direction = Literal["in", "out"]

MIN_LINE_LENGTH = 1e-3  # relative to the frame
DEFAULT_BAND = 0.04  # of the box height (docs/tracker.md, "Counting lines": chosen on every clip)
# Frames of heights behind the second estimate of the feet (docs/tracker.md, "Counting lines").
DEFAULT_HEIGHT_FRAMES = 25


@dataclass(frozen=True)
class Line:
    """A counting line (see the module docstring)."""

    name: str
    a: Point
    b: Point
    inbound: Side = "left"
    min_crossing: int = 2
    band: float = DEFAULT_BAND
    height_frames: int = DEFAULT_HEIGHT_FRAMES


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
class _Run:
    """One estimate of a track's place against one line: its confirmed side and the run of
    frames on one side that may change it."""

    side: Side | None = None  # confirmed side
    run_side: Side | None = None
    run: int = 0


def _side(dist: float, band_px: float) -> Side | None:
    """The side of a line a place ``dist`` pixels from it is on (signed: negative is left;
    None: within ``band_px`` of it)."""
    if abs(dist) < band_px:
        return None
    return "left" if dist < 0 else "right"


def _follow(r: _Run, s: Side | None, min_crossing: int) -> None:
    """Extend or break ``r``'s run with this frame's side ``s``; confirm the side after
    ``min_crossing`` frames on it. A frame on the line (None) does neither."""
    if s is None:
        return
    if s == r.run_side:
        r.run += 1
    else:
        r.run_side, r.run = s, 1
    if r.run >= min_crossing:
        r.side = s


@dataclass
class LineState:
    """One track's state against one line."""

    bottom: _Run = field(default_factory=_Run)  # the bottom centre
    top: _Run = field(default_factory=_Run)  # the top plus the usual height
    heights: deque[float] = field(default_factory=deque)  # the last ones, oldest first
    ranked: list[float] = field(default_factory=list)  # the same, in increasing order
    side: Side | None = None  # the side both estimates last agreed on
    last_on_side: Point | None = None  # the last bottom centre on that side


def _usual_height(state: LineState, h: float, frames: int) -> float:
    """The median of the track's last ``frames`` box heights, ``h`` (this frame's) the
    newest (kept sorted as they come: no sort per frame)."""
    state.heights.append(h)
    bisect.insort(state.ranked, h)
    while len(state.heights) > frames:
        del state.ranked[bisect.bisect_left(state.ranked, state.heights.popleft())]
    r, n = state.ranked, len(state.ranked)
    return r[n // 2] if n % 2 else (r[n // 2 - 1] + r[n // 2]) / 2.0


def _distance(line: Line, x: float, y: float, width: int, height: int) -> float:
    """The signed distance, pixels, of pixel ``(x, y)`` from ``line`` (negative: left)."""
    dx, dy = (line.b[0] - line.a[0]) * width, (line.b[1] - line.a[1]) * height
    across = dy * (x - line.a[0] * width)
    return (dx * (y - line.a[1] * height) - across) / max(math.hypot(dx, dy), 1e-9)


def seed(state: LineState, line: Line, origin: Box, box: Box, width: int, height: int) -> None:
    """Start a track's fresh state against ``line`` on the side its ``origin`` (the box it
    was born from, :attr:`tracker.types.Track.origin`) was on, as if its place had been
    confirmed there. A track is reported only once the tracker has confirmed it, some
    frames after it was born, and an object that crossed the line in between is counted
    then (its path from the origin's place crossing the segment, ``min_crossing`` frames on
    the new side as usual). Both estimates of the feet at birth must agree, as a
    crossing's do: the origin's bottom, and its top plus the first reported ``box``'s
    height (a track is often born from a piece, a head or a torso, whose box then grows
    down to the feet). The state stays as it was where they do not, where the origin's
    place is within the band, or where ``box`` is back on the origin's side (the track
    then confirms its side itself)."""
    x1, y1, x2, y2 = origin
    cx, bottom, h = (x1 + x2) / 2.0, min(y2, height), box[3] - box[1]
    s = _side(_distance(line, cx, bottom, width, height), line.band * (y2 - y1))
    feet = _side(_distance(line, cx, min(y1 + h, height), width, height), line.band * h)
    now_x, now_y = (box[0] + box[2]) / 2.0, min(box[3], height)
    now = _side(_distance(line, now_x, now_y, width, height), line.band * h)
    if s is None or s != feet or now == s:
        return
    state.bottom = _Run(s, s, line.min_crossing)
    state.top = _Run(s, s, line.min_crossing)
    state.side, state.last_on_side = s, (cx / width, bottom / height)


def step(state: LineState, line: Line, box: Box, width: int, height: int) -> Direction | None:
    """Follow a track's side of ``line`` with its ``box`` this frame (the frame is ``width``
    x ``height``); the direction of a crossing counted now."""
    x1, y1, x2, y2 = box
    h, cx, bottom = y2 - y1, (x1 + x2) / 2.0, min(y2, height)
    s = _side(_distance(line, cx, bottom, width, height), line.band * h)
    _follow(state.bottom, s, line.min_crossing)
    agreed = state.bottom.side
    if line.height_frames > 0:
        usual = _usual_height(state, h, line.height_frames)
        top = min(y1 + usual, height)
        _follow(
            state.top,
            _side(_distance(line, cx, top, width, height), line.band * usual),
            line.min_crossing,
        )
        agreed = agreed if agreed == state.top.side else None
    p = (cx / width, bottom / height)
    way: Direction | None = None
    if agreed is not None and agreed != state.side:
        if state.side is not None and segments_cross(state.last_on_side or p, p, line.a, line.b):
            way = "in" if agreed == line.inbound else "out"
        state.side = agreed
    if s is not None and s == state.side:
        state.last_on_side = p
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
    tracks: Mapping[int, Iterable[tuple[int, Box]]],
    line: Line,
    width: int,
    height: int,
    origins: Mapping[int, Box | None] | None = None,
) -> Counts:
    """The crossings of ``line`` by tracks ``{id: [(frame, box), ...]}`` (frames in
    increasing order; a frame missing from a track's list is a frame it was not seen),
    each started from its origin in ``origins`` (its first report's ``Track.origin``)
    where it has one (:func:`seed`)."""
    out = Counts()
    for tid, seq in tracks.items():
        st = LineState()
        for k, (frame, box) in enumerate(seq):
            if k == 0 and origins and (origin := origins.get(tid)) is not None:
                seed(st, line, origin, box, width, height)
            way = step(st, line, box, width, height)
            if way == "in":
                out.into += 1
            elif way == "out":
                out.out += 1
            if way is not None:
                out.events.append((frame, tid, way))
    return out
