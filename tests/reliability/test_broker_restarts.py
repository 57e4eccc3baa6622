"""The broker stopped and started ten times in the middle of a stream of QoS 1 events: every event the producer
published is stored exactly once by the back end's real ingest (batcher, writes) on a real MongoDB-protocol server.

Mosquitto 2.0 restores persistent sessions, their queued messages and their plain subscriptions from its
persistence file, but not their shared (``$share/...``) subscriptions: what is published after a restart and
before a share member has subscribed again matches no subscription. The bus subscribes again on every connect,
and a publisher's bus sends such a message again (the broker's PUBACK says "no matching subscribers") for
``unrouted_retry_s`` after its own connect. The second test shows the back end's ``backend`` share group losing
nothing across restarts; the third pins down what the broker keeps and what only the resend saves, and what
neither does (see docs/reliability.md, "Shared subscriptions across broker restarts").
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from datetime import UTC, datetime, timedelta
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
from shared.contracts.topics import Filters, TopicKind
from tests.reliability.servers import RestartableBroker, acked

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


def stream_through_restarts(
    broker: RestartableBroker, mongo_uri: str, consumer: Consumer, restarts: int, up_s: float, consumer_delay_s: int
) -> tuple[set[str], list[str], list[str], dict[str, int]]:
    """Publish a stream while the broker restarts; returns (ids published, ids never acked, ids stored, the
    producer's bus counters)."""
    db_name = f"restarts_{uuid.uuid4().hex[:10]}"
    producer_bus = BusSettings(url=broker.url, reconnect_min_s=1, reconnect_max_s=1)  # resends for 30 s (default)
    consumer_bus = BusSettings(url=broker.url, reconnect_min_s=consumer_delay_s, reconnect_max_s=consumer_delay_s)
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=db_name,
        admin_password="restart-admin-password-5",
        server="werkzeug",
        instance=f"r{uuid.uuid4().hex[:6]}",
    )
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
        return ids, [mid for mid, info in sent if not acked(info)], stored, producer.stats()
    finally:
        stop.set()
        producer.stop()
        mongo.drop_database(db_name)
        mongo.close()


def test_every_event_published_is_stored_once_across_ten_broker_restarts(
    broker: RestartableBroker, mongo_uri: str
) -> None:
    ids, unacked, stored, _ = stream_through_restarts(broker, mongo_uri, ingest_consumer, 10, 0.8, 1)
    assert broker.restarts == 10 and len(ids) > 10 * RATE_HZ * 0.8 * 0.5
    assert unacked == [], f"{len(unacked)} of {len(ids)} publishes never got their PUBACK"
    assert len(stored) == len(set(stored)) == len(ids), (len(stored), len(ids))
    assert set(stored) == ids
    print(f"{len(ids)} events through {broker.restarts} broker restarts, {len(stored)} stored, 0 lost, 0 duplicated")


def test_the_back_end_share_group_keeps_every_event_across_broker_restarts(
    broker: RestartableBroker, mongo_uri: str
) -> None:
    # The consumer comes back 3 s after each restart, the producer after 1 s: for about 2 s the 'backend'
    # share group does not exist on the broker, and only the producer's resend gets those events through.
    ids, unacked, stored, counters = stream_through_restarts(broker, mongo_uri, backend_consumer, 2, 1.0, 3)
    assert unacked == []
    assert len(stored) == len(set(stored)), "stored twice"
    assert set(stored) == ids, f"{len(ids - set(stored))} of {len(ids)} events lost"
    assert counters["resent_unrouted"] > 0, "the restarts opened no window: the test proves nothing"
    print(f"{len(ids)} events through 2 restarts into the share group, {counters['resent_unrouted']} sent again")


class Collector:
    """A bus on one filter (optionally in a share group) that keeps the ids it receives."""

    def __init__(self, url: str, name: str, share_group: str | None) -> None:
        self.ids: set[str] = set()
        self._url, self._name, self._group = url, name, share_group
        self.bus: Bus | None = None

    def start(self) -> None:
        self.bus = Bus(BusSettings(url=self._url), service="collector", instance=self._name)
        self.bus.subscribe(Filters.LOCALIZED, lambda d: self.ids.add(d.message.id), share_group=self._group)
        self.bus.start()
        assert self.bus.wait_connected(10)

    def stop(self) -> None:
        assert self.bus is not None
        self.bus.stop()  # its persistent session stays on the broker (120 s)


def publish_batch(producer: Bus, tag: int, n: int = 5) -> set[str]:
    """Publish ``n`` events and wait for their PUBACKs; returns their ids."""
    batch = [event(tag * 100 + i) for i in range(n)]
    infos = [producer.publish(topics.localized(m.asset, m.camera), m) for m in batch]
    for info in infos:
        info.wait_for_publish(5)
    return {m.id for m in batch}


def settle(collector: Collector, expected: set[str], timeout_s: float = 8.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not expected <= collector.ids and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # anything else that is coming


def test_what_survives_a_broker_restart_for_a_share_group(broker: RestartableBroker) -> None:
    """Kept by the broker: messages queued for an offline member before the restart. Dropped by the broker:
    messages published after the restart until a member has subscribed again; the publisher's resend saves
    them, unless another (plain) subscription matched them, which makes the broker report them delivered."""
    member = Collector(broker.url, "member", "g")
    member.start()
    plain_settings = BusSettings(url=broker.url, reconnect_min_s=1, reconnect_max_s=1, unrouted_retry_s=0)
    resend_settings = plain_settings.model_copy(update={"unrouted_retry_s": 30})
    no_resend = Bus(plain_settings, service="producer", instance="once").start()
    resend = Bus(resend_settings, service="producer", instance="again").start()
    try:
        assert no_resend.wait_connected(10) and resend.wait_connected(10)
        member.stop()
        queued = publish_batch(no_resend, 1)  # the member's offline session holds its share: queued
        broker.restart()
        assert no_resend.wait_connected(10) and resend.wait_connected(10)
        dropped = publish_batch(no_resend, 2)  # no $share subscription on the broker now: routed to no one
        saved = publish_batch(resend, 3)
        time.sleep(0.5)  # the resends find no one either, for now
        member.start()
        after = publish_batch(no_resend, 4)
        settle(member, queued | saved | after)
        assert queued <= member.ids, "messages queued before the restart were lost"
        assert after <= member.ids
        assert saved <= member.ids, "the publisher's resend did not reach the returning member"
        assert not dropped & member.ids, "the broker kept the share group across the restart: update the docs"
        assert no_resend.stats()["unrouted"] == len(dropped)
        assert resend.stats()["resent_unrouted"] >= len(saved)

        observer = Collector(broker.url, "observer", None)  # a plain, persistent subscription on the same topic
        observer.start()
        member.stop()
        broker.restart()
        assert resend.wait_connected(10)
        time.sleep(0.5)
        observed = publish_batch(resend, 5)  # the observer's restored subscription matches: PUBACK success
        member.start()
        settle(observer, observed)
        assert observed <= observer.ids
        assert not observed & member.ids, "the share group got what only a plain subscription matched"
        observer.stop()
    finally:
        no_resend.stop()
        resend.stop()
        if member.bus is not None:
            member.bus.stop()
