"""``create_app(settings)``: the FastAPI application and its lifespan."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import Depends, FastAPI
from fastapi.staticfiles import StaticFiles

import tracker

from .api import health, streams, ws
from .api.deps import require_key
from .hub import Hub
from .manager import Manager
from .metrics import Metrics
from .settings import Settings
from .store import Store

log = logging.getLogger("flowsentry.app")

STATIC_DIR = Path(__file__).parent / "static"

DESCRIPTION = """Moving-object tracking on camera streams (sparse optical flow with a moving
window and a memorized estimator). POST a stream URL, then read its tracks from the
WebSocket `/v1/streams/{id}/ws` (message types `frame`, `status`, `event`, `lag`; see
docs/service.md). When `FLOWSENTRY_API_KEY` is set, every `/v1` endpoint needs
`Authorization: Bearer <key>` (or `?token=<key>`)."""


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[dict[str, Any]]:
        store = Store(settings.db)
        metrics = Metrics()
        manager: Manager | None = None

        def on_latency(stream_id: str, ms: float) -> None:
            metrics.observe_latency(stream_id, ms)
            if manager is not None and (h := manager.streams.get(stream_id)) is not None:
                h.record_latency(ms)

        hub = Hub(on_latency=on_latency)
        manager = Manager(settings, store, hub, metrics)
        metrics.bind(lambda: manager.streams, hub.count)
        settings.media_dir.mkdir(parents=True, exist_ok=True)
        await manager.start()
        try:
            yield {"manager": manager, "settings": settings}
        finally:
            await manager.shutdown()
            store.close()

    app = FastAPI(
        title="flowsentry",
        version=tracker.__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
    )
    app.include_router(health.router)
    app.include_router(streams.router, dependencies=[Depends(require_key)])
    app.include_router(ws.router)
    # The dashboard: static files, no build step. Mounted last so the API routes win.
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="dashboard")
    return app
