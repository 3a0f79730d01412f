"""Prometheus metrics: per-stream gauges and counters read from the streams at scrape
time, and a frame -> publish latency histogram observed by the hub.

Each app has its own registry (no process-global state), so several apps (tests) coexist.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

from prometheus_client import CollectorRegistry, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, Metric
from prometheus_client.registry import Collector

from .lockout import Lockout
from .model import State

if TYPE_CHECKING:
    from .pool import StreamHandle

LATENCY_BUCKETS_MS = (1, 2, 5, 10, 20, 35, 50, 75, 100, 200, 500, 1000, 5000)


# (family, metric name after "flowsentry_stream_", key in StreamHandle.counters(), help)
_PER_STREAM: tuple[tuple[type[GaugeMetricFamily | CounterMetricFamily], str, str, str], ...] = (
    (GaugeMetricFamily, "fps_in", "fps_in", "Frames read per second"),
    (GaugeMetricFamily, "fps_out", "fps_out", "Frames tracked per second"),
    (CounterMetricFamily, "frames", "frames_in", "Frames read from the source"),
    (CounterMetricFamily, "frames_processed", "frames_processed", "Frames tracked"),
    (
        CounterMetricFamily,
        "frames_dropped",
        "frames_dropped",
        "Frames replaced by a newer one before the tracker took them",
    ),
    (CounterMetricFamily, "reconnects", "reconnects", "Reconnection attempts"),
    (CounterMetricFamily, "errors", "errors", "Frames the tracker failed on"),
    (
        CounterMetricFamily,
        "suppressed",
        "suppressed",
        "Moving candidates the tracker held back unconfirmed (swaying things)",
    ),
    (GaugeMetricFamily, "decode_ms", "decode_ms", "Read+decode time per frame (EWMA), ms"),
    (GaugeMetricFamily, "track_ms", "track_ms", "Tracker time per frame (EWMA), ms"),
    (GaugeMetricFamily, "subscribers", "subscribers", "Connected WebSocket clients"),
    (GaugeMetricFamily, "tracks", "tracks", "Tracks in the last frame"),
)


class _StreamCollector(Collector):
    def __init__(
        self, streams: Callable[[], Mapping[str, StreamHandle]], subscribers: Callable[[str], int]
    ) -> None:
        self.streams = streams
        self.subscribers = subscribers

    def collect(self) -> Iterable[Metric]:
        lab = ["stream_id"]
        families = [
            (kind(f"flowsentry_stream_{name}", doc, labels=lab), key)
            for kind, name, key, doc in _PER_STREAM
        ]
        state = GaugeMetricFamily(
            "flowsentry_stream_state", "1 for the stream's current state", labels=[*lab, "state"]
        )
        for sid, h in list(self.streams().items()):
            c = {**h.counters(), "subscribers": self.subscribers(sid)}
            for family, key in families:
                family.add_metric([sid], c[key])
            for s in State:
                state.add_metric([sid, s.value], 1.0 if h.state is s else 0.0)
        yield from (family for family, _ in families)
        yield state


class _MqttCollector(Collector):
    def __init__(self, status: Callable[[], dict[str, Any]]) -> None:
        self.status = status

    def collect(self) -> Iterable[Metric]:
        st = self.status()
        up = GaugeMetricFamily("flowsentry_mqtt_connected", "1 while connected to the broker")
        up.add_metric([], 1.0 if st["connected"] else 0.0)
        dropped = CounterMetricFamily(
            "flowsentry_mqtt_dropped", "Messages dropped while the broker was away (queue full)"
        )
        dropped.add_metric([], st["dropped"])
        yield up
        yield dropped


class _EventsCollector(Collector):
    def __init__(self, dropped: Callable[[], int]) -> None:
        self.dropped = dropped

    def collect(self) -> Iterable[Metric]:
        dropped = CounterMetricFamily(
            "flowsentry_events_dropped",
            "Event states not stored: the store could not be written and too many waited",
        )
        dropped.add_metric([], self.dropped())
        yield dropped


class _AuthCollector(Collector):
    def __init__(self, lockout: Lockout) -> None:
        self.lockout = lockout

    def collect(self) -> Iterable[Metric]:
        failures = CounterMetricFamily(
            "flowsentry_auth_failures", "Requests and WebSockets with a missing or wrong API key"
        )
        failures.add_metric([], self.lockout.failures)
        yield failures
        refused = CounterMetricFamily(
            "flowsentry_auth_refused",
            "Attempts refused (429) from addresses with too many failed authentications",
        )
        refused.add_metric([], self.lockout.refused)
        yield refused


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.latency = Histogram(
            "flowsentry_frame_publish_latency_ms",
            "Capture -> WebSocket publish latency, ms",
            ["stream_id"],
            buckets=LATENCY_BUCKETS_MS,
            registry=self.registry,
        )

    def bind(
        self, streams: Callable[[], Mapping[str, StreamHandle]], subscribers: Callable[[str], int]
    ) -> None:
        self.registry.register(_StreamCollector(streams, subscribers))

    def bind_mqtt(self, status: Callable[[], dict[str, Any]]) -> None:
        """The MQTT connection's state and drops (with ``FLOWSENTRY_MQTT_URL``)."""
        self.registry.register(_MqttCollector(status))

    def bind_events(self, dropped: Callable[[], int]) -> None:
        """The event states the recorder had to drop (service/recorder.py)."""
        self.registry.register(_EventsCollector(dropped))

    def bind_auth(self, lockout: Lockout) -> None:
        """Failed and refused authentications (service/lockout.py)."""
        self.registry.register(_AuthCollector(lockout))

    def observe_latency(self, stream_id: str, ms: float) -> None:
        self.latency.labels(stream_id).observe(ms)

    def forget(self, stream_id: str) -> None:
        with contextlib.suppress(KeyError):
            self.latency.remove(stream_id)

    def render(self) -> bytes:
        return generate_latest(self.registry)
