"""Dependencies shared by the routers (``Annotated`` aliases).

The manager and the settings live in the lifespan state (``request.state``), set by
``create_app``'s lifespan: no module globals.
"""

from __future__ import annotations

import hmac
from typing import Annotated, Any, cast

from fastapi import Depends, HTTPException, status
from starlette.requests import HTTPConnection

from ..lockout import Lockout
from ..manager import Manager
from ..pool import StreamHandle
from ..schemas import ErrorBody
from ..settings import Settings
from ..tickets import Tickets


def get_manager(conn: HTTPConnection) -> Manager:
    return cast(Manager, conn.state.manager)


def get_settings(conn: HTTPConnection) -> Settings:
    return cast(Settings, conn.state.settings)


def get_tickets(conn: HTTPConnection) -> Tickets:
    return cast(Tickets, conn.state.tickets)


def get_lockout(conn: HTTPConnection) -> Lockout:
    return cast(Lockout, conn.state.lockout)


ManagerDep = Annotated[Manager, Depends(get_manager)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
TicketsDep = Annotated[Tickets, Depends(get_tickets)]

# The answers of :func:`require_key`, for the OpenAPI document of every route it guards.
AUTH_ERRORS: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorBody, "description": "Missing or wrong API key"},
    429: {"model": ErrorBody, "description": "Too many failed authentications from this address"},
}

UNAUTHORIZED = (
    "missing or wrong API key: send 'Authorization: Bearer <FLOWSENTRY_API_KEY>', "
    "or ?ticket=<a ticket from POST /v1/ws-ticket> where headers cannot be set"
)


def key_ok(conn: HTTPConnection, settings: Settings) -> bool:
    """True if no key is configured or the connection presents it: ``Authorization: Bearer
    KEY``; for browsers, which cannot set headers on a WebSocket or an ``<img>``, a
    single-use ``?ticket=`` (:mod:`service.tickets`). The key itself is never taken from a
    URL (URLs end up in proxies' logs and browsers' histories)."""
    if settings.api_key is None:
        return True
    expected = settings.api_key.get_secret_value().encode()
    auth = conn.headers.get("authorization", "")
    scheme, _, given = auth.partition(" ")
    if scheme.lower() == "bearer" and hmac.compare_digest(given.strip().encode(), expected):
        return True
    ticket = conn.query_params.get("ticket")
    return ticket is not None and get_tickets(conn).redeem(ticket)


def origin_ok(conn: HTTPConnection, settings: Settings) -> bool:
    """A WebSocket upgrade comes from this service's own pages or from no browser: no
    ``Origin`` header (programs), an origin whose host and port are the request's
    ``Host``, or one listed in ``FLOWSENTRY_ALLOWED_ORIGINS``. Browsers send any page's
    origin with an upgrade, and no CORS rule stops a page on another site from opening a
    WebSocket to a node that needs no key (loopback, ``FLOWSENTRY_AUTH=off``)."""
    origin = conn.headers.get("origin")
    if origin is None:
        return True
    if origin.rstrip("/").lower() in settings.allowed_origins:
        return True
    _, sep, rest = origin.partition("://")
    return bool(sep) and rest.rstrip("/").lower() == conn.headers.get("host", "").lower()


def authenticate(conn: HTTPConnection, settings: Settings) -> tuple[int, int] | None:
    """:func:`key_ok`, refused while the client is locked out (:mod:`service.lockout`):
    None when the connection may go on; else ``(401, 0)``, or ``(429, seconds to wait)``.
    A failure counts towards the lockout, a success forgets the client's failures."""
    if settings.api_key is None:
        return None
    lockout, client = get_lockout(conn), conn.client.host if conn.client else ""
    wait = lockout.retry_after(client)
    if wait is not None:
        return status.HTTP_429_TOO_MANY_REQUESTS, wait
    if key_ok(conn, settings):
        lockout.succeeded(client)
        return None
    lockout.failed(client)
    return status.HTTP_401_UNAUTHORIZED, 0


def locked_out(wait: int) -> str:
    return f"too many failed authentications from this address: try again in {wait} s"


def require_key(conn: HTTPConnection, settings: SettingsDep) -> None:
    refused = authenticate(conn, settings)
    if refused is None:
        return
    code, wait = refused
    if code == status.HTTP_429_TOO_MANY_REQUESTS:
        raise HTTPException(code, locked_out(wait), headers={"Retry-After": str(wait)})
    raise HTTPException(code, UNAUTHORIZED, headers={"WWW-Authenticate": "Bearer"})


def get_stream(stream_id: str, manager: ManagerDep) -> StreamHandle:
    h = manager.streams.get(stream_id)
    if h is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no stream with id {stream_id!r}")
    return h


StreamDep = Annotated[StreamHandle, Depends(get_stream)]
