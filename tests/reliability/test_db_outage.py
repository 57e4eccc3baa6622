"""The database stopped for 60 s under a steady stream of QoS 1 events, the back end running as its own process.

Real parts: Mosquitto (persistence on), nx-27017 stopped and started again on the same port and data folder,
``python -m services.backend``, and a producer publishing localized fixes with QoS 1 at a steady rate from
before the outage until after it. While the database is away ``/health`` answers 503 (database not ok); once it
is back, every event the broker acknowledged to the producer is in the store exactly once, within
``CATCH_UP_LIMIT_S``, and the back end never exited.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import paho.mqtt.client as mqtt
import pytest
from pymongo import MongoClient

from bench.support.polling import wait_until
from services.stack.servers import free_port
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.base import new_id
from shared.contracts.examples import EXAMPLES
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import TopicKind
from tests.reliability.servers import RestartableBroker, RestartableNx, acked

pytestmark = [pytest.mark.slow, pytest.mark.broker, pytest.mark.mongo, pytest.mark.timeout(240)]

ROOT = Path(__file__).resolve().parents[2]
RATE_HZ = 50.0
OBJECTS = 8
BEFORE_S = 4.0
OUTAGE_S = 60.0
AFTER_S = 4.0
UNHEALTHY_WITHIN_S = 8.0
"""The health check pings with the back end's database timeout (3 s by default): 503 from then on."""
CATCH_UP_LIMIT_S = 30.0
HEALTH_POLL_S = 0.5
PASSWORD = "db-outage-admin-password-8"


@dataclass(frozen=True, slots=True)
class HealthSample:
    """One answer of ``/health``: when it was asked and answered (monotonic), the HTTP status, the database's state
    and the messages received but not stored yet."""

    at: float
    answered: float
    status: int
    database_ok: bool | None
    pending: int


def get_health(url: str) -> HealthSample:
    at = time.monotonic()
    try:
        with urllib.request.urlopen(f"{url}/health", timeout=15) as response:
            status, body = response.status, json.loads(response.read())
    except urllib.error.HTTPError as exc:
        status, body = exc.code, json.loads(exc.read())
    except (urllib.error.URLError, OSError):
        return HealthSample(at, time.monotonic(), 0, None, 0)
    return HealthSample(at, time.monotonic(), status, body["database"]["ok"], body["ingest_pending"])


def event(i: int) -> LocalizedObject:
    """The ``i``-th fix of a few objects seen again and again (so the event lifecycle works as in service)."""
    base = EXAMPLES[TopicKind.LOCALIZED]
    assert isinstance(base, LocalizedObject)
    now = datetime.now(UTC)
    return base.model_copy(
        update={"id": new_id(), "object_id": f"o{i % OBJECTS}", "frame_seq": i, "capture_time": now, "timestamp": now}
    )


@pytest.fixture
def nx(tmp_path: Path) -> Iterator[RestartableNx]:
    server = RestartableNx(tmp_path)
    server.start()
    yield server
    server.stop()


@pytest.fixture
def backend(tmp_path: Path, broker: RestartableBroker, nx: RestartableNx) -> Iterator[tuple[str, str, Any]]:
    """``python -m services.backend`` on the broker and nx; yields (HTTP URL, database name, process)."""
    port = free_port()
    database = f"dbout_{uuid.uuid4().hex[:8]}"
    env = {
        **os.environ,
        "MQTT_URL": broker.url,
        "MONGO_URI": nx.uri,
        "INUS_BACKEND_DATABASE": database,
        "INUS_BACKEND_ADMIN_PASSWORD": PASSWORD,
        "INUS_BACKEND_PORT": str(port),
        "INUS_BACKEND_INSTANCE": "dbout",
    }
    log = (tmp_path / "backend.log").open("wb")
    process = subprocess.Popen([sys.executable, "-m", "services.backend"], cwd=ROOT, env=env, stdout=log, stderr=log)
    url = f"http://127.0.0.1:{port}"
    try:
        assert wait_until(lambda: get_health(url).status == 200, 60, 0.2), "back end not healthy at start"
        yield url, database, process
    finally:
        process.terminate()
        try:
            process.wait(15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        log.close()


def test_database_stopped_for_a_minute_loses_nothing_and_health_says_so(
    broker: RestartableBroker, nx: RestartableNx, backend: tuple[str, str, Any], tmp_path: Path
) -> None:
    url, database, process = backend
    producer = Bus(BusSettings(url=broker.url), service="localization", instance="dbout", persistent=False)
    sent: list[tuple[str, mqtt.MQTTMessageInfo]] = []
    samples: list[HealthSample] = []
    stop = threading.Event()

    def produce() -> None:
        i, next_at = 0, time.monotonic()
        while not stop.is_set():
            message = event(i)
            sent.append((message.id, producer.publish(topics.localized(message.asset, message.camera), message)))
            i += 1
            next_at += 1 / RATE_HZ
            time.sleep(max(0.0, next_at - time.monotonic()))

    def poll_health() -> None:
        while not stop.wait(HEALTH_POLL_S):
            samples.append(get_health(url))

    mongo: MongoClient[dict[str, Any]] = MongoClient(nx.uri, serverSelectionTimeoutMS=5000)
    threads = [threading.Thread(target=produce, daemon=True), threading.Thread(target=poll_health, daemon=True)]
    try:
        producer.start()
        assert producer.wait_connected(10)
        first = event(0)
        producer.publish(topics.localized(first.asset, first.camera), first).wait_for_publish(5)
        collection = mongo[database]["localized"]
        assert wait_until(lambda: collection.find_one({"_id": first.id}), 20), "the back end stores nothing"
        mongo.close()
        for thread in threads:
            thread.start()
        time.sleep(BEFORE_S)
        nx.stop()
        down_at = time.monotonic()
        time.sleep(OUTAGE_S)
        assert process.poll() is None, "the back end exited while the database was away"
        restart_at = time.monotonic()
        nx.start()
        up_at = time.monotonic()
        backlog = len(sent) + 1  # every event published before the database came back, and the first
        mongo = MongoClient(nx.uri, serverSelectionTimeoutMS=5000)
        collection = mongo[database]["localized"]
        caught_up = wait_until(lambda: collection.count_documents({}) >= backlog, CATCH_UP_LIMIT_S, 0.25)
        caught_up_s = time.monotonic() - up_at
        time.sleep(max(0.0, up_at + AFTER_S - time.monotonic()))
        stop.set()
        for thread in threads:
            thread.join(20)
        assert wait_until(lambda: all(acked(info) for _, info in sent), 20), "publishes without PUBACK"
        ids = {mid for mid, _ in sent} | {first.id}
        wait_until(lambda: collection.count_documents({}) >= len(ids), 10, 0.25)
        stored = [d["_id"] for d in collection.find({}, {"_id": 1})]
        healthy_again = wait_until(lambda: get_health(url).status == 200, 10)
    finally:
        stop.set()
        producer.stop()
        mongo.close()

    assert process.poll() is None, "the back end exited"
    before = [s for s in samples if s.answered < down_at]
    during = [s for s in samples if down_at + UNHEALTHY_WITHIN_S <= s.at and s.answered < restart_at]
    assert before and all(s.status == 200 for s in before), [s.status for s in before]
    assert len(during) >= 10, len(during)
    assert all(s.status == 503 and s.database_ok is False for s in during), [
        (round(s.at - down_at, 1), round(s.answered - down_at, 1), s.status) for s in during
    ]
    first_503 = min((s.answered for s in samples if s.status == 503 and s.at >= down_at), default=float("inf"))
    assert healthy_again
    assert len(ids) > RATE_HZ * (BEFORE_S + OUTAGE_S + AFTER_S) * 0.8, len(ids)
    missing = ids - set(stored)
    assert not missing, f"{len(missing)} of {len(ids)} acknowledged events not stored"
    assert len(stored) == len(set(stored)) == len(ids), (len(stored), len(set(stored)), len(ids))
    assert caught_up, f"the {backlog} events of the backlog not stored within {CATCH_UP_LIMIT_S:.0f} s"
    print(
        f"{len(ids)} events at {RATE_HZ:.0f}/s, database away {OUTAGE_S:.0f} s: first 503 after "
        f"{first_503 - down_at:.1f} s, {len(during)} health polls all 503 (up to "
        f"{max(s.pending for s in samples)} messages pending in the back end), every event stored once "
        f"(the backlog of {backlog} within {caught_up_s:.1f} s of the database's return)"
    )
