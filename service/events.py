"""Object events with a lifecycle, from a stream's tracks, frame by frame (the worker runs
:class:`Events`; the fields are :class:`service.model.Event`).

- ``new``: once a confirmed track has been reported (outside every mask) in
  ``min_frames`` frames (the service's ``FLOWSENTRY_EVENT_MIN_FRAMES``, 5): the event
  starts at its first report and carries what happened since (zones, crossings); a track
  reported in fewer frames, a glimpse or a sliver of a swaying tree, makes no event at all
  (docs/service.md, "Five frames before an event");
- ``update``: something a site acts on changed (``changes`` says what, from
  :data:`service.model.EVENT_CHANGES`): a zone ``entered`` or ``left``, a line ``crossed``,
  the object became ``stationary`` (held still by the estimator for ``STILL_S``: it stopped,
  or it is hidden) or ``moving`` again (moving for ``STILL_S``), ``loitering`` started;
- ``end``: the track is no longer reported, or the tracker restarted (new configuration),
  or the stream stopped.

A held track keeps its box (the paper's estimator), so it keeps its zones and stays one
event: a person who stops behind a pillar is not reported as gone and back.

Snapshots: each event keeps a picture of the frame at which its object was seen best (the
largest box, halved when the box touches the frame's edge, where the object is cut, and
weighed 0.7 while the estimator holds it, when it may be hidden): the caller's ``grab``
makes the picture (the worker: a reduced colour copy, so that no decoded frame is held), at
the event's first frame and then whenever the view is ``SNAPSHOT_GAIN`` better than the
picture kept. :meth:`Events.snapshots_due` hands the picture out to be encoded at once,
then a better one at most every ``SNAPSHOT_EVERY_S``, and at the end when a better one is
left. At most ``MAX_KEPT`` pictures are kept per stream, however many objects there are (a
better view of an object that has its picture waits for a free place; its first is always
taken, and handed out at once).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from tracker import Track, TrackState, boxes

from .messages import Change, EventMessage, TrackAnalytics
from .model import Event, EventKind
from .zones import place

STILL_S = 1.0  # held (or moving) this long before "stationary" (or "moving")
PATH_PERIOD_S = 0.5  # at most one place per half second in an event's positions
PATH_POINTS = 20  # the latest places kept
SNAPSHOT_EVERY_S = 2.0
SNAPSHOT_GAIN = 1.1  # a view this much better replaces the picture kept
MAX_KEPT = 3  # distinct pictures kept per stream


@dataclass(frozen=True)
class SnapshotDue:
    """A picture to encode for an event: ``picture`` (what the caller's ``grab`` made) with
    ``box`` drawn (pixels of a ``width`` x ``height`` frame)."""

    event_id: str
    picture: Any
    box: tuple[float, float, float, float]
    width: int
    height: int


@dataclass
class _Live:
    event: Event
    track: Track  # the latest (its JSON is made only for a message)
    still_since: float | None = None
    moving_since: float | None = None
    best_score: float = 0.0  # of the picture kept (or, none kept, of the last encoded)
    best: tuple[Any, tuple[float, float, float, float]] | None = None  # not yet encoded
    snapped: bool = False
    snap_t: float = -math.inf
    frames: int = 1  # frames reported so far
    announced: bool = False  # its ``new`` sent (after ``min_frames`` reported frames)


def view_score(
    box: tuple[float, float, float, float],
    state: TrackState,
    width: int,
    height: int,
    edge_px: float = boxes.EDGE_PX,
) -> float:
    """How well a box shows its object, for the choice of the snapshot (module docstring);
    ``edge_px``: a box side this close to the frame's edge is cut by it (the tracker's rule,
    :data:`tracker.boxes.EDGE_PX`, in the pixels of the frame: times the tracker's
    processing factor where it reduces the frame)."""
    cut = boxes.touches_border(box, (width, height), edge_px)
    return boxes.area(box) * (0.5 if cut else 1.0) * (0.7 if state == "estimated" else 1.0)


class Events:
    """One stream's live events; :meth:`step` once per frame gives the messages to send."""

    def __init__(self, stream_id: str, min_frames: int = 1) -> None:
        self.stream_id = stream_id
        self.min_frames = max(1, min_frames)
        self._live: dict[int, _Live] = {}
        self._ended: list[_Live] = []  # ended with a better picture still to encode

    def step(
        self,
        tracks: list[Track],
        analytics: dict[int, TrackAnalytics],
        t: float,
        width: int,
        height: int,
        grab: Callable[[], Any] | None = None,
        edge_px: float = boxes.EDGE_PX,
    ) -> list[EventMessage]:
        """The ``event`` messages of this frame. ``tracks``: the reported ones; ``analytics``:
        :meth:`service.zones.Analytics.update`'s per-track dict (empty without zones or
        lines); ``grab()``: this frame's picture for the snapshots, called at most once,
        only when an event needs it (None: no snapshots); ``edge_px``: as for
        :func:`view_score`."""
        messages: list[EventMessage] = []
        picture: list[Any] = []  # grabbed once, shared by the events that keep it
        kept = set()
        if grab is not None:
            kept = {id(lv.best[0]) for lv in (*self._live.values(), *self._ended) if lv.best}
        seen = {tr.id for tr in tracks}
        for tid in [i for i in self._live if i not in seen]:
            gone = self._live.pop(tid)
            if gone.announced:  # a track gone before its event began leaves nothing
                messages.append(self._end(gone, t))
        for tr in tracks:
            info = analytics.get(tr.id)
            live = self._live.get(tr.id)
            if live is None:
                live = self._live[tr.id] = self._start(tr, t, width, height)
            else:
                live.frames += 1
            changes = self._advance(live, tr, info, t)
            if not live.announced and live.frames >= self.min_frames:
                live.announced = True
                messages.append(_message("new", live, []))
            elif live.announced and changes:
                messages.append(_message("update", live, changes))
            if grab is not None and live.announced:
                score = view_score(tr.box, tr.state, width, height, edge_px)
                first = not live.snapped and live.best is None
                room = bool(picture) or len(kept) < MAX_KEPT or first
                if score > 0 and score >= live.best_score * SNAPSHOT_GAIN and room:
                    picture = picture or [grab()]
                    kept.add(id(picture[0]))
                    live.best_score, live.best = score, (picture[0], tr.box)
        return messages

    def end_all(self, t: float) -> list[EventMessage]:
        """``end`` for every live event (the tracker restarts or the stream stops)."""
        messages = [self._end(live, t) for live in self._live.values() if live.announced]
        self._live.clear()
        return messages

    def snapshots_due(self, t: float) -> list[SnapshotDue]:
        """The pictures to encode now (module docstring); each is handed out once."""
        due = []
        for live in self._live.values():
            if live.best is None:
                continue
            if not live.snapped or t - live.snap_t >= SNAPSHOT_EVERY_S:
                due.append(self._take(live, t))  # kept: it is better than the last
        due += [self._take(live, t) for live in self._ended if live.best is not None]
        self._ended.clear()
        return due

    def _take(self, live: _Live, t: float) -> SnapshotDue:
        assert live.best is not None
        picture, box = live.best
        live.best, live.snapped, live.snap_t = None, True, t
        ev = live.event
        ev.has_snapshot = True
        return SnapshotDue(ev.id, picture, box, ev.width, ev.height)

    def _start(self, tr: Track, t: float, width: int, height: int) -> _Live:
        ev = Event(
            id=f"{self.stream_id}-{int(t * 1000)}-{tr.id}",
            stream_id=self.stream_id,
            track_id=tr.id,
            start_time=t,
            end_time=None,
            last_seen=t,
            kind="new",
            width=width,
            height=height,
            box=[],
            area=0.0,
            max_area=0.0,
            state=tr.state,
            stationary=False,
        )
        return _Live(ev, tr)

    def _advance(
        self, live: _Live, tr: Track, info: TrackAnalytics | None, t: float
    ) -> list[Change]:
        """Bring the event to this frame; what changed, as ``changes`` entries."""
        ev = live.event
        changes: list[Change] = []
        ev.last_seen, ev.state, live.track = t, tr.state, tr
        ev.person = tr.person if tr.person is not None else ev.person
        ev.box = [round(v, 1) for v in tr.box]
        ev.area = round(boxes.area(tr.box), 1)
        ev.max_area = max(ev.max_area, ev.area)
        if not ev.positions or t - ev.positions[-1][0] >= PATH_PERIOD_S:
            x, y = place(tr, ev.width, ev.height)
            ev.positions = [*ev.positions, [round(t, 3), round(x, 4), round(y, 4)]][-PATH_POINTS:]
        zones = [] if info is None else list(info["zones"])
        for z in zones:
            if z not in ev.current_zones:
                changes.append({"what": "entered", "zone": z})
                if z not in ev.entered_zones:
                    ev.entered_zones.append(z)
        changes += [{"what": "left", "zone": z} for z in ev.current_zones if z not in zones]
        ev.current_zones = zones
        for c in [] if info is None else info["crossed"]:
            ev.crossings.append({**c, "t": round(t, 3)})
            changes.append({"what": "crossed", "line": c["line"], "direction": c["direction"]})
        loitering = [] if info is None else list(info["loitering"])
        changes += [{"what": "loitering", "zone": z} for z in loitering if z not in ev.loitering]
        ev.loitering = loitering
        changes += self._stillness(live, tr.state == "estimated", t)
        return changes

    def _stillness(self, live: _Live, held: bool, t: float) -> list[Change]:
        ev = live.event
        if held:
            live.moving_since = None
            live.still_since = t if live.still_since is None else live.still_since
            if not ev.stationary and t - live.still_since >= STILL_S:
                ev.stationary = True
                return [{"what": "stationary"}]
        else:
            live.still_since = None
            live.moving_since = t if live.moving_since is None else live.moving_since
            if ev.stationary and t - live.moving_since >= STILL_S:
                ev.stationary = False
                return [{"what": "moving"}]
        return []

    def _end(self, live: _Live, t: float) -> EventMessage:
        ev = live.event
        ev.kind, ev.end_time = "end", min(ev.last_seen, t)
        ev.current_zones, ev.loitering = [], []
        if live.best is not None:
            self._ended.append(live)
        return _message("end", live, [])


def _message(kind: EventKind, live: _Live, changes: list[Change]) -> EventMessage:
    """The ``event`` message (docs/service.md): the event as it is now, what changed, and
    the track as the frame messages show it."""
    live.event.kind = kind
    return {
        "type": "event",
        "kind": kind,
        "changes": changes,
        "event": asdict(live.event),
        "track": live.track.as_dict(),
    }
