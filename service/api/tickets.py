"""``POST /v1/ws-ticket``: a single-use ticket for a URL that cannot carry a header."""

from __future__ import annotations

from fastapi import APIRouter

from ..schemas import Ticket
from .deps import AUTH_ERRORS, TicketsDep

router = APIRouter(tags=["auth"])


@router.post(
    "/v1/ws-ticket",
    responses=AUTH_ERRORS,
)
async def ws_ticket(tickets: TicketsDep) -> Ticket:
    """A ticket that authenticates one WebSocket connection or one preview request, as
    ``?ticket=...``, once, within ``expires_in_s``: browsers use it so that the API key
    itself never appears in a URL."""
    return Ticket(ticket=tickets.issue(), expires_in_s=tickets.ttl_s)
