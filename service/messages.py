"""The messages the service sends, defined once: what a WebSocket client and an MQTT
subscriber receive (docs/service.md, "WebSocket messages" and "MQTT").

Each shape is a ``TypedDict``: the worker builds plain dictionaries (they cross the process
pipe and are encoded to JSON as they are, at no cost per frame), and mypy checks every
place that builds or reads one. The same types give the machine-readable contract:
:func:`asyncapi` builds the AsyncAPI 3.0 document of the WebSocket and MQTT channels from
them (``python -m service --asyncapi asyncapi/asyncapi.json``; a test keeps the committed
copy current and checks real messages against it).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, NotRequired

from pydantic import ConfigDict, TypeAdapter, WithJsonSchema, with_config
from pydantic.json_schema import JsonSchemaMode
from typing_extensions import TypedDict

from tracker import FrameFlag, TrackRecord
from tracker.counting import Direction

from .model import ChangeKind, Event, EventKind, State

_STRICT = ConfigDict(extra="forbid")


@with_config(_STRICT)
class GlobalMotionRecord(TypedDict):
    """The camera's motion fitted on the points this frame (pixels, degrees)."""

    dx: float
    dy: float
    rotation_deg: float
    scale: float
    valid: bool


@with_config(_STRICT)
class PointsRecord(TypedDict):
    """Every live point (``?points=true``): positions and states, one entry per point."""

    xy: list[list[float]]
    moving: list[bool]
    estimator: list[int]
    track_id: list[int]


@with_config(_STRICT)
class Heading(TypedDict):
    """A track's way over its last frames: 0 = right, 90 = down."""

    angle_deg: float
    speed_px_s: float


@with_config(_STRICT)
class Crossed(TypedDict):
    line: str
    direction: Direction


@with_config(_STRICT)
class TrackAnalytics(TypedDict):
    """What a stream with zones or lines adds to each track (service/zones.py)."""

    zones: list[str]
    loitering: list[str]
    direction: Heading | None
    crossed: list[Crossed]


@with_config(_STRICT)
class FrameTrack(TrackRecord):
    """A track in a frame message: the tracker's record, and with zones or lines their
    analytics."""

    zones: NotRequired[list[str]]
    loitering: NotRequired[list[str]]
    direction: NotRequired[Heading | None]
    crossed: NotRequired[list[Crossed]]


@with_config(_STRICT)
class ZoneOccupancy(TypedDict):
    occupancy: int
    tracks: list[int]


LineCounts = TypedDict("LineCounts", {"in": int, "out": int})
"""A line's cumulative counts (``in`` is a keyword: the functional form)."""
LineCounts.__pydantic_config__ = _STRICT  # type: ignore[attr-defined]  # as with_config does


@with_config(_STRICT)
class Place(TypedDict):
    """Per frame, with zones or lines: every zone's occupancy, every line's counts."""

    zones: dict[str, ZoneOccupancy]
    lines: dict[str, LineCounts]


@with_config(_STRICT)
class FrameMessage(TypedDict):
    """Each tracked frame (``latency_ms``, capture -> publish, is filled in by the hub)."""

    type: Literal["frame"]
    stream_id: str
    seq: int
    frame_index: int
    ts: float
    width: int
    height: int
    tracks: list[FrameTrack]
    global_motion: GlobalMotionRecord
    flags: list[FrameFlag]
    latency_ms: float | None
    zones: NotRequired[dict[str, ZoneOccupancy]]
    lines: NotRequired[dict[str, LineCounts]]
    points: NotRequired[PointsRecord]


@with_config(_STRICT)
class Change(TypedDict):
    """One thing a site acts on that changed (``what``): a zone ``entered`` / ``left`` /
    ``loitering`` (with ``zone``), a line ``crossed`` (``line``, ``direction``),
    ``stationary`` / ``moving``."""

    what: ChangeKind
    zone: NotRequired[str]
    line: NotRequired[str]
    direction: NotRequired[Direction]


def _schema_of(cls: type) -> dict[str, Any]:
    return TypeAdapter(cls).json_schema()


# The event as stored (``dataclasses.asdict`` of service.model.Event, its one definition):
# a dictionary to the type checker, the Event's schema in the contract.
EventRecord = Annotated[dict[str, Any], WithJsonSchema(_schema_of(Event))]


@with_config(_STRICT)
class EventMessage(TypedDict):
    """An object event's lifecycle (service/events.py): the event as it is now, what
    changed, and the track as the frame messages show it."""

    type: Literal["event"]
    kind: EventKind
    changes: list[Change]
    event: EventRecord
    track: TrackRecord


@with_config(_STRICT)
class StatusMessage(TypedDict):
    """On connect and at each state change of the stream."""

    type: Literal["status"]
    state: State
    detail: str


@with_config(_STRICT)
class LagMessage(TypedDict):
    """Before the next message, when this client was too slow and messages were dropped."""

    type: Literal["lag"]
    dropped: int
    dropped_total: int


def status_message(state: State, detail: str) -> StatusMessage:
    """The ``status`` message: sent by the worker at each state change, by the pool when a
    worker process dies, by the WebSocket route on connect."""
    return {"type": "status", "state": state, "detail": detail}


WorkerMessage = FrameMessage | EventMessage | StatusMessage
"""What a stream's worker publishes (to the hub, the recorder and MQTT)."""


@with_config(_STRICT)
class MqttEvent(EventMessage):
    """``<prefix>/<node>/events``: an event message with the stream it came from."""

    stream_id: str


ActivityKind = Literal["crossed", "loitering"]
"""The changes Home Assistant's event entity shows (service/homeassistant.py)."""


@with_config(_STRICT)
class Activity(TypedDict):
    """``<prefix>/<node>/<stream>/activity``: Home Assistant's event entity (a crossing,
    a track that starts loitering)."""

    event_type: ActivityKind
    track_id: int
    line: NotRequired[str]
    direction: NotRequired[Direction]
    zone: NotRequired[str]


@with_config(_STRICT)
class StreamStats(TypedDict):
    """One stream in ``<prefix>/<node>/stats``."""

    name: str
    state: State
    fps_in: float | None
    fps_out: float | None
    frames_dropped: int | None
    tracks: int | None
    latency_ms: float | None


# -- the contract -------------------------------------------------------------------------

# Each message id of the contract: its payload type (JSON) and what it says.
JSON_MESSAGES: dict[str, tuple[Any, str]] = {
    "frame": (FrameMessage, "Each tracked frame: its tracks and the camera's motion"),
    "event": (EventMessage, "An object event: new, update (what changed) or end"),
    "status": (StatusMessage, "The stream's state: on connect and at each change"),
    "lag": (LagMessage, "Messages this client was too slow for were dropped"),
    "mqttEvent": (MqttEvent, "An event message with the stream it came from"),
    "lineCounts": (LineCounts, "A line's cumulative counts, on change"),
    "activity": (Activity, "A crossing or a track that starts loitering"),
    "stats": (dict[str, StreamStats], "Every 5 s: each stream's rates and state, by id"),
}
# The MQTT payloads sent as plain text: their schema and what they say.
TEXT_MESSAGES: dict[str, tuple[dict[str, Any], str]] = {
    "state": ({"type": "string", "enum": [s.value for s in State]}, "The stream's state"),
    "occupancy": ({"type": "string", "pattern": "^[0-9]+$"}, "The tracks in the zone"),
    "available": ({"type": "string", "enum": ["online", "offline"]}, "The node's presence"),
}
_WS = "/v1/streams/{stream_id}/ws"
_WS_MESSAGES = ("status", "frame", "event", "lag")
# channel id: (address, what it carries, message ids, retained)
_MQTT: dict[str, tuple[str, str, list[str], bool]] = {
    "available": ("{prefix}/{node}/available", "online; offline (last will)", ["available"], True),
    "state": ("{prefix}/{node}/{stream_id}/state", "A stream's state", ["state"], True),
    "occupancy": (
        "{prefix}/{node}/{stream_id}/{zone}/occupancy",
        "A zone's occupancy",
        ["occupancy"],
        True,
    ),
    "lines": ("{prefix}/{node}/{stream_id}/lines/{line}", "A line's counts", ["lineCounts"], True),
    "events": ("{prefix}/{node}/events", "Every stream's events (QoS 1)", ["mqttEvent"], False),
    "activity": (
        "{prefix}/{node}/{stream_id}/activity",
        "Home Assistant's event entity",
        ["activity"],
        False,
    ),
    "stats": ("{prefix}/{node}/stats", "Every stream's figures (QoS 0)", ["stats"], False),
}
_PARAMETERS = {
    "prefix": "FLOWSENTRY_MQTT_PREFIX",
    "node": "FLOWSENTRY_NODE_ID",
    "stream_id": "the stream's id (POST /v1/streams)",
    "zone": "a zone's name",
    "line": "a line's name",
}
_BROKER = "FLOWSENTRY_MQTT_URL"


def _ref(kind: str, name: str) -> dict[str, str]:
    return {"$ref": f"#/{kind}/{name}"}


def asyncapi(version: str) -> dict[str, Any]:
    """The AsyncAPI 3.0 document of the service's WebSocket and MQTT channels, its
    payload schemas generated from the types above."""
    adapters: list[tuple[str, JsonSchemaMode, TypeAdapter[Any]]] = [
        (name, "serialization", TypeAdapter(t)) for name, (t, _) in JSON_MESSAGES.items()
    ]
    top, defs = TypeAdapter.json_schemas(adapters, ref_template="#/components/schemas/{model}")
    schemas: dict[str, Any] = dict(defs.get("$defs", {}))
    messages: dict[str, Any] = {}
    for name, (_, summary) in JSON_MESSAGES.items():
        payload = top[(name, "serialization")]
        messages[name] = {"name": name, "summary": summary, "contentType": "application/json"}
        messages[name]["payload"] = payload
    for name, (payload, summary) in TEXT_MESSAGES.items():
        messages[name] = {"name": name, "summary": summary, "contentType": "text/plain"}
        messages[name]["payload"] = payload
    channels: dict[str, Any] = {
        "stream": {
            "address": _WS,
            "title": "A stream's live messages (WebSocket)",
            "servers": [_ref("servers", "api")],
            "parameters": {"stream_id": {"description": _PARAMETERS["stream_id"]}},
            "messages": {m: _ref("components/messages", m) for m in _WS_MESSAGES},
            "bindings": {"ws": {"query": _query_schema()}},
        }
    }
    for cid, (address, title, ids, retained) in _MQTT.items():
        names = [p for p in _PARAMETERS if "{" + p + "}" in address]
        channels[cid] = {
            "address": address,
            "title": title + (" (retained)" if retained else ""),
            "servers": [_ref("servers", "broker")],
            "parameters": {p: {"description": _PARAMETERS[p]} for p in names},
            "messages": {m: _ref("components/messages", m) for m in ids},
        }
    operations = {
        f"send_{cid}": {
            "action": "send",
            "channel": _ref("channels", cid),
            "messages": [_ref(f"channels/{cid}/messages", m) for m in ch["messages"]],
        }
        for cid, ch in channels.items()
    }
    return {
        "asyncapi": "3.0.0",
        "info": {
            "title": "flowsentry",
            "version": version,
            "description": "The WebSocket and MQTT messages of the flowsentry service "
            "(docs/service.md). Generated from service/messages.py: "
            "python -m service --asyncapi asyncapi/asyncapi.json. Home Assistant's "
            "discovery configs (homeassistant/...) follow Home Assistant's own schema.",
        },
        "servers": {
            "api": {"host": "127.0.0.1:8000", "protocol": "ws", "description": "The service"},
            "broker": {
                "host": "broker:1883",
                "protocol": "mqtt",
                "description": "FLOWSENTRY_MQTT_URL",
            },
        },
        "channels": channels,
        "operations": operations,
        "components": {"messages": messages, "schemas": schemas},
    }


def _query_schema() -> dict[str, Any]:
    return {
        "type": "object",
        "properties": {
            "max_fps": {"type": "number", "exclusiveMinimum": 0, "maximum": 1000},
            "points": {"type": "boolean", "default": False},
            "ticket": {"type": "string", "description": "from POST /v1/ws-ticket"},
        },
    }
