"""``python -m services.backend``: the back end (ingest, REST API, live stream, web workstation)."""

from __future__ import annotations

import argparse
import json
import logging
import sys
import threading

from services.backend.app import API_VERSION, TITLE, route_specs
from services.backend.config import BackendSettings
from services.backend.http.openapi import document
from services.backend.server import HttpServer
from services.backend.service import Backend
from shared.bus import BusSettings
from shared.runtime import run_service
from shared.settings import env_name

logger = logging.getLogger("services.backend")


def workstation_line(url: str, settings: BackendSettings, generated_password: str | None) -> str:
    """The one line that tells a person where the workstation is and how to log in."""
    if generated_password is not None:
        login = f"{settings.admin_username} / {generated_password}"
    elif settings.admin_password is not None:
        login = f"{settings.admin_username} / the password of {env_name(BackendSettings, 'admin_password')}"
    else:
        login = f"{settings.admin_username} (an existing account, its password unchanged)"
    return f"INUS workstation: {url}  login: {login}"


def serve(settings: BackendSettings, bus_settings: BusSettings, stop: threading.Event) -> int:
    """Start ingest and the HTTP server, print the workstation line, serve until ``stop``, then stop both."""
    backend = Backend(settings, bus_settings)
    server: HttpServer | None = None
    try:
        backend.start()
        try:
            server = HttpServer(backend.app, settings).start()
        except OSError as exc:
            print(f"backend: cannot listen on {settings.host}:{settings.port}: {exc.strerror or exc}", file=sys.stderr)
            return 1
        # one write (a pipe takes it whole): the server thread's first log line must not land inside it
        sys.stdout.write(workstation_line(server.public_url, settings, backend.generated_password) + "\n")
        sys.stdout.flush()
        stop.wait()
    finally:
        if server is not None:
            server.stop()
        backend.stop()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run until SIGTERM or Ctrl-C; ``--openapi`` prints the OpenAPI document instead; exit 1 on a bad setting."""
    parser = argparse.ArgumentParser(prog="python -m services.backend", description=__doc__.splitlines()[0])
    parser.add_argument("--openapi", action="store_true", help="print the OpenAPI document and exit")
    args = parser.parse_args(argv)
    if args.openapi:
        print(json.dumps(document(route_specs(), title=TITLE, version=API_VERSION), indent=2))
        return 0
    return run_service("backend", BackendSettings, serve)


if __name__ == "__main__":
    sys.exit(main())
