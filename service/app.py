"""``create_app(settings)``: the FastAPI application and its lifespan."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import Depends, FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException
from starlette.routing import compile_path
from starlette.types import ASGIApp, Message, Receive, Scope, Send

import tracker

from . import apikey
from .api import events, health, streams, tickets, ws
from .api.deps import require_key
from .hub import Hub
from .lockout import Lockout
from .manager import Manager
from .metrics import Metrics
from .settings import Settings
from .store import Store, StoreError
from .tickets import Tickets
from .urls import redact_text

log = logging.getLogger("flowsentry.app")

STATIC_DIR = Path(__file__).parent / "static"

# Every HTTP answer: no MIME sniffing, no referrer, never framed. The dashboard's pages also
# get a content security policy: its own scripts and styles only (no inline ones), pictures
# from itself or the blob: URLs it makes of snapshots, connections (fetch, the WebSocket)
# to itself. FastAPI's /docs and /redoc pages load Swagger UI and ReDoc from a CDN with an
# inline script, so they go without the policy.
BASIC_HEADERS = (
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
    (b"x-frame-options", b"DENY"),
)
CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
    "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; "
    "frame-ancestors 'none'"
)
API_DOCS = ("/docs", "/redoc")

DESCRIPTION = """Moving-object tracking on camera streams (sparse optical flow with a moving
window and a memorized estimator). POST a stream URL, then read its tracks from the
WebSocket `/v1/streams/{id}/ws` (message types `frame`, `status`, `event`, `lag`; see
docs/service.md). Where the node requires an API key (`FLOWSENTRY_API_KEY`, or the one
generated at the first start when it is bound to a non-loopback address), every `/v1`
endpoint needs `Authorization: Bearer <key>`; where a browser cannot set a header (the
WebSocket, the preview), a single-use `?ticket=` from `POST /v1/ws-ticket`."""


def create_app(settings: Settings | None = None) -> FastAPI:
    configured = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[dict[str, Any]]:
        try:
            settings = apikey.resolve(configured)
        except apikey.KeyFileError as e:
            log.error("%s", e)
            raise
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
        metrics.bind_events(lambda: manager.recorder.dropped)
        lockout = Lockout(settings.auth_max_failures)
        metrics.bind_auth(lockout)
        if manager.mqtt is not None:
            metrics.bind_mqtt(manager.mqtt.status)
        settings.media_dir.mkdir(parents=True, exist_ok=True)
        await manager.start()
        try:
            yield {
                "manager": manager,
                "settings": settings,
                "tickets": Tickets(),
                "lockout": lockout,
            }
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
    app.include_router(events.router, dependencies=[Depends(require_key)])
    app.include_router(tickets.router, dependencies=[Depends(require_key)])
    app.include_router(ws.router)
    app.add_middleware(SecurityHeaders)
    app.add_exception_handler(HTTPException, _http_error)
    app.add_exception_handler(StoreError, _store_error)
    app.add_exception_handler(RequestValidationError, _invalid)
    # The dashboard: static files, no build step. Under /static rather than mounted at /,
    # where the mount would answer every method the API routes do not (405 with a wrong
    # Allow header, found by Schemathesis).
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="dashboard")

    @app.get("/", include_in_schema=False)
    async def dashboard() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html")

    return app


class SecurityHeaders:
    """ASGI middleware adding :data:`BASIC_HEADERS` and, outside :data:`API_DOCS`, the
    :data:`CSP` to every HTTP answer (streamed ones included; WebSockets untouched)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        extra = list(BASIC_HEADERS)
        if not str(scope["path"]).startswith(API_DOCS):
            extra.append((b"content-security-policy", CSP.encode()))

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, receive, send_with_headers)


async def _invalid(request: Request, exc: Exception) -> Response:
    """FastAPI's 422, every text it echoes back redacted: a body that failed validation may
    hold a camera URL with its password."""
    assert isinstance(exc, RequestValidationError)
    return JSONResponse({"detail": _redacted(jsonable_encoder(exc.errors()))}, status_code=422)


def _redacted(value: Any) -> Any:
    if isinstance(value, str):
        return redact_text(value)
    if isinstance(value, list):
        return [_redacted(v) for v in value]
    if isinstance(value, dict):
        return {k: _redacted(v) for k, v in value.items()}
    return value


async def _store_error(request: Request, exc: Exception) -> Response:
    """A write to the stream store failed: nothing was changed (see Manager), say why."""
    log.error("%s %s: %s", request.method, request.url.path, exc)
    return JSONResponse({"detail": str(exc)}, status_code=503)


async def _http_error(request: Request, exc: Exception) -> Response:
    """Two corrections to the framework's answers, both found by Schemathesis:

    - FastAPI answers 400 when a body cannot be parsed at all (bytes that are not UTF-8)
      but 422 when it is not JSON or not valid: one documented status, 422, for both;
    - Starlette's 405 lists in ``Allow`` the methods of the first route with that path
      only (``GET /v1/streams`` and ``POST /v1/streams`` are two routes): list every
      method the OpenAPI document gives that path."""
    assert isinstance(exc, HTTPException)
    if exc.status_code == 400 and exc.__cause__ is not None:
        err = {"type": "json_invalid", "loc": ["body"], "msg": "the body is not JSON (UTF-8)"}
        return JSONResponse({"detail": [err]}, status_code=422)
    if exc.status_code == 405:
        allowed = {
            method.upper()
            for template, ops in request.app.openapi()["paths"].items()
            if compile_path(template)[0].match(request.url.path)
            for method in ops
        }
        if allowed:
            exc.headers = {**(exc.headers or {}), "Allow": ", ".join(sorted(allowed))}
    return await http_exception_handler(request, exc)
