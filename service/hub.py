"""Fan-out of a stream's messages to its WebSocket subscribers.

Runs on the event loop only (workers hand messages over with ``call_soon_threadsafe``).
Each subscriber has its own bounded queue: when it is full the oldest *frame* message is
dropped (status and event messages are kept in preference), the drop is counted and the
subscriber is told before its next message. A slow client therefore loses frames, never
slows the worker or the other clients.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from .messages import LagMessage, WorkerMessage


@dataclass(eq=False)  # identity hash: subscribers live in sets
class Subscriber:
    """One WebSocket client of one stream."""

    maxlen: int
    max_fps: float | None = None
    points: bool = False
    queue: deque[tuple[str, str]] = field(default_factory=deque)
    event: asyncio.Event = field(default_factory=asyncio.Event)
    dropped_total: int = 0
    dropped_unreported: int = 0
    sent: int = 0
    _last_frame_t: float = -1e18

    def offer(self, kind: str, text: str) -> None:
        if len(self.queue) >= self.maxlen:
            victim = next((i for i, (k, _) in enumerate(self.queue) if k == "frame"), 0)
            del self.queue[victim]
            self.dropped_total += 1
            self.dropped_unreported += 1
        self.queue.append((kind, text))
        self.event.set()

    def wants_frame(self, now: float) -> bool:
        if self.max_fps is None:
            return True
        if now - self._last_frame_t < 1.0 / self.max_fps:
            return False
        self._last_frame_t = now
        return True

    async def next_items(self) -> list[tuple[str, str]]:
        """Wait for the next ``(kind, text)``; it comes after a ``lag`` report if messages
        were dropped since the last call."""
        while not self.queue:
            self.event.clear()
            await self.event.wait()
        kind, text = self.queue.popleft()
        out: list[tuple[str, str]] = []
        if self.dropped_unreported:
            lag: LagMessage = {
                "type": "lag",
                "dropped": self.dropped_unreported,
                "dropped_total": self.dropped_total,
            }
            out.append(("lag", json.dumps(lag)))
            self.dropped_unreported = 0
        out.append((kind, text))
        self.sent += 1
        return out


class Hub:
    """Subscribers per stream id; ``publish`` serialises a message once per variant."""

    def __init__(self, on_latency: Callable[[str, float], None] | None = None) -> None:
        self._subs: dict[str, set[Subscriber]] = {}
        self._on_latency = on_latency

    def subscribe(self, stream_id: str, sub: Subscriber) -> None:
        self._subs.setdefault(stream_id, set()).add(sub)

    def unsubscribe(self, stream_id: str, sub: Subscriber) -> None:
        subs = self._subs.get(stream_id)
        if subs is not None:
            subs.discard(sub)
            if not subs:
                del self._subs[stream_id]

    def count(self, stream_id: str) -> int:
        return len(self._subs.get(stream_id, ()))

    def wants_points(self, stream_id: str) -> bool:
        """Whether any subscriber of ``stream_id`` asked for the points."""
        return any(s.points for s in list(self._subs.get(stream_id, ())))

    def close_stream(self, stream_id: str) -> set[Subscriber]:
        return self._subs.pop(stream_id, set())

    def publish(self, stream_id: str, message: WorkerMessage) -> None:
        """Deliver ``message`` to every subscriber of ``stream_id``. Frame messages get
        their ``latency_ms`` (capture -> publish) filled in here."""
        kind = message["type"]
        if message["type"] == "frame":
            now = time.time()
            latency_ms = max(0.0, (now - float(message["ts"])) * 1000.0)
            message["latency_ms"] = round(latency_ms, 2)
            if self._on_latency is not None:
                self._on_latency(stream_id, latency_ms)
        subs = self._subs.get(stream_id)
        if not subs:
            return
        if message["type"] != "frame":
            text = json.dumps(message)
            for s in subs:
                s.offer(kind, text)
            return
        now_m = time.monotonic()
        plain: str | None = None
        full: str | None = None
        for s in subs:
            if not s.wants_frame(now_m):
                continue
            if s.points and "points" in message:
                if full is None:
                    full = json.dumps(message)
                s.offer(kind, full)
            else:
                if plain is None:
                    plain = json.dumps({k: v for k, v in message.items() if k != "points"})
                s.offer(kind, plain)
