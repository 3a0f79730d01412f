"""Prometheus metrics: per-stream gauges and counters read from the streams at scrape
time, and a frame -> publish latency histogram observed by the hub.

Each app has its own registry (no process-global state), so several apps (tests) coexist.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING

from prometheus_client import CollectorRegistry, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, Metric
from prometheus_client.registry import Collector

if TYPE_CHECKING:
    from .pool import StreamHandle

STATES = ("starting", "running", "reconnecting", "stopped", "failed")
LATENCY_BUCKETS_MS = (1, 2, 5, 10, 20, 35, 50, 75, 100, 200, 500, 1000, 5000)


class _StreamCollector(Collector):
    def __init__(
        self, streams: Callable[[], Mapping[str, StreamHandle]], subscribers: Callable[[str], int]
    ) -> None:
        self.streams = streams
        self.subscribers = subscribers

    def collect(self) -> Iterable[Metric]:
        lab = ["stream_id"]
        fps_in = GaugeMetricFamily("flowsentry_stream_fps_in", "Frames read per second", labels=lab)
        fps_out = GaugeMetricFamily(
            "flowsentry_stream_fps_out", "Frames tracked per second", labels=lab
        )
        frames = CounterMetricFamily(
            "flowsentry_stream_frames", "Frames read from the source", labels=lab
        )
        processed = CounterMetricFamily(
            "flowsentry_stream_frames_processed", "Frames tracked", labels=lab
        )
        dropped = CounterMetricFamily(
            "flowsentry_stream_frames_dropped",
            "Frames replaced by a newer one before the tracker took them",
            labels=lab,
        )
        reconnects = CounterMetricFamily(
            "flowsentry_stream_reconnects", "Reconnection attempts", labels=lab
        )
        errors = CounterMetricFamily(
            "flowsentry_stream_errors", "Frames the tracker failed on", labels=lab
        )
        decode = GaugeMetricFamily(
            "flowsentry_stream_decode_ms", "Read+decode time per frame (EWMA), ms", labels=lab
        )
        track = GaugeMetricFamily(
            "flowsentry_stream_track_ms", "Tracker time per frame (EWMA), ms", labels=lab
        )
        subs = GaugeMetricFamily(
            "flowsentry_stream_subscribers", "Connected WebSocket clients", labels=lab
        )
        tracks = GaugeMetricFamily(
            "flowsentry_stream_tracks", "Tracks in the last frame", labels=lab
        )
        state = GaugeMetricFamily(
            "flowsentry_stream_state", "1 for the stream's current state", labels=[*lab, "state"]
        )
        for sid, h in list(self.streams().items()):
            c = h.counters()
            fps_in.add_metric([sid], c["fps_in"])
            fps_out.add_metric([sid], c["fps_out"])
            frames.add_metric([sid], c["frames_in"])
            processed.add_metric([sid], c["frames_processed"])
            dropped.add_metric([sid], c["frames_dropped"])
            reconnects.add_metric([sid], c["reconnects"])
            errors.add_metric([sid], c["errors"])
            decode.add_metric([sid], c["decode_ms"])
            track.add_metric([sid], c["track_ms"])
            subs.add_metric([sid], self.subscribers(sid))
            tracks.add_metric([sid], c["tracks"])
            for s in STATES:
                state.add_metric([sid, s], 1.0 if h.state.value == s else 0.0)
        yield from (fps_in, fps_out, frames, processed, dropped, reconnects, errors)
        yield from (decode, track, subs, tracks, state)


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

    def observe_latency(self, stream_id: str, ms: float) -> None:
        self.latency.labels(stream_id).observe(ms)

    def forget(self, stream_id: str) -> None:
        with contextlib.suppress(KeyError):
            self.latency.remove(stream_id)

    def render(self) -> bytes:
        return generate_latest(self.registry)
