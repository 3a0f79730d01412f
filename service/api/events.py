"""REST: /v1/events (the stored object events, filtered and paged) and their snapshots."""

from __future__ import annotations

import asyncio
import math
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path, Query, status
from fastapi.responses import Response

from ..model import Event, EventKind
from ..schemas import ErrorBody, EventPage, ValidationErrorBody
from ..store import EventQuery
from .deps import AUTH_ERRORS, ManagerDep

router = APIRouter(prefix="/v1/events", tags=["events"])

EventId = Annotated[str, Path(pattern=r"^[A-Za-z0-9_-]{1,128}$")]
_ERRORS: dict[int | str, dict[str, Any]] = {
    **AUTH_ERRORS,
    503: {"model": ErrorBody, "description": "The event store cannot be read"},
}
_NO_EVENT: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorBody, "description": "No such event (or it was removed by retention)"}
}


def _cursor(text: str) -> tuple[float, str]:
    start, sep, event_id = text.partition(":")
    try:
        t = float(start)
    except ValueError:
        t = math.nan
    if not sep or not event_id or not math.isfinite(t):
        raise HTTPException(
            status.HTTP_422_UNPROCESSABLE_CONTENT,
            "cursor: not a cursor from this endpoint's 'next' (pass it back unchanged)",
        )
    return t, event_id


@router.get(
    "",
    responses={
        422: {"model": ValidationErrorBody, "description": "A bad filter or cursor"},
        **_ERRORS,
    },
)
async def list_events(
    manager: ManagerDep,
    stream: Annotated[str | None, Query(max_length=64, description="A stream id")] = None,
    zone: Annotated[
        str | None, Query(max_length=64, description="Events that entered this zone")
    ] = None,
    since: Annotated[
        float | None,
        Query(allow_inf_nan=False, description="Tracked at or after (epoch seconds)"),
    ] = None,
    until: Annotated[
        float | None,
        Query(allow_inf_nan=False, description="Started at or before (epoch seconds)"),
    ] = None,
    kind: Annotated[
        EventKind | None,
        Query(description="The event's latest lifecycle message: new, update or end (ended)"),
    ] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    cursor: Annotated[
        str | None, Query(max_length=200, description="The 'next' of the page before")
    ] = None,
) -> EventPage:
    """The stored events, newest first; a page holds up to ``limit``, ``next`` leads on."""
    q = EventQuery(
        stream=stream,
        zone=zone,
        since=since,
        until=until,
        kind=kind,
        limit=limit,
        after=None if cursor is None else _cursor(cursor),
    )
    events, after = await asyncio.to_thread(manager.store.events, q)
    return EventPage(events=events, next=None if after is None else f"{after[0]!r}:{after[1]}")


async def _event(manager: ManagerDep, event_id: str) -> Event:
    ev = await asyncio.to_thread(manager.store.event, event_id)
    if ev is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no event with id {event_id!r}")
    return ev


@router.get("/{event_id}", responses={**_NO_EVENT, **_ERRORS})
async def get_event(event_id: EventId, manager: ManagerDep) -> Event:
    return await _event(manager, event_id)


@router.get(
    "/{event_id}/snapshot.jpg",
    response_class=Response,
    responses={
        200: {
            "content": {"image/jpeg": {}},
            "description": "The frame where the object was seen best, its box drawn",
        },
        404: {
            "model": ErrorBody,
            "description": "No such event, or no picture of it (yet: it is written within "
            "a few seconds of the object's confirmation)",
        },
        **_ERRORS,
    },
)
async def event_snapshot(event_id: EventId, manager: ManagerDep) -> Response:
    ev = await _event(manager, event_id)
    path = manager.recorder.snapshot_path(ev.id)
    try:
        # Read whole (tens of kB): a better picture may replace the file at any moment.
        jpeg = await asyncio.to_thread(path.read_bytes) if ev.has_snapshot else None
    except FileNotFoundError:
        jpeg = None  # removed by the retention meanwhile
    if jpeg is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"event {event_id!r} has no snapshot yet")
    # The picture can still improve while the object is tracked: cached once it ended.
    cache = "max-age=86400" if ev.end_time is not None else "no-cache"
    return Response(jpeg, media_type="image/jpeg", headers={"Cache-Control": cache})
