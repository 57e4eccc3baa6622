"""The back end when its database or broker is away: nothing acknowledged is lost, and it says so."""

from __future__ import annotations

import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.service import Backend
from services.backend.store.assets import status_writes
from services.backend.store.documents import to_model
from services.backend.store.writes import apply
from services.stack.servers import LOOPBACK, find_nx, free_port, mongo_ping, nx_command
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.assets import AssetStatus
from shared.contracts.base import new_id, utc_now
from shared.contracts.examples import EXAMPLES
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import TopicKind
from tests.fixtures.mosquitto import SecuredBroker

PASSWORD = "outage-admin-password-3"


class Nx:
    """An nx-27017 of our own, so it can be stopped and started again on the same port and files."""

    def __init__(self, data_dir: Path) -> None:
        self.port = free_port()
        self.uri = f"mongodb://{LOOPBACK}:{self.port}"
        self.data_dir = data_dir
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        command = nx_command(find_nx(), self.port, self.data_dir)
        self.process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        assert wait_until(lambda: mongo_ping(self.uri), 20), "nx-27017 did not start"

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            self.process.wait(10)


@pytest.fixture
def nx(tmp_path: Path) -> Iterator[Nx]:
    server = Nx(tmp_path / "nx")
    server.start()
    try:
        yield server
    finally:
        server.stop()


def settings(uri: str, **extra: Any) -> BackendSettings:
    return BackendSettings(
        mongo_uri=uri,
        database=f"outage_{uuid.uuid4().hex[:8]}",
        admin_password=PASSWORD,
        server="werkzeug",
        instance="itest",
        mongo_timeout_ms=300,
        ingest_batch_wait_ms=2,
        **extra,
    )


def test_database_outage_holds_messages_until_it_returns(nx: Nx, mqtt_broker: SecuredBroker) -> None:
    creds = mqtt_broker.users["backend"]
    backend = Backend(
        settings(nx.uri), BusSettings(url=mqtt_broker.url, username=creds.username, password=creds.password)
    ).start()
    pub = mqtt_broker.users["localization"]
    publisher = Bus(
        BusSettings(url=mqtt_broker.url, username=pub.username, password=pub.password),
        service="localization",
        instance="outage-test",
        persistent=False,
    )
    publisher.start()
    client: Any = backend.app.test_client()
    try:
        assert backend.bus.wait_connected(10) and publisher.wait_connected(10)
        base = EXAMPLES[TopicKind.LOCALIZED]
        first, second = (base.model_copy(update={"id": new_id()}) for _ in range(2))
        topic = topics.localized(base.asset, base.camera)  # type: ignore[attr-defined]
        publisher.publish(topic, first).wait_for_publish(5)
        coll = backend.store.db["localized"]
        assert wait_until(lambda: coll.find_one({"_id": first.id}))

        nx.stop()
        publisher.publish(topic, second).wait_for_publish(5)
        assert wait_until(lambda: backend.metrics.registry.get_sample_value("inus_backend_store_retries_total"))
        health = client.get("/health")
        assert health.status_code == 503 and health.json["database"]["ok"] is False and health.json["broker"]["ok"]

        nx.start()
        stored = wait_until(lambda: coll.find_one({"_id": second.id}), 30)
        assert stored is not None and to_model(LocalizedObject, stored).id == second.id
        assert wait_until(lambda: client.get("/health").status_code == 200)
    finally:
        publisher.stop()
        backend.stop()


def test_broker_outage_refuses_commands_and_degrades_health(nx: Nx) -> None:
    backend = Backend(settings(nx.uri), BusSettings(url=f"mqtt://{LOOPBACK}:{free_port()}")).start()
    client: Any = backend.app.test_client()
    try:
        login = client.post("/api/v1/auth/login", json={"username": "admin", "password": PASSWORD})
        auth = {"Authorization": f"Bearer {login.json['token']}"}
        status = AssetStatus.model_validate(EXAMPLES[TopicKind.ASSET_STATUS].model_dump())  # uav1 with camera rgb
        apply(backend.store.db, status_writes(status, utc_now()))
        refused = client.post("/api/v1/commands/zoom", json={"asset": "uav1", "camera": "rgb", "zoom": 3}, headers=auth)
        assert refused.status_code == 503 and refused.json["error"]["code"] == "broker_unavailable"
        audit = client.get("/api/v1/commands?status=failed", headers=auth).json["items"]
        assert len(audit) == 1 and audit[0]["issued_by"] == "admin" and audit[0]["kind"] == "zoom"
        health = client.get("/health")
        assert health.status_code == 503 and health.json["broker"]["ok"] is False and health.json["database"]["ok"]
    finally:
        backend.stop()
