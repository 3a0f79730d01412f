"""Keeps the object events: their latest state in the store, their snapshots on disk, both
within the retention (``FLOWSENTRY_EVENTS_MAX`` events, ``FLOWSENTRY_EVENTS_MAX_AGE_DAYS``).

The workers' event messages arrive on the event loop (:meth:`EventRecorder.add`), the
snapshots on the pool's reader threads (:meth:`EventRecorder.add_snapshot`). Both wait in
memory, only the latest per event (an event's row holds its latest state), and are written
every ``FLUSH_S`` in one transaction, from a thread; at shutdown what waits is written.
A store that cannot be written keeps them waiting (up to ``MAX_PENDING`` events: what goes
beyond is counted in :attr:`EventRecorder.dropped`). The retention is applied at each write
and, when nothing is written, every ``PRUNE_S`` (or a quarter of the age limit, if shorter),
so that an idle node lets its old events go too.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import threading
import time
from pathlib import Path

from .messages import EventMessage
from .model import Event
from .store import Store, StoreError

log = logging.getLogger("flowsentry.events")

FLUSH_S = 1.0
MAX_PENDING = 10_000
PRUNE_S = 60.0


class EventRecorder:
    def __init__(self, store: Store, snapshot_dir: Path, max_events: int, max_age_s: float) -> None:
        self.store = store
        self.snapshot_dir = snapshot_dir
        self.max_events, self.max_age_s = max_events, max_age_s
        self.dropped = 0
        self._events: dict[str, Event] = {}
        self._snapshots: dict[str, bytes] = {}
        self._lock = threading.Lock()
        self._flushing = asyncio.Lock()
        self._task: asyncio.Task[None] | None = None
        self._pruned_at = 0.0  # time.monotonic() of the last retention

    def snapshot_path(self, event_id: str) -> Path:
        return self.snapshot_dir / f"{event_id}.jpg"

    async def start(self) -> None:
        await asyncio.to_thread(self._end_dangling, None)
        self._task = asyncio.create_task(self._every(FLUSH_S))

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        await self.flush()

    def add(self, message: EventMessage) -> None:
        """An ``event`` message of a worker (service/events.py)."""
        ev = Event(**message["event"])
        with self._lock:
            if ev.id not in self._events and len(self._events) >= MAX_PENDING:
                self.dropped += 1
                return
            self._events[ev.id] = ev

    def add_snapshot(self, event_id: str, jpeg: bytes) -> None:
        with self._lock:
            self._snapshots[event_id] = jpeg

    async def end_stream(self, stream_id: str) -> None:
        """The open events of a stream that was deleted, or whose process died, end when
        they were last seen."""
        await self.flush()
        try:
            await asyncio.to_thread(self._end_dangling, stream_id)
        except StoreError as e:
            log.warning("stream %s: its events were not ended: %s", stream_id, e)

    async def flush(self) -> None:
        async with self._flushing:
            with self._lock:
                events, self._events = self._events, {}
                snapshots, self._snapshots = self._snapshots, {}
            if not events and not snapshots:
                if time.monotonic() - self._pruned_at >= min(PRUNE_S, self.max_age_s / 4):
                    with contextlib.suppress(StoreError, OSError):  # tried again later
                        await asyncio.to_thread(self._prune)
                return
            try:
                await asyncio.to_thread(self._write, list(events.values()), snapshots)
            except (StoreError, OSError) as e:
                log.warning("%d event(s) not stored, retrying: %s", len(events), e)
                with self._lock:  # put back under what arrived meanwhile
                    self._events = {**events, **self._events}
                    self._snapshots = {**snapshots, **self._snapshots}

    async def _every(self, period_s: float) -> None:
        while True:
            await asyncio.sleep(period_s)
            await self.flush()

    def _end_dangling(self, stream_id: str | None) -> None:
        if not self.store.read_only:
            self.store.end_dangling(stream_id)

    def _write(self, events: list[Event], snapshots: dict[str, bytes]) -> None:
        """In a thread: the rows, then the pictures of the events that are stored, then
        what the retention removes."""
        self.store.put_events(events)
        self.snapshot_dir.mkdir(parents=True, exist_ok=True)
        written = []
        for event_id, jpeg in snapshots.items():
            if self.store.event(event_id) is None:
                continue  # removed meanwhile (retention, or its stream deleted)
            path = self.snapshot_path(event_id)
            tmp = path.with_suffix(".tmp")
            tmp.write_bytes(jpeg)
            os.replace(tmp, path)  # a reader never sees half a picture
            written.append(event_id)
        self.store.mark_snapshots(written)
        self._prune()

    def _prune(self) -> None:
        """In a thread: the retention, the events and their snapshots."""
        if self.store.read_only:
            return
        self._pruned_at = time.monotonic()
        for event_id in self.store.prune_events(self.max_events, time.time() - self.max_age_s):
            self.snapshot_path(event_id).unlink(missing_ok=True)
