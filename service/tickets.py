"""Single-use tickets that stand in for the API key where a browser must put a credential in
a URL (the WebSocket and the ``<img>`` of the MJPEG preview cannot send headers).

``POST /v1/ws-ticket`` (with the key in the ``Authorization`` header) returns a random
ticket; ``?ticket=`` then authenticates one request or WebSocket, once, within
``ttl_s``. The key itself never travels in a URL, so it never reaches a proxy's or a
browser's history; the ticket that does is spent.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable

TTL_S = 30.0
MAX_OPEN = 1024


class Tickets:
    """Open tickets with their expiry; at most ``max_open`` (the oldest go first)."""

    def __init__(
        self,
        ttl_s: float = TTL_S,
        max_open: int = MAX_OPEN,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.ttl_s, self.max_open, self._clock = ttl_s, max_open, clock
        self._open: OrderedDict[str, float] = OrderedDict()
        self._lock = threading.Lock()  # redeemed from FastAPI's thread pool too

    def issue(self) -> str:
        ticket = secrets.token_urlsafe(24)
        with self._lock:
            self._expire()
            while len(self._open) >= self.max_open:
                self._open.popitem(last=False)
            self._open[ticket] = self._clock() + self.ttl_s
        return ticket

    def redeem(self, ticket: str) -> bool:
        """True once for a ticket issued less than ``ttl_s`` ago; False ever after."""
        with self._lock:
            self._expire()
            return self._open.pop(ticket, None) is not None

    def _expire(self) -> None:
        now = self._clock()
        while self._open and next(iter(self._open.values())) <= now:
            self._open.popitem(last=False)
