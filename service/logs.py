"""Logging with secrets removed: every record of the service (its own loggers, uvicorn's
server and access logs, the worker processes) passes :class:`Redact` before it is written.

What is removed (:func:`service.urls.redact_text`, the one rule for every place a URL leaves
the process): the value of any query parameter that carries a credential (``token``,
``ticket``, ``key``, ``pwd``, ``loginpas``, ``signature``...: ``service.urls.SECRET_PARAMS``)
and the password of any URL (``rtsp://user:***@host``). uvicorn's access log writes the
request line with its query string (``GET /v1/streams/x/preview.mjpg?token=KEY``) and its
WebSocket log the path (``"WebSocket /v1/streams/x/ws?token=KEY" [accepted]``): both pass
through here.
"""

from __future__ import annotations

import contextlib
import logging
import sys
from typing import Any

from .urls import redact_text

FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def _clean(value: Any) -> Any:
    return redact_text(value) if isinstance(value, str) else value


class Redact(logging.Filter):
    """Rewrites a record in place: its formatted message, or for uvicorn's access log (whose
    formatter reads its fields from ``record.args`` by position, so they stay a tuple) its
    message and string arguments one by one."""

    def filter(self, record: logging.LogRecord) -> bool:
        formatted = None
        if record.name != "uvicorn.access" and record.args:
            # A secret can span the arguments (the websockets library's debug log writes a
            # request header as "< %s: %s" % (name, value)): redact the formatted message.
            # A call whose arguments do not fit its format is left to the handler, which
            # reports it as it would have.
            with contextlib.suppress(TypeError, ValueError):
                formatted = record.getMessage()
        if formatted is not None:
            record.msg, record.args = redact_text(formatted), None
        elif isinstance(record.msg, str):
            record.msg = redact_text(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(_clean(a) for a in record.args)
        elif isinstance(record.args, dict):
            record.args = {k: _clean(v) for k, v in record.args.items()}
        if record.exc_info and record.exc_info[1] is not None and not record.exc_text:
            # Format the traceback now, redacted (an exception's text may name a URL).
            record.exc_text = redact_text(logging.Formatter().formatException(record.exc_info))
        return True


def uvicorn_config(level: str) -> dict[str, Any]:
    """A ``logging.config.dictConfig`` for uvicorn (its ``log_config``): uvicorn's own
    formatters, one format for the service's loggers, :class:`Redact` on every handler."""
    level = level.upper()
    return {
        "version": 1,
        "disable_existing_loggers": False,
        "filters": {"redact": {"()": Redact}},
        "formatters": {
            "default": {"format": FORMAT},
            "access": {
                "()": "uvicorn.logging.AccessFormatter",
                "fmt": "%(asctime)s %(levelname)s uvicorn.access: "
                '%(client_addr)s - "%(request_line)s" %(status_code)s',
                "use_colors": False,
            },
        },
        "handlers": {
            "default": {
                "class": "logging.StreamHandler",
                "formatter": "default",
                "filters": ["redact"],
                "stream": "ext://sys.stderr",
            },
            "access": {
                "class": "logging.StreamHandler",
                "formatter": "access",
                "filters": ["redact"],
                "stream": "ext://sys.stdout",
            },
        },
        "root": {"handlers": ["default"], "level": level},
        "loggers": {
            "uvicorn": {"handlers": ["default"], "level": level, "propagate": False},
            "uvicorn.error": {"level": level},
            "uvicorn.access": {"handlers": ["access"], "level": level, "propagate": False},
        },
    }


def configure_worker_process(level: int = logging.WARNING) -> None:
    """Logging in a worker process (a fresh interpreter): to stderr, redacted."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(FORMAT))
    handler.addFilter(Redact())
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(level)
