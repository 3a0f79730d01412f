"""The API key a node requires: configured, generated at first start, or none.

Bound to a loopback address (the default, ``127.0.0.1``) the service is open, as a program
on the same machine is. Bound to any other address (the Docker image binds ``0.0.0.0``) it
requires a key: ``FLOWSENTRY_API_KEY`` where set, else one generated at the first start
(``secrets.token_urlsafe``, 256 bits), stored with mode 0600 in ``api_key`` beside the
store and printed once in the log with the command that reads it again; later starts read
it from there. ``FLOWSENTRY_AUTH=off`` is the explicit opt-out, logged at every start.
This is what Jupyter (a token) and Frigate 0.14 (a generated admin password) do.
"""

from __future__ import annotations

import ipaddress
import logging
import os
import secrets
import stat
from pathlib import Path

from pydantic import SecretStr

from .settings import Settings

log = logging.getLogger("flowsentry.auth")

KEY_FILE = "api_key"  # beside the store (``Settings.db``)


class KeyFileError(RuntimeError):
    """The key file cannot be read or written (the message says which and why)."""


def key_file(settings: Settings) -> Path:
    return settings.db.parent / KEY_FILE


def is_loopback(host: str) -> bool:
    """Whether binding ``host`` keeps the service on this machine (``localhost``,
    ``127.0.0.0/8``, ``::1``); any other name or address, ``0.0.0.0`` included, does not."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def resolve(settings: Settings) -> Settings:
    """``settings`` with the key this node requires (``api_key`` None: none); logs which.
    Raises :class:`KeyFileError` where a key is needed and its file fails."""
    where = f"{settings.host}:{settings.port}"
    if settings.api_key is not None:
        log.info("API key required (FLOWSENTRY_API_KEY)")
        return settings
    if settings.auth == "off":
        if not is_loopback(settings.host):
            log.warning(
                "authentication is off (FLOWSENTRY_AUTH=off): anyone who can reach %s can "
                "watch every camera and change every stream",
                where,
            )
        return settings
    if is_loopback(settings.host):
        return settings
    path = key_file(settings)
    key = _read(path) if path.exists() else None
    if key is None:
        key = _create(path)
        log.warning(
            "bound to %s with no FLOWSENTRY_API_KEY: generated an API key, required by every "
            "/v1 endpoint and the dashboard:\n\n    %s\n\nstored in %s (mode 0600); read it "
            "again with: cat %s (in a container: docker exec <container> cat %s). Set "
            "FLOWSENTRY_API_KEY to choose one, FLOWSENTRY_AUTH=off to turn authentication off.",
            where,
            key,
            path,
            path,
            path,
        )
    else:
        log.info("API key required (bound to %s): read from %s", where, path)
    return settings.model_copy(update={"api_key": SecretStr(key)})


def _read(path: Path) -> str:
    try:
        mode = stat.S_IMODE(path.stat().st_mode)
        if mode & 0o077:
            os.chmod(path, 0o600)
            log.warning("%s was readable by others (mode %o): set to 0600", path, mode)
        key = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError) as e:
        raise KeyFileError(f"cannot read the API key file {path}: {e}") from e
    if not key:
        raise KeyFileError(
            f"the API key file {path} is empty: delete it to have a new key generated, or "
            f"set FLOWSENTRY_API_KEY"
        )
    return key


def _create(path: Path) -> str:
    key = secrets.token_urlsafe(32)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(key + "\n")
    except OSError as e:
        raise KeyFileError(f"cannot write the API key file {path}: {e}") from e
    return key
