"""Failed authentications, per client address: a client that fails ``max_failures`` times
(``FLOWSENTRY_AUTH_MAX_FAILURES``, 10; 0: never) within ``window_s`` is refused (``429``
with ``Retry-After``, or WebSocket close 4429) until its oldest failure in the window is
``window_s`` old, whatever key it then presents, so an API key cannot be guessed at the
speed of the network. A success forgets the client's failures. The totals are in
``/metrics`` (``flowsentry_auth_failures``, ``flowsentry_auth_refused``).

The address is the connection's peer: behind a reverse proxy, every client shares the
proxy's unless uvicorn is told to trust its ``X-Forwarded-For`` (``--proxy-headers``).
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable

MAX_FAILURES = 10
WINDOW_S = 60.0
MAX_CLIENTS = 4096  # addresses remembered (the oldest go first)


class Lockout:
    """Recent failures per client address (module docstring)."""

    def __init__(
        self,
        max_failures: int = MAX_FAILURES,
        window_s: float = WINDOW_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.max_failures, self.window_s, self._clock = max_failures, window_s, clock
        self._failed: OrderedDict[str, deque[float]] = OrderedDict()
        self._lock = threading.Lock()  # checked from FastAPI's thread pool too
        self.failures = 0  # failed authentications, in all
        self.refused = 0  # attempts refused while locked out, in all

    def retry_after(self, client: str) -> int | None:
        """Whole seconds ``client`` must wait before it may try again (None: it may now);
        a refusal is counted."""
        with self._lock:
            times = self._recent(client)
            if self.max_failures <= 0 or times is None or len(times) < self.max_failures:
                return None
            self.refused += 1
            return max(math.ceil(times[0] + self.window_s - self._clock()), 1)

    def failed(self, client: str) -> None:
        with self._lock:
            self.failures += 1
            times = self._recent(client) or deque()
            times.append(self._clock())
            while len(times) > self.max_failures:
                times.popleft()
            self._failed[client] = times
            self._failed.move_to_end(client)
            while len(self._failed) > MAX_CLIENTS:
                self._failed.popitem(last=False)

    def succeeded(self, client: str) -> None:
        with self._lock:
            self._failed.pop(client, None)

    def _recent(self, client: str) -> deque[float] | None:
        """The client's failures within the window (dropping older ones)."""
        times = self._failed.get(client)
        if times is None:
            return None
        while times and times[0] <= self._clock() - self.window_s:
            times.popleft()
        if not times:
            del self._failed[client]
            return None
        return times
