"""``python -m service`` (console script ``flowsentry``): run the service with uvicorn.

With no configuration it listens on 127.0.0.1:8000 and starts the synthetic demo stream.
``--openapi PATH`` writes the OpenAPI spec instead (``-`` for stdout), ``--asyncapi PATH``
the AsyncAPI document of the WebSocket and MQTT messages; ``--healthcheck``
asks a running service's ``/healthz`` (the Docker HEALTHCHECK); ``--write-demo-clip PATH``
writes the synthetic demo scene as a video file (the compose file's camera simulator plays
it).
"""

from __future__ import annotations

import argparse
import json
import sys
import urllib.request
from pathlib import Path
from types import FrameType

import uvicorn
from pydantic import ValidationError
from pydantic_settings import SettingsError

from . import logs
from .settings import Settings


def openapi_json() -> str:
    from .app import create_app

    spec = create_app(Settings(demo=False)).openapi()
    return json.dumps(spec, indent=2, sort_keys=True) + "\n"


def asyncapi_json() -> str:
    import tracker

    from .messages import asyncapi

    return json.dumps(asyncapi(tracker.__version__), indent=2, sort_keys=True) + "\n"


def _write(text: str, path: str) -> int:
    """``text`` to ``path`` (``-``: stdout); 1 with the reason when it cannot be written."""
    if path == "-":
        sys.stdout.write(text)
        return 0
    try:
        Path(path).write_text(text)
    except OSError as e:
        print(f"flowsentry: cannot write {path}: {e}", file=sys.stderr)
        return 1
    return 0


def healthcheck(settings: Settings) -> int:
    host = "127.0.0.1" if settings.host in ("0.0.0.0", "::", "") else settings.host
    url = f"http://{host}:{settings.port}/healthz"
    try:
        with urllib.request.urlopen(url, timeout=3) as r:
            ok = r.status == 200
    except (OSError, ValueError) as e:
        print(f"flowsentry: {url}: {e}", file=sys.stderr)
        return 1
    return 0 if ok else 1


def write_demo_clip(path: Path, fps: float = 25.0) -> int:
    from tracker import demo_scene

    scene = demo_scene()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        scene.write_video(path, fps)
    except OSError as e:
        print(f"flowsentry: {e}", file=sys.stderr)
        return 1
    print(f"wrote {path} ({len(scene)} frames, {scene.width}x{scene.height}, {fps:g} fps)")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="flowsentry", description=__doc__.splitlines()[0])
    ap.add_argument("--host", help="overrides FLOWSENTRY_HOST (default 127.0.0.1)")
    ap.add_argument("--port", type=int, help="overrides FLOWSENTRY_PORT (default 8000)")
    ap.add_argument("--openapi", metavar="PATH", help="write the OpenAPI spec and exit")
    ap.add_argument(
        "--asyncapi", metavar="PATH", help="write the WebSocket and MQTT AsyncAPI and exit"
    )
    ap.add_argument(
        "--healthcheck", action="store_true", help="exit 0 if the service answers /healthz"
    )
    ap.add_argument("--write-demo-clip", metavar="PATH", help="write the demo scene as MPEG-4")
    args = ap.parse_args(argv)
    if args.write_demo_clip:
        return write_demo_clip(Path(args.write_demo_clip))
    if args.openapi:
        return _write(openapi_json(), args.openapi)
    if args.asyncapi:
        return _write(asyncapi_json(), args.asyncapi)

    from .app import create_app

    overrides = {k: v for k, v in (("host", args.host), ("port", args.port)) if v is not None}
    try:
        settings = Settings(**overrides)
    except ValidationError as e:
        # Without the values: a bad API key or broker URL must not end up in a log.
        problems = "\n".join(
            f"  {'.'.join(map(str, err['loc'])) or 'settings'}: {err['msg']}" for err in e.errors()
        )
        print(
            f"flowsentry: invalid settings (FLOWSENTRY_* environment):\n{problems}", file=sys.stderr
        )
        return 2
    except SettingsError as e:
        print(f"flowsentry: invalid settings (FLOWSENTRY_* environment):\n{e}", file=sys.stderr)
        return 2
    if args.healthcheck:
        return healthcheck(settings)
    config = uvicorn.Config(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_config=logs.uvicorn_config(settings.log_level),
        log_level=settings.log_level,
        timeout_graceful_shutdown=3,
        # Compressing every frame message for every client costs CPU a Pi needs for tracking.
        ws_per_message_deflate=False,
    )
    _Server(config).run()
    return 0


class _Server(uvicorn.Server):
    """uvicorn re-raises SIGTERM/SIGINT after a graceful shutdown, to exit with the signal's
    status. As PID 1 in a container the kernel ignores that signal, and under qemu-user (the
    arm64 build check) the process then waits forever (measured: `podman stop` needed
    SIGKILL). Exit normally instead."""

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        super().handle_exit(sig, frame)
        captured = getattr(self, "_captured_signals", None)
        if isinstance(captured, list):
            captured.clear()


if __name__ == "__main__":
    sys.exit(main())
