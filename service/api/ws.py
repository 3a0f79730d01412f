"""WebSocket: /v1/streams/{id}/ws, every frame's tracks, status changes and track events.

Close codes: 4401 wrong or missing API key, 4403 a browser page from another origin
(``FLOWSENTRY_ALLOWED_ORIGINS``), 4404 no such stream, 4429 too many subscribers
(or too many failed authentications from this address: service/lockout.py), 1000 stream
deleted, 1001 server shutting down.
"""

from __future__ import annotations

import asyncio
import contextlib
import json

from fastapi import APIRouter, Query, WebSocket, WebSocketDisconnect, status

from ..hub import Subscriber
from ..messages import status_message
from .deps import ManagerDep, SettingsDep, authenticate, locked_out, origin_ok

router = APIRouter(tags=["websocket"])


@router.websocket("/v1/streams/{stream_id}/ws")
async def stream_ws(
    websocket: WebSocket,
    stream_id: str,
    manager: ManagerDep,
    settings: SettingsDep,
    max_fps: float | None = Query(None, gt=0, le=1000),
    points: bool = Query(False),
) -> None:
    await websocket.accept()
    if not origin_ok(websocket, settings):
        origin = websocket.headers.get("origin", "")[:200]
        await websocket.close(4403, f"origin {origin} not allowed (FLOWSENTRY_ALLOWED_ORIGINS)")
        return
    refused = authenticate(websocket, settings)
    if refused is not None:
        code, wait = refused
        await websocket.close(
            *(
                (4429, locked_out(wait))
                if code == status.HTTP_429_TOO_MANY_REQUESTS
                else (4401, "missing or wrong API key (?ticket=... from POST /v1/ws-ticket)")
            )
        )
        return
    w = manager.streams.get(stream_id)
    if w is None:
        await websocket.close(4404, f"no stream with id {stream_id}")
        return
    if manager.hub.count(stream_id) >= settings.max_subscribers:
        await websocket.close(4429, f"too many subscribers (limit {settings.max_subscribers})")
        return
    sub = Subscriber(maxlen=settings.subscriber_queue, max_fps=max_fps, points=points)
    manager.hub.subscribe(stream_id, sub)
    if points:
        manager.subscribers_changed(stream_id)
    sub.offer("status", json.dumps(status_message(w.state, w.detail)))
    receiver = asyncio.create_task(_drain(websocket))
    try:
        while True:
            getter = asyncio.create_task(sub.next_items())
            done, _ = await asyncio.wait({getter, receiver}, return_when=asyncio.FIRST_COMPLETED)
            if receiver in done:
                getter.cancel()
                return
            for kind, text in getter.result():
                if kind == "close":
                    await websocket.close(1000, text)
                    return
                await websocket.send_text(text)
    except (WebSocketDisconnect, RuntimeError, ConnectionError):
        return
    except asyncio.CancelledError:
        with contextlib.suppress(Exception):
            await websocket.close(1001, "server shutting down")
        raise
    finally:
        receiver.cancel()
        manager.hub.unsubscribe(stream_id, sub)
        if points and stream_id in manager.streams:
            manager.subscribers_changed(stream_id)


async def _drain(websocket: WebSocket) -> None:
    """Read (and ignore) client messages until it disconnects."""
    try:
        while True:
            msg = await websocket.receive()
            if msg["type"] == "websocket.disconnect":
                return
    except (WebSocketDisconnect, RuntimeError):
        return
