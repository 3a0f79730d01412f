"""Liveness, readiness and Prometheus metrics (no API key: probes and scrapers)."""

from __future__ import annotations

from fastapi import APIRouter, Response, status
from fastapi.concurrency import run_in_threadpool
from prometheus_client import CONTENT_TYPE_LATEST

from ..schemas import Health, Readiness
from .deps import ManagerDep

router = APIRouter(tags=["health"])


@router.get("/healthz")
async def healthz() -> Health:
    """The process is up and its event loop answers."""
    return Health(status="ok")


@router.get("/readyz", responses={503: {"model": Readiness, "description": "Not ready"}})
async def readyz(manager: ManagerDep, response: Response) -> Readiness:
    """The store answers and every stream that should run has a live worker process."""
    store_ok = await run_in_threadpool(manager.store.ping)
    workers = {sid: h.healthy() for sid, h in list(manager.streams.items())}
    body = Readiness(
        ready=store_ok and all(workers.values()),
        store=store_ok,
        store_error=manager.store.write_error,
        workers=workers,
        mqtt=manager.mqtt.status() if manager.mqtt is not None else None,
    )
    if not body.ready:
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
    return body


@router.get(
    "/metrics",
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST: {}}, "description": "Prometheus text"}},
)
async def metrics(manager: ManagerDep) -> Response:
    return Response(manager.metrics.render(), media_type=CONTENT_TYPE_LATEST)
