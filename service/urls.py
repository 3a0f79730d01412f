"""Stream URL policy: which URLs a stream may name, and how they are shown.

Schemes: ``rtsp``/``rtsps``, ``http``/``https`` (MJPEG), ``file`` (only inside the media
folder), ``device`` (``device:///dev/videoN``) and ``synthetic`` (``synthetic://demo``).
Credentials embedded in a URL are kept for opening it and never returned or logged: use
:func:`redact` for a URL shown and :func:`redact_text` for any text that may quote one (the
logs, error details). Both take out the same things: the password of ``user:password@``
and the value of every query parameter named in :data:`SECRET_PARAMS`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit, urlunsplit

NETWORK_SCHEMES = ("rtsp", "rtsps", "http", "https")
SCHEMES = (*NETWORK_SCHEMES, "file", "device", "synthetic")
SYNTHETIC_SCENES = ("demo",)
_SYNTHETIC_PARAMS = {
    "width": (16, 4096),
    "height": (16, 4096),
    "fps": (1, 1000),
    "frames": (2, 100_000),
}
_DEVICE = re.compile(r"^/dev/video[0-9]{1,3}$")


SECRET_PARAMS = (
    # this service's own: the API key (older clients) and the WebSocket / preview tickets
    "token",
    "ticket",
    "key",
    "api_key",
    "apikey",
    "access_token",
    # cameras that take their credentials in the query string (Foscam's ``pwd``, the CGI
    # of many low-cost cameras ``loginpas``) and signed URLs
    "password",
    "passwd",
    "pass",
    "pwd",
    "loginpas",
    "auth",
    "secret",
    "signature",
    "sig",
    "credential",
    "credentials",
)
"""Query parameters whose value is a credential (case-insensitive; also any name ending in
one after ``-`` or ``_``), masked wherever a URL leaves the process; the rest of a URL stays
readable."""
# name=value up to the next & ; # space or quote, after ? & or ;, the name one of
# SECRET_PARAMS or ending in one after a - or _ (X-Amz-Signature, X-Goog-Credential).
_SECRET_QUERY = re.compile(
    rf"(?i)([?&;](?:[\w.-]*[-_])?(?:{'|'.join(SECRET_PARAMS)})=)[^&;#\s\"']*"
)
# user:password@ in a URL (any scheme); the user name is kept.
_URL_PASSWORD = re.compile(r"(?i)\b([a-z][a-z0-9+.-]*://[^\s/:@\"']*):[^\s/@\"']*@")


# A credential header as uvicorn's debug log writes a WebSocket upgrade's request headers
# ("< authorization: Bearer KEY").
_AUTH_HEADER = re.compile(r"(?i)\b((?:proxy-)?authorization:\s*(?:[a-z]+\s+)?)\S+")


def redact_text(text: str) -> str:
    """``text`` with every URL password, credential query value and ``Authorization``
    header value replaced by ``***``."""
    text = _AUTH_HEADER.sub(r"\1***", text)
    text = _SECRET_QUERY.sub(r"\1***", text)
    return _URL_PASSWORD.sub(r"\1:***@", text)


class UrlError(ValueError):
    """The URL is not allowed; the message says why and what would be."""


@dataclass(frozen=True)
class ParsedUrl:
    """A checked URL. ``path`` is the resolved file for ``file://``, the device node for
    ``device://``; ``params`` the synthetic scene's integer parameters."""

    url: str
    scheme: str
    path: Path | None = None
    params: tuple[tuple[str, int], ...] = ()


def redact(url: str) -> str:
    """``url`` with its password and credential query values (:data:`SECRET_PARAMS`)
    replaced by ``***``; the user name and the other parameters are kept (what
    :func:`redact_text` does to a URL in a text)."""
    try:
        parts = urlsplit(url)
    except ValueError:
        return "<unparseable url>"
    if parts.password is not None:
        userinfo, _, hostport = parts.netloc.rpartition("@")
        netloc = f"{userinfo.split(':', 1)[0]}:***@{hostport}"
        url = urlunsplit((parts.scheme, netloc, parts.path, parts.query, parts.fragment))
    return _SECRET_QUERY.sub(r"\1***", url)  # the URL as written, but for the secrets


def _host_allowed(host: str, allowed: list[str]) -> bool:
    host = host.lower().rstrip(".")
    for pattern in allowed:
        p = pattern.lower().rstrip(".")
        if p.startswith("*.") and (host.endswith(p[1:]) or host == p[2:]):
            return True
        if host == p:
            return True
    return False


def check_url(url: str, media_dir: Path, allowed_hosts: list[str]) -> ParsedUrl:
    """Validate ``url`` against the policy; raise :class:`UrlError` with the reason."""
    if not url or len(url) > 4096:
        raise UrlError("url must be a non-empty string of at most 4096 characters")
    if any(ord(c) < 32 or c == " " for c in url):
        raise UrlError("url must not contain spaces or control characters")
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as e:
        raise UrlError(f"url is malformed: {e}") from None
    scheme = parts.scheme.lower()
    if scheme not in SCHEMES:
        raise UrlError(
            f"unsupported url scheme {parts.scheme or '(none)'!r}; supported: "
            + ", ".join(f"{s}://" for s in SCHEMES)
        )
    if scheme in NETWORK_SCHEMES:
        host = parts.hostname
        if not host:
            raise UrlError(f"{scheme}:// url needs a host")
        if port == 0:
            raise UrlError("url port must be in 1-65535")
        if allowed_hosts and not _host_allowed(host, allowed_hosts):
            raise UrlError(f"host {host!r} is not in the allowed hosts (FLOWSENTRY_ALLOWED_HOSTS)")
        return ParsedUrl(url, scheme)
    if scheme == "file":
        return ParsedUrl(url, scheme, path=_media_path(parts.netloc, parts.path, media_dir))
    if scheme == "device":
        if parts.netloc or not _DEVICE.match(parts.path):
            raise UrlError("device url must look like device:///dev/video0")
        return ParsedUrl(url, scheme, path=Path(parts.path))
    # synthetic
    if parts.netloc not in SYNTHETIC_SCENES or parts.path not in ("", "/"):
        raise UrlError(
            "synthetic url must name a scene: "
            + ", ".join(f"synthetic://{s}" for s in SYNTHETIC_SCENES)
        )
    params: dict[str, int] = {}
    for name, values in parse_qs(parts.query, keep_blank_values=True).items():
        if name not in _SYNTHETIC_PARAMS:
            raise UrlError(
                f"synthetic url parameter {name!r} unknown; known: {sorted(_SYNTHETIC_PARAMS)}"
            )
        lo, hi = _SYNTHETIC_PARAMS[name]
        try:
            v = int(values[-1])
        except ValueError:
            raise UrlError(f"synthetic url parameter {name} must be an integer") from None
        if not lo <= v <= hi:
            raise UrlError(f"synthetic url parameter {name} must be in [{lo}, {hi}], got {v}")
        params[name] = v
    return ParsedUrl(url, scheme, params=tuple(sorted(params.items())))


def _media_path(netloc: str, raw_path: str, media_dir: Path) -> Path:
    if netloc not in ("", "localhost"):
        raise UrlError(
            "file url must be file:///path (absolute) or file:name (inside the media folder)"
        )
    path_str = unquote(raw_path)
    if not path_str:
        raise UrlError("file url has no path")
    if "\x00" in path_str:
        raise UrlError("file url must not contain NUL")
    if ".." in Path(path_str).parts:
        raise UrlError("file url must not contain '..'")
    root = media_dir.resolve()
    candidate = Path(path_str) if path_str.startswith("/") else root / path_str
    resolved = candidate.resolve()  # follows symlinks: a link out of the folder is caught here
    if resolved != root and root not in resolved.parents:
        raise UrlError(f"file url must point inside the media folder {root} (FLOWSENTRY_MEDIA_DIR)")
    return resolved
