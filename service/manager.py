"""Owns the stream workers: create, update, delete, restore at start-up, stop at shutdown.

Runs on the event loop; everything that may block (the store's commits, joining worker
threads) goes to a thread so that the API never waits on a stream.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
import uuid
from pathlib import Path
from typing import Any

import cv2

from .hub import Hub
from .metrics import Metrics
from .settings import Settings
from .store import Store
from .urls import ParsedUrl, UrlError, check_url, redact
from .worker import State, StreamSpec, Worker, WorkerTiming

log = logging.getLogger("flowsentry.manager")

DEMO_URL = "synthetic://demo"


class LimitError(RuntimeError):
    pass


class Manager:
    def __init__(self, settings: Settings, store: Store, hub: Hub, metrics: Metrics) -> None:
        self.settings = settings
        self.store = store
        self.hub = hub
        self.metrics = metrics
        self.workers: dict[str, Worker] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self.timing = WorkerTiming(
            open_timeout_s=settings.open_timeout_s,
            read_timeout_s=settings.read_timeout_s,
            reconnect_initial_s=settings.reconnect_initial_s,
            reconnect_max_s=max(settings.reconnect_max_s, settings.reconnect_initial_s),
        )

    @property
    def media_dir(self) -> Path:
        return self.settings.media_dir

    def check(self, url: str) -> ParsedUrl:
        return check_url(url, self.settings.media_dir, self.settings.allowed_hosts)

    # --- lifecycle -------------------------------------------------------------------

    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        # Parallelism comes from running streams side by side; OpenCV's own thread pool
        # would make every stream's threads compete for the same cores.
        cv2.setNumThreads(self.settings.opencv_threads)
        specs = await asyncio.to_thread(self.store.list)
        for spec in specs:
            self._launch(spec)
        if not specs and self.settings.demo:
            await self.create(DEMO_URL, name="demo", loop=True)
        log.info("%d stream(s) running", len(self.workers))

    async def shutdown(self, timeout_s: float = 1.5) -> None:
        workers = list(self.workers.values())
        for w in workers:
            w.request_stop()
        deadline = time.monotonic() + timeout_s
        stuck = 0
        for w in workers:
            if not await asyncio.to_thread(w.join, max(0.0, deadline - time.monotonic())):
                stuck += 1
        if stuck:
            log.warning("%d stream(s) still inside a blocking read at shutdown", stuck)
        self.workers.clear()

    # --- operations ------------------------------------------------------------------

    async def create(
        self,
        url: str,
        name: str | None = None,
        loop: bool = False,
        realtime: bool = True,
        rtsp_transport: str = "tcp",
        tracker: dict[str, Any] | None = None,
    ) -> Worker:
        """Raises UrlError (bad URL), LimitError (too many streams), ValueError (config)."""
        if len(self.workers) >= self.settings.max_streams:
            raise LimitError(
                f"the limit of {self.settings.max_streams} streams is reached "
                "(FLOWSENTRY_MAX_STREAMS); delete one first"
            )
        parsed = self.check(url)
        overrides = dict(tracker or {})
        self.settings.tracker_config(overrides)  # raises ValueError if invalid
        spec = StreamSpec(
            id=uuid.uuid4().hex[:12],
            name=name or _default_name(parsed),
            url=url,
            loop=loop,
            realtime=realtime,
            rtsp_transport=rtsp_transport,
            tracker=overrides,
            created_at=time.time(),
        )
        await asyncio.to_thread(self.store.put, spec)
        return self._launch(spec, parsed)

    async def update(
        self, stream_id: str, name: str | None, tracker: dict[str, Any] | None
    ) -> Worker:
        w = self.workers[stream_id]
        if tracker is not None:
            merged = {**w.spec.tracker, **tracker}
            merged = {k: v for k, v in merged.items() if v is not None}
            config = self.settings.tracker_config(merged)
            w.set_tracker(merged, config)
        if name is not None:
            w.rename(name)
        await asyncio.to_thread(self.store.put, w.spec)
        return w

    async def delete(self, stream_id: str) -> None:
        w = self.workers.pop(stream_id)
        w.request_stop()
        await asyncio.to_thread(self.store.delete, stream_id)
        for sub in self.hub.close_stream(stream_id):
            sub.offer("close", "stream deleted")
        self.metrics.forget(stream_id)
        # The API does not wait for a source stuck in a blocking call: the daemon threads
        # exit on their own when the call times out.
        if not await asyncio.to_thread(w.join, 1.0):
            log.warning("stream %s: worker still inside a blocking call after delete", stream_id)
        log.info("stream %s (%s) deleted", stream_id, redact(w.spec.url))

    # --- internals -------------------------------------------------------------------

    def _launch(self, spec: StreamSpec, parsed: ParsedUrl | None = None) -> Worker:
        failure = None
        config = None
        try:
            parsed = parsed or self.check(spec.url)
            config = self.settings.tracker_config(spec.tracker)
        except (UrlError, ValueError, TypeError) as e:
            # A stored stream that the current policy or tracker rejects: shown as failed.
            failure = f"not started: {e}"
            parsed = None
        sid = spec.id

        def publish(msg: dict[str, Any]) -> None:
            self._publish(sid, msg)

        def wants_points() -> bool:
            return self.hub.wants_points(sid)

        worker = Worker(
            spec,
            parsed,
            config or self.settings.tracker_config(),
            self.timing,
            publish=publish,
            wants_points=wants_points,
            failure=failure,
        )
        self.workers[spec.id] = worker
        worker.start()
        log.info("stream %s (%s) started", spec.id, redact(spec.url))
        return worker

    def _publish(self, stream_id: str, message: dict[str, Any]) -> None:
        """Called from worker threads."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        # RuntimeError: the loop closed between the check and the call.
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(self._deliver, stream_id, message)

    def _deliver(self, stream_id: str, message: dict[str, Any]) -> None:
        if stream_id in self.workers:
            self.hub.publish(stream_id, message)


def _default_name(parsed: ParsedUrl) -> str:
    if parsed.path is not None:
        return parsed.path.name
    if parsed.scheme == "synthetic":
        return "synthetic"
    from urllib.parse import urlsplit

    return urlsplit(parsed.url).hostname or parsed.scheme


__all__ = ["DEMO_URL", "LimitError", "Manager", "State", "UrlError"]
