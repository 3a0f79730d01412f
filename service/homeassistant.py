"""Home Assistant MQTT discovery: what a node's streams look like in Home Assistant.

Each node is one device, ``flowsentry <node>``; each stream gives it these entities
(component ids ``<stream>_...``; the topics are those of :mod:`service.mqtt`):

- ``<stream>_state``: a ``sensor`` with ``device_class: enum`` and the stream states as its
  ``options``;
- per zone (not masks): ``<stream>_<zone>_occupied``, a ``binary_sensor`` with
  ``device_class: occupancy`` (on while anything is in it), and ``<stream>_<zone>_occupancy``,
  a ``sensor`` with the number of tracks in it (``state_class: measurement``);
- per line: ``<stream>_<line>_in`` and ``_out``, ``sensor`` with ``state_class:
  total_increasing`` (a reset of the counts reads as a new cycle, not a drop);
- ``<stream>_activity``: an ``event`` entity, one event per crossing (``crossed``, with the
  line and direction) and per track that starts loitering in a zone (``loitering``).

Two forms of the same entities (``FLOWSENTRY_HA_DISCOVERY``): ``device``, one retained
``homeassistant/device/flowsentry_<node>/config`` with the device (``dev``), the origin
(``o``) and every entity under ``cmps`` (Home Assistant's device-based discovery, in
releases after 2024.3: home-assistant/core PR 109030 and its rework); and
``component``, one retained ``homeassistant/<platform>/flowsentry_<node>_<id>/config`` per
entity, each with the device and the origin (every Home Assistant release with MQTT
discovery). Removing a stream or a zone removes its entities: in the device form the
component's entry is sent with its platform alone (``{"p": "sensor"}``), in the component
form its config topic gets an empty retained payload, as the MQTT integration's
documentation describes (home-assistant.io/integrations/mqtt, "Discovery messages").
"""

from __future__ import annotations

import re
from typing import Any, Literal, get_args

import tracker

from .messages import Activity, ActivityKind, Change
from .model import State, StreamSpec

PREFIX = "homeassistant"  # Home Assistant's default discovery prefix
STATUS = f"{PREFIX}/status"  # where Home Assistant publishes its birth message
Form = Literal["device", "component", "off"]
# The event entity's event types, each a ``changes`` entry of a track event (docs/service.md).
ACTIVITY: tuple[str, ...] = get_args(ActivityKind)
# The origin has no support URL: the project publishes none (the field is optional).
ORIGIN = {"name": "flowsentry", "sw": tracker.__version__}

Components = dict[str, dict[str, Any]]


def object_id(text: str) -> str:
    """``text`` as a discovery topic's object id (only ``[A-Za-z0-9_-]``)."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", text)


def device(node: str) -> dict[str, Any]:
    return {
        "ids": [f"flowsentry_{object_id(node)}"],
        "name": f"flowsentry {node}",
        "mf": "flowsentry",
        "sw": tracker.__version__,
    }


def components(node: str, base: str, spec: StreamSpec) -> Components:
    """The stream's entities by component id, each with its platform ``p`` (``base``: the
    node's topics, ``P/N``)."""
    sid, name, topic = spec.id, spec.name, f"{base}/{spec.id}"
    out: Components = {
        f"{sid}_state": {
            "p": "sensor",
            "name": f"{name} state",
            "state_topic": f"{topic}/state",
            "device_class": "enum",
            "options": [s.value for s in State],
        },
        f"{sid}_activity": {
            "p": "event",
            "name": f"{name} activity",
            "state_topic": f"{topic}/activity",
            "event_types": list(ACTIVITY),
        },
    }
    for zone in (z["name"] for z in spec.zones if z.get("kind", "zone") == "zone"):
        occupancy = f"{topic}/{zone}/occupancy"
        out[f"{sid}_{zone}_occupied"] = {
            "p": "binary_sensor",
            "name": f"{name} {zone} occupied",
            "state_topic": occupancy,
            "device_class": "occupancy",
            "value_template": "{{ 'ON' if value | int > 0 else 'OFF' }}",
        }
        out[f"{sid}_{zone}_occupancy"] = {
            "p": "sensor",
            "name": f"{name} {zone} occupancy",
            "state_topic": occupancy,
            "state_class": "measurement",
        }
    for line in (ln["name"] for ln in spec.lines):
        for way in ("in", "out"):
            out[f"{sid}_{line}_{way}"] = {
                "p": "sensor",
                "name": f"{name} {line} {way}",
                "state_topic": f"{topic}/lines/{line}",
                "value_template": f"{{{{ value_json['{way}'] }}}}",
                "state_class": "total_increasing",
            }
    return {
        object_id(cid): {**c, "unique_id": f"flowsentry_{object_id(node)}_{object_id(cid)}"}
        for cid, c in out.items()
    }


def removed(gone: Components) -> Components:
    """The device form's entries that remove these components: their platform alone."""
    return {cid: {"p": c["p"]} for cid, c in gone.items()}


def device_config(node: str, base: str, cmps: Components) -> tuple[str, dict[str, Any]]:
    """The device form: one topic and payload for every entity of the node."""
    payload = {
        "dev": device(node),
        "o": ORIGIN,
        "cmps": cmps,
        "availability_topic": f"{base}/available",
        "qos": 1,
    }
    return f"{PREFIX}/device/flowsentry_{object_id(node)}/config", payload


def component_configs(node: str, base: str, cmps: Components) -> dict[str, dict[str, Any]]:
    """The component form: a topic and payload per entity (no ``p``: the topic says it)."""
    out = {}
    for cid, c in cmps.items():
        config = {k: v for k, v in c.items() if k != "p"}
        config |= {
            "device": device(node),
            "origin": ORIGIN,
            "availability_topic": f"{base}/available",
            "qos": 1,
        }
        out[component_topic(node, cid, c["p"])] = config
    return out


def component_topic(node: str, cid: str, platform: str) -> str:
    return f"{PREFIX}/{platform}/flowsentry_{object_id(node)}_{cid}/config"


def activity(change: Change, track_id: int) -> Activity | None:
    """The event entity's message for one ``changes`` entry of a track event, or None
    (not one of :data:`ACTIVITY`)."""
    what = change["what"]
    if what == "crossed":
        return {
            "event_type": what,
            "track_id": track_id,
            "line": change["line"],
            "direction": change["direction"],
        }
    if what == "loitering":
        return {"event_type": what, "track_id": track_id, "zone": change["zone"]}
    return None
