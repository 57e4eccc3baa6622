"""A consumer slower than its frame stream: frames are dropped (oldest first) and counted, the buffer and the
process's memory stay bounded, and the QoS 1 events on the same connection are all handled."""

from __future__ import annotations

import os
import threading
import time
import uuid

import pytest

from shared.bus import Bus, BusSettings, Delivery
from shared.bus.lanes import Lane
from shared.contracts import topics
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import Filters
from tests.fixtures.mosquitto import DevBroker
from tests.fuzz import payloads
from tests.reliability.servers import rss_bytes
from tests.reliability.test_broker_restarts import event

pytestmark = [pytest.mark.slow, pytest.mark.broker, pytest.mark.timeout(90)]

FRAMES = 2500
FRAME_BYTES = 40_000
EVENTS = 300
HANDLER_S = 0.02
RSS_LIMIT = 48 * 1024 * 1024
"""Less than half of the ~100 MB of frames sent: they cannot all have been held."""


def test_a_slow_consumer_drops_frames_but_never_events(mqtt_dev_broker: DevBroker) -> None:
    settings = BusSettings(url=mqtt_dev_broker.url, session_expiry_s=0)
    consumer = Bus(settings, service="detection", instance=uuid.uuid4().hex[:8], persistent=False)
    producer = Bus(settings, service="ingest", instance=uuid.uuid4().hex[:8], persistent=False)
    frames_seen: list[int] = []
    events_seen: list[str] = []
    lock = threading.Lock()
    deepest = [0]

    def on_frame(delivery: Delivery) -> None:
        time.sleep(HANDLER_S)
        with lock:
            frames_seen.append(delivery.message.frame.seq)  # type: ignore[attr-defined]
            deepest[0] = max(deepest[0], len(frame_lane()))

    def on_event(delivery: Delivery) -> None:
        assert isinstance(delivery.message, LocalizedObject)
        with lock:
            events_seen.append(delivery.message.id)

    consumer.subscribe(Filters.FRAMES, on_frame)

    def frame_lane() -> Lane:
        return consumer._subs[0].lane

    consumer.subscribe(Filters.LOCALIZED, on_event)
    header = payloads.frame_header()
    image = payloads.jpeg(64, 48).ljust(FRAME_BYTES, b"\0")
    with consumer, producer:
        assert consumer.wait_connected(10) and producer.wait_connected(10)  # subscriptions acknowledged
        rss_before = rss_bytes(os.getpid())
        sent: list[str] = []
        for i in range(FRAMES):
            frame = header.model_copy(update={"frame": header.frame.model_copy(update={"seq": i})})
            # written to the socket before the next: the growth measured is the consumer's, not the producer's queue
            producer.publish_frame(frame, image).wait_for_publish(5)
            if i % (FRAMES // EVENTS) == 0 and len(sent) < EVENTS:
                message = event(i)
                sent.append(message.id)
                producer.publish(topics.localized(message.asset, message.camera), message)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (len(events_seen) < len(sent) or consumer.stats()["queued"]):
            time.sleep(0.1)
        rss_growth = rss_bytes(os.getpid()) - rss_before
        stats = consumer.stats()
    assert sorted(events_seen) == sorted(sent) and len(sent) == EVENTS
    assert stats["dropped"] > 0, stats
    frames_received = stats["received"] - len(events_seen)
    assert frames_received == len(frames_seen) + stats["dropped"], stats  # every frame handled or counted
    assert frames_seen == sorted(frames_seen)  # the oldest are dropped; order is kept
    assert 0 < deepest[0] <= settings.frame_buffer
    assert rss_growth < RSS_LIMIT, f"RSS grew by {rss_growth / 1e6:.1f} MB"
    print(
        f"frames received {frames_received}, handled {len(frames_seen)}, dropped {stats['dropped']}, "
        f"events {len(events_seen)}/{EVENTS}, RSS growth {rss_growth / 1e6:.1f} MB"
    )
