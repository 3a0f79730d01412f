"""The service's shared vocabulary, defined once: a stream's stored record, its states,
its counters, the worker timing, the running average the counters use, and the object
events with their lifecycle.

Imported by the worker, the pool, the store, the metrics and the schemas; it needs neither
the tracker nor OpenCV (the store reads a row with this module alone).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal, get_args


class State(StrEnum):
    STARTING = "starting"
    RUNNING = "running"
    RECONNECTING = "reconnecting"
    STOPPED = "stopped"
    FAILED = "failed"


@dataclass(frozen=True)
class StreamSpec:
    """A stream's persisted definition. ``url`` may hold credentials: show ``redact(url)``."""

    id: str
    name: str
    url: str
    loop: bool = False
    realtime: bool = True
    rtsp_transport: str = "tcp"
    tracker: dict[str, Any] = field(default_factory=dict)
    created_at: float = 0.0
    # Zones and lines as the API took them (service/schemas.py ZoneIn, LineIn).
    zones: list[dict[str, Any]] = field(default_factory=list)
    lines: list[dict[str, Any]] = field(default_factory=list)
    # The lines' counts as last saved ({name: {"in", "out"}}): a restart goes on from them.
    line_counts: dict[str, dict[str, int]] = field(default_factory=dict)


Capture = Literal["pyav", "opencv"]
ThreadType = Literal["none", "slice", "frame", "auto"]


@dataclass(frozen=True)
class Decoding:
    """How network and file sources are decoded (``Settings``): ``capture`` "pyav" or
    "opencv";
    ``decoder`` "software" or an FFmpeg decoder to try first (``h264_v4l2m2m``); the
    decoder's ``threads`` and ``thread_type`` ("none", "slice", "frame", "auto"); ``fast``
    skips the deblocking filter (``service.av_source.FAST_OPTIONS``)."""

    capture: Capture = "pyav"
    decoder: str = "software"
    threads: int = 1
    thread_type: ThreadType = "slice"
    fast: bool = False


@dataclass(frozen=True)
class WorkerTiming:
    """Source timeouts and reconnect backoff, seconds, how sources are decoded, the event
    snapshots' JPEG quality and largest side (px), and the frames a track is reported in
    before its event begins (:class:`service.events.Events`)."""

    open_timeout_s: float = 10.0
    read_timeout_s: float = 5.0
    reconnect_initial_s: float = 0.5
    reconnect_max_s: float = 30.0
    decoding: Decoding = Decoding()
    snapshot_quality: int = 80
    snapshot_max_px: int = 640
    event_min_frames: int = 5


# A stream's counters as its worker reports them (``Worker.counters``), with their types and
# the value before the first report. The cumulative ones add up over the stream's life: the
# pool carries them over when a worker process restarts. The REST ``Counters`` model
# (service/schemas.py) is built from this table, plus what the API adds.
CUMULATIVE = (
    "frames_in",
    "frames_processed",
    "frames_dropped",
    "errors",
    "reconnects",
    "suppressed",  # candidates the tracker held back (Tracker.suppressed: swaying things)
)
COUNTERS: dict[str, tuple[Any, Any]] = {
    **{k: (int, 0) for k in CUMULATIVE},
    "fps_in": (float, 0.0),
    "fps_out": (float, 0.0),
    "decode_ms": (float, 0.0),
    "track_ms": (float, 0.0),
    "tracks": (int, 0),
    "last_frame_at": (float | None, None),  # capture time of the last frame, epoch s
    "decoder": (str, ""),  # what decodes the source, e.g. "h264 (software, 1 thread)"
    "lines": (dict[str, dict[str, int]], {}),  # each line's "in" / "out" counts
}


def zero_counters() -> dict[str, Any]:
    """The counters of a stream that has not reported yet."""
    return {k: dict(zero) if isinstance(zero, dict) else zero for k, (_, zero) in COUNTERS.items()}


def running_mean(mean: float, x: float, first: bool) -> float:
    """The exponentially weighted mean of the per-frame timings and the latency: the new
    value weighs 0.1 (about the last ten frames); the first value starts it."""
    return x if first else 0.9 * mean + 0.1 * x


# An event's lifecycle (service/events.py): ``new`` once the tracker has confirmed the object,
# ``update`` when something a site acts on changed (``EVENT_CHANGES``), ``end`` when it is gone.
EventKind = Literal["new", "update", "end"]
ChangeKind = Literal["entered", "left", "crossed", "stationary", "moving", "loitering"]
EVENT_KINDS: tuple[str, ...] = get_args(EventKind)
EVENT_CHANGES: tuple[str, ...] = get_args(ChangeKind)


@dataclass
class Event:
    """One object from its confirmation to its end, as stored, served by ``GET /v1/events``
    and sent in the ``event`` messages (WebSocket, MQTT). Times are epoch seconds, boxes
    ``[x1, y1, x2, y2]`` in pixels of a ``width`` x ``height`` frame, places relative."""

    id: str  # "<stream_id>-<start, ms>-<track_id>": unique across restarts
    stream_id: str
    track_id: int
    start_time: float
    end_time: float | None  # None while the object is tracked
    last_seen: float
    kind: str  # the latest of EVENT_KINDS
    width: int
    height: int
    box: list[float]  # the latest box
    area: float  # of the latest box, px^2
    max_area: float  # of the largest box seen
    state: str  # the track's latest state: "moving" or "estimated" (held)
    stationary: bool  # held still by the estimator for STILL_S (stopped, or hidden)
    entered_zones: list[str] = field(default_factory=list)  # every zone it entered, in order
    current_zones: list[str] = field(default_factory=list)
    loitering: list[str] = field(default_factory=list)  # zones where it is loitering now
    # Each counted crossing: {"line", "direction": "in" | "out", "t"}.
    crossings: list[dict[str, Any]] = field(default_factory=list)
    # Its path: the place (bottom centre of the box, relative) at most once per
    # PATH_PERIOD_S, the latest PATH_POINTS: [[t, x, y], ...].
    positions: list[list[float]] = field(default_factory=list)
    has_snapshot: bool = False  # GET /v1/events/{id}/snapshot.jpg has a picture
    # The tracker's appearance check (tracker/appearance.py): whether it looks like a
    # person so far (its latest verdict); None where the check is off or has not looked.
    person: bool | None = None
