"""MQTT: a node's streams, zones and lines published to one broker, so that a fleet of nodes
reports to one place (paho-mqtt 2.x, ``CallbackAPIVersion.VERSION2``).

Topics (``P`` = ``FLOWSENTRY_MQTT_PREFIX``, ``N`` = ``FLOWSENTRY_NODE_ID``; docs/service.md):

- ``P/N/available``: ``online``; the broker publishes the retained last will ``offline``
  when the node goes away;
- ``P/N/<stream>/state``: the stream's state (retained);
- ``P/N/<stream>/<zone>/occupancy``: the number of tracks in the zone (retained, on change);
- ``P/N/<stream>/lines/<line>``: ``{"in", "out"}`` (retained, on change);
- ``P/N/events``: each track event, QoS 1;
- ``P/N/stats``: every few seconds, each stream's state, rates and track count;
- ``P/N/<stream>/activity``: one message per crossing and per track that starts loitering,
  for Home Assistant's event entity (``{"event_type", "track_id", ...}``, QoS 1);
- Home Assistant MQTT discovery (:mod:`service.homeassistant`): the node as one device with
  each stream's state, zones, lines and activity as its entities, in the device form (one
  retained ``homeassistant/device/flowsentry_N/config``) or one retained config per entity
  (``FLOWSENTRY_HA_DISCOVERY``); sent again whenever Home Assistant announces itself on
  ``homeassistant/status`` (``online``: its birth message, after a restart that may have
  lost them); a deleted stream's or zone's entities are removed, and its retained values
  cleared.

The broker going away never stalls tracking: publishing only queues (at most
``queue_limit`` events not yet acknowledged by the broker; an event beyond that is dropped
and counted in :attr:`MqttBridge.dropped`), paho reconnects with a capped backoff, and the
retained values are published again on each connection, so a consumer that subscribes
late, or a broker that restarted, gets the current state. While the broker is away only
events are queued: a state, occupancy or count is kept as its latest value (sent on
reconnection) and stats are skipped (the next ones supersede them).
"""

from __future__ import annotations

import json
import logging
import threading
from collections import deque
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlsplit

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion

from . import homeassistant as ha
from .messages import MqttEvent, StreamStats, WorkerMessage
from .model import StreamSpec

log = logging.getLogger("flowsentry.mqtt")


def parse_url(url: str) -> tuple[str, int, bool, str | None, str | None]:
    """``(host, port, tls, user, password)`` of ``mqtt://`` or ``mqtts://`` URL; ValueError
    otherwise."""
    parts = urlsplit(url)
    if parts.scheme not in ("mqtt", "mqtts") or not parts.hostname:
        got = f"a {parts.scheme} URL" if parts.scheme else "no scheme"
        raise ValueError(
            "expected mqtt://[user:password@]host[:port] or mqtts://... "
            f"(got {got}{'' if parts.hostname else ', no host'})"
        )
    tls = parts.scheme == "mqtts"
    port = parts.port or (8883 if tls else 1883)
    user = unquote(parts.username) if parts.username else None
    password = unquote(parts.password) if parts.password else None
    return parts.hostname, port, tls, user, password


class MqttBridge:
    """Publishes what the node's workers report (:meth:`publish`, called on the event loop)
    to the broker at ``url``."""

    def __init__(
        self,
        url: str,
        prefix: str,
        node: str,
        queue_limit: int = 1000,
        ca_file: Path | None = None,
        discovery: ha.Form = "device",
    ) -> None:
        """``ca_file``: for ``mqtts://``, the CA certificate (PEM) that signed the broker's,
        instead of the system's CAs (a site's own CA); ``discovery``: the form of Home
        Assistant's discovery (:mod:`service.homeassistant`), or ``off``."""
        host, port, tls, user, password = parse_url(url)
        self.host, self.port = host, port
        self.node = node
        self.base = f"{prefix}/{node}"
        self.dropped = 0
        self.connected = False
        self._retained: dict[str, str] = {}  # topic -> last payload, sent again on connect
        self.discovery = discovery
        # Home Assistant's entities by stream, and the device form's removed ones (sent
        # with their platform alone for as long as this process runs).
        self._entities: dict[str, ha.Components] = {}
        self._gone: ha.Components = {}
        self._lock = threading.Lock()
        c = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=f"flowsentry-{node}")
        c.will_set(f"{self.base}/available", "offline", qos=1, retain=True)
        if user is not None:
            c.username_pw_set(user, password)
        if tls:
            c.tls_set(ca_certs=None if ca_file is None else str(ca_file))
        self.queue_limit = queue_limit
        # The events sent and not yet acknowledged, and the latest acknowledgements (one
        # can come before publish() returns its message id). Their own lock: paho calls
        # on_publish holding its own locks, never take it around a publish().
        self._unacked: set[int] = set()
        self._acked: deque[int] = deque(maxlen=1000)
        self._acks = threading.Lock()
        c.reconnect_delay_set(min_delay=1, max_delay=30)
        c.on_connect = self._on_connect
        c.on_publish = self._on_publish
        c.on_disconnect = self._on_disconnect
        c.message_callback_add(ha.STATUS, self._on_ha_status)
        self.client = c

    def start(self) -> None:
        self.client.connect_async(self.host, self.port, keepalive=30)
        self.client.loop_start()

    def stop(self) -> None:
        if self.connected:
            self.client.publish(f"{self.base}/available", "offline", qos=1, retain=True)
        self.client.disconnect()
        self.client.loop_stop()

    def status(self) -> dict[str, Any]:
        """For ``/readyz``: connected, and the messages dropped while the queue was full."""
        return {"connected": self.connected, "dropped": self.dropped}

    def describe(self, spec: StreamSpec) -> None:
        """The stream as it is now (created, or its zones, lines or name changed): its Home
        Assistant entities, those no longer there removed."""
        before = self._entities.get(spec.id, {})
        now = ha.components(self.node, self.base, spec)
        self._entities[spec.id] = now
        self._discover(before, now)

    def forget(self, stream_id: str) -> None:
        """The stream is deleted: its entities removed, its retained values cleared."""
        self._discover(self._entities.pop(stream_id, {}), {})
        base = f"{self.base}/{stream_id}/"
        with self._lock:
            topics = [t for t in self._retained if t.startswith(base)]
        for topic in topics:
            self._clear(topic)

    def publish(self, stream_id: str, message: WorkerMessage) -> None:
        """One worker message: states, zone occupancy and line counts (when they change),
        track events and their activity."""
        base = f"{self.base}/{stream_id}"
        if message["type"] == "status":
            self._retain(f"{base}/state", message["state"])
        elif message["type"] == "frame":
            for zone, z in message.get("zones", {}).items():
                self._retain(f"{base}/{zone}/occupancy", str(z["occupancy"]))
            for line, counts in message.get("lines", {}).items():
                self._retain(f"{base}/lines/{line}", json.dumps(counts, sort_keys=True))
        elif message["type"] == "event":
            event: MqttEvent = {"stream_id": stream_id, **message}
            self._event(f"{self.base}/events", json.dumps(event))
            for change in message.get("changes", []):
                act = ha.activity(change, message["track"]["id"])
                if act is not None:
                    self._event(f"{base}/activity", json.dumps(act, sort_keys=True))

    def stats(self, streams: dict[str, StreamStats]) -> None:
        if self.connected:  # else skipped: the next ones supersede them
            self._send(f"{self.base}/stats", json.dumps(streams, sort_keys=True), 0)

    def _discover(self, before: ha.Components, now: ha.Components) -> None:
        """Home Assistant's discovery brought from ``before`` to ``now`` (one stream's)."""
        if self.discovery == "off" or before == now:
            return
        gone = {cid: c for cid, c in before.items() if cid not in now}
        if self.discovery == "component":
            for cid, c in gone.items():
                self._clear(ha.component_topic(self.node, cid, c["p"]))
            for topic, config in ha.component_configs(self.node, self.base, now).items():
                self._retain(topic, json.dumps(config, sort_keys=True))
            return
        self._gone = {k: v for k, v in self._gone.items() if k not in now} | ha.removed(gone)
        every = {cid: c for e in self._entities.values() for cid, c in e.items()}
        topic, payload = ha.device_config(self.node, self.base, {**self._gone, **every})
        self._retain(topic, json.dumps(payload, sort_keys=True))

    def _clear(self, topic: str) -> None:
        """The retained message at ``topic`` removed: an empty retained payload, kept like
        any retained value so that a broker that was away gets it on reconnection."""
        with self._lock:
            known = topic in self._retained
        if known:
            self._retain(topic, "")

    def _retain(self, topic: str, payload: str) -> None:
        """Kept as the topic's latest value; sent now if connected, else on connection
        (:meth:`_on_connect` sends every kept value)."""
        with self._lock:
            if self._retained.get(topic) == payload:
                return
            self._retained[topic] = payload
        if self.connected:
            self._send(topic, payload, 1, retain=True)

    def _event(self, topic: str, payload: str) -> None:
        """QoS 1, kept by paho until the broker acknowledges it (resent on reconnection),
        up to ``queue_limit`` of them."""
        with self._acks:
            full = len(self._unacked) >= self.queue_limit
        if full:
            self.dropped += 1
            return
        info = self.client.publish(topic, payload, qos=1)
        with self._acks:
            if info.mid not in self._acked:
                self._unacked.add(info.mid)

    def _on_publish(
        self, client: mqtt.Client, userdata: Any, mid: int, reason: Any, props: Any
    ) -> None:
        with self._acks:
            self._unacked.discard(mid)
            self._acked.append(mid)

    def _send(self, topic: str, payload: str, qos: int, retain: bool = False) -> None:
        self.client.publish(topic, payload, qos=qos, retain=retain)

    def _on_connect(
        self, client: mqtt.Client, userdata: Any, flags: Any, reason: Any, props: Any
    ) -> None:
        if reason.is_failure:
            log.warning(
                "MQTT broker %s:%d refused the connection: %s", self.host, self.port, reason
            )
            return
        self.connected = True
        log.info("MQTT connected to %s:%d", self.host, self.port)
        client.publish(f"{self.base}/available", "online", qos=1, retain=True)
        client.subscribe(ha.STATUS, qos=1)
        self._send_retained(client)

    def _send_retained(self, client: mqtt.Client, prefix: str = "") -> None:
        """Every kept value (under ``prefix``) published again, retained."""
        with self._lock:
            retained = [(t, p) for t, p in self._retained.items() if t.startswith(prefix)]
        for topic, payload in retained:
            client.publish(topic, payload, qos=1, retain=True)

    def _on_ha_status(self, client: mqtt.Client, userdata: Any, msg: Any) -> None:
        """Home Assistant's birth message: it (re)started, send it the discovery again."""
        if msg.payload == b"online":
            log.info("Home Assistant is online: discovery sent again")
            self._send_retained(client, f"{ha.PREFIX}/")

    def _on_disconnect(
        self, client: mqtt.Client, userdata: Any, flags: Any, reason: Any, props: Any
    ) -> None:
        if self.connected:
            log.warning(
                "MQTT disconnected from %s:%d (%s); reconnecting", self.host, self.port, reason
            )
        self.connected = False
