"""Service settings: environment variables with the ``FLOWSENTRY_`` prefix.

The names are a public contract (deployments and the Docker image use them). Settings are
built in ``service.__main__`` (or by a test) and passed to ``create_app``; nothing reads the
environment at import time.
"""

from __future__ import annotations

import os
import re
import socket
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from tracker import TrackerConfig

from .homeassistant import Form
from .model import Capture, Decoding, ThreadType, WorkerTiming


def default_data_dir() -> Path:
    """``$XDG_DATA_HOME/flowsentry``, else ``~/.local/share/flowsentry``."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "flowsentry"


class Settings(BaseSettings):
    """Every knob of the service. Environment: ``FLOWSENTRY_<NAME>`` (case-insensitive);
    ``FLOWSENTRY_TRACKER``, ``FLOWSENTRY_ALLOWED_HOSTS`` and ``FLOWSENTRY_ALLOWED_ORIGINS``
    take JSON."""

    model_config = SettingsConfigDict(env_prefix="FLOWSENTRY_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    db: Path = Field(default_factory=lambda: default_data_dir() / "streams.db")
    media_dir: Path = Field(default_factory=lambda: default_data_dir() / "media")
    api_key: SecretStr | None = None
    # "auto": a key is required where one is set, or where the service is bound to a
    # non-loopback address (generated at the first start: service/apikey.py); "off": never.
    auth: Literal["auto", "off"] = "auto"
    demo: bool = True
    # Streams to create when the store is empty (first start of a deployment): a JSON list
    # of POST /v1/streams bodies. Later starts restore what is stored instead.
    streams: list[dict[str, Any]] = Field(default_factory=list)
    log_level: str = "info"

    # Limits.
    max_streams: int = Field(default=16, ge=1, le=1024)
    max_subscribers: int = Field(default=32, ge=1, le=10_000)
    subscriber_queue: int = Field(default=32, ge=1, le=10_000)
    # Failed authentications per client address per minute before it is refused for the
    # rest of that minute (service/lockout.py); 0: never.
    auth_max_failures: int = Field(default=10, ge=0, le=1_000_000)
    # Origins (scheme://host[:port]) of other sites' pages allowed to open the WebSocket;
    # the service's own pages and clients that send no Origin always may.
    allowed_origins: list[str] = Field(default_factory=list)
    # Hosts that network URLs may name (exact, or "*.example.com"); empty = any host.
    allowed_hosts: list[str] = Field(default_factory=list)

    # Sources: every open and read has a deadline; reconnects back off exponentially.
    # (The defaults of these and of the decoding are the worker's, service/model.py.)
    open_timeout_s: float = Field(default=WorkerTiming.open_timeout_s, gt=0, le=300)
    read_timeout_s: float = Field(default=WorkerTiming.read_timeout_s, gt=0, le=300)
    reconnect_initial_s: float = Field(default=WorkerTiming.reconnect_initial_s, gt=0, le=600)
    reconnect_max_s: float = Field(default=WorkerTiming.reconnect_max_s, gt=0, le=3600)

    # Decoding of network and file sources (docs/service.md, "Decoding"): PyAV hands the
    # tracker the luma already reduced to its processing size; "opencv" is the former path
    # (cv2.VideoCapture, full-size BGR). decoder: "software" or an FFmpeg decoder tried
    # first, with software as the fallback (Raspberry Pi 4: "h264_v4l2m2m").
    capture: Capture = Decoding.capture
    decoder: str = Field(
        default=Decoding.decoder, min_length=1, max_length=64, pattern=r"^[a-z0-9_]+$"
    )
    decode_threads: int = Field(default=Decoding.threads, ge=1, le=16)
    decode_thread_type: ThreadType = Decoding.thread_type
    decode_fast: bool = Decoding.fast

    # MQTT (service/mqtt.py): off unless a broker URL is set, mqtt:// or mqtts://, with
    # user:password@ where the broker needs them (kept out of the logs and the API).
    mqtt_url: SecretStr | None = None
    mqtt_prefix: str = Field(
        default="flowsentry", min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$"
    )
    node_id: str = Field(
        default_factory=lambda: (
            re.sub(r"[^A-Za-z0-9_.-]", "-", socket.gethostname())[:64] or "node"
        ),
        min_length=1,
        max_length=64,
        pattern=r"^[A-Za-z0-9_.-]+$",
    )
    mqtt_queue: int = Field(default=1000, ge=1, le=1_000_000)
    mqtt_ca_file: Path | None = None  # mqtts://: the broker's CA (PEM), else the system's
    # Home Assistant discovery over MQTT (service/homeassistant.py): "device" (one config
    # for the node, Home Assistant after 2024.3), "component" (one per entity, every
    # release) or "off".
    ha_discovery: Form = "device"

    # Object events (service/events.py): kept in the store, with their snapshots under
    # snapshot_dir, up to this many and this old (the oldest go first).
    events_max: int = Field(default=10_000, ge=1, le=10_000_000)
    events_max_age_days: float = Field(default=10.0, gt=0, le=3650)
    # An event snapshot's largest side: the worker keeps up to 3 such pictures per stream.
    snapshot_max_px: int = Field(default=WorkerTiming.snapshot_max_px, ge=160, le=4096)
    # A track makes an event once it has been reported in this many frames (1: at once).
    event_min_frames: int = Field(default=WorkerTiming.event_min_frames, ge=1, le=1000)

    # Streams run in this many worker processes (0 = one per CPU); see service/pool.py.
    worker_processes: int = Field(default=0, ge=0, le=256)

    # Snapshot and preview encoding.
    jpeg_quality: int = Field(default=WorkerTiming.snapshot_quality, ge=10, le=100)
    preview_quality: int = Field(default=70, ge=10, le=95)
    preview_max_fps: float = Field(default=10.0, gt=0, le=60)

    # Overrides of TrackerConfig applied to every stream (a stream's own overrides win).
    tracker: dict[str, Any] = Field(default_factory=dict)

    @field_validator("tracker")
    @classmethod
    def _tracker_valid(cls, v: dict[str, Any]) -> dict[str, Any]:
        try:
            TrackerConfig().replace(**v)
        except (TypeError, ValueError) as e:
            raise ValueError(str(e)) from e
        return v

    @field_validator("streams")
    @classmethod
    def _streams_valid(cls, v: list[dict[str, Any]]) -> list[dict[str, Any]]:
        from .schemas import StreamCreate  # schemas import tracker only; no cycle at runtime

        for i, body in enumerate(v):
            try:
                StreamCreate.model_validate(body)
            except ValueError as e:
                raise ValueError(f"stream {i}: {e}") from e
        return v

    @field_validator("mqtt_url")
    @classmethod
    def _mqtt_url_valid(cls, v: SecretStr | None) -> SecretStr | None:
        if v is None or not v.get_secret_value():
            return None
        from .mqtt import parse_url

        parse_url(v.get_secret_value())  # ValueError with the expected form
        return v

    @field_validator("mqtt_ca_file")
    @classmethod
    def _ca_readable(cls, v: Path | None) -> Path | None:
        if v is not None and not v.is_file():
            raise ValueError(f"no such file: {v}")
        return v

    @field_validator("api_key")
    @classmethod
    def _key_not_blank(cls, v: SecretStr | None) -> SecretStr | None:
        return None if v is None or not v.get_secret_value() else v

    @field_validator("allowed_origins")
    @classmethod
    def _origins_valid(cls, v: list[str]) -> list[str]:
        out = []
        for origin in v:
            o = origin.strip().rstrip("/").lower()
            if not re.fullmatch(r"https?://[^/?#\s]+", o):
                raise ValueError(f"expected scheme://host[:port], got {origin!r}")
            out.append(o)
        return out

    @model_validator(mode="after")
    def _auth_consistent(self) -> Settings:
        if self.auth == "off" and self.api_key is not None:
            raise ValueError(
                "FLOWSENTRY_AUTH=off and FLOWSENTRY_API_KEY are both set: unset one of them"
            )
        return self

    @property
    def snapshot_dir(self) -> Path:
        """Where the events' snapshots are kept: ``snapshots/`` beside the store."""
        return self.db.parent / "snapshots"

    def tracker_config(self, overrides: dict[str, Any] | None = None) -> TrackerConfig:
        return TrackerConfig().replace(**{**self.tracker, **(overrides or {})})
