"""Zones and lines of a stream, and what the tracks do with them, frame by frame.

Coordinates are relative to the frame (0-1, x right, y down), so a definition survives a
change of the camera's resolution. A track's *place* is the bottom centre of its box
(where the feet are: the convention of Frigate, supervision and DeepStream).

- A **zone** is a simple polygon. A track is in it once its place has been inside for
  ``inertia`` consecutive frames, and leaves after as many frames outside (against jitter
  at the edge). A track the estimator holds (stopped or hidden) keeps its box, so it stays
  in its zone. ``loiter_s`` > 0: the track is *loitering* once it has been in the zone that
  long. A ``mask`` zone hides what is in it: a track whose place is inside is not reported.
- A **line** counts the tracks whose place crosses it, by direction: the rule, its
  ``inbound`` side, ``min_crossing`` frames each side, its dead ``band`` and the second
  estimate of the feet over ``height_frames``, is the library's (:mod:`tracker.counting`),
  which the evaluation scores with too; a track starts from where it was born
  (``Track.origin``), so a crossing made while the tracker was confirming it counts.

No web framework here: the schemas validate requests with :func:`polygon_problem` and
:func:`line_problem`, the worker runs :class:`Analytics`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Literal

from tracker import Track
from tracker.counting import (
    Direction,
    Line,
    LineState,
    Point,
    line_problem,
    seed,
    segments_cross,
    step,
)
from tracker.counting import place as box_place

from .messages import Heading, LineCounts, Place, TrackAnalytics, ZoneOccupancy

__all__ = ["Analytics", "Line", "Zone", "line_problem", "place", "polygon_problem"]

MAX_POINTS = 100  # per polygon
ZoneKind = Literal["zone", "mask"]  # a mask: nothing whose place is inside is reported
HISTORY = 10  # places kept per track, for the direction of travel


@dataclass(frozen=True)
class Zone:
    name: str
    points: tuple[Point, ...]
    kind: ZoneKind = "zone"
    inertia: int = 3
    loiter_s: float = 0.0


def polygon_problem(points: list[Point]) -> str | None:
    """Why ``points`` is not a usable zone (None: it is)."""
    if not 3 <= len(points) <= MAX_POINTS:
        return f"a zone needs 3 to {MAX_POINTS} points, got {len(points)}"
    if any(not (0.0 <= v <= 1.0) for p in points for v in p):
        return "points are relative to the frame: every coordinate in [0, 1]"
    n = len(points)
    edges = [(points[i], points[(i + 1) % n]) for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # neighbours share a corner
            if segments_cross(*edges[i], *edges[j]):
                return f"the polygon intersects itself (edges {i} and {j})"
    if abs(_area(points)) < 1e-6:
        return "the polygon has no area"
    return None


def place(track: Track, width: int, height: int) -> Point:
    """The track's place: its box's bottom centre, relative to the frame."""
    return box_place(track.box, width, height)


@dataclass
class _Membership:
    inside_run: int = 0
    outside_run: int = 0
    member: bool = False
    since: float = 0.0


# A track the tracker stops reporting for a while (held too briefly, a box implausible for
# a frame) keeps its side of each line this long, seconds: back with the same id, a
# crossing made across the gap counts, as flowsentry_eval counts the same tracks.
LINE_MEMORY_S = 10.0


@dataclass
class _TrackState:
    history: deque[tuple[float, Point]] = field(default_factory=lambda: deque(maxlen=HISTORY))
    zones: dict[str, _Membership] = field(default_factory=dict)
    lines: dict[str, LineState] = field(default_factory=dict)


class Analytics:
    """A stream's zones and lines applied to its tracks, one frame after the other."""

    def __init__(self, zones: list[Zone], lines: list[Line]) -> None:
        self.zones = [z for z in zones if z.kind == "zone"]
        self.masks = [z for z in zones if z.kind == "mask"]
        self.lines = lines
        self.counts = {ln.name: {"in": 0, "out": 0} for ln in lines}
        self._tracks: dict[int, _TrackState] = {}
        # The line states of tracks not reported lately: (when last seen, states).
        self._gone: dict[int, tuple[float, dict[str, LineState]]] = {}

    @classmethod
    def of(
        cls,
        zones: list[dict[str, Any]],
        lines: list[dict[str, Any]],
        counts: dict[str, dict[str, int]] | None = None,
    ) -> Analytics:
        """From a stream's stored definitions (``StreamSpec.zones`` / ``lines``) and the
        counts saved for its lines (``StreamSpec.line_counts``)."""
        a = cls(
            [Zone(**{**z, "points": tuple(tuple(p) for p in z["points"])}) for z in zones],
            [Line(**{**ln, "a": tuple(ln["a"]), "b": tuple(ln["b"])}) for ln in lines],
        )
        for name, c in (counts or {}).items():
            if name in a.counts:
                a.counts[name] = {"in": int(c.get("in", 0)), "out": int(c.get("out", 0))}
        return a

    @property
    def active(self) -> bool:
        """Whether there is anything to report: zones or lines (masks only hide tracks)."""
        return bool(self.zones or self.lines)

    def forget_tracks(self) -> None:
        """The tracker restarted (its ids start again): no track state carries over."""
        self._tracks.clear()
        self._gone.clear()

    def reset_counts(self) -> None:
        self.counts = {ln.name: {"in": 0, "out": 0} for ln in self.lines}

    def carry_counts(self, old: Analytics) -> None:
        """Take over the counts of ``old``'s lines that have the same names as these."""
        for name, c in old.counts.items():
            if name in self.counts:
                self.counts[name] = dict(c)

    def visible(self, tracks: tuple[Track, ...], width: int, height: int) -> list[Track]:
        """The tracks outside every mask."""
        return [
            t
            for t in tracks
            if not any(_inside(place(t, width, height), m.points) for m in self.masks)
        ]

    def update(
        self, tracks: list[Track], width: int, height: int, t: float
    ) -> tuple[dict[int, TrackAnalytics], Place]:
        """Per track (by id): ``zones`` (names it is in), ``loitering`` (names),
        ``direction`` (``angle_deg``, 0 = right, 90 = down, and ``speed_px_s``; None until
        it has moved for two frames), ``crossed`` (the crossings it made in this frame:
        ``{"line", "direction": "in" | "out"}``); and for the frame: per zone its
        occupancy and tracks, per line its cumulative ``in`` / ``out``."""
        seen = {tr.id for tr in tracks}
        for tid in [tid for tid in self._tracks if tid not in seen]:
            self._gone[tid] = (t, self._tracks.pop(tid).lines)
        if self._gone:
            self._gone = {k: v for k, v in self._gone.items() if t - v[0] <= LINE_MEMORY_S}
        per_track: dict[int, TrackAnalytics] = {}
        for tr in tracks:
            st = self._tracks.get(tr.id)
            if st is None:
                st = self._tracks[tr.id] = _TrackState()
                if tr.id in self._gone:  # back after a gap: on the side it was
                    st.lines = self._gone.pop(tr.id)[1]
            p = place(tr, width, height)
            st.history.append((t, p))
            per_track[tr.id] = {
                "zones": [z.name for z in self.zones if self._zone_step(st, z, p, t)],
                "loitering": [
                    z.name
                    for z in self.zones
                    if z.loiter_s > 0
                    and st.zones[z.name].member
                    and t - st.zones[z.name].since >= z.loiter_s
                ],
                "direction": _direction(st.history, width, height),
                "crossed": [
                    {"line": ln.name, "direction": way}
                    for ln in self.lines
                    if (way := self._line_step(st, ln, tr, width, height)) is not None
                ],
            }
        zones: dict[str, ZoneOccupancy] = {
            z.name: {
                "occupancy": sum(z.name in d["zones"] for d in per_track.values()),
                "tracks": sorted(i for i, d in per_track.items() if z.name in d["zones"]),
            }
            for z in self.zones
        }
        lines: dict[str, LineCounts] = {
            name: {"in": c["in"], "out": c["out"]} for name, c in self.counts.items()
        }
        return per_track, {"zones": zones, "lines": lines}

    def _zone_step(self, st: _TrackState, z: Zone, p: Point, t: float) -> bool:
        m = st.zones.setdefault(z.name, _Membership())
        if _inside(p, z.points):
            m.inside_run, m.outside_run = m.inside_run + 1, 0
            if not m.member and m.inside_run >= z.inertia:
                m.member, m.since = True, t
        else:
            m.inside_run, m.outside_run = 0, m.outside_run + 1
            if m.member and m.outside_run >= z.inertia:
                m.member = False
        return m.member

    def _line_step(
        self, st: _TrackState, ln: Line, tr: Track, width: int, height: int
    ) -> Direction | None:
        """Follow the track's side of ``ln``; the direction of a crossing counted now. A
        track first reported (its ``origin`` set) starts on the side it was born on."""
        state = st.lines.get(ln.name)
        if state is None:
            state = st.lines[ln.name] = LineState()
            if tr.origin is not None:
                seed(state, ln, tr.origin, tr.box, width, height)
        way = step(state, ln, tr.box, width, height)
        if way is not None:
            self.counts[ln.name][way] += 1
        return way


def _area(points: list[Point] | tuple[Point, ...]) -> float:
    return 0.5 * sum(
        points[i][0] * points[(i + 1) % len(points)][1]
        - points[(i + 1) % len(points)][0] * points[i][1]
        for i in range(len(points))
    )


def _inside(p: Point, poly: tuple[Point, ...]) -> bool:
    """Even-odd ray casting."""
    x, y = p
    inside = False
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _direction(history: deque[tuple[float, Point]], width: int, height: int) -> Heading | None:
    if len(history) < 3:
        return None
    (t0, a), (t1, b) = history[0], history[-1]
    if t1 <= t0:
        return None
    dx, dy = (b[0] - a[0]) * width, (b[1] - a[1]) * height
    return {
        "angle_deg": round(math.degrees(math.atan2(dy, dx)) % 360.0, 1),
        "speed_px_s": round(math.hypot(dx, dy) / (t1 - t0), 1),
    }
