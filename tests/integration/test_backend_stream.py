"""The live stream over a real HTTP server: events arrive as they are stored; Last-Event-ID resumes from the store."""

from __future__ import annotations

import http.client
import importlib.util
import json
import queue
import threading
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any
from urllib.parse import urlsplit

import pytest

from services.backend.config import BackendSettings
from services.backend.server import HttpServer
from services.backend.service import Backend
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.base import new_id
from shared.contracts.examples import EXAMPLES
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import TopicKind
from tests.fixtures.mosquitto import SecuredBroker

PASSWORD = "stream-admin-password-9"
WAIT_S = 10.0


@dataclass(frozen=True)
class Event:
    """One parsed Server-Sent Event."""

    id: int
    event: str
    data: str


def call(url: str, method: str = "GET", body: Any = None, headers: dict[str, str] | None = None) -> Any:
    """(status, JSON body) of one request."""
    parts = urlsplit(url)
    conn = http.client.HTTPConnection(parts.hostname or "127.0.0.1", parts.port, timeout=WAIT_S)
    payload = None if body is None else json.dumps(body)
    conn.request(
        method,
        parts.path + (f"?{parts.query}" if parts.query else ""),
        payload,
        {
            "Content-Type": "application/json",
            **(headers or {}),
        },
    )
    response = conn.getresponse()
    data = response.read()
    conn.close()
    return response.status, json.loads(data) if data else None


class SseReader:
    """Reads one event stream in a thread into a queue."""

    def __init__(self, url: str, headers: dict[str, str]) -> None:
        parts = urlsplit(url)
        self.conn = http.client.HTTPConnection(parts.hostname or "127.0.0.1", parts.port, timeout=WAIT_S)
        self.conn.request("GET", f"{parts.path}?{parts.query}", headers=headers)
        self.response = self.conn.getresponse()
        assert self.response.status == 200, self.response.read()
        self.events: queue.Queue[Event] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        fields: dict[str, str] = {}
        pending = ""
        try:
            while chunk := self.response.read1(65536):
                pending += chunk.decode()
                *lines, pending = pending.split("\n")
                for line in lines:
                    if line:
                        name, _, value = line.partition(": ")
                        fields[name] = value
                        continue
                    if "data" in fields and "id" in fields:
                        self.events.put(Event(int(fields["id"]), fields.get("event", "message"), fields["data"]))
                    fields = {}
        except (OSError, ValueError, AttributeError):
            return

    def take(self, n: int) -> list[Event]:
        return [self.events.get(timeout=WAIT_S) for _ in range(n)]

    def close(self) -> None:
        self.conn.close()


def servers() -> list[Any]:
    kinds: list[Any] = ["werkzeug"]
    waitress_missing = importlib.util.find_spec("waitress") is None
    kinds.append(pytest.param("waitress", marks=pytest.mark.skipif(waitress_missing, reason="waitress not installed")))
    return kinds


@dataclass
class Live:
    base: str
    token: str
    publisher: Bus
    backend: Backend


@pytest.fixture(params=servers())
def live(request: pytest.FixtureRequest, mqtt_broker: SecuredBroker, mongo_uri: str) -> Iterator[Live]:
    db_name = f"stream_{uuid.uuid4().hex[:12]}"
    creds = mqtt_broker.users["backend"]
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=db_name,
        admin_password=PASSWORD,
        server=request.param,
        port=0,
        instance="itest",
        stream_poll_s=0.05,
        stream_keepalive_s=1.0,
        ingest_batch_wait_ms=2,
        stream_gap_grace_s=0.5,
    )
    backend = Backend(settings, BusSettings(url=mqtt_broker.url, username=creds.username, password=creds.password))
    backend.start()
    server = HttpServer(backend.app, settings).start()
    pub_creds = mqtt_broker.users["localization"]
    publisher = Bus(
        BusSettings(url=mqtt_broker.url, username=pub_creds.username, password=pub_creds.password),
        service="localization",
        instance="stream-test",
        persistent=False,
    )
    publisher.start()
    assert publisher.wait_connected(WAIT_S) and backend.bus.wait_connected(WAIT_S)
    status, login = call(f"{server.url}/api/v1/auth/login", "POST", {"username": "admin", "password": PASSWORD})
    assert status == 200, login
    try:
        yield Live(server.url, login["token"], publisher, backend)
    finally:
        publisher.stop()
        backend.store.client.drop_database(db_name)
        backend.stop()
        server.stop()


def publish(live: Live, n: int) -> list[LocalizedObject]:
    base = LocalizedObject.model_validate(EXAMPLES[TopicKind.LOCALIZED].model_dump())
    sent: list[LocalizedObject] = []
    for i in range(n):
        message = base.model_copy(update={"id": new_id(), "frame_seq": i, "timestamp": datetime.now(UTC)})
        live.publisher.publish(topics.localized(message.asset, message.camera), message).wait_for_publish(5)
        sent.append(message)
    return sent


def test_events_arrive_live_and_resume_after_reconnect(live: Live) -> None:
    url = f"{live.base}/api/v1/stream?channels=localized&access_token={live.token}"
    first = SseReader(url, {})
    sent = publish(live, 3)
    got = first.take(3)
    assert [e.event for e in got] == ["localized"] * 3
    assert [LocalizedObject.model_validate_json(e.data).id for e in got] == [m.id for m in sent]
    assert [e.id for e in got] == sorted(e.id for e in got)
    first.close()

    missed = publish(live, 4)
    resumed = SseReader(
        f"{live.base}/api/v1/stream?channels=localized",
        {
            "Authorization": f"Bearer {live.token}",
            "Last-Event-ID": str(got[-1].id),
        },
    )
    again = resumed.take(4)
    assert [LocalizedObject.model_validate_json(e.data).id for e in again] == [m.id for m in missed]
    assert again[0].id > got[-1].id
    fresh = SseReader(url, {})
    later = publish(live, 1)
    assert [LocalizedObject.model_validate_json(e.data).id for e in fresh.take(1)] == [later[0].id]
    resumed.close()
    fresh.close()


def test_stream_refuses_bad_requests(live: Live) -> None:
    status, body = call(f"{live.base}/api/v1/stream")
    assert status == 401 and body["error"]["code"] == "unauthorized"
    status, body = call(f"{live.base}/api/v1/stream?channels=secrets&access_token={live.token}")
    assert status == 400 and body["error"]["code"] == "invalid_request"
    status, body = call(
        f"{live.base}/api/v1/stream", headers={"Authorization": f"Bearer {live.token}", "Last-Event-ID": "x1"}
    )
    assert status == 400 and body["error"]["code"] == "invalid_last_event_id"


def test_a_sequence_number_never_written_does_not_stall_the_stream(live: Live) -> None:
    from services.backend.store.sequence import allocate

    reader = SseReader(f"{live.base}/api/v1/stream?channels=localized&access_token={live.token}", {})
    hole = allocate(live.backend.store.db, 1)
    sent = publish(live, 1)
    got = reader.take(1)
    assert got[0].id > hole and LocalizedObject.model_validate_json(got[0].data).id == sent[0].id
    reader.close()
