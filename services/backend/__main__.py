"""``python -m services.backend``: the back end (ingest, REST API, live stream, web workstation)."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import signal
import sys
from types import FrameType

from pydantic import ValidationError

from services.backend.app import API_VERSION, TITLE, route_specs
from services.backend.config import BackendSettings
from services.backend.http.openapi import document
from services.backend.server import HttpServer
from services.backend.service import Backend
from shared.bus import BusSettings
from shared.runtime import configure_logging
from shared.settings import env_name

logger = logging.getLogger("services.backend")


def _terminate(_signum: int, _frame: FrameType | None) -> None:
    raise SystemExit(0)


def workstation_line(url: str, settings: BackendSettings, generated_password: str | None) -> str:
    """The one line that tells a person where the workstation is and how to log in."""
    if generated_password is not None:
        login = f"{settings.admin_username} / {generated_password}"
    elif settings.admin_password is not None:
        login = f"{settings.admin_username} / the password of {env_name(BackendSettings, 'admin_password')}"
    else:
        login = f"{settings.admin_username} (an existing account, its password unchanged)"
    return f"INUS workstation: {url}  login: {login}"


def main(argv: list[str] | None = None) -> int:
    """Run until SIGTERM or Ctrl-C; ``--openapi`` prints the OpenAPI document instead."""
    parser = argparse.ArgumentParser(prog="python -m services.backend", description=__doc__.splitlines()[0])
    parser.add_argument("--openapi", action="store_true", help="print the OpenAPI document and exit")
    args = parser.parse_args(argv)
    if args.openapi:
        print(json.dumps(document(route_specs(), title=TITLE, version=API_VERSION), indent=2))
        return 0
    configure_logging()
    try:
        settings = BackendSettings()
        bus_settings = BusSettings()
    except ValidationError as exc:
        print(f"invalid back-end configuration:\n{exc}", file=sys.stderr)
        return 2
    backend = Backend(settings, bus_settings)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        with contextlib.suppress(KeyboardInterrupt):
            backend.start()
            server = HttpServer(backend.app, settings)
            print(workstation_line(server.public_url, settings, backend.generated_password), flush=True)
            server.run()
    finally:
        backend.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
