"""Owns the streams: create, update, delete, restore at start-up, stop at shutdown.

Runs on the event loop. Streams run in worker processes (:mod:`service.pool`); everything
that may block (the store's commits, stopping the pool) goes to a thread so that the API
never waits on a stream.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
import uuid
from dataclasses import replace
from typing import Any
from urllib.parse import urlsplit

from .hub import Hub
from .messages import StreamStats, WorkerMessage
from .metrics import Metrics
from .model import Decoding, State, StreamSpec, WorkerTiming
from .mqtt import MqttBridge
from .pool import StreamHandle, WorkerPool
from .recorder import EventRecorder
from .schemas import StreamCreate
from .settings import Settings
from .store import Store, StoreError
from .urls import ParsedUrl, UrlError, check_url, redact

COUNTS_SAVE_S = 5.0  # how often changed line counts are stored

log = logging.getLogger("flowsentry.manager")

DEMO_URL = "synthetic://demo"
# The demo's zone and line, where its walkers go: walker 1 stands in "stop" for a while,
# then crosses "gate" and comes back (tracker/synth.py), so that a new user sees
# occupancy, counts and events at once.
DEMO_ZONES = [{"name": "stop", "points": [[0.4, 0.7], [0.55, 0.7], [0.55, 0.95], [0.4, 0.95]]}]
DEMO_LINES = [{"name": "gate", "a": [0.6, 0.6], "b": [0.6, 1.0], "inbound": "left"}]


class LimitError(RuntimeError):
    pass


class Manager:
    def __init__(self, settings: Settings, store: Store, hub: Hub, metrics: Metrics) -> None:
        self.settings = settings
        self.store = store
        self.hub = hub
        self.metrics = metrics
        self.streams: dict[str, StreamHandle] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._saver: asyncio.Task[None] | None = None
        # Held across a stored record's read, write and replacement (update, delete, the
        # counts' saving), so that none of them writes back a record another just changed.
        self._specs = asyncio.Lock()
        self._tasks: set[asyncio.Task[None]] = set()
        self.mqtt: MqttBridge | None = None
        if settings.mqtt_url is not None:
            self.mqtt = MqttBridge(
                settings.mqtt_url.get_secret_value(),
                settings.mqtt_prefix,
                settings.node_id,
                settings.mqtt_queue,
                settings.mqtt_ca_file,
                settings.ha_discovery,
            )
        timing = WorkerTiming(
            open_timeout_s=settings.open_timeout_s,
            read_timeout_s=settings.read_timeout_s,
            reconnect_initial_s=settings.reconnect_initial_s,
            reconnect_max_s=max(settings.reconnect_max_s, settings.reconnect_initial_s),
            decoding=Decoding(
                settings.capture,
                settings.decoder,
                settings.decode_threads,
                settings.decode_thread_type,
                settings.decode_fast,
            ),
            snapshot_quality=settings.jpeg_quality,
            snapshot_max_px=settings.snapshot_max_px,
            event_min_frames=settings.event_min_frames,
        )
        self.recorder = EventRecorder(
            store,
            settings.snapshot_dir,
            settings.events_max,
            settings.events_max_age_days * 86400.0,
        )
        self.pool = WorkerPool(
            settings.worker_processes, timing, self._publish, self._keep_snapshot, self._lost
        )

    def check(self, url: str) -> ParsedUrl:
        return check_url(url, self.settings.media_dir, self.settings.allowed_hosts)

    # --- lifecycle -------------------------------------------------------------------

    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        if self.mqtt is not None:
            self.mqtt.start()
        await self.recorder.start()
        self.pool.start()
        specs = await asyncio.to_thread(self.store.list)
        for spec in specs:
            self._launch(spec)
        if not specs and self.settings.streams:
            for body in self.settings.streams:
                req = StreamCreate.model_validate(body)
                try:
                    await self.create(req)
                except (UrlError, LimitError, ValueError) as e:
                    log.error("FLOWSENTRY_STREAMS: %s not created: %s", redact(req.url), e)
        elif not specs and self.settings.demo:
            demo = {"url": DEMO_URL, "name": "demo", "loop": True}
            await self.create(
                StreamCreate.model_validate({**demo, "zones": DEMO_ZONES, "lines": DEMO_LINES})
            )
        log.info("%d stream(s); up to %d worker process(es)", len(self.streams), self.pool.n)
        self._saver = asyncio.create_task(self._every(COUNTS_SAVE_S))

    async def _every(self, period_s: float) -> None:
        """The periodic work: the line counts stored, the stats published over MQTT."""
        while True:
            await asyncio.sleep(period_s)
            await self.save_counts()
            if self.mqtt is not None:
                self.mqtt.stats({sid: _stats(h) for sid, h in list(self.streams.items())})

    async def save_counts(self) -> None:
        """Store each stream's line counts where they changed (every ``COUNTS_SAVE_S`` and
        at shutdown, so that a restart goes on from them). A store that cannot be written
        is logged and tried again next time."""
        for h in list(self.streams.values()):
            async with self._specs:
                counts = h.counters().get("lines") or {}
                if h.id not in self.streams or not counts or counts == h.spec.line_counts:
                    continue
                spec = replace(h.spec, line_counts=counts)
                try:
                    await asyncio.to_thread(self.store.put, spec)
                except StoreError as e:
                    log.warning("stream %s: line counts not saved: %s", h.id, e)
                    continue
                h.spec = spec

    async def shutdown(self) -> None:
        if self._saver is not None:
            self._saver.cancel()
        await self.save_counts()
        if self.mqtt is not None:
            self.mqtt.stop()
        self.streams.clear()
        # Shutdown must be prompt (< 2 s) even with a source hung in a read: the pool waits
        # 1 s for its processes, then kills them.
        await asyncio.to_thread(self.pool.shutdown, 1.0)
        await self.recorder.stop()

    # --- operations ------------------------------------------------------------------

    async def create(self, req: StreamCreate) -> StreamHandle:
        """Raises UrlError (bad URL), LimitError (too many streams), ValueError (config),
        StoreError (not saved, not started)."""
        if len(self.streams) >= self.settings.max_streams:
            raise LimitError(
                f"the limit of {self.settings.max_streams} streams is reached "
                "(FLOWSENTRY_MAX_STREAMS); delete one first"
            )
        parsed = self.check(req.url)
        overrides = req.tracker.overrides()
        self.settings.tracker_config(overrides)  # raises ValueError if invalid
        spec = StreamSpec(
            id=uuid.uuid4().hex[:12],
            name=req.name or _default_name(parsed),
            url=req.url,
            loop=req.loop,
            realtime=req.realtime,
            rtsp_transport=req.rtsp_transport,
            tracker=overrides,
            created_at=time.time(),
            zones=[z.model_dump() for z in req.zones],
            lines=[ln.model_dump() for ln in req.lines],
        )
        await asyncio.to_thread(self.store.put, spec)
        return self._launch(spec, parsed)

    async def update(
        self,
        stream_id: str,
        name: str | None,
        tracker: dict[str, Any] | None,
        zones: list[dict[str, Any]] | None = None,
        lines: list[dict[str, Any]] | None = None,
    ) -> StreamHandle:
        """Raises ValueError (config) or StoreError (not saved: nothing was changed).
        ``None``: unchanged."""
        async with self._specs:
            return await self._update(stream_id, name, tracker, zones, lines)

    async def _update(
        self,
        stream_id: str,
        name: str | None,
        tracker: dict[str, Any] | None,
        zones: list[dict[str, Any]] | None,
        lines: list[dict[str, Any]] | None,
    ) -> StreamHandle:
        h = self.streams[stream_id]
        spec = h.spec if name is None else replace(h.spec, name=name)
        spec = replace(
            spec,
            zones=spec.zones if zones is None else zones,
            lines=spec.lines if lines is None else lines,
        )
        config = None
        if tracker is not None:
            merged = {**h.spec.tracker, **tracker}
            merged = {k: v for k, v in merged.items() if v is not None}
            config = self.settings.tracker_config(merged)  # raises ValueError if invalid
            spec = replace(spec, tracker=merged)
        await asyncio.to_thread(self.store.put, spec)
        if config is not None:
            self.pool.set_tracker(h, spec.tracker, config)
        if zones is not None or lines is not None:
            self.pool.set_zones(h, spec.zones, spec.lines)
        h.spec = spec
        if self.mqtt is not None:
            self.mqtt.describe(spec)
        return h

    def reset_counts(self, stream_id: str) -> None:
        """The stream's line counts back to 0 (from the worker's next frame)."""
        self.pool.reset_counts(self.streams[stream_id])

    async def delete(self, stream_id: str) -> None:
        """Returns at once: the worker stops in its process, even from a blocking read.
        Raises StoreError (not deleted from the store: the stream keeps running, or it
        would come back at the next start)."""
        async with self._specs:
            await asyncio.to_thread(self.store.delete, stream_id)
            h = self.streams.pop(stream_id)
        self.pool.stop(h)
        await self.recorder.end_stream(stream_id)
        for sub in self.hub.close_stream(stream_id):
            sub.offer("close", "stream deleted")
        self.metrics.forget(stream_id)
        if self.mqtt is not None:
            self.mqtt.forget(stream_id)
        log.info("stream %s (%s) deleted", stream_id, redact(h.spec.url))

    def subscribers_changed(self, stream_id: str) -> None:
        """Points are computed in the worker only while some subscriber asked for them."""
        self.pool.set_points(stream_id, self.hub.wants_points(stream_id))

    # --- internals -------------------------------------------------------------------

    def _launch(self, spec: StreamSpec, parsed: ParsedUrl | None = None) -> StreamHandle:
        handle: StreamHandle
        try:
            parsed = parsed or self.check(spec.url)
            handle = StreamHandle(spec, parsed, self.settings.tracker_config(spec.tracker))
        except (UrlError, ValueError, TypeError) as e:
            # A stored stream that the current policy or settings reject: shown as failed.
            handle = StreamHandle(
                spec, None, self.settings.tracker_config(), State.FAILED, f"not started: {e}"
            )
        self.streams[spec.id] = handle
        if self.mqtt is not None:
            self.mqtt.describe(spec)
        self.pool.launch(handle)
        log.info("stream %s (%s): %s", spec.id, redact(spec.url), handle.state.value)
        return handle

    def _publish(self, stream_id: str, message: WorkerMessage) -> None:
        """Called from the pool's reader threads."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        # RuntimeError: the loop closed between the check and the call.
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(self._deliver, stream_id, message)

    def _deliver(self, stream_id: str, message: WorkerMessage) -> None:
        if stream_id in self.streams:
            if message["type"] == "event":
                self.recorder.add(message)
            self.hub.publish(stream_id, message)
            if self.mqtt is not None:
                self.mqtt.publish(stream_id, message)

    def _lost(self, stream_id: str) -> None:
        """Called from the pool's reader threads: the stream's process died; its events
        end when they were last seen (the restarted tracker starts new ones)."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(self._end_events_of, stream_id)

    def _end_events_of(self, stream_id: str) -> None:
        task = asyncio.create_task(self.recorder.end_stream(stream_id))
        self._tasks.add(task)  # kept until done (the loop holds tasks weakly)
        task.add_done_callback(self._tasks.discard)

    def _keep_snapshot(self, stream_id: str, event_id: str, jpeg: bytes) -> None:
        """Called from the pool's reader threads."""
        if stream_id in self.streams:
            self.recorder.add_snapshot(event_id, jpeg)


def _stats(h: StreamHandle) -> StreamStats:
    """What ``<prefix>/<node>/stats`` says of a stream."""
    c = h.counters()
    return {
        "name": h.spec.name,
        "state": h.state,
        "fps_in": c.get("fps_in"),
        "fps_out": c.get("fps_out"),
        "frames_dropped": c.get("frames_dropped"),
        "tracks": c.get("tracks"),
        "latency_ms": c.get("latency_ms"),
    }


def _default_name(parsed: ParsedUrl) -> str:
    if parsed.path is not None:
        return parsed.path.name
    if parsed.scheme == "synthetic":
        return "synthetic"
    return urlsplit(parsed.url).hostname or parsed.scheme
