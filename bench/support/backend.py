"""A back end serving the workstation over HTTP, for the browser benchmarks: an officer account, a publisher."""

from __future__ import annotations

import contextlib
import importlib.util
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from services.backend.config import REPO_ROOT, BackendSettings
from services.backend.server import HttpServer
from services.backend.service import Backend
from shared.bus import Bus, BusSettings
from shared.contracts.base import Message

WEBUI_DIST = REPO_ROOT / "webui" / "dist"
ADMIN_PASSWORD = "bench-admin-password-5"
OFFICER = ("officer", "bench-watch-keeper-pass-6")
"""The officer's user name and password."""


@dataclass
class ServedBackend:
    """The running back end, its HTTP server and a bus client that publishes as an asset would."""

    backend: Backend
    http: HttpServer
    publisher: Bus

    @property
    def url(self) -> str:
        return self.http.url

    def token(self, user: str, password: str) -> str:
        """A session token from the real login route."""
        res = self.backend.app.test_client().post("/api/v1/auth/login", json={"username": user, "password": password})
        body: Any = res.get_json()
        if res.status_code != 200:
            raise RuntimeError(f"login of {user} failed: {body}")
        return str(body["token"])

    def publish(self, topic: str, message: Message) -> None:
        """Publish a contract message (QoS and retain as its topic kind has them) and wait for the broker."""
        self.publisher.publish(topic, message).wait_for_publish(10)


@contextlib.contextmanager
def served_backend(mqtt_url: str, mongo_uri: str, **tuning: Any) -> Iterator[ServedBackend]:
    """A back end on this broker and database (a fresh database), the web UI from webui/dist, HTTP on a free port."""
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=f"bench_{uuid.uuid4().hex[:12]}",
        admin_password=ADMIN_PASSWORD,
        server="waitress" if importlib.util.find_spec("waitress") else "werkzeug",
        port=0,
        instance=f"bench{uuid.uuid4().hex[:6]}",
        webui_dir=WEBUI_DIST,
        **tuning,
    )
    backend = Backend(settings, BusSettings(url=mqtt_url)).start()
    publisher = Bus(BusSettings(url=mqtt_url), service="bench", instance="publisher", persistent=False).start()
    http = HttpServer(backend.app, settings).start()
    served = ServedBackend(backend, http, publisher)
    try:
        if not (backend.bus.wait_connected(10) and publisher.wait_connected(10)):
            raise RuntimeError("the back end or the publisher did not reach the broker")
        admin = {"Authorization": f"Bearer {served.token('admin', ADMIN_PASSWORD)}"}
        user, password = OFFICER
        made = backend.app.test_client().post(
            "/api/v1/users", json={"username": user, "role": "officer", "password": password}, headers=admin
        )
        if made.status_code != 201:
            raise RuntimeError(f"could not make the officer: {made.get_json()}")
        yield served
    finally:
        publisher.stop()
        http.stop()
        backend.stop()
