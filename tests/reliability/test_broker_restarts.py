"""The broker stopped and started ten times in the middle of a stream of QoS 1 events: every event the producer
published is stored exactly once by the back end's real ingest (batcher, writes) on a real MongoDB-protocol server.

Mosquitto 2.0 restores persistent sessions and their plain subscriptions from its persistence file, but not
their shared (``$share/...``) subscriptions: what is published after a restart and before a share member
has resubscribed reaches no one. The second test shows it for the back end, which consumes through the
``backend`` share group (see docs/reliability.md).
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import paho.mqtt.client as mqtt
import pytest
from pymongo import MongoClient

from services.backend.batching import Batcher
from services.backend.config import BackendSettings
from services.backend.ingest import SUBSCRIBED, Ingest
from services.backend.metrics import Metrics
from services.backend.service import Backend
from services.backend.store.database import Store
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.base import new_id
from shared.contracts.examples import EXAMPLES
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import TopicKind
from tests.reliability.servers import RestartableBroker

pytestmark = [pytest.mark.slow, pytest.mark.broker, pytest.mark.mongo, pytest.mark.timeout(120)]

RATE_HZ = 150.0
Consumer = Callable[[BackendSettings, BusSettings], AbstractContextManager[Bus]]


def event(i: int) -> LocalizedObject:
    base = EXAMPLES[TopicKind.LOCALIZED]
    assert isinstance(base, LocalizedObject)
    t0 = datetime(2026, 5, 1, tzinfo=UTC)
    return base.model_copy(
        update={"id": new_id(), "object_id": f"r{i}", "frame_seq": i, "capture_time": t0 + timedelta(seconds=i)}
    )


def acked(info: mqtt.MQTTMessageInfo) -> bool:
    """Whether the broker sent the PUBACK. A message published while disconnected keeps the info's rc
    NO_CONN (so ``is_published`` raises) although paho queues it and sends it after the reconnect."""
    return bool(info._published)


@contextmanager
def ingest_consumer(settings: BackendSettings, bus_settings: BusSettings) -> Iterator[Bus]:
    """The back end's ingest (store, batcher, deferred acks) on plain subscriptions of a persistent session."""
    store = Store(settings)
    store.setup()
    metrics = Metrics()
    ingest = Ingest(store.db, metrics, history_interval_s=1.0, trajectory_interval_s=1.0)
    batcher = Batcher(ingest.store, metrics, max_batch=1000, wait_s=0.002, max_pending=200)
    bus = Bus(bus_settings, service="backend", instance=settings.instance)
    for topic_filter in SUBSCRIBED:
        bus.subscribe_deferred(topic_filter, batcher.put)
    bus.start()
    try:
        yield bus
    finally:
        bus.stop()
        batcher.stop()
        store.close()


@contextmanager
def backend_consumer(settings: BackendSettings, bus_settings: BusSettings) -> Iterator[Bus]:
    """The whole back end (its ``backend`` share group)."""
    backend = Backend(settings, bus_settings).start()
    try:
        yield backend.bus
    finally:
        backend.stop()


@pytest.fixture
def broker(tmp_path: Path) -> Iterator[RestartableBroker]:
    server = RestartableBroker(tmp_path)
    server.start()
    yield server
    server.stop()


def stream_through_restarts(
    broker: RestartableBroker, mongo_uri: str, consumer: Consumer, restarts: int, up_s: float, consumer_delay_s: int
) -> tuple[set[str], list[str], list[str]]:
    """Publish a stream while the broker restarts; returns (ids published, ids never acked, ids stored)."""
    db_name = f"restarts_{uuid.uuid4().hex[:10]}"
    producer_bus = BusSettings(url=broker.url, reconnect_min_s=1, reconnect_max_s=1)
    consumer_bus = BusSettings(url=broker.url, reconnect_min_s=consumer_delay_s, reconnect_max_s=consumer_delay_s)
    settings = BackendSettings(
        mongo_uri=mongo_uri, database=db_name, admin_password="restart-admin-password-5", server="werkzeug",
        instance=f"r{uuid.uuid4().hex[:6]}",
    )  # fmt: skip
    producer = Bus(producer_bus, service="localization", instance="restarts")  # persistent: resends after reconnect
    sent: list[tuple[str, mqtt.MQTTMessageInfo]] = []
    stop = threading.Event()

    def produce() -> None:
        i = 0
        while not stop.is_set():
            message = event(i)
            sent.append((message.id, producer.publish(topics.localized(message.asset, message.camera), message)))
            i += 1
            time.sleep(1 / RATE_HZ)

    mongo: MongoClient[dict[str, Any]] = MongoClient(mongo_uri)
    try:
        with consumer(settings, consumer_bus) as bus:
            producer.start()
            assert producer.wait_connected(10) and bus.wait_connected(10)
            thread = threading.Thread(target=produce, daemon=True)
            thread.start()
            for _ in range(restarts):
                time.sleep(up_s)
                broker.restart()
            time.sleep(up_s)
            stop.set()
            thread.join(5)
            deadline = time.monotonic() + 30
            while not all(acked(info) for _, info in sent) and time.monotonic() < deadline:
                time.sleep(0.1)
            ids = {mid for mid, _ in sent}
            collection = mongo[db_name]["localized"]
            settle = time.monotonic() + 5
            while collection.count_documents({}) < len(ids) and time.monotonic() < min(deadline, settle):
                time.sleep(0.2)
            stored = [d["_id"] for d in collection.find({}, {"_id": 1})]
        return ids, [mid for mid, info in sent if not acked(info)], stored
    finally:
        stop.set()
        producer.stop()
        mongo.drop_database(db_name)
        mongo.close()


def test_every_event_published_is_stored_once_across_ten_broker_restarts(
    broker: RestartableBroker, mongo_uri: str
) -> None:
    ids, unacked, stored = stream_through_restarts(broker, mongo_uri, ingest_consumer, 10, 0.8, 1)
    assert broker.restarts == 10 and len(ids) > 10 * RATE_HZ * 0.8 * 0.5
    assert unacked == [], f"{len(unacked)} of {len(ids)} publishes never got their PUBACK"
    assert len(stored) == len(set(stored)) == len(ids), (len(stored), len(ids))
    assert set(stored) == ids
    print(f"{len(ids)} events through {broker.restarts} broker restarts, {len(stored)} stored, 0 lost, 0 duplicated")


@pytest.mark.xfail(
    strict=True,
    reason="Mosquitto 2.0 does not restore $share subscriptions from persistence: events published after a "
    "restart, before the back end resubscribes to its 'backend' share group, are lost",
)
def test_the_back_end_share_group_keeps_every_event_across_broker_restarts(
    broker: RestartableBroker, mongo_uri: str
) -> None:
    ids, unacked, stored = stream_through_restarts(broker, mongo_uri, backend_consumer, 2, 1.0, 3)
    assert unacked == []
    assert set(stored) == ids
