"""``python -m service`` (console script ``flowsentry``): run the service with uvicorn.

With no configuration it listens on 127.0.0.1:8000 and starts the synthetic demo stream.
``--openapi PATH`` writes the OpenAPI spec instead (``-`` for stdout).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from pydantic import ValidationError
from pydantic_settings import SettingsError


def openapi_json() -> str:
    from .app import create_app
    from .settings import Settings

    spec = create_app(Settings(demo=False)).openapi()
    return json.dumps(spec, indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="flowsentry", description=__doc__.splitlines()[0])
    ap.add_argument("--host", help="overrides FLOWSENTRY_HOST (default 127.0.0.1)")
    ap.add_argument("--port", type=int, help="overrides FLOWSENTRY_PORT (default 8000)")
    ap.add_argument("--openapi", metavar="PATH", help="write the OpenAPI spec and exit")
    args = ap.parse_args(argv)
    if args.openapi:
        text = openapi_json()
        if args.openapi == "-":
            sys.stdout.write(text)
        else:
            Path(args.openapi).write_text(text)
        return 0

    import uvicorn

    from .app import create_app
    from .settings import Settings

    overrides = {k: v for k, v in (("host", args.host), ("port", args.port)) if v is not None}
    try:
        settings = Settings(**overrides)
    except (ValidationError, SettingsError) as e:
        print(f"flowsentry: invalid settings (FLOWSENTRY_* environment):\n{e}", file=sys.stderr)
        return 2
    logging.basicConfig(
        level=settings.log_level.upper(),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level,
        timeout_graceful_shutdown=3,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
