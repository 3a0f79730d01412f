"""REST request and response models (the WebSocket messages are documented in
``docs/service.md`` and built in :mod:`service.worker`)."""

from __future__ import annotations

import dataclasses
import typing
from datetime import datetime
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model, model_validator

from tracker import TrackerConfig
from tracker.counting import Line

from .model import COUNTERS, Event, State
from .zones import MAX_POINTS, Zone, ZoneKind, line_problem, polygon_problem


class _OverridesBase(BaseModel):
    # Strict: JSON false is not the integer 0, nor "5" the number 5 (an int is still a float).
    model_config = ConfigDict(extra="forbid", strict=True)

    @model_validator(mode="after")
    def _valid_config(self) -> _OverridesBase:
        # Ranges live in TrackerConfig (one source of truth); its message names the field.
        TrackerConfig().replace(**self.model_dump(exclude_none=True))
        return self

    def overrides(self) -> dict[str, Any]:
        return self.model_dump(exclude_unset=True)


def _overrides_model() -> type[_OverridesBase]:
    hints = typing.get_type_hints(TrackerConfig)
    defaults = TrackerConfig()
    fields: dict[str, Any] = {
        f.name: (hints[f.name] | None, Field(default=None, examples=[getattr(defaults, f.name)]))
        for f in dataclasses.fields(TrackerConfig)
    }
    return create_model(
        "TrackerOverrides",
        __base__=_OverridesBase,
        __doc__="Optional overrides of TrackerConfig; ranges as in tracker/config.py.",
        **fields,
    )


if TYPE_CHECKING:
    TrackerOverrides = _OverridesBase
else:
    TrackerOverrides = _overrides_model()


Coordinate = Annotated[float, Field(ge=0.0, le=1.0)]
# [x, y], relative to the frame (a list: strict models take no JSON array as a tuple).
RelPoint = Annotated[list[Coordinate], Field(min_length=2, max_length=2)]


class ZoneIn(BaseModel):
    """A zone (or a mask) in coordinates relative to the frame (service/zones.py)."""

    model_config = ConfigDict(extra="forbid", strict=True)

    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    points: list[RelPoint] = Field(
        min_length=3, max_length=MAX_POINTS, description="The polygon's corners, x and y in 0-1"
    )
    # The defaults are the zone's (service/zones.py), written once.
    kind: ZoneKind = Field(
        default=Zone.kind, description="mask: nothing whose place is inside is reported"
    )
    inertia: int = Field(
        default=Zone.inertia, ge=1, le=1000, description="frames inside before it counts"
    )
    loiter_s: float = Field(
        default=Zone.loiter_s, ge=0, le=86_400, description="dwell that is loitering"
    )

    @model_validator(mode="after")
    def _simple(self) -> ZoneIn:
        problem = polygon_problem([(x, y) for x, y in self.points])
        if problem:
            raise ValueError(f"zone {self.name!r}: {problem}")
        return self


class LineIn(BaseModel):
    """A counting line from ``a`` to ``b``, relative to the frame (service/zones.py)."""

    model_config = ConfigDict(extra="forbid", strict=True)

    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    a: RelPoint
    b: RelPoint
    # The defaults are the counting line's (tracker/counting.py), written once.
    inbound: Literal["left", "right"] = Field(
        default=Line.inbound,
        description="The side a track enters by (seen standing at a, looking at b)",
    )
    min_crossing: int = Field(
        default=Line.min_crossing, ge=1, le=1000, description="frames on each side"
    )
    band: float = Field(
        default=Line.band,
        ge=0.0,
        le=1.0,
        description="dead band along the line, as a fraction of the track's box height: a "
        "place that close to the line is on neither side (box jitter is not a crossing)",
    )
    height_frames: int = Field(
        default=Line.height_frames,
        ge=0,
        le=1000,
        description="frames of the track's box heights whose median, added to the box's "
        "top, is a second estimate of the feet that must cross too (a bottom edge that "
        "jumps while the top stays is not a crossing); 0: the bottom edge alone",
    )

    @model_validator(mode="after")
    def _long_enough(self) -> LineIn:
        problem = line_problem((self.a[0], self.a[1]), (self.b[0], self.b[1]))
        if problem:
            raise ValueError(f"line {self.name!r}: {problem}")
        return self


def _unique(items: list[ZoneIn] | list[LineIn], what: str) -> None:
    names = [i.name for i in items]
    if len(names) != len(set(names)):
        raise ValueError(f"{what} names must be unique")


class StreamCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    url: str = Field(
        ...,
        min_length=1,
        max_length=4096,
        description="rtsp(s)://, http(s):// (MJPEG), file:///path or file:name (inside the "
        "media folder), device:///dev/videoN, or synthetic://demo",
        examples=["rtsp://user:secret@camera.local:554/stream1"],
    )
    name: str | None = Field(default=None, min_length=1, max_length=100)
    loop: bool = Field(
        False, description="Replay a file (or synthetic scene) from the start at its end"
    )
    realtime: bool = Field(
        default=True,
        description="Files and synthetic scenes: play at their frame rate, dropping frames "
        "the tracker cannot keep up with (like a camera). False: read as fast as the tracker "
        "goes and drop nothing (analysis of recorded footage). Live sources are always real time.",
    )
    rtsp_transport: Literal["tcp", "udp"] = "tcp"
    tracker: TrackerOverrides = Field(default_factory=TrackerOverrides)
    zones: list[ZoneIn] = Field(default_factory=list, max_length=32)
    lines: list[LineIn] = Field(default_factory=list, max_length=32)

    @model_validator(mode="after")
    def _names(self) -> StreamCreate:
        _unique(self.zones, "zone")
        _unique(self.lines, "line")
        return self


class StreamUpdate(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    name: str | None = Field(default=None, min_length=1, max_length=100)
    tracker: TrackerOverrides | None = Field(
        None,
        description="Merged into the stream's overrides (null removes one); applied live, "
        "the tracker restarts with the new parameters",
    )
    zones: list[ZoneIn] | None = Field(
        None, max_length=32, description="Replace the zones ([] removes them)"
    )
    lines: list[LineIn] | None = Field(
        None,
        max_length=32,
        description="Replace the lines ([] removes them); a line that keeps its name keeps "
        "its counts",
    )

    @model_validator(mode="after")
    def _names(self) -> StreamUpdate:
        _unique(self.zones or [], "zone")
        _unique(self.lines or [], "line")
        return self


def _counters_model() -> type[BaseModel]:
    """The REST counters: the worker's (service/model.py), the running mean of the publish
    latency, and the WebSocket subscribers."""
    fields: dict[str, Any] = {k: (t, ...) for k, (t, _) in COUNTERS.items()}
    fields["last_frame_at"] = (
        float | None,
        Field(description="Capture time of the last frame, epoch s"),
    )
    fields["latency_ms"] = (float, ...)
    fields["subscribers"] = (int, ...)
    return create_model("Counters", **fields)


if TYPE_CHECKING:
    Counters = BaseModel
else:
    Counters = _counters_model()


class StreamOut(BaseModel):
    id: str
    name: str
    url: str = Field(
        description="The stream URL with its password and credential query values replaced by ***"
    )
    loop: bool
    realtime: bool
    rtsp_transport: Literal["tcp", "udp"]
    state: State
    detail: str = Field(description="Why the stream is in its state (empty when running)")
    created_at: datetime
    tracker: dict[str, Any] = Field(description="This stream's overrides")
    tracker_config: dict[str, Any] = Field(description="The effective configuration")
    zones: list[ZoneIn]
    lines: list[LineIn]
    counters: Counters


class StreamList(BaseModel):
    streams: list[StreamOut]


class EventPage(BaseModel):
    events: list[Event] = Field(description="Newest first")
    next: str | None = Field(
        description="Pass as ?cursor= for the next page, with the same filters; null on "
        "the last page"
    )


class Health(BaseModel):
    status: Literal["ok"]


class Readiness(BaseModel):
    ready: bool
    store: bool
    store_error: str = Field(
        description="Why the last write to the store failed (empty once one succeeds); "
        "streams keep running meanwhile"
    )
    workers: dict[str, bool]
    mqtt: dict[str, Any] | None = Field(
        None,
        description="With FLOWSENTRY_MQTT_URL: connected, and the messages dropped while "
        "the broker was away and the queue full (tracking goes on either way)",
    )


class ErrorBody(BaseModel):
    detail: str


class ValidationErrorBody(BaseModel):
    """422: a field, the URL policy or a tracker parameter (``detail`` a sentence), or the
    body itself (``detail`` FastAPI's list of errors: not JSON, a wrong type, a missing
    field)."""

    detail: str | list[dict[str, Any]]


class NoFrame(BaseModel):
    """409 from the snapshot while the stream has no frame yet (it is starting, or its
    source is down); ``Retry-After`` says when to ask again."""

    detail: str
    state: State


class NuisanceMap(BaseModel):
    """Where the stream's picture moves without anything travelling (tracker/nuisance.py):
    per cell the share of moving points that turned back, and masks suggested over the
    cells at ``level`` or more (for the user to keep, with PATCH, or discard)."""

    rows: int
    cols: int
    cell: tuple[float, float] = Field(description="A cell's width and height, relative")
    levels: list[list[float]] = Field(description="rows x cols shares, 0-1")
    level: float
    min_turns: float
    suggested_masks: list[ZoneIn]


class Ticket(BaseModel):
    ticket: str = Field(description="Pass as ?ticket=... to one WebSocket or preview request")
    expires_in_s: float
