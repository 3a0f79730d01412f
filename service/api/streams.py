"""REST: /v1/streams (create, list, read, update, delete), the snapshot and the MJPEG preview."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from datetime import UTC, datetime
from typing import Any

import cv2
import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request, Response, status
from fastapi.responses import JSONResponse, StreamingResponse

from tracker import NuisancePicture

from ..manager import LimitError, Manager
from ..model import State
from ..pool import StreamHandle
from ..schemas import (
    Counters,
    ErrorBody,
    LineIn,
    NoFrame,
    NuisanceMap,
    StreamCreate,
    StreamList,
    StreamOut,
    StreamUpdate,
    ValidationErrorBody,
    ZoneIn,
)
from ..urls import UrlError, redact
from ..zones import polygon_problem
from .deps import AUTH_ERRORS, ManagerDep, SettingsDep, StreamDep

router = APIRouter(prefix="/v1/streams", tags=["streams"])

_ERRORS: dict[int | str, dict[str, Any]] = {
    **AUTH_ERRORS,
    404: {"model": ErrorBody, "description": "No such stream"},
}
# The operations that write the store (service/app.py turns StoreError into this answer).
_STORE_ERROR: dict[int | str, dict[str, Any]] = {
    503: {
        "model": ErrorBody,
        "description": "The stream store cannot be written (disk full, read-only): nothing "
        "was changed; running streams go on",
    }
}


_SNAPSHOT_RETRY_S = 1  # a frame can come at any moment once the source answers


def stream_out(w: StreamHandle, manager: Manager) -> StreamOut:
    s = w.spec
    counters = w.counters()
    counters["subscribers"] = manager.hub.count(s.id)
    return StreamOut(
        id=s.id,
        name=s.name,
        url=redact(s.url),
        loop=s.loop,
        realtime=s.realtime,
        rtsp_transport="udp" if s.rtsp_transport == "udp" else "tcp",
        state=w.state,
        detail=w.detail,
        created_at=datetime.fromtimestamp(s.created_at, UTC),
        tracker=dict(s.tracker),
        tracker_config=w.config.to_dict(),
        zones=[ZoneIn.model_validate(z) for z in s.zones],
        lines=[LineIn.model_validate(ln) for ln in s.lines],
        counters=Counters(**counters),
    )


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    responses={
        409: {"model": ErrorBody, "description": "Too many streams"},
        **_STORE_ERROR,
        422: {
            "model": ValidationErrorBody,
            "description": "Bad URL, scheme, field or tracker parameter, or a body that is "
            "not JSON",
        },
        **_ERRORS,
    },
)
async def create_stream(body: StreamCreate, manager: ManagerDep, response: Response) -> StreamOut:
    """Start tracking a stream. A well-formed URL that cannot be opened still creates the
    stream: it shows ``reconnecting`` (network) or ``failed`` (file) with the reason."""
    try:
        w = await manager.create(body)
    except UrlError as e:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, f"url: {e}") from None
    except LimitError as e:
        raise HTTPException(status.HTTP_409_CONFLICT, str(e)) from None
    except (ValueError, TypeError) as e:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, f"tracker: {e}") from None
    response.headers["Location"] = f"/v1/streams/{w.spec.id}"
    return stream_out(w, manager)


@router.get("", responses=_ERRORS)
async def list_streams(manager: ManagerDep) -> StreamList:
    return StreamList(streams=[stream_out(w, manager) for w in list(manager.streams.values())])


@router.get("/{stream_id}", responses=_ERRORS)
async def get_stream(w: StreamDep, manager: ManagerDep) -> StreamOut:
    return stream_out(w, manager)


@router.patch(
    "/{stream_id}",
    responses={
        422: {
            "model": ValidationErrorBody,
            "description": "Bad field or tracker parameter, or a body that is not JSON",
        },
        **_STORE_ERROR,
        **_ERRORS,
    },
)
async def update_stream(body: StreamUpdate, w: StreamDep, manager: ManagerDep) -> StreamOut:
    """Rename, change tracker parameters live (the stream's tracker restarts), or replace
    the zones or lines (from the next frame)."""
    tracker = body.tracker.overrides() if body.tracker is not None else None
    zones = None if body.zones is None else [z.model_dump() for z in body.zones]
    lines = None if body.lines is None else [ln.model_dump() for ln in body.lines]
    try:
        await manager.update(w.spec.id, body.name, tracker, zones, lines)
    except (ValueError, TypeError) as e:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, f"tracker: {e}") from None
    return stream_out(w, manager)


@router.post(
    "/{stream_id}/counters/reset",
    status_code=status.HTTP_204_NO_CONTENT,
    responses=_ERRORS,
)
async def reset_counters(w: StreamDep, manager: ManagerDep) -> Response:
    """Set the stream's line counts (``in`` / ``out``) back to 0, from its next frame."""
    manager.reset_counts(w.spec.id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.delete(
    "/{stream_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    responses={**_STORE_ERROR, **_ERRORS},
)
async def delete_stream(w: StreamDep, manager: ManagerDep) -> Response:
    """Stop the stream's worker and forget the stream. Returns promptly even while the
    source is connecting or hung."""
    await manager.delete(w.spec.id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get(
    "/{stream_id}/snapshot.jpg",
    response_class=Response,
    responses={
        200: {"content": {"image/jpeg": {}}, "description": "The latest frame"},
        409: {
            "model": NoFrame,
            "description": "No frame yet (the stream is starting or its source is down); "
            "Retry-After is set while one can still come",
            "headers": {"Retry-After": {"schema": {"type": "integer"}}},
        },
        **_ERRORS,
    },
)
async def snapshot(
    w: StreamDep,
    manager: ManagerDep,
    settings: SettingsDep,
    overlay: bool = Query(False, description="Draw the boxes, ids and estimator states"),
) -> Response:
    jpeg, info = await manager.pool.snapshot(w, overlay, settings.jpeg_quality)
    if jpeg is None:
        body = NoFrame(
            detail=f"no snapshot: {info}" + (f" ({w.detail})" if w.detail else ""),
            state=w.state,
        )
        ended = w.state in (State.STOPPED, State.FAILED)
        return JSONResponse(
            body.model_dump(),
            status_code=status.HTTP_409_CONFLICT,
            headers={} if ended else {"Retry-After": str(_SNAPSHOT_RETRY_S)},
        )
    return Response(
        jpeg,
        media_type="image/jpeg",
        headers={"Cache-Control": "no-store", "X-Frame-Index": info},
    )


_NO_MAP = {
    409: {
        "model": NoFrame,
        "description": "No map yet (the stream is not running); Retry-After while it starts",
        "headers": {"Retry-After": {"schema": {"type": "integer"}}},
    },
    **_ERRORS,
}
_Level = Query(0.05, ge=0.001, le=1.0, description="Share of turning points that makes a cell hot")
_MinTurns = Query(15.0, ge=0.0, le=1e9, description="Points a hot cell must have seen turn back")


async def _nuisance(w: StreamHandle, manager: Manager) -> NuisancePicture | JSONResponse:
    picture, info = await manager.pool.nuisance(w)
    if picture is None or picture.width == 0:
        ended = w.state in (State.STOPPED, State.FAILED)
        why = info if picture is None else "no frame received yet"
        return JSONResponse(
            NoFrame(detail=f"no nuisance map: {why}", state=w.state).model_dump(),
            status_code=status.HTTP_409_CONFLICT,
            headers={} if ended else {"Retry-After": str(_SNAPSHOT_RETRY_S)},
        )
    return picture


@router.get("/{stream_id}/nuisance", response_model=NuisanceMap, responses=_NO_MAP)
async def nuisance(
    w: StreamDep, manager: ManagerDep, level: float = _Level, min_turns: float = _MinTurns
) -> NuisanceMap | JSONResponse:
    """The stream's nuisance map (swaying trees, water, flags: where points move back and
    forth), and suggested masks over its hot cells, ready for ``PATCH`` as zones."""
    picture = await _nuisance(w, manager)
    if isinstance(picture, JSONResponse):
        return picture
    masks = []
    for k, points in enumerate(picture.suggested_masks(level, min_turns, max_masks=5)):
        if polygon_problem(points) is None:
            corners = [[x, y] for x, y in points]
            masks.append(ZoneIn(name=f"nuisance-{k + 1}", kind="mask", points=corners))
    rows, cols = picture.levels.shape
    return NuisanceMap(
        rows=rows,
        cols=cols,
        cell=(picture.cell_px / picture.width, picture.cell_px / picture.height),
        levels=[[round(v, 3) for v in row] for row in picture.levels.tolist()],
        level=level,
        min_turns=min_turns,
        suggested_masks=masks,
    )


@router.get(
    "/{stream_id}/nuisance.png",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}, "description": "The map"}, **_NO_MAP},
)
async def nuisance_png(
    w: StreamDep, manager: ManagerDep, level: float = _Level, min_turns: float = _MinTurns
) -> Response:
    """The nuisance map as a picture of one pixel per cell, to stretch over the frame: red,
    as opaque as the cell is hot (fully at twice ``level``), clear where nothing sways."""
    picture = await _nuisance(w, manager)
    if isinstance(picture, JSONResponse):
        return picture
    alpha = np.clip(picture.levels.astype(np.float64) / (2 * level), 0.0, 1.0) * 200
    alpha[picture.turned < min_turns] = 0
    rgba = np.zeros((*picture.levels.shape, 4), np.uint8)
    rgba[..., 2] = 255  # BGRA: red
    rgba[..., 3] = alpha.astype(np.uint8)
    ok, png = cv2.imencode(".png", rgba)
    if not ok:
        raise HTTPException(status.HTTP_500_INTERNAL_SERVER_ERROR, "PNG encoding failed")
    return Response(bytes(png), media_type="image/png", headers={"Cache-Control": "no-store"})


@router.get(
    "/{stream_id}/preview.mjpg",
    response_class=StreamingResponse,
    responses={
        200: {
            "content": {"multipart/x-mixed-replace; boundary=frame": {}},
            "description": "MJPEG frames (no overlay), at most FLOWSENTRY_PREVIEW_MAX_FPS",
        },
        **_ERRORS,
    },
)
async def preview(
    w: StreamDep,
    manager: ManagerDep,
    settings: SettingsDep,
    request: Request,
    fps: float | None = Query(None, gt=0, le=60, description="Capped at the configured maximum"),
    quality: int | None = Query(None, ge=10, le=95, description="JPEG quality"),
) -> StreamingResponse:
    """A live preview for browsers (``<img src=...>``); boxes are drawn by the client
    from the WebSocket messages. A frame is sent only when a new one was tracked, so the
    picture stops, rather than repeats, while the source is down."""
    period = 1.0 / min(fps or settings.preview_max_fps, settings.preview_max_fps)
    q = quality or settings.preview_quality

    async def parts() -> AsyncIterator[bytes]:
        last = None
        loop = asyncio.get_running_loop()
        while w.id in manager.streams and not await request.is_disconnected():
            t0 = loop.time()
            jpeg, info = await manager.pool.snapshot(w, False, q)
            if jpeg is not None and info != last:
                last = info
                head = (
                    "--frame\r\nContent-Type: image/jpeg\r\n"
                    f"Content-Length: {len(jpeg)}\r\nX-Frame-Index: {info}\r\n\r\n"
                )
                yield head.encode() + jpeg + b"\r\n"
            await asyncio.sleep(max(0.0, period - (loop.time() - t0)))

    return StreamingResponse(
        parts(),
        media_type="multipart/x-mixed-replace; boundary=frame",
        headers={"Cache-Control": "no-store"},
    )
