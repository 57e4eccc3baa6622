"""The running platform for browser tests and bench/e2e.py: back end over HTTP, WHEP video, users, Chromium."""

from __future__ import annotations

import logging
import os
import tempfile
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from services.backend.config import REPO_ROOT, BackendSettings
from services.backend.server import HttpServer
from services.backend.service import Backend
from services.ingest.assets import LiveConfig
from services.ingest.live import LiveEncoder
from services.ingest.whep import WhepServer
from shared.bus import BusSettings
from shared.contracts import topics
from shared.contracts.assets import AssetStatus
from shared.contracts.base import Message
from shared.contracts.detections import Detections
from shared.contracts.localization import LocalizedObject
from shared.contracts.telemetry import Telemetry
from shared.contracts.tracks import TrackUpdate
from tests.fixtures.mqtt import Probe

logger = logging.getLogger(__name__)

WEBUI_DIST = REPO_ROOT / "webui" / "dist"
ADMIN_PASSWORD = "e2e-admin-password-1"
PASSWORDS = {"officer": "e2e-watch-keeper-pass-2", "viewer": "e2e-onlooker-pass-3"}
VIDEO_SIZE = (640, 360)


def artifacts_dir() -> Path:
    """Where screenshots go: $INUS_E2E_ARTIFACTS, else <tmp>/inus-e2e-artifacts."""
    path = Path(os.environ.get("INUS_E2E_ARTIFACTS") or Path(tempfile.gettempdir()) / "inus-e2e-artifacts")
    path.mkdir(parents=True, exist_ok=True)
    return path


class SyntheticCamera:
    """Feeds a live encoder with a moving test pattern (a bright square on a gradient) at ``fps``."""

    def __init__(self, encoder: LiveEncoder, fps: float = 15.0) -> None:
        self.encoder = encoder
        self.fps = fps
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="synthetic-camera", daemon=True)
        w, h = VIDEO_SIZE
        ramp = np.linspace(40, 120, w, dtype=np.uint8)
        self._base = np.repeat(np.repeat(ramp[None, :, None], h, axis=0), 3, axis=2)

    def start(self) -> SyntheticCamera:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2)

    def _run(self) -> None:
        n = 0
        w = VIDEO_SIZE[0]
        while not self._stop.is_set():
            image = self._base.copy()
            x = (n * 8) % (w - 60)
            image[150:210, x : x + 60] = (40, 220, 255)
            self.encoder.push(image, time.monotonic())
            n += 1
            self._stop.wait(1.0 / self.fps)


@dataclass
class Platform:
    """A back end serving HTTP with officer and viewer users, a publisher on the broker, and WHEP video."""

    backend: Backend
    http: HttpServer
    publisher: Probe
    broker_host: str
    broker_port: int
    whep: WhepServer | None = None
    encoder: LiveEncoder | None = None
    camera: SyntheticCamera | None = None
    probes: list[Probe] = field(default_factory=list)

    @property
    def url(self) -> str:
        return self.http.url

    def publish(self, message: Message, *, retain: bool = False) -> None:
        """Publish a contract message on its topic (QoS 1, waits for the broker)."""
        self.publisher.publish(topic_of(message), message.to_json(), retain=retain)

    def probe(self, name: str, will: tuple[str, bytes] | None = None) -> Probe:
        """Another MQTT client (closed with the platform)."""
        p = Probe(name)
        p.connect(self.broker_host, self.broker_port, will=will)
        self.probes.append(p)
        return p

    def token(self, role: str) -> str:
        """A session token of the ``role`` user (from the real login route)."""
        client = self.backend.app.test_client()
        password = ADMIN_PASSWORD if role == "admin" else PASSWORDS[role]
        res = client.post("/api/v1/auth/login", json={"username": role, "password": password})
        body = res.get_json()
        assert res.status_code == 200, body
        return str(body["token"])

    def stop(self) -> None:
        for p in self.probes:
            p.close()
        self.publisher.close()
        if self.camera is not None:
            self.camera.stop()
        if self.whep is not None:
            self.whep.stop()
        if self.encoder is not None:
            self.encoder.stop()
        self.http.stop()
        self.backend.stop()


def topic_of(message: Message) -> str:
    """The topic a test message goes to."""
    if isinstance(message, LocalizedObject):
        return topics.localized(message.asset, message.camera)
    if isinstance(message, TrackUpdate):
        return topics.tracks(message.frame.asset, message.frame.camera)
    if isinstance(message, Detections):
        return topics.detections(message.frame.asset, message.frame.camera)
    if isinstance(message, AssetStatus):
        return topics.asset_status(message.asset)
    if isinstance(message, Telemetry):
        return topics.telemetry(message.asset)
    raise TypeError(f"no topic for {type(message).__name__}")


FAST = {"ingest_batch_wait_ms": 1, "stream_poll_s": 0.05}
"""Test settings: the shortest batching and stream polling (the benchmark keeps the defaults)."""


def start_platform(
    broker_host: str,
    broker_port: int,
    mongo_uri: str,
    *,
    video: tuple[str, str] | None,
    tuning: dict[str, Any] | None = None,
) -> Platform:
    """Start the back end (HTTP on a free port) and, for ``video`` = (asset, camera), a WHEP endpoint."""
    whep = encoder = camera = None
    if video is not None:
        encoder = LiveEncoder(f"{video[0]}/{video[1]}", LiveConfig(codec="vp8", fps=15, bitrate_kbps=600))
        encoder.start()
        whep = WhepServer({video: encoder}, host="127.0.0.1", port=0).start()  # reached through the back end
        camera = SyntheticCamera(encoder).start()
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=f"e2e_{uuid.uuid4().hex[:12]}",
        admin_password=ADMIN_PASSWORD,
        server="werkzeug",
        port=0,
        instance=f"e2e{uuid.uuid4().hex[:6]}",
        webui_dir=WEBUI_DIST,
        token_cache_s=0,
        command_timeout_s=5.0,
        ingest_origins=[whep.url_for(*video)] if whep is not None and video is not None else ["http://127.0.0.1:8889"],
        **(FAST if tuning is None else tuning),
    )
    # a one-off back end ends its session when it stops: an offline member of the "backend" share group would keep
    # its share of the next module's messages for the session expiry (docs/reliability.md)
    bus = BusSettings(url=f"mqtt://{broker_host}:{broker_port}", session_expiry_s=0)
    backend = Backend(settings, bus).start()
    if not backend.bus.wait_connected(10):
        backend.stop()
        raise RuntimeError(f"back end did not reach the broker: {backend.bus.last_error}")
    http = HttpServer(backend.app, settings).start()
    client = backend.app.test_client()
    res = client.post("/api/v1/auth/login", json={"username": "admin", "password": ADMIN_PASSWORD})
    admin = {"Authorization": f"Bearer {res.get_json()['token']}"}
    for role, password in PASSWORDS.items():
        made = client.post("/api/v1/users", json={"username": role, "role": role, "password": password}, headers=admin)
        assert made.status_code == 201, made.json
    publisher = Probe("e2e-publisher")
    publisher.connect(broker_host, broker_port)
    return Platform(backend, http, publisher, broker_host, broker_port, whep, encoder, camera)
