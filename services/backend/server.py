"""The HTTP server: waitress (production) or Werkzeug's threaded server; both stream Server-Sent Events."""

from __future__ import annotations

import logging
import threading
from typing import Any

from flask import Flask

from services.backend.config import BackendSettings

logger = logging.getLogger(__name__)


class HttpServer:
    """A WSGI server bound at construction (so the port is known), served by ``run`` or in a thread."""

    def __init__(self, app: Flask, settings: BackendSettings) -> None:
        self.kind = settings.server
        self._server: Any
        if settings.server == "waitress":
            from waitress.server import create_server

            self._server = create_server(
                app,
                host=settings.host,
                port=settings.port,
                threads=settings.http_threads,
                ident="inus",
                channel_timeout=max(120, int(settings.stream_keepalive_s * 4)),
            )
            self.port = int(self._server.effective_port)
        else:
            from werkzeug.serving import make_server

            self._server = make_server(settings.host, settings.port, app, threaded=True)
            self.port = int(self._server.server_port)
        self.host = settings.host
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        """Base URL of the server."""
        return f"http://{self.host}:{self.port}"

    @property
    def public_url(self) -> str:
        """Where a browser on this machine opens it (loopback for a server bound to every address)."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "", "::") else self.host
        return f"http://{host}:{self.port}"

    def run(self) -> None:
        """Serve until stopped."""
        logger.info("serving HTTP on %s (%s)", self.url, self.kind)
        if self.kind == "waitress":
            self._server.run()
        else:
            self._server.serve_forever()

    def start(self) -> HttpServer:
        """Serve in a background thread."""
        self._thread = threading.Thread(target=self.run, name="backend-http", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving."""
        if self.kind == "waitress":
            self._server.task_dispatcher.shutdown(timeout=2)  # requests in hand finish before the sockets close
            self._server.close()
        else:
            self._server.shutdown()
            self._server.server_close()
        if self._thread is not None:
            self._thread.join(5)
